// vc3d-points: single image to point cloud on the cube dataset (train one model, or run the
// four-way Chamfer/Hausdorff x clean/noisy experiment).
#include "data_parallel_tool.h"
#include "points_run.h"
#include "tool_main.h"
#include "vc3d/learning/points_training.h"

#include <iostream>
#include <map>

namespace {

namespace vl = vc3d::learning;

// Reads every key of configs/points.yaml into the run options (defaults where a key is absent).
vl::PointsRunOptions read_options(vc3d::tools::Config& c) {
  vl::PointsRunOptions o;
  o.split.train_cubes = c.get<int>("split.train_cubes", o.split.train_cubes);
  o.split.eval_cubes = c.get<int>("split.eval_cubes", o.split.eval_cubes);
  o.split.seed = c.get<std::uint64_t>("split.seed", o.split.seed);
  o.model.image_size = c.get<int>("model.image_size", o.model.image_size);
  o.model.channels = c.get<int>("model.channels", o.model.channels);
  o.model.feature_dim = c.get<int>("model.feature_dim", o.model.feature_dim);
  o.model.num_points = c.get<int>("model.num_points", o.model.num_points);
  o.model.decoder = vl::parse_point_decoder(c.get<std::string>("model.decoder", vl::to_string(o.model.decoder)));
  o.train.epochs = c.get<int>("train.epochs", o.train.epochs);
  o.train.batch_size = c.get<int>("train.batch_size", o.train.batch_size);
  o.train.learning_rate = c.get<double>("train.learning_rate", o.train.learning_rate);
  o.train.lr_decay = c.get<double>("train.lr_decay", o.train.lr_decay);
  o.train.seed = c.get<std::uint64_t>("train.seed", o.train.seed);
  o.train.fscore_threshold = c.get<double>("train.fscore_threshold", o.train.fscore_threshold);
  o.train.eval_every = c.get<int>("train.eval_every", o.train.eval_every);
  o.checkpoint_every = c.get<int>("output.checkpoint_every", o.checkpoint_every);
  return o;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"vc3d-points: single image to point cloud (Chamfer / Hausdorff losses) on the cube dataset"};
  app.require_subcommand(1);
  auto* train = app.add_subcommand("train", "train one model");
  auto* experiment = app.add_subcommand("experiment", "train CD/HD x clean/noisy and write table.md, analysis.md");
  vc3d::tools::CommonOptions train_opts, exp_opts;
  vc3d::tools::add_common_options(*train, train_opts);
  vc3d::tools::add_common_options(*experiment, exp_opts);
  std::string train_data, exp_data, variant = "clean", loss = "chamfer";
  bool resume = false;
  train->add_flag("--resume", resume, "Continue from <output-dir>/checkpoint.pt (after an interruption)");
  train->add_option("--data", train_data, "cube dataset folder (vc3d-cubes output)")->required();
  train->add_option("--variant", variant, "training targets")->check(CLI::IsMember({"clean", "noisy"}));
  train->add_option("--loss", loss, "training loss")->check(CLI::IsMember({"chamfer", "hausdorff"}));
  experiment->add_option("--data", exp_data, "cube dataset folder (vc3d-cubes output)")->required();
  experiment->add_flag("--resume", resume,
                       "Continue an interrupted experiment: finished trainings are restored from their "
                       "<output-dir>/<run>/checkpoint.pt, the interrupted one continues, the rest start");
  vc3d::tools::DataParallelOptions parallel;
  vc3d::tools::add_data_parallel_options(*train, parallel);
  vc3d::tools::add_data_parallel_options(*experiment, parallel);
  return vc3d::tools::tool_main(app, argc, argv, [&] {
    const bool is_train = train->parsed();
    if (const auto code = vc3d::tools::launch_ranks_if_requested(parallel, argc, argv)) return *code;
    vc3d::tools::CommonOptions& opts = is_train ? train_opts : exp_opts;
    vc3d::tools::configure_threads(opts.threads);
    auto config = vc3d::tools::load_config(opts);
    vl::PointsRunOptions o = read_options(config);
    const int grid_views = config.get<int>("output.grid_views", 6);
    const int baseline_steps = config.get<int>("baseline.steps", 300);
    config.check_all_used();
    if (grid_views < 0 || grid_views > 64)
      throw std::invalid_argument("output.grid_views is " + std::to_string(grid_views) + "; expected 0..64");
    o.data_dir = is_train ? train_data : exp_data;
    if (!std::filesystem::is_directory(o.data_dir / "clean"))
      throw vc3d::tools::UsageError("--data " + o.data_dir.string() + " has no clean/ folder; expected vc3d-cubes output");
    if (is_train) {
      o.variant = vl::parse_cube_variant(variant);
      o.train.loss = vl::parse_points_loss(loss);
    }
    o.resume = resume;
    vl::validate(o);  // every option, the split and meta.json, before anything is written
    const auto checkpoint = opts.output_dir / "checkpoint.pt";
    // The experiment's trainings checkpoint into <output-dir>/<run>/checkpoint.pt.
    const auto checkpoint_of = [&](const std::string& run) { return opts.output_dir / run / "checkpoint.pt"; };
    std::vector<vl::EpochRecord> before;
    std::map<std::string, std::vector<vl::EpochRecord>> before_of;  // the experiment's, by run
    if (resume && is_train) {
      if (!std::filesystem::exists(checkpoint))
        throw vc3d::tools::UsageError("--resume: no checkpoint at " + checkpoint.string());
      before = vl::read_points_checkpoint(checkpoint).history;  // a corrupt one is bad input (exit 2)
    } else if (resume) {
      for (const auto v : {vl::CubeVariant::clean, vl::CubeVariant::noisy})
        for (const auto l : {vl::PointsLoss::chamfer, vl::PointsLoss::hausdorff}) {
          const std::string run = vl::run_name(v, l);
          if (std::filesystem::exists(checkpoint_of(run)))
            before_of[run] = vl::read_points_checkpoint(checkpoint_of(run)).history;  // corrupt: exit 2
        }
      if (before_of.empty())
        throw vc3d::tools::UsageError("--resume: no checkpoint in " + opts.output_dir.string() +
                                      "/<run>/ (only an interrupted experiment leaves one)");
    }
    // Data-parallel ranks (a world of one without launch variables): every rank trains on its
    // share of each batch, rank 0 alone writes the run folder.
    vc3d::learning::ProcessGroup group = vc3d::tools::join_process_group(parallel);
    vl::ParallelHooks hooks;
    if (group.distributed()) {
      hooks.rank = group.rank();
      hooks.world_size = group.world_size();
      hooks.writes_outputs = group.is_root();
      hooks.after_backward = [&](const std::vector<torch::Tensor>& p) { group.average_gradients(p); };
      hooks.synchronize = [&](const std::vector<torch::Tensor>& t) { group.broadcast(t, 0); };
      hooks.any = [&](bool stop) { return group.any(stop); };
      hooks.group = &group;
      std::cerr << "vc3d-points: rank " << group.rank() << " of " << group.world_size() << "\n";
    }
    vc3d::tools::RunStart start;
    start.resume = resume;
    start.resume_hint = is_train ? "--resume to continue its training" : "--resume to continue its trainings";
    if (group.is_root()) vc3d::tools::begin_run(opts, config, start);
    namespace pts = vc3d::tools::points;
    try {
      if (is_train) {
        const std::string label = vl::run_name(o.variant, o.train.loss);
        std::cerr << "vc3d-points: " << label << ": training on " << o.split.train_cubes << " cubes, evaluating on "
                  << o.split.eval_cubes << "\n";
        if (resume)
          std::cerr << "vc3d-points: resuming after epoch " << before.size() << "\n";
        if (!group.is_root()) {
          vl::run_points_training(o, checkpoint, {}, hooks);
          group.barrier();
          return 0;
        }
        const auto r = vl::run_points_training(o, checkpoint, pts::RunLog(opts.output_dir, label, o.train.epochs, before),
                                               hooks);
        group.barrier();
        pts::write_run(opts.output_dir, o, r, grid_views);
        std::cerr << "vc3d-points: done in " << r.seconds << " s; eval CD " << r.final_eval.chamfer << " HD "
                  << r.final_eval.hausdorff << " F " << r.final_eval.fscore << "\n";
      } else if (!group.is_root()) {
        vl::run_points_experiment(o, baseline_steps, checkpoint_of, {}, {}, hooks);
        group.barrier();
        return 0;
      } else {
        std::map<std::string, pts::RunLog> logs;
        if (resume)
          for (const auto& [run, history] : before_of)
            std::cerr << "vc3d-points: " << run << ": resuming after epoch " << history.size() << " of "
                      << o.train.epochs << "\n";
        const auto experiment = vl::run_points_experiment(
            o, baseline_steps, checkpoint_of,
            [&](const std::string& run, const vl::EpochRecord& r) {
              auto it = logs.find(run);
              if (it == logs.end())
                it = logs.emplace(run, pts::RunLog(opts.output_dir / run, run, o.train.epochs, before_of[run])).first;
              it->second(r);
            },
            [&](const vl::PointsExperimentRun& run) {
              vl::PointsRunOptions ro = o;
              ro.variant = run.variant;
              ro.train.loss = run.loss;
              pts::write_run(opts.output_dir / vl::run_name(run.variant, run.loss), ro, run.result, grid_views);
            },
            hooks);
        group.barrier();
        pts::write_experiment(opts.output_dir, o, experiment);
        std::cerr << "vc3d-points: wrote " << (opts.output_dir / "table.md").string() << "\n";
      }
    } catch (const vc3d::Interrupted& e) {
      // The message names the epoch and the checkpoint (for the experiment, its run's folder).
      throw vc3d::Interrupted(e.signal(), std::string(e.what()) + "; resume with: " + vc3d::tools::resume_command());
    }
    return 0;
  });
}

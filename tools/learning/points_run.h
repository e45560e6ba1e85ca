#pragma once
// vc3d-points' outputs: the per-epoch logs, a run's predictions, picture and metrics, and the
// experiment's tables and analysis. The library (vc3d/learning/points_training.h) trains and
// returns results; this writes them.
#include <filesystem>
#include <string>

#include <nlohmann/json.hpp>

#include "vc3d/learning/points_training.h"

namespace vc3d::tools::points {

/// history.csv and history.json of one run, rewritten (atomically) after every epoch, and one
/// progress line per epoch on stderr.
class RunLog {
 public:
  /// `before`: a resumed run's earlier epochs (written with the next epoch, not printed).
  RunLog(std::filesystem::path out, std::string label, int epochs,
         const std::vector<learning::EpochRecord>& before = {});
  void operator()(const learning::EpochRecord& record);

 private:
  void add(const learning::EpochRecord& record);
  std::filesystem::path out_;
  std::string label_;
  int epochs_;
  std::string csv_;
  nlohmann::json json_ = nlohmann::json::array();
};

/// Writes a finished run into `out`: predictions/<cube>_<view>_{pred,gt}.ply and
/// predictions.png (input | ground truth | prediction) for `grid_views` evaluation views spread
/// over the evaluation set, and metrics.json.
void write_run(const std::filesystem::path& out, const learning::PointsRunOptions& options,
               const learning::PointsRunResult& result, int grid_views);

/// Writes the experiment's table.md, table.json and analysis.md into `out`.
void write_experiment(const std::filesystem::path& out, const learning::PointsRunOptions& base,
                      const learning::PointsExperiment& experiment);

}  // namespace vc3d::tools::points

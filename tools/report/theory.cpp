#include "theory.h"

#include <cmath>
#include <fstream>
#include <sstream>

#include <nlohmann/json.hpp>
#include <torch/types.h>

#include "vc3d/learning/hausdorff_distance.h"
#include "vc3d/rendering/compositing.h"

namespace vc3d::report {
namespace fs = std::filesystem;

namespace {

std::string sci(double v, int digits = 3) {
  std::ostringstream s;
  s.precision(digits);
  s << std::scientific << v;
  return s.str();
}

std::string fixed(double v, int digits = 4) {
  std::ostringstream s;
  s.precision(digits);
  s << std::fixed << v;
  return s.str();
}

std::string figure1() {
  // Segments x1-x2, x2-x3, x3-x4 of Figure 1 (framework-facts.md): lengths in m, sigma in 1/m.
  const auto sigmas = torch::tensor({3.0, 10.0, 5.0}, torch::kDouble);
  const auto lengths = torch::tensor({2.0, 1.0, 3.0}, torch::kDouble);
  std::ostringstream md;
  md << "### Problem 1.3: transmittance through Figure 1's medium\n\n"
     << "In a homogeneous segment of density sigma and length l the transmittance is exp(-sigma l), "
        "and transmittances of consecutive segments multiply, so T(x1, x4) = exp(-sum_i sigma_i l_i). "
        "The optical depth does not depend on the direction of travel, so T(x4, x1) = T(x1, x4).\n\n"
     << "| from | to | optical depth | T (vc3d::rendering::transmittance) |\n| --- | --- | --- | --- |\n";
  const char* ends[] = {"x2", "x3", "x4"};
  for (int k = 1; k <= 3; ++k) {
    const double t = rendering::transmittance(sigmas.slice(0, 0, k), lengths.slice(0, 0, k)).item<double>();
    md << "| x1 | " << ends[k - 1] << " | " << fixed(-std::log(t), 1) << " | " << sci(t) << " |\n";
  }
  const double total = rendering::transmittance(sigmas, lengths).item<double>();
  md << "\nSo **T(x4, x1) = exp(-(3 x 2 + 10 x 1 + 5 x 3)) = exp(-31) = " << sci(total)
     << "**: the medium is practically opaque.\n";
  return md.str();
}

std::string hausdorff_metric() {
  torch::manual_seed(7);
  const auto opts = torch::TensorOptions().dtype(torch::kDouble);
  const auto a = torch::rand({200, 3}, opts);
  const auto b = torch::rand({150, 3}, opts) + 0.1;
  const auto c = torch::randn({180, 3}, opts) * 0.5;
  auto h = [](const torch::Tensor& x, const torch::Tensor& y) {
    return learning::hausdorff_distance(x, y).item<double>();
  };
  const double hab = h(a, b), hba = h(b, a), hbc = h(b, c), hac = h(a, c), haa = h(a, a);
  std::ostringstream md;
  md << "### Problem 2.1(a): the Hausdorff distance is a metric\n\n"
     << "For non-empty finite sets P, Q with d(p, Q) = min_q |p - q|, the directed distance is "
        "d(P, Q) = max_p d(p, Q) and h(P, Q) = max{d(P, Q), d(Q, P)}.\n\n"
     << "- **Positivity.** Every |p - q| >= 0, so every min and max of them is >= 0: h(P, Q) >= 0.\n"
     << "- **Identity.** h(P, P) = 0 because each p is at distance 0 from itself. Conversely, if "
        "h(P, Q) = 0 then d(p, Q) = 0 for every p in P, and since Q is finite the minimum is attained: "
        "some q equals p, so P is a subset of Q; symmetrically Q is a subset of P, hence P = Q. "
        "(For infinite sets this needs closed sets.)\n"
     << "- **Symmetry.** The definition is the max of the two directed distances, which is symmetric "
        "in P and Q.\n"
     << "- **Triangle inequality.** Take any a in A. Let b* in B be nearest to a and c* in C nearest "
        "to b*. Then d(a, C) <= |a - c*| <= |a - b*| + |b* - c*| = d(a, B) + d(b*, C) <= d(A, B) + "
        "d(B, C). Taking the max over a gives d(A, C) <= d(A, B) + d(B, C); the same argument from C's "
        "side gives d(C, A) <= d(C, B) + d(B, A). Both are <= h(A, B) + h(B, C), so "
        "h(A, C) <= h(A, B) + h(B, C).\n\n"
     << "Checked numerically with vc3d::learning::hausdorff_distance on three seeded random clouds "
        "(200, 150 and 180 points): h(A, B) = " << fixed(hab) << ", h(B, A) = " << fixed(hba)
     << " (symmetric), h(A, A) = " << fixed(haa, 1) << ", and h(A, C) = " << fixed(hac)
     << " <= h(A, B) + h(B, C) = " << fixed(hab + hbc) << ".\n";
  return md.str();
}

std::string read_text(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

// The first file named `name` among the runs of `section`.
fs::path find_in_runs(const std::vector<Run>& runs, Section section, const std::string& name) {
  for (const auto& run : runs) {
    if (run.section != section) continue;
    for (const auto& list : {run.markdowns, run.jsons}) {
      for (const auto& f : list) {
        if (f.filename() == name) return f;
      }
    }
  }
  return {};
}

// A table of the single trainings among the runs (`vc3d-points train` folders: metrics.json
// with a "loss" and history.json), as `make demo` makes them: each model's evaluation metrics
// and the fraction of predicted points that received a gradient in its last epoch. "" if none.
std::string point_trainings_table(const std::vector<Run>& runs) {
  std::ostringstream rows;
  for (const auto& run : runs) {
    if (run.section != Section::kPoints) continue;
    const fs::path metrics_file = run.dir / "metrics.json", history_file = run.dir / "history.json";
    if (!fs::exists(metrics_file) || !fs::exists(history_file)) continue;
    try {
      const auto metrics = nlohmann::json::parse(read_text(metrics_file));
      const auto history = nlohmann::json::parse(read_text(history_file));
      if (!metrics.contains("loss") || !history.is_array() || history.empty()) continue;
      const auto& eval = metrics.at("eval");
      rows << "| " << metrics.value("variant", "?") << ", " << metrics.at("loss").get<std::string>()
           << " | " << sci(eval.at("chamfer").get<double>()) << " | "
           << fixed(eval.at("hausdorff").get<double>()) << " | "
           << fixed(eval.at("fscore").get<double>(), 3) << " | "
           << fixed(100 * history.back().at("grad_fraction").get<double>(), 3) << "% |\n";
    } catch (const nlohmann::json::exception&) {
      continue;  // not a training run of this form
    }
  }
  if (rows.str().empty()) return {};
  return "| model | eval CD | eval HD | F-score | points with a gradient (last epoch) |\n"
         "| --- | --- | --- | --- | --- |\n" + rows.str();
}

std::string cited(const std::vector<Run>& runs, Section section, const std::string& file,
                  const std::string& question, const std::string& reasoning,
                  const std::string& short_runs = {}) {
  std::ostringstream md;
  md << "### " << question << "\n\n" << reasoning << "\n\n";
  const fs::path found = find_in_runs(runs, section, file);
  if (found.empty()) {
    if (!short_runs.empty()) {
      md << "**Measured in the short trainings given** (far from converged; the experiment below "
            "measures the full recipe):\n\n" << short_runs << "\n";
    }
    md << "_No measured run was given for this question: run `" << how_to_make(section)
       << "` and pass its folder to vc3d-report to see the measurements._\n";
  } else {
    md << "**Measured** (from `" << found.string() << "`):\n\n" << read_text(found) << "\n";
  }
  return md.str();
}

}  // namespace

TheoryAnswers compute_theory_answers(const std::vector<Run>& runs) {
  TheoryAnswers answers;
  answers.markdown += figure1() + "\n" + hausdorff_metric() + "\n";
  answers.markdown += cited(
      runs, Section::kPoints, "analysis.md", "Problem 2.2(d): why is the Hausdorff loss rarely used?",
      "The Hausdorff distance is a max over points of a min over points: its gradient reaches one "
      "predicted point (or one target point) per cloud and step, so nearly all of a predicted cloud "
      "gets no learning signal, and the one point that does is, by construction, the worst outlier "
      "of either cloud: a single noisy or outlier target point decides the loss. The Chamfer "
      "distance averages over every point of both clouds, so every point receives a gradient and "
      "single outliers are diluted.",
      point_trainings_table(runs));
  answers.markdown += "\n" + cited(
      runs, Section::kSurface, "answers.md", "Problem 3.3: f0 against f1, and does f2 do better?",
      "A degree-0 basis fits a weighted average of constraint values (a Shepard interpolant): away "
      "from the constraints its value flattens and the zero set is pulled toward the data's centre "
      "of mass, rounding corners. Degree 1 fits a local plane, reproducing linear functions exactly, "
      "so the signed distance near a smooth surface is modelled well. Degree 2 adds curvature terms "
      "(10 unknowns) that need well-spread neighbourhoods: on nearly planar or sparse neighbourhoods "
      "the system is ill-conditioned and needs regularisation.");
  return answers;
}

}  // namespace vc3d::report

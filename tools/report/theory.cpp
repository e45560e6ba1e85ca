#include "theory.h"

#include <cmath>
#include <sstream>

#include <torch/types.h>

#include "vc3d/learning/hausdorff_distance.h"
#include "vc3d/rendering/compositing.h"

namespace vc3d::report {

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

std::string transmittance_answer_impl() {
  // Segments x1-x2, x2-x3, x3-x4 of Figure 1 (framework-facts.md): lengths in m, sigma in 1/m.
  const auto sigmas = torch::tensor({3.0, 10.0, 5.0}, torch::kDouble);
  const auto lengths = torch::tensor({2.0, 1.0, 3.0}, torch::kDouble);
  std::ostringstream md;
  md << ""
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

std::string hausdorff_metric_impl() {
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
  md << ""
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

}  // namespace

std::string transmittance_answer() { return transmittance_answer_impl(); }

std::string hausdorff_metric_answer() { return hausdorff_metric_impl(); }

std::string hausdorff_loss_reasoning() {
  return "The Hausdorff distance is a max over points of a min over points: its gradient reaches one "
         "predicted point (or one target point) per cloud and step, so nearly all of a predicted cloud "
         "gets no learning signal, and the one point that does is, by construction, the worst outlier "
         "of either cloud: a single noisy or outlier target point decides the loss. The Chamfer "
         "distance averages over every point of both clouds, so every point receives a gradient and "
         "single outliers are diluted. The table above measures both effects: the column of points "
         "with a gradient, and the clean against noisy rows.";
}

std::string mls_degree_reasoning() {
  return "A degree-0 basis fits a weighted average of constraint values (a Shepard interpolant): away "
         "from the constraints its value flattens and the zero set is pulled toward the data's centre "
         "of mass, rounding corners. Degree 1 fits a local plane, reproducing linear functions exactly, "
         "so the signed distance near a smooth surface is modelled well. Degree 2 adds curvature terms "
         "(10 unknowns) that need well-spread neighbourhoods: on nearly planar or sparse neighbourhoods "
         "the system is ill-conditioned and needs regularisation.";
}

}  // namespace vc3d::report

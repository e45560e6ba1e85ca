#pragma once
// The course's theory questions, answered with numbers computed by vc3d's own routines and with
// citations of the measured runs handed to the report.

#include <string>
#include <vector>

#include "report_builder.h"

namespace vc3d::report {

struct TheoryAnswers {
  std::string markdown;  // the answers as Markdown (rendered into the HTML page as well)
};

/// Computes the Figure 1 transmittance with vc3d::rendering::transmittance, checks the Hausdorff
/// metric axioms numerically with vc3d::learning::hausdorff_distance, and cites the Problem 2
/// and Problem 3 runs among `runs` (their analysis/table files) for the empirical questions.
TheoryAnswers compute_theory_answers(const std::vector<Run>& runs);

}  // namespace vc3d::report

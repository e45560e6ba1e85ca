#pragma once
// The course's theory questions, answered with numbers computed by vc3d's own routines; each
// answer is placed under the question it belongs to.

#include <string>

namespace vc3d::report {

/// Problem 1.3: the transmittance through Figure 1's medium, computed with
/// vc3d::rendering::transmittance (Markdown, with a table of the partial transmittances).
std::string transmittance_answer();

/// Problem 2.1(a): the proof that the Hausdorff distance is a metric, with a numerical check of
/// the axioms by vc3d::learning::hausdorff_distance on seeded random clouds (Markdown).
std::string hausdorff_metric_answer();

/// Problem 2.2(d): why the Hausdorff loss is rarely used, the reasoning (Markdown); the measured
/// evidence is the Problem 2 table and analysis next to it.
std::string hausdorff_loss_reasoning();

/// Problem 3.3: f0 against f1 and whether f2 does better, the reasoning (Markdown); the measured
/// evidence is the Problem 3 table and answers next to it.
std::string mls_degree_reasoning();

}  // namespace vc3d::report

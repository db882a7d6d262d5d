#pragma once
/// Metrics shared by the quality harnesses: ROC curves, precision and recall, angles.

#include <cstdint>
#include <vector>

namespace noctua::eval {

/// One operating point of a detector swept over a parameter.
struct RocPoint {
  double param = 0.0;  ///< The swept parameter's value (e.g. dt in us).
  double fpr = 0.0;    ///< False positive rate: noise events kept / noise events.
  double tpr = 0.0;    ///< True positive rate: signal events kept / signal events.
};

/// Area under the ROC curve through the points, with (0,0) and (1,1) added, by the trapezoid rule
/// over the points sorted by FPR (the upper envelope is not taken: the curve is what was measured).
double RocAuc(std::vector<RocPoint> points);

/// TPR at the given FPR, interpolated linearly on the curve as RocAuc builds it.
double TprAtFpr(std::vector<RocPoint> points, double fpr);

struct PrecisionRecall {
  uint64_t true_positives = 0;
  uint64_t false_positives = 0;
  uint64_t false_negatives = 0;
  [[nodiscard]] double precision() const;
  [[nodiscard]] double recall() const;
  [[nodiscard]] double f1() const;
};

}  // namespace noctua::eval

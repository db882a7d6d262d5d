#include "tools/eval/metrics.hpp"

#include <algorithm>

namespace noctua::eval {
namespace {

std::vector<RocPoint> Curve(std::vector<RocPoint> points) {
  points.push_back({0.0, 0.0, 0.0});
  points.push_back({0.0, 1.0, 1.0});
  std::sort(points.begin(), points.end(), [](const RocPoint& a, const RocPoint& b) {
    return a.fpr != b.fpr ? a.fpr < b.fpr : a.tpr < b.tpr;
  });
  return points;
}

}  // namespace

double RocAuc(std::vector<RocPoint> points) {
  const auto curve = Curve(std::move(points));
  double area = 0.0;
  for (std::size_t i = 1; i < curve.size(); ++i) {
    area += (curve[i].fpr - curve[i - 1].fpr) * 0.5 * (curve[i].tpr + curve[i - 1].tpr);
  }
  return area;
}

double TprAtFpr(std::vector<RocPoint> points, double fpr) {
  const auto curve = Curve(std::move(points));
  for (std::size_t i = 1; i < curve.size(); ++i) {
    if (curve[i].fpr >= fpr) {
      const double span = curve[i].fpr - curve[i - 1].fpr;
      if (span <= 0.0) return curve[i].tpr;
      const double w = (fpr - curve[i - 1].fpr) / span;
      return curve[i - 1].tpr + w * (curve[i].tpr - curve[i - 1].tpr);
    }
  }
  return 1.0;
}

double PrecisionRecall::precision() const {
  const uint64_t d = true_positives + false_positives;
  return d == 0 ? 0.0 : static_cast<double>(true_positives) / static_cast<double>(d);
}
double PrecisionRecall::recall() const {
  const uint64_t d = true_positives + false_negatives;
  return d == 0 ? 0.0 : static_cast<double>(true_positives) / static_cast<double>(d);
}
double PrecisionRecall::f1() const {
  const double p = precision();
  const double r = recall();
  return p + r == 0.0 ? 0.0 : 2.0 * p * r / (p + r);
}

}  // namespace noctua::eval

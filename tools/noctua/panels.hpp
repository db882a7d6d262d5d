#pragma once
/// The four panels of the paper's Fig. 2 (a)-(d) for one time window: raw events, filtered
/// events, corner events, and the detected objects over the filtered events.

#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "core/hough_detector.hpp"
#include "core/types.hpp"

namespace noctua::cli {

class PanelRenderer {
 public:
  PanelRenderer(Resolution resolution, int scale);

  void AddRaw(EventSpan events);
  void AddFiltered(EventSpan events);
  void AddCorners(EventSpan events);
  void SetObjects(const std::vector<Object>& objects) { objects_ = objects; }
  void Clear();

  /// The four panels side by side, each titled, with caption under them.
  [[nodiscard]] cv::Mat Render(const std::string& caption) const;

 private:
  cv::Mat Panel(const std::vector<Event>& events, bool corners_style) const;

  Resolution resolution_;
  int scale_;
  std::vector<Event> raw_;
  std::vector<Event> filtered_;
  std::vector<Event> corners_;
  std::vector<Object> objects_;
};

}  // namespace noctua::cli

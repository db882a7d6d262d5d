#include "tools/noctua/panels.hpp"

#include <cmath>
#include <opencv2/imgproc.hpp>

namespace noctua::cli {

PanelRenderer::PanelRenderer(Resolution resolution, int scale)
    : resolution_(resolution), scale_(scale) {}

void PanelRenderer::AddRaw(EventSpan events) {
  raw_.insert(raw_.end(), events.begin(), events.end());
}
void PanelRenderer::AddFiltered(EventSpan events) {
  filtered_.insert(filtered_.end(), events.begin(), events.end());
}
void PanelRenderer::AddCorners(EventSpan events) {
  corners_.insert(corners_.end(), events.begin(), events.end());
}
void PanelRenderer::Clear() {
  raw_.clear();
  filtered_.clear();
  corners_.clear();
  objects_.clear();
}

cv::Mat PanelRenderer::Panel(const std::vector<Event>& events, bool corners_style) const {
  cv::Mat img(resolution_.height, resolution_.width, CV_8UC3, cv::Scalar(0, 0, 0));
  for (const Event& e : events) {
    img.at<cv::Vec3b>(e.y, e.x) = e.on ? cv::Vec3b(80, 80, 255) : cv::Vec3b(255, 160, 60);
  }
  cv::Mat big;
  cv::resize(img, big, {}, scale_, scale_, cv::INTER_NEAREST);
  if (corners_style) {
    for (const Event& e : events) {
      cv::circle(big, {e.x * scale_ + scale_ / 2, e.y * scale_ + scale_ / 2}, scale_ + 1,
                 cv::Scalar(0, 255, 255), 1, cv::LINE_AA);
    }
  }
  return big;
}

cv::Mat PanelRenderer::Render(const std::string& caption) const {
  std::vector<cv::Mat> panels = {Panel(raw_, false), Panel(filtered_, false), Panel(corners_, true),
                                 Panel(filtered_, false)};
  cv::Mat& objects = panels[3];
  for (const Object& o : objects_) {
    const cv::Point p0(o.x_min * scale_, o.y_min * scale_);
    const cv::Point p1((o.x_max + 1) * scale_, (o.y_max + 1) * scale_);
    cv::rectangle(objects, p0, p1, cv::Scalar(0, 255, 0), 2);
    const cv::Point c(static_cast<int>(o.cx * scale_), static_cast<int>(o.cy * scale_));
    // Arrow: the displacement over 0.1 s.
    const cv::Point tip(static_cast<int>((o.cx + 0.1 * o.vx_px_s) * scale_),
                        static_cast<int>((o.cy + 0.1 * o.vy_px_s) * scale_));
    cv::arrowedLine(objects, c, tip, cv::Scalar(0, 255, 255), 2, cv::LINE_AA, 0, 0.2);
    cv::circle(objects, c, 3, cv::Scalar(255, 255, 255), -1);
  }
  const char* titles[] = {"(a) raw events", "(b) filtered events", "(c) corner events",
                          "(d) objects"};
  const int counts[] = {static_cast<int>(raw_.size()), static_cast<int>(filtered_.size()),
                        static_cast<int>(corners_.size()), static_cast<int>(objects_.size())};
  for (int i = 0; i < 4; ++i) {
    const std::string label = std::string(titles[i]) + ": " + std::to_string(counts[i]);
    // The label sits on a dark band of its own, so that no event or box drawn under it hides it.
    int baseline = 0;
    const cv::Size text = cv::getTextSize(label, cv::FONT_HERSHEY_SIMPLEX, 0.5, 1, &baseline);
    cv::Mat& panel = panels[static_cast<std::size_t>(i)];
    const cv::Rect band(0, 0, std::min(text.width + 16, panel.cols),
                        std::min(20 + baseline + 4, panel.rows));
    panel(band).setTo(cv::Scalar(0, 0, 0));
    cv::putText(panel, label, {8, 20}, cv::FONT_HERSHEY_SIMPLEX, 0.5, cv::Scalar(255, 255, 255), 1,
                cv::LINE_AA);
    cv::rectangle(panels[static_cast<std::size_t>(i)], {0, 0},
                  {panels[0].cols - 1, panels[0].rows - 1}, cv::Scalar(90, 90, 90), 1);
  }
  cv::Mat row;
  cv::hconcat(panels, row);
  cv::Mat out(row.rows + 28, row.cols, CV_8UC3, cv::Scalar(30, 30, 30));
  row.copyTo(out(cv::Rect(0, 0, row.cols, row.rows)));
  cv::putText(out, caption, {8, row.rows + 19}, cv::FONT_HERSHEY_SIMPLEX, 0.5,
              cv::Scalar(230, 230, 230), 1, cv::LINE_AA);
  return out;
}

}  // namespace noctua::cli

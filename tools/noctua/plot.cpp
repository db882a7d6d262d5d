#include "tools/noctua/plot.hpp"

#include <cmath>
#include <cstdio>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "core/check.hpp"

namespace noctua::cli {
namespace {

cv::Scalar Bgr(int rgb) {
  return {double(rgb & 0xFF), double((rgb >> 8) & 0xFF), double((rgb >> 16) & 0xFF)};
}

std::string Tick(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, std::fabs(v) >= 100 ? "%.0f" : "%.2g", v);
  return buf;
}

cv::Mat DrawPanel(const PlotSpec& spec, const std::vector<Series>& series) {
  cv::Mat img(spec.height, spec.width, CV_8UC3, cv::Scalar(255, 255, 255));
  const int left = 70, right = 20, top = 40, bottom = 55;
  const int w = spec.width - left - right;
  const int h = spec.height - top - bottom;
  auto fx = [&](double x) {
    double a = spec.log_x ? (std::log10(x) - std::log10(spec.x_min)) /
                                (std::log10(spec.x_max) - std::log10(spec.x_min))
                          : (x - spec.x_min) / (spec.x_max - spec.x_min);
    return left + static_cast<int>(std::lround(a * w));
  };
  auto fy = [&](double y) {
    return top + h -
           static_cast<int>(std::lround((y - spec.y_min) / (spec.y_max - spec.y_min) * h));
  };
  const cv::Scalar grey(200, 200, 200), black(0, 0, 0);
  for (int i = 0; i <= 5; ++i) {
    const double yv = spec.y_min + (spec.y_max - spec.y_min) * i / 5.0;
    cv::line(img, {left, fy(yv)}, {left + w, fy(yv)}, grey, 1);
    cv::putText(img, Tick(yv), {5, fy(yv) + 5}, cv::FONT_HERSHEY_SIMPLEX, 0.45, black, 1,
                cv::LINE_AA);
    double xv = spec.x_min + (spec.x_max - spec.x_min) * i / 5.0;
    if (spec.log_x) xv = spec.x_min * std::pow(spec.x_max / spec.x_min, i / 5.0);
    cv::line(img, {fx(xv), top}, {fx(xv), top + h}, grey, 1);
    cv::putText(img, Tick(xv), {fx(xv) - 15, top + h + 18}, cv::FONT_HERSHEY_SIMPLEX, 0.45, black,
                1, cv::LINE_AA);
  }
  cv::rectangle(img, {left, top}, {left + w, top + h}, black, 1);
  cv::putText(img, spec.title, {left, 22}, cv::FONT_HERSHEY_SIMPLEX, 0.5, black, 1, cv::LINE_AA);
  cv::putText(img, spec.x_label, {left + w / 2 - 60, spec.height - 12}, cv::FONT_HERSHEY_SIMPLEX,
              0.5, black, 1, cv::LINE_AA);
  cv::putText(img, spec.y_label, {5, top - 8}, cv::FONT_HERSHEY_SIMPLEX, 0.45, black, 1,
              cv::LINE_AA);
  int legend_y = top + h - 18 * static_cast<int>(series.size());
  for (const Series& s : series) {
    const cv::Scalar c = Bgr(s.color_bgr);
    for (std::size_t i = 1; i < s.x.size(); ++i) {
      cv::line(img, {fx(s.x[i - 1]), fy(s.y[i - 1])}, {fx(s.x[i]), fy(s.y[i])}, c, 2, cv::LINE_AA);
    }
    for (std::size_t i = 0; i < s.x.size(); ++i)
      cv::circle(img, {fx(s.x[i]), fy(s.y[i])}, 3, c, -1);
    cv::line(img, {left + w - 200, legend_y - 4}, {left + w - 175, legend_y - 4}, c, 2);
    cv::putText(img, s.label, {left + w - 170, legend_y}, cv::FONT_HERSHEY_SIMPLEX, 0.45, black, 1,
                cv::LINE_AA);
    legend_y += 18;
  }
  return img;
}

}  // namespace

void SaveLinePlots(const std::filesystem::path& png, const std::vector<PlotSpec>& specs,
                   const std::vector<std::vector<Series>>& series) {
  NOCTUA_THROW_UNLESS(specs.size() == series.size() && !specs.empty(), "plot: one spec per panel");
  std::vector<cv::Mat> panels;
  for (std::size_t i = 0; i < specs.size(); ++i) panels.push_back(DrawPanel(specs[i], series[i]));
  cv::Mat out;
  cv::hconcat(panels, out);
  if (png.has_parent_path()) std::filesystem::create_directories(png.parent_path());
  std::filesystem::path tmp = png;
  tmp += ".partial.png";
  NOCTUA_THROW_UNLESS(cv::imwrite(tmp.string(), out), png.string() << ": cannot write PNG");
  std::filesystem::rename(tmp, png);
}

}  // namespace noctua::cli

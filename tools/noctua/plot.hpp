#pragma once
/// Small line plots drawn with OpenCV and saved as PNG (ROC curves, rate histograms).

#include <filesystem>
#include <string>
#include <vector>

namespace noctua::cli {

struct Series {
  std::string label;
  std::vector<double> x;
  std::vector<double> y;
  int color_bgr = 0x000000;  ///< 0xRRGGBB.
};

struct PlotSpec {
  std::string title;
  std::string x_label;
  std::string y_label;
  double x_min = 0.0;
  double x_max = 1.0;
  double y_min = 0.0;
  double y_max = 1.0;
  bool log_x = false;
  int width = 640;
  int height = 480;
};

/// Draws the series into one panel per spec and writes a PNG with the panels side by side.
void SaveLinePlots(const std::filesystem::path& png, const std::vector<PlotSpec>& specs,
                   const std::vector<std::vector<Series>>& series);

}  // namespace noctua::cli

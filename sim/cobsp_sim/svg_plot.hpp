// Small SVG plots for the simulator's outputs: line plots (linear or log y)
// and maps with equal axes, legends and ticks. Plain text out; no
// dependency.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "core/status.hpp"

namespace cobsp::sim {

class SvgPlot {
 public:
  SvgPlot(std::string title, double width = 720, double height = 420);
  void x_axis(double lo, double hi, std::string label);
  void y_axis(double lo, double hi, std::string label, bool log = false);
  // Widens one axis so that a metre is as long on both (maps).
  void equal_aspect();

  void line(const std::vector<Eigen::Vector2d>& points, const std::string& color,
            double width = 1.5, bool dashed = false, const std::string& legend = "");
  void dots(const std::vector<Eigen::Vector2d>& points, const std::string& color, double radius,
            const std::string& legend = "");
  void rect(double x0, double y0, double x1, double y1, const std::string& fill, double opacity,
            const std::string& legend = "");
  void horizontal_band(double y0, double y1, const std::string& fill, double opacity,
                       const std::string& legend = "");
  // The n-sigma ellipse of a 2x2 covariance, drawn `scale` times enlarged.
  void ellipse(const Eigen::Vector2d& center, const Eigen::Matrix2d& covariance, double n_sigma,
               double scale, const std::string& color);
  void label(const Eigen::Vector2d& at, const std::string& text, const std::string& color = "#333");

  std::string svg() const;
  Status save(const std::string& path) const;

 private:
  double px(double x) const;
  double py(double y) const;
  std::string title_, x_label_, y_label_;
  double width_, height_;
  double x_lo_ = 0, x_hi_ = 1, y_lo_ = 0, y_hi_ = 1;
  bool log_y_ = false;
  std::vector<std::string> body_;
  std::vector<std::pair<std::string, std::string>> legend_;  // (swatch svg, text)
};

}  // namespace cobsp::sim

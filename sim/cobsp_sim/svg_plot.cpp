#include "cobsp_sim/svg_plot.hpp"

#include <Eigen/Eigenvalues>
#include <cmath>
#include <cstdio>
#include <fstream>

namespace cobsp::sim {

namespace {

constexpr double kLeft = 70, kRight = 20, kTop = 34, kBottom = 48;

std::string fmt(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.2f", v);
  return b;
}

std::string escape(const std::string& s) {
  std::string out;
  for (char c : s) {
    if (c == '<') {
      out += "&lt;";
    } else if (c == '>') {
      out += "&gt;";
    } else if (c == '&') {
      out += "&amp;";
    } else {
      out += c;
    }
  }
  return out;
}

std::string tick_label(double v) {
  char b[32];
  const double a = std::abs(v);
  if (a != 0 && (a < 1e-3 || a >= 1e5)) {
    std::snprintf(b, sizeof b, "%.0e", v);
  } else {
    std::snprintf(b, sizeof b, "%g", v);
  }
  return b;
}

// About five round ticks over [lo, hi].
std::vector<double> ticks(double lo, double hi) {
  const double span = hi - lo;
  if (!(span > 0)) return {lo};
  const double raw = span / 5, mag = std::pow(10, std::floor(std::log10(raw)));
  double step = mag;
  for (double m : {1.0, 2.0, 5.0, 10.0}) {
    if (m * mag >= raw) {
      step = m * mag;
      break;
    }
  }
  std::vector<double> out;
  for (double t = std::ceil(lo / step) * step; t <= hi + 1e-9 * span; t += step) {
    out.push_back(std::abs(t) < 1e-12 * span ? 0.0 : t);
  }
  return out;
}

}  // namespace

SvgPlot::SvgPlot(std::string title, double width, double height)
    : title_(std::move(title)), width_(width), height_(height) {}

void SvgPlot::x_axis(double lo, double hi, std::string label) {
  x_lo_ = lo;
  x_hi_ = hi > lo ? hi : lo + 1;
  x_label_ = std::move(label);
}

void SvgPlot::y_axis(double lo, double hi, std::string label, bool log) {
  log_y_ = log;
  if (log) {
    lo = std::max(lo, 1e-300);
    hi = std::max(hi, lo * 10);
  }
  y_lo_ = lo;
  y_hi_ = hi > lo ? hi : lo + 1;
  y_label_ = std::move(label);
}

void SvgPlot::equal_aspect() {
  const double w = width_ - kLeft - kRight, h = height_ - kTop - kBottom;
  const double sx = (x_hi_ - x_lo_) / w, sy = (y_hi_ - y_lo_) / h;
  if (sx > sy) {
    const double c = (y_lo_ + y_hi_) / 2, half = sx * h / 2;
    y_lo_ = c - half;
    y_hi_ = c + half;
  } else {
    const double c = (x_lo_ + x_hi_) / 2, half = sy * w / 2;
    x_lo_ = c - half;
    x_hi_ = c + half;
  }
}

double SvgPlot::px(double x) const {
  return kLeft + (x - x_lo_) / (x_hi_ - x_lo_) * (width_ - kLeft - kRight);
}

double SvgPlot::py(double y) const {
  double f;
  if (log_y_) {
    f = (std::log10(std::max(y, 1e-300)) - std::log10(y_lo_)) /
        (std::log10(y_hi_) - std::log10(y_lo_));
  } else {
    f = (y - y_lo_) / (y_hi_ - y_lo_);
  }
  return height_ - kBottom - f * (height_ - kTop - kBottom);
}

void SvgPlot::line(const std::vector<Eigen::Vector2d>& points, const std::string& color,
                   double width, bool dashed, const std::string& legend) {
  if (points.empty()) return;
  std::string d = "<polyline fill=\"none\" stroke=\"" + color + "\" stroke-width=\"" + fmt(width) +
                  "\"" + (dashed ? " stroke-dasharray=\"6,4\"" : "") + " points=\"";
  for (const auto& p : points) d += fmt(px(p.x())) + "," + fmt(py(p.y())) + " ";
  body_.push_back(d + "\"/>");
  if (!legend.empty()) {
    legend_.emplace_back("<line x1=\"0\" y1=\"0\" x2=\"18\" y2=\"0\" stroke=\"" + color +
                             "\" stroke-width=\"" + fmt(width) + "\"" +
                             (dashed ? " stroke-dasharray=\"6,4\"" : "") + "/>",
                         legend);
  }
}

void SvgPlot::dots(const std::vector<Eigen::Vector2d>& points, const std::string& color,
                   double radius, const std::string& legend) {
  std::string g = "<g fill=\"" + color + "\">";
  for (const auto& p : points) {
    g += "<circle cx=\"" + fmt(px(p.x())) + "\" cy=\"" + fmt(py(p.y())) + "\" r=\"" + fmt(radius) +
         "\"/>";
  }
  body_.push_back(g + "</g>");
  if (!legend.empty()) {
    legend_.emplace_back("<circle cx=\"9\" cy=\"0\" r=\"3\" fill=\"" + color + "\"/>", legend);
  }
}

void SvgPlot::rect(double x0, double y0, double x1, double y1, const std::string& fill,
                   double opacity, const std::string& legend) {
  const double a = px(x0), b = px(x1), c = py(y1), d = py(y0);
  body_.push_back("<rect x=\"" + fmt(std::min(a, b)) + "\" y=\"" + fmt(std::min(c, d)) +
                  "\" width=\"" + fmt(std::abs(b - a)) + "\" height=\"" + fmt(std::abs(d - c)) +
                  "\" fill=\"" + fill + "\" fill-opacity=\"" + fmt(opacity) + "\" stroke=\"" +
                  fill + "\"/>");
  if (!legend.empty()) {
    legend_.emplace_back("<rect x=\"0\" y=\"-6\" width=\"18\" height=\"12\" fill=\"" + fill +
                             "\" fill-opacity=\"" + fmt(opacity) + "\"/>",
                         legend);
  }
}

void SvgPlot::horizontal_band(double y0, double y1, const std::string& fill, double opacity,
                              const std::string& legend) {
  rect(x_lo_, y0, x_hi_, y1, fill, opacity, legend);
}

void SvgPlot::ellipse(const Eigen::Vector2d& center, const Eigen::Matrix2d& covariance,
                      double n_sigma, double scale, const std::string& color) {
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> es(covariance);
  const Eigen::Vector2d ev = es.eigenvalues().cwiseMax(0.0);
  std::vector<Eigen::Vector2d> pts;
  for (int i = 0; i <= 48; ++i) {
    const double a = 2 * 3.14159265358979 * i / 48;
    const Eigen::Vector2d u(std::cos(a) * std::sqrt(ev(0)), std::sin(a) * std::sqrt(ev(1)));
    pts.push_back(center + n_sigma * scale * (es.eigenvectors() * u));
  }
  line(pts, color, 1.0);
}

void SvgPlot::label(const Eigen::Vector2d& at, const std::string& text, const std::string& color) {
  body_.push_back("<text x=\"" + fmt(px(at.x())) + "\" y=\"" + fmt(py(at.y())) +
                  "\" font-size=\"12\" fill=\"" + color + "\">" + escape(text) + "</text>");
}

std::string SvgPlot::svg() const {
  std::string s = "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" + fmt(width_) +
                  "\" height=\"" + fmt(height_) + "\" font-family=\"sans-serif\">\n";
  s += "<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n";
  s += "<text x=\"" + fmt(width_ / 2) + "\" y=\"20\" text-anchor=\"middle\" font-size=\"15\">" +
       escape(title_) + "</text>\n";
  const double x0 = kLeft, x1 = width_ - kRight, y0 = kTop, y1 = height_ - kBottom;
  s += "<defs><clipPath id=\"plot\"><rect x=\"" + fmt(x0) + "\" y=\"" + fmt(y0) + "\" width=\"" +
       fmt(x1 - x0) + "\" height=\"" + fmt(y1 - y0) + "\"/></clipPath></defs>\n";
  // Grid and ticks.
  for (double t : ticks(x_lo_, x_hi_)) {
    s += "<line x1=\"" + fmt(px(t)) + "\" y1=\"" + fmt(y0) + "\" x2=\"" + fmt(px(t)) + "\" y2=\"" +
         fmt(y1) + "\" stroke=\"#e4e4e4\"/>";
    s += "<text x=\"" + fmt(px(t)) + "\" y=\"" + fmt(y1 + 16) +
         "\" text-anchor=\"middle\" font-size=\"11\">" + tick_label(t) + "</text>\n";
  }
  std::vector<double> yt;
  if (log_y_) {
    for (double e = std::ceil(std::log10(y_lo_)); e <= std::log10(y_hi_) + 1e-9; e += 1) {
      yt.push_back(std::pow(10.0, e));
    }
  } else {
    yt = ticks(y_lo_, y_hi_);
  }
  for (double t : yt) {
    s += "<line x1=\"" + fmt(x0) + "\" y1=\"" + fmt(py(t)) + "\" x2=\"" + fmt(x1) + "\" y2=\"" +
         fmt(py(t)) + "\" stroke=\"#e4e4e4\"/>";
    s += "<text x=\"" + fmt(x0 - 6) + "\" y=\"" + fmt(py(t) + 4) +
         "\" text-anchor=\"end\" font-size=\"11\">" + tick_label(t) + "</text>\n";
  }
  s += "<g clip-path=\"url(#plot)\">\n";
  for (const std::string& b : body_) s += b + "\n";
  s += "</g>\n";
  s += "<rect x=\"" + fmt(x0) + "\" y=\"" + fmt(y0) + "\" width=\"" + fmt(x1 - x0) +
       "\" height=\"" + fmt(y1 - y0) + "\" fill=\"none\" stroke=\"#444\"/>\n";
  s += "<text x=\"" + fmt((x0 + x1) / 2) + "\" y=\"" + fmt(height_ - 10) +
       "\" text-anchor=\"middle\" font-size=\"12\">" + escape(x_label_) + "</text>\n";
  s += "<text transform=\"translate(16," + fmt((y0 + y1) / 2) +
       ") rotate(-90)\" text-anchor=\"middle\" font-size=\"12\">" + escape(y_label_) + "</text>\n";
  // Legend, top right inside the frame.
  double ly = y0 + 14;
  for (const auto& [swatch, text] : legend_) {
    s += "<g transform=\"translate(" + fmt(x1 - 230) + "," + fmt(ly) + ")\">" + swatch +
         "<text x=\"24\" y=\"4\" font-size=\"11\">" + escape(text) + "</text></g>\n";
    ly += 16;
  }
  return s + "</svg>\n";
}

Status SvgPlot::save(const std::string& path) const {
  std::ofstream out(path);
  if (!out) return Status(StatusCode::kUnavailable, "cannot write " + path);
  out << svg();
  return out ? Status::ok() : Status(StatusCode::kUnavailable, "write failed: " + path);
}

}  // namespace cobsp::sim

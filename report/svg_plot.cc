#include "report/svg_plot.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>

#include "core/options.h"

namespace footscan {

void SvgPlotOptions::Check() const {
  OptionChecker check("SvgPlotOptions");
  check.GreaterEqual("width_px", width_px, 200);
  check.GreaterEqual("height_px", height_px, 120);
}

namespace {

constexpr const char* kPalette[] = {"#1f77b4", "#d62728", "#2ca02c", "#ff7f0e",
                                    "#9467bd", "#8c564b", "#e377c2", "#17becf"};
constexpr int kLeft = 64, kRight = 16, kTop = 28, kBottom = 40;

std::string Number(double value) {
  if (value == 0.0) return "0";
  const double magnitude = std::abs(value);
  if (magnitude >= 1e5 || magnitude < 1e-3) return fmt::format("{:.2e}", value);
  return fmt::format("{:.6g}", value);
}

double NiceStep(double range, int count) {
  const double rough = range / std::max(1, count);
  const double power = std::pow(10.0, std::floor(std::log10(rough)));
  const double fraction = rough / power;
  const double nice = fraction < 1.5 ? 1.0 : fraction < 3.0 ? 2.0 : fraction < 7.0 ? 5.0 : 10.0;
  return nice * power;
}

std::string Header(const SvgPlotOptions& options) {
  std::string svg = fmt::format(
      "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{0}\" height=\"{1}\" viewBox=\"0 0 {0} {1}\" "
      "font-family=\"sans-serif\" font-size=\"11\" role=\"img\">\n"
      "<rect width=\"{0}\" height=\"{1}\" fill=\"white\"/>\n",
      options.width_px, options.height_px);
  svg += fmt::format("<title>{}</title>\n", EscapeXml(options.title));
  svg += fmt::format("<text x=\"{}\" y=\"16\" text-anchor=\"middle\" font-size=\"13\" "
                     "font-weight=\"bold\">{}</text>\n",
                     options.width_px / 2, EscapeXml(options.title));
  return svg;
}

}  // namespace

std::string EscapeXml(const std::string& text) {
  std::string out;
  out.reserve(text.size());
  for (char c : text) {
    switch (c) {
      case '&': out += "&amp;"; break;
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '"': out += "&quot;"; break;
      case '\'': out += "&#39;"; break;
      default: out += c;
    }
  }
  return out;
}

std::vector<double> NiceTicks(double lo, double hi, int count) {
  if (!(hi > lo)) return {lo};
  const double step = NiceStep(hi - lo, count);
  std::vector<double> ticks;
  for (double t = std::ceil(lo / step - 1e-9) * step; t <= hi + 1e-9 * step; t += step) {
    ticks.push_back(std::abs(t) < 1e-12 * step ? 0.0 : t);
  }
  return ticks;
}

std::string LinePlotSvg(const std::vector<PlotSeries>& series, const SvgPlotOptions& options) {
  options.Check();
  double x_lo = std::numeric_limits<double>::infinity(), x_hi = -x_lo, y_lo = x_lo, y_hi = -x_lo;
  for (const PlotSeries& s : series) {
    for (size_t i = 0; i < std::min(s.x.size(), s.y.size()); ++i) {
      if (!std::isfinite(s.x[i]) || !std::isfinite(s.y[i])) continue;
      x_lo = std::min(x_lo, s.x[i]), x_hi = std::max(x_hi, s.x[i]);
      y_lo = std::min(y_lo, s.y[i]), y_hi = std::max(y_hi, s.y[i]);
    }
  }
  std::string svg = Header(options);
  const int plot_w = options.width_px - kLeft - kRight, plot_h = options.height_px - kTop - kBottom;
  if (!std::isfinite(x_lo)) {
    svg += fmt::format("<text x=\"{}\" y=\"{}\" text-anchor=\"middle\">no data</text>\n</svg>\n",
                       options.width_px / 2, options.height_px / 2);
    return svg;
  }
  if (options.y_from_zero) y_lo = std::min(0.0, y_lo);
  // Pad single values and flat lines so they sit inside the frame.
  if (x_hi - x_lo < 1e-12) x_lo -= 0.5, x_hi += 0.5;
  if (y_hi - y_lo < 1e-12 * std::max(1.0, std::abs(y_hi))) {
    const double pad = std::max(std::abs(y_hi) * 0.05, 1e-9);
    y_hi += pad;
    if (!options.y_from_zero || y_lo - pad >= 0.0) y_lo -= pad;
  }
  const std::vector<double> x_ticks = NiceTicks(x_lo, x_hi, 6), y_ticks = NiceTicks(y_lo, y_hi, 5);
  const auto px = [&](double x) { return kLeft + (x - x_lo) / (x_hi - x_lo) * plot_w; };
  const auto py = [&](double y) { return kTop + plot_h - (y - y_lo) / (y_hi - y_lo) * plot_h; };
  svg += fmt::format("<rect x=\"{}\" y=\"{}\" width=\"{}\" height=\"{}\" fill=\"none\" stroke=\"#999\"/>\n",
                     kLeft, kTop, plot_w, plot_h);
  for (double t : x_ticks) {
    svg += fmt::format("<line x1=\"{0:.1f}\" y1=\"{1}\" x2=\"{0:.1f}\" y2=\"{2}\" stroke=\"#eee\"/>"
                       "<text x=\"{0:.1f}\" y=\"{3}\" text-anchor=\"middle\">{4}</text>\n",
                       px(t), kTop, kTop + plot_h, kTop + plot_h + 14, Number(t));
  }
  for (double t : y_ticks) {
    svg += fmt::format("<line x1=\"{1}\" y1=\"{0:.1f}\" x2=\"{2}\" y2=\"{0:.1f}\" stroke=\"#eee\"/>"
                       "<text x=\"{3}\" y=\"{4:.1f}\" text-anchor=\"end\">{5}</text>\n",
                       py(t), kLeft, kLeft + plot_w, kLeft - 4, py(t) + 4, Number(t));
  }
  svg += fmt::format("<text x=\"{}\" y=\"{}\" text-anchor=\"middle\">{}</text>\n", kLeft + plot_w / 2,
                     options.height_px - 6, EscapeXml(options.x_label));
  svg += fmt::format("<text transform=\"translate(14 {}) rotate(-90)\" text-anchor=\"middle\">{}</text>\n",
                     kTop + plot_h / 2, EscapeXml(options.y_label));
  for (size_t s = 0; s < series.size(); ++s) {
    const char* colour = kPalette[s % std::size(kPalette)];
    std::string path, markers;
    bool pen_down = false;
    for (size_t i = 0; i < std::min(series[s].x.size(), series[s].y.size()); ++i) {
      const double x = series[s].x[i], y = series[s].y[i];
      if (!std::isfinite(x) || !std::isfinite(y)) {
        pen_down = false;
        continue;
      }
      path += fmt::format("{}{:.1f},{:.1f} ", pen_down ? "L" : "M", px(x), py(y));
      markers += fmt::format("<circle cx=\"{:.1f}\" cy=\"{:.1f}\" r=\"2.5\" fill=\"{}\"/>", px(x), py(y), colour);
      pen_down = true;
    }
    svg += fmt::format("<path d=\"{}\" fill=\"none\" stroke=\"{}\" stroke-width=\"1.5\"/>{}\n", path,
                       colour, markers);
    if (series.size() > 1) {
      const int ly = kTop + 12 + 14 * static_cast<int>(s);
      svg += fmt::format("<rect x=\"{}\" y=\"{}\" width=\"10\" height=\"3\" fill=\"{}\"/>"
                         "<text x=\"{}\" y=\"{}\">{}</text>\n",
                         kLeft + 8, ly - 4, colour, kLeft + 22, ly, EscapeXml(series[s].name));
    }
  }
  svg += "</svg>\n";
  return svg;
}

std::string BarChartSvg(const std::vector<Bar>& bars, const std::string& unit,
                        const SvgPlotOptions& options) {
  options.Check();
  SvgPlotOptions sized = options;
  constexpr int kRow = 20, kLabel = 140;
  sized.height_px = std::max(options.height_px, kTop + 12 + kRow * static_cast<int>(bars.size()));
  std::string svg = Header(sized);
  double max_value = 0.0;
  for (const Bar& bar : bars) max_value = std::max(max_value, std::isfinite(bar.value) ? bar.value : 0.0);
  const double bar_w = sized.width_px - kLabel - 90;
  for (size_t i = 0; i < bars.size(); ++i) {
    const int y = kTop + kRow * static_cast<int>(i);
    const double value = std::isfinite(bars[i].value) ? bars[i].value : 0.0;
    const double w = max_value > 0 ? value / max_value * bar_w : 0.0;
    svg += fmt::format("<text x=\"{}\" y=\"{}\" text-anchor=\"end\">{}</text>"
                       "<rect x=\"{}\" y=\"{}\" width=\"{:.1f}\" height=\"{}\" fill=\"{}\"/>"
                       "<text x=\"{:.1f}\" y=\"{}\">{} {}</text>\n",
                       kLabel - 6, y + 13, EscapeXml(bars[i].label), kLabel, y + 3, w, kRow - 6,
                       kPalette[0], kLabel + w + 4, y + 13, Number(value), EscapeXml(unit));
  }
  svg += "</svg>\n";
  return svg;
}

}  // namespace footscan

// Plots for the session report as inline SVG text, generated here so the report needs no
// script, no font and no network: line plots of per-frame values over time (errors,
// measurements) and horizontal bar charts (stage timings). Axis ticks are "nice" numbers
// (1, 2, 5 x 10^k, Heckbert 1990, "Nice numbers for graph labels").
#pragma once

#include <string>
#include <vector>

namespace footscan {

struct PlotSeries {
  std::string name;        // legend text
  std::vector<double> x;   // same length as y; non-finite points are left out (gaps)
  std::vector<double> y;
};

struct SvgPlotOptions {
  std::string title;
  std::string x_label;
  std::string y_label;
  int width_px = 640;          // picture size, px, >= 200
  int height_px = 260;         // px, >= 120
  bool y_from_zero = false;    // the y range starts at 0 (errors, times)
  void Check() const;          // throws InvalidArgument naming the field
};

// A line plot with markers, one colour per series (a fixed palette), a legend when there is
// more than one series. A plot without finite points says "no data". The text is a complete
// <svg> element.
std::string LinePlotSvg(const std::vector<PlotSeries>& series, const SvgPlotOptions& options);

struct Bar {
  std::string label;
  double value = 0.0;
};

// Horizontal bars with their values printed (`unit` after the number).
std::string BarChartSvg(const std::vector<Bar>& bars, const std::string& unit,
                        const SvgPlotOptions& options);

// Tick positions covering [lo, hi] with about `count` nice steps.
std::vector<double> NiceTicks(double lo, double hi, int count);

// Escapes &, <, >, " and ' for HTML/SVG text and attributes.
std::string EscapeXml(const std::string& text);

}  // namespace footscan

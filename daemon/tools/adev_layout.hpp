// What the Allan deviation plot shows, decided once for both backends (and
// for the tests): one panel per unit, log axes that end where the data end,
// each curve's style and which of its marks are drawn, and per panel a
// legend of exactly the styles drawn in it. adev_plot.cpp only places this
// on a canvas.
//
// Styles: with more than one sensor, colour tells the sensor (fused in
// near-black) and dash plus marker tell the axis (x solid with circles,
// y dashed with squares, z dotted with triangles); with one sensor only the
// colour tells the axis as well. A column whose name is not a SPEC §5 name
// (gyro{i}_x, accel_z, ...; or col1, col2 of a headerless file) is a "sensor"
// of its own: own colour, solid line, circles.
#pragma once

#include <optional>
#include <span>
#include <string>
#include <vector>

#include "adev_plot.hpp"
#include "plot_canvas.hpp"

namespace imufuse::tools {

struct LogAxis {
  struct Tick {
    double value = 0;
    bool major = false;  // a power of ten
    std::string label;   // empty: not labelled
  };
  double lo = 1, hi = 10;
  std::vector<Tick> ticks;
  // 0 at lo, 1 at hi, linear in log10.
  double frac(double v) const;
};

// Around [data_min, data_max] (> 0) with `pad` decades each side, widened
// about its centre to `min_span` decades. Ticks at 1..9 x 10^k; powers of ten
// labelled 10^k, or, when fewer than two are in range, 1, 2 and 5 x 10^k
// labelled in plain numbers.
LogAxis log_axis(double data_min, double data_max, double pad, double min_span);

enum class Component { None, X, Y, Z };

// What a column name says. sensor: -1 for the fused gyro_x .. accel_z, i for
// gyro{i}_x ..., and then group is "fused" or "sensor i"; for any other name
// the group is the name itself and component None.
struct ColumnId {
  std::string group;
  int sensor = -1;
  Component component = Component::None;
};
ColumnId identify_column(const std::string& name);

struct CurvePlan {
  std::size_t curve = 0;  // index into the curves given
  plot::Stroke line;
  plot::Marker marker = plot::Marker::Circle;
  struct Mark {
    std::size_t point = 0;  // index into the curve's points
    bool hollow = false;    // on fewer than kMinFitClusters clusters: not used by the fits
  };
  std::vector<Mark> marks;
  bool n_line = false, k_line = false;  // the -1/2 and +1/2 fits, when found
  double n_from = 0, n_to = 0, k_from = 0, k_to = 0;  // their tau spans
  bool n_mark = false;  // N where it is read, at tau = 1 s
  bool b_mark = false;  // B where it is read: the curve's flat minimum
  double b_tau = 0, b_adev = 0;
};

struct LegendEntry {
  enum class Kind { Sensor, Component, FitN, FitK, BiasInstability, Unfitted };
  Kind kind = Kind::Sensor;
  std::string label;
  std::optional<plot::Stroke> line;  // the sample line, if any
  std::optional<plot::Marker> marker;
  plot::Rgb marker_colour;
  bool hollow = false;
};

struct PanelPlan {
  std::string unit;  // of every curve in it; empty: none known
  std::string title, y_label;
  LogAxis y;
  std::vector<CurvePlan> curves;
  std::vector<LegendEntry> legend;
};

struct AdevLayout {
  LogAxis x;  // shared by the panels
  std::vector<PanelPlan> panels;
};

// Panels in the order rad/s, m/s², other units as they come, no unit last;
// only those with curves. nullopt when no curve has a positive finite point.
std::optional<AdevLayout> layout_adev_plot(std::span<const AdevCurve> curves);

}  // namespace imufuse::tools

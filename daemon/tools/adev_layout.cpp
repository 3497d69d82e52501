#include "adev_layout.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <map>
#include <string_view>
#include <tuple>

namespace imufuse::tools {
namespace {

namespace allan = fusion::allan;
using plot::Marker;
using plot::Rgb;
using plot::Stroke;

// Tableau 10: distinct, and kind to colour-blind readers.
constexpr Rgb kPalette[] = {{0.306, 0.475, 0.655}, {0.949, 0.557, 0.169}, {0.882, 0.341, 0.349},
                            {0.463, 0.718, 0.698}, {0.349, 0.631, 0.310}, {0.929, 0.788, 0.282},
                            {0.690, 0.478, 0.631}, {1.000, 0.616, 0.655}, {0.612, 0.459, 0.373},
                            {0.729, 0.690, 0.675}};
constexpr Rgb kFused = {0.13, 0.13, 0.13};
constexpr Rgb kKeyGrey = {0.33, 0.33, 0.33};
// With one sensor: x, y, z in blue, orange, purple.
constexpr Rgb kComponentColour[] = {kPalette[0], kPalette[1], kPalette[6]};
constexpr double kLineWidth = 1.6, kFusedWidth = 2.2;
// B = min sigma / 0.664 (IEEE 952, as fit_noise reads it): the mark sits at that minimum.
constexpr double kBiasFactor = 0.664;
// At most about this many point markers along a curve (an `all` tau grid has thousands).
constexpr int kMaxMarks = 40;

bool usable(const allan::Point& p) {
  return p.tau_s > 0 && p.value > 0 && std::isfinite(p.value) && std::isfinite(p.tau_s);
}

bool in_range(const LogAxis& a, double v) { return v >= a.lo * (1 - 1e-9) && v <= a.hi * (1 + 1e-9); }

std::vector<double> dash_of(Component c) {
  switch (c) {
    case Component::Y: return {5, 4.5};
    case Component::Z: return {0.1, 3.8};
    default: return {};
  }
}

Marker marker_of(Component c) {
  switch (c) {
    case Component::Y: return Marker::Square;
    case Component::Z: return Marker::Triangle;
    default: return Marker::Circle;
  }
}

const char* component_label(Component c) {
  switch (c) {
    case Component::X: return "x axis";
    case Component::Y: return "y axis";
    case Component::Z: return "z axis";
    default: return "";
  }
}

Stroke fit_stroke(Rgb colour) { return {colour, 1.0, 0.6, {7, 3, 0.1, 3}}; }

// The tau span [from, to] of the line sigma = c * tau^slope that is inside
// the box tau in [from, to], sigma in y; nullopt when none of it is.
std::optional<std::pair<double, double>> visible_span(double c, double slope, double from, double to,
                                                      const LogAxis& y) {
  if (!(c > 0) || !(to > from)) return std::nullopt;
  double a = std::log10(from), b = std::log10(to);
  // log sigma = log c + slope * log tau, inside [log y.lo, log y.hi].
  const double t0 = (std::log10(y.lo) - std::log10(c)) / slope, t1 = (std::log10(y.hi) - std::log10(c)) / slope;
  a = std::max(a, std::min(t0, t1)), b = std::min(b, std::max(t0, t1));
  if (!(b > a)) return std::nullopt;
  return std::pair{std::pow(10.0, a), std::pow(10.0, b)};
}

std::string superscript(int v) {
  static const char* const kDigit[] = {"\u2070", "\u00b9", "\u00b2", "\u00b3", "\u2074",
                                       "\u2075", "\u2076", "\u2077", "\u2078", "\u2079"};
  std::string s = v < 0 ? "\u207b" : "";
  for (const char ch : std::to_string(v < 0 ? -v : v)) s += kDigit[ch - '0'];
  return s;
}

std::string plain(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", v);
  return buf;
}

struct Group {
  std::string key, name;
  int sensor = -1;
  bool fused = false;
  std::size_t first = 0;  // first curve in it
  Rgb colour;
};

// Fused first, then the sensors by index, then other columns as they come.
bool group_before(const Group& a, const Group& b) {
  const auto rank = [](const Group& g) { return g.fused ? 0 : g.sensor >= 0 ? 1 : 2; };
  if (rank(a) != rank(b)) return rank(a) < rank(b);
  if (rank(a) == 1 && a.sensor != b.sensor) return a.sensor < b.sensor;
  return a.first < b.first;
}

int unit_rank(const std::string& unit) {
  if (unit == "rad/s") return 0;
  if (unit == "m/s\u00b2") return 1;
  return unit.empty() ? 3 : 2;
}

std::string panel_title(const std::string& unit) {
  if (unit == "rad/s") return "Gyroscope";
  if (unit == "m/s\u00b2") return "Accelerometer";
  if (unit == "\u00b0C") return "Temperature";
  if (unit.empty()) return "Columns without a known unit";
  return "Columns in " + unit;
}

}  // namespace

double LogAxis::frac(double v) const {
  return (std::log10(v) - std::log10(lo)) / (std::log10(hi) - std::log10(lo));
}

LogAxis log_axis(double data_min, double data_max, double pad, double min_span) {
  double a = std::log10(data_min) - pad, b = std::log10(data_max) + pad;
  if (b - a < min_span) {
    const double mid = (a + b) / 2;
    a = mid - min_span / 2, b = mid + min_span / 2;
  }
  LogAxis axis;
  axis.lo = std::pow(10.0, a), axis.hi = std::pow(10.0, b);
  for (int d = static_cast<int>(std::floor(a)); d <= static_cast<int>(std::floor(b)); ++d)
    for (int k = 1; k <= 9; ++k) {
      const double v = k * std::pow(10.0, d);
      if (in_range(axis, v)) axis.ticks.push_back({v, k == 1, ""});
    }
  const auto majors = std::count_if(axis.ticks.begin(), axis.ticks.end(), [](const auto& t) { return t.major; });
  if (majors >= 2) {
    for (auto& t : axis.ticks)
      if (t.major) t.label = "10" + superscript(static_cast<int>(std::lround(std::log10(t.value))));
    return axis;
  }
  int labelled = 0;
  for (auto& t : axis.ticks) {
    const double k = t.value / std::pow(10.0, std::floor(std::log10(t.value) + 1e-9));
    if (std::abs(k - 1) < 1e-6 || std::abs(k - 2) < 1e-6 || std::abs(k - 5) < 1e-6)
      t.label = plain(t.value), ++labelled;
  }
  if (labelled < 2)
    for (auto& t : axis.ticks) t.label = plain(t.value);
  return axis;
}

ColumnId identify_column(const std::string& name) {
  for (const std::string_view kind : {"gyro", "accel"}) {
    if (!name.starts_with(kind)) continue;
    std::size_t i = kind.size();
    const std::size_t digits_at = i;
    while (i < name.size() && std::isdigit(static_cast<unsigned char>(name[i]))) ++i;
    const std::size_t digits = i - digits_at;
    if (digits > 3 || name.size() != i + 2 || name[i] != '_') break;
    const char axis = name[i + 1];
    if (axis != 'x' && axis != 'y' && axis != 'z') break;
    const Component c = axis == 'x' ? Component::X : axis == 'y' ? Component::Y : Component::Z;
    if (digits == 0) return {"fused", -1, c};
    const int sensor = std::stoi(name.substr(digits_at, digits));
    return {"sensor " + std::to_string(sensor), sensor, c};
  }
  return {name, -1, Component::None};
}

std::optional<AdevLayout> layout_adev_plot(std::span<const AdevCurve> curves) {
  // The curves worth drawing, and the tau range of all of them.
  std::vector<std::size_t> drawn;
  double tmin = INFINITY, tmax = 0;
  for (std::size_t i = 0; i < curves.size(); ++i) {
    bool any = false;
    for (const auto& p : curves[i].points)
      if (usable(p)) any = true, tmin = std::min(tmin, p.tau_s), tmax = std::max(tmax, p.tau_s);
    if (any) drawn.push_back(i);
  }
  if (drawn.empty()) return std::nullopt;

  // Groups (sensors), coloured once for all panels.
  std::vector<ColumnId> ids(curves.size());
  std::vector<Group> groups;
  std::vector<std::string> keys(curves.size());
  std::map<std::string, std::size_t> group_of;  // key -> index into groups, after sorting
  for (std::size_t i : drawn) {
    ids[i] = identify_column(curves[i].name);
    // A column named "fused" or "sensor 0" is not that sensor.
    const bool parsed = ids[i].component != Component::None;
    keys[i] = (parsed ? "sensor:" : "column:") + ids[i].group;
    if (std::none_of(groups.begin(), groups.end(), [&](const Group& g) { return g.key == keys[i]; }))
      groups.push_back({keys[i], ids[i].group, ids[i].sensor, parsed && ids[i].sensor < 0, i, {}});
  }
  std::sort(groups.begin(), groups.end(), group_before);
  std::size_t next_colour = 0;
  for (std::size_t g = 0; g < groups.size(); ++g) {
    groups[g].colour = groups[g].fused ? kFused : kPalette[next_colour++ % std::size(kPalette)];
    group_of[groups[g].key] = g;
  }
  const bool by_component = groups.size() == 1 && ids[groups[0].first].component != Component::None;

  AdevLayout layout;
  layout.x = log_axis(tmin, tmax, 0.02, 0.5);

  // Panels by unit.
  std::vector<std::string> units;
  for (std::size_t i : drawn)
    if (std::find(units.begin(), units.end(), curves[i].unit) == units.end()) units.push_back(curves[i].unit);
  std::stable_sort(units.begin(), units.end(),
                   [](const std::string& a, const std::string& b) { return unit_rank(a) < unit_rank(b); });
  for (const std::string& unit : units) {
    PanelPlan panel;
    panel.unit = unit;
    panel.title = panel_title(unit);
    panel.y_label = unit.empty() ? "\u03c3(\u03c4)" : "\u03c3(\u03c4) (" + unit + ")";
    std::vector<std::size_t> mine;
    double smin = INFINITY, smax = 0;
    for (std::size_t i : drawn)
      if (curves[i].unit == unit) {
        mine.push_back(i);
        for (const auto& p : curves[i].points)
          if (usable(p)) smin = std::min(smin, p.value), smax = std::max(smax, p.value);
      }
    panel.y = log_axis(smin, smax, 0.08, 1.0);

    bool any_hollow = false, any_n_line = false, any_n_mark = false, any_k = false, any_b = false;
    std::vector<bool> group_here(groups.size(), false), group_has_component(groups.size(), false);
    bool component_here[4] = {false, false, false, false};
    for (std::size_t i : mine) {
      const AdevCurve& c = curves[i];
      const ColumnId& id = ids[i];
      const std::size_t g = group_of[keys[i]];
      group_here[g] = true;
      if (id.component != Component::None) group_has_component[g] = true;
      component_here[static_cast<int>(id.component)] = true;
      CurvePlan plan;
      plan.curve = i;
      const Rgb colour = by_component && id.component != Component::None
                             ? kComponentColour[static_cast<int>(id.component) - 1]
                             : groups[g].colour;
      plan.line = {colour, groups[g].fused ? kFusedWidth : kLineWidth, 1, dash_of(id.component)};
      plan.marker = marker_of(id.component);
      // Point markers, thinned to about kMaxMarks a curve, evenly in log tau.
      std::vector<std::size_t> points;
      for (std::size_t k = 0; k < c.points.size(); ++k)
        if (usable(c.points[k])) points.push_back(k);
      const double step = points.size() <= kMaxMarks ? 0 : std::log10(layout.x.hi / layout.x.lo) / kMaxMarks;
      double last = -INFINITY;
      for (std::size_t k : points) {
        const allan::Point& p = c.points[k];
        if (std::log10(p.tau_s) - last < step * (1 - 1e-9)) continue;
        last = std::log10(p.tau_s);
        const double clusters = static_cast<double>(p.terms + 2 * p.m - 1) / static_cast<double>(p.m);
        plan.marks.push_back({k, clusters < allan::kMinFitClusters});
        any_hollow = any_hollow || plan.marks.back().hollow;
      }
      // The fits, where they are inside the panel.
      const allan::NoiseFit& f = c.fit;
      if (f.N_found) {
        const double to = std::min(layout.x.hi, 2 * std::max(f.N_tau_max, 1.0));
        if (auto span = visible_span(f.N, -0.5, layout.x.lo, to, panel.y))
          plan.n_line = true, std::tie(plan.n_from, plan.n_to) = *span;
        plan.n_mark = in_range(layout.x, 1.0) && in_range(panel.y, f.N);
      }
      if (f.K_found) {
        const double from = f.tau_B > 0 ? std::max(layout.x.lo, f.tau_B / 3) : layout.x.lo;
        if (auto span = visible_span(f.K / std::sqrt(3.0), 0.5, from, layout.x.hi, panel.y))
          plan.k_line = true, std::tie(plan.k_from, plan.k_to) = *span;
      }
      if (f.B > 0 && f.tau_B > 0) {
        plan.b_tau = f.tau_B, plan.b_adev = kBiasFactor * f.B;
        for (const auto& p : c.points)
          if (usable(p) && std::abs(p.tau_s - f.tau_B) <= 1e-9 * f.tau_B) plan.b_adev = p.value;
        plan.b_mark = in_range(layout.x, plan.b_tau) && in_range(panel.y, plan.b_adev);
      }
      any_n_line = any_n_line || plan.n_line, any_n_mark = any_n_mark || plan.n_mark;
      any_k = any_k || plan.k_line, any_b = any_b || plan.b_mark;
      panel.curves.push_back(std::move(plan));
    }

    // The legend: what is drawn in this panel, and nothing else.
    using Kind = LegendEntry::Kind;
    for (std::size_t g = 0; g < groups.size(); ++g) {
      if (!group_here[g]) continue;
      LegendEntry e{Kind::Sensor, groups[g].name, std::nullopt, std::nullopt, groups[g].colour, false};
      if (!by_component) {
        e.line = Stroke{groups[g].colour, groups[g].fused ? kFusedWidth : kLineWidth, 1, {}};
        if (!group_has_component[g]) e.marker = Marker::Circle;  // the whole style of a plain column
      }
      panel.legend.push_back(std::move(e));
    }
    for (const Component c : {Component::X, Component::Y, Component::Z}) {
      if (!component_here[static_cast<int>(c)]) continue;
      const Rgb colour = by_component ? kComponentColour[static_cast<int>(c) - 1] : kKeyGrey;
      panel.legend.push_back({Kind::Component, component_label(c), Stroke{colour, kLineWidth, 1, dash_of(c)},
                              marker_of(c), colour, false});
    }
    if (any_n_line || any_n_mark) {
      LegendEntry e{Kind::FitN, any_n_mark ? "\u2212\u00bd fit, N read at \u03c4 = 1 s" : "\u2212\u00bd fit (N)",
                    std::nullopt, std::nullopt, kKeyGrey, false};
      if (any_n_line) e.line = fit_stroke(kKeyGrey);
      if (any_n_mark) e.marker = Marker::Diamond;
      panel.legend.push_back(std::move(e));
    }
    if (any_k)
      panel.legend.push_back({Kind::FitK, "+\u00bd fit (K, read at \u03c4 = 3 s)", fit_stroke(kKeyGrey), std::nullopt,
                              kKeyGrey, false});
    if (any_b)
      panel.legend.push_back({Kind::BiasInstability, "B at the flat minimum (\u03c3 = 0.664 B)", std::nullopt,
                              Marker::Star, kKeyGrey, false});
    if (any_hollow)
      panel.legend.push_back({Kind::Unfitted,
                              "< " + std::to_string(static_cast<int>(allan::kMinFitClusters)) +
                                  " clusters, not fitted",
                              std::nullopt, Marker::Circle, kKeyGrey, true});
    layout.panels.push_back(std::move(panel));
  }
  return layout;
}

}  // namespace imufuse::tools

#include "adev_plot.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>

#include "adev_layout.hpp"
#include "png_writer.hpp"
#include "raster_canvas.hpp"
#include "svg_canvas.hpp"
#include "text_rasterizer.hpp"

namespace imufuse::tools {
namespace {

using plot::Anchor;
using plot::Canvas;
using plot::Marker;
using plot::Pt;
using plot::Rgb;
using plot::Stroke;
using plot::TextStyle;

// Page in points (SVG) or pixels / kPngScale (PNG).
constexpr double kWidth = 1000;
constexpr double kLeft = 92, kRight = 290, kTop = 78;
constexpr double kPanelHead = 28, kPanelFoot = 56, kPanelGap = 12, kBottom = 8;
constexpr double kPngScale = 1.5;  // crisp on high-density screens

constexpr Rgb kPage = {0.97, 0.97, 0.965}, kWhite = {1, 1, 1};
constexpr Rgb kInk = {0.1, 0.1, 0.1}, kAxisInk = {0.2, 0.2, 0.2}, kSoftInk = {0.38, 0.38, 0.38};
constexpr Rgb kMinorGrid = {0.92, 0.92, 0.92}, kMajorGrid = {0.78, 0.78, 0.78};
const Stroke kNoEdge{{}, 0, 1, {}};
constexpr std::size_t kMaxValueCurves = 6;  // the fitted values beside a panel of at most this many curves

double frame_height(std::size_t panels) { return panels == 1 ? 400 : 320; }

double page_height(std::size_t panels) {
  const double n = static_cast<double>(panels);
  return kTop + n * (kPanelHead + frame_height(panels) + kPanelFoot) + (n - 1) * kPanelGap + kBottom;
}

// A panel's plot area on the page, and the data -> page mapping.
struct Frame {
  double x0, y0, x1, y1;
  const LogAxis& x;
  const LogAxis& y;
  double px(double tau) const { return x0 + x.frac(tau) * (x1 - x0); }
  double py(double s) const { return y1 - y.frac(s) * (y1 - y0); }
  Pt at(double tau, double s) const { return {px(tau), py(s)}; }
};

TextStyle style(double size, Rgb colour, Anchor anchor = Anchor::Start, bool bold = false) {
  TextStyle t;
  t.size = size, t.colour = colour, t.anchor = anchor, t.bold = bold;
  return t;
}

void line(Canvas& cv, Pt a, Pt b, const Stroke& s) {
  const Pt p[] = {a, b};
  cv.polyline(p, s);
}

std::string sci(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.3g", v);
  return buf;
}

void draw_grid_and_axes(Canvas& cv, const Frame& f, const PanelPlan& p) {
  cv.begin_group("grid");
  for (const bool major : {false, true}) {
    const Stroke s{major ? kMajorGrid : kMinorGrid, major ? 0.9 : 0.6, 1, {}};
    for (const auto& t : f.x.ticks)
      if (t.major == major) line(cv, {f.px(t.value), f.y0}, {f.px(t.value), f.y1}, s);
    for (const auto& t : f.y.ticks)
      if (t.major == major) line(cv, {f.x0, f.py(t.value)}, {f.x1, f.py(t.value)}, s);
  }
  cv.end_group();
  cv.begin_group("axes");
  const Stroke tick{kAxisInk, 0.8, 1, {}};
  for (const auto& t : f.x.ticks) {
    const double x = f.px(t.value), len = t.major ? 6 : 3.5;
    line(cv, {x, f.y1}, {x, f.y1 - len}, tick);
    line(cv, {x, f.y0}, {x, f.y0 + len}, tick);
    if (!t.label.empty()) cv.text({x, f.y1 + 17}, t.label, style(11, kInk, Anchor::Middle));
  }
  for (const auto& t : f.y.ticks) {
    const double y = f.py(t.value), len = t.major ? 6 : 3.5;
    line(cv, {f.x0, y}, {f.x0 + len, y}, tick);
    line(cv, {f.x1, y}, {f.x1 - len, y}, tick);
    if (!t.label.empty()) cv.text({f.x0 - 7, y + 4}, t.label, style(11, kInk, Anchor::End));
  }
  const Pt border[] = {{f.x0, f.y0}, {f.x1, f.y0}, {f.x1, f.y1}, {f.x0, f.y1}, {f.x0, f.y0}};
  cv.polyline(border, {kAxisInk, 1.0, 1, {}});
  cv.text({(f.x0 + f.x1) / 2, f.y1 + 42}, "\u03c4 (s)", style(12.5, kInk, Anchor::Middle));
  TextStyle vertical = style(12.5, kInk, Anchor::Middle);
  vertical.vertical = true;
  cv.text({f.x0 - 58, (f.y0 + f.y1) / 2}, p.y_label, vertical);
  cv.end_group();
}

void draw_curves(Canvas& cv, const Frame& f, const PanelPlan& p, std::span<const AdevCurve> curves) {
  cv.begin_group("curves", {}, plot::Rect{f.x0, f.y0, f.x1 - f.x0, f.y1 - f.y0});
  // The fits under the data.
  cv.begin_group("fits");
  for (const CurvePlan& c : p.curves) {
    const auto& fit = curves[c.curve].fit;
    const Stroke s{c.line.colour, 1.0, 0.6, {7, 3, 0.1, 3}};
    if (c.n_line) line(cv, f.at(c.n_from, fit.N / std::sqrt(c.n_from)), f.at(c.n_to, fit.N / std::sqrt(c.n_to)), s);
    if (c.k_line)
      line(cv, f.at(c.k_from, fit.K * std::sqrt(c.k_from / 3)), f.at(c.k_to, fit.K * std::sqrt(c.k_to / 3)), s);
  }
  cv.end_group();
  for (const CurvePlan& c : p.curves) {
    const AdevCurve& curve = curves[c.curve];
    cv.begin_group("curve", curve.name);
    std::vector<Pt> pts;
    for (const auto& q : curve.points)
      if (q.tau_s > 0 && q.value > 0 && std::isfinite(q.tau_s) && std::isfinite(q.value))
        pts.push_back(f.at(q.tau_s, q.value));
    cv.polyline(pts, c.line);
    const double r = c.line.width > 2 ? 3.1 : 2.7;
    for (const auto& m : c.marks) {
      const auto& q = curve.points[m.point];
      if (m.hollow) cv.marker(c.marker, f.at(q.tau_s, q.value), r, kWhite, {c.line.colour, 1.2, 1, {}});
      else cv.marker(c.marker, f.at(q.tau_s, q.value), r, c.line.colour, kNoEdge);
    }
    cv.end_group();
  }
  cv.end_group();
  // N and B on top of every curve, unclipped (they are inside the frame).
  for (const CurvePlan& c : p.curves) {
    const AdevCurve& curve = curves[c.curve];
    if (c.n_mark) {
      cv.begin_group("n-mark", curve.name);
      cv.marker(Marker::Diamond, f.at(1.0, curve.fit.N), 4.2, c.line.colour, {kWhite, 1.0, 1, {}});
      cv.end_group();
    }
    if (c.b_mark) {
      cv.begin_group("b-mark", curve.name);
      const Pt at = f.at(c.b_tau, c.b_adev);
      cv.marker(Marker::Star, at, 4.6, c.line.colour, {kWhite, 0.9, 1, {}});
      // Below and to the right, unless that leaves the frame.
      const bool left = at.x > f.x1 - 18, above = at.y > f.y1 - 16;
      cv.text({at.x + (left ? -7 : 7), at.y + (above ? -7 : 14)}, "B",
              style(10.5, c.line.colour, left ? Anchor::End : Anchor::Start, true));
      cv.end_group();
    }
  }
}

// Beside the panel: the legend, then the fitted values when there is room.
void draw_legend(Canvas& cv, const Frame& f, const PanelPlan& p, std::span<const AdevCurve> curves) {
  const double x = f.x1 + 18, bottom = f.y1 + kPanelFoot - 6;
  double y = f.y0 + 12;
  cv.begin_group("legend");
  for (const LegendEntry& e : p.legend) {
    cv.begin_group("legend-entry", e.label);
    if (e.line) line(cv, {x, y - 4}, {x + 28, y - 4}, *e.line);
    if (e.marker) {
      if (e.hollow) cv.marker(*e.marker, {x + 14, y - 4}, 2.9, kWhite, {e.marker_colour, 1.2, 1, {}});
      else cv.marker(*e.marker, {x + 14, y - 4}, e.kind == LegendEntry::Kind::BiasInstability ? 4.6 : 2.9,
                     e.marker_colour, kNoEdge);
    }
    const bool heading = !e.line && !e.marker;  // the one sensor, its axes told by colour
    cv.text({heading ? x : x + 36, y}, e.label, style(11, kInk, Anchor::Start, heading));
    cv.end_group();
    y += 17;
  }
  cv.end_group();
  if (p.curves.size() > kMaxValueCurves) return;
  const std::string& u = curves[p.curves.front().curve].unit;
  const std::string& us = curves[p.curves.front().curve].unit_per_s;
  const double need = 16 + (u.empty() ? 14 : 28) + 28.0 * static_cast<double>(p.curves.size());
  if (y + need > bottom) return;
  cv.begin_group("values");
  y += 12;
  if (u.empty()) {
    cv.text({x, y}, "fitted N, B, K", style(10, kSoftInk)), y += 14;
  } else {
    cv.text({x, y}, "N in " + u + "/\u221aHz, B in " + u + ",", style(10, kSoftInk)), y += 14;
    cv.text({x, y}, "K in " + (us.empty() ? u + "/s" : us) + "/\u221aHz", style(10, kSoftInk)), y += 14;
  }
  for (const CurvePlan& c : p.curves) {
    const AdevCurve& curve = curves[c.curve];
    const auto& fit = curve.fit;
    const auto value = [](bool found, double v) { return found ? sci(v) : v > 0 ? "< " + sci(v) : "\u2013"; };
    y += 14;
    cv.text({x, y}, curve.name, style(10.5, c.line.colour, Anchor::Start, true));
    y += 14;
    cv.text({x + 8, y},
            "N " + value(fit.N_found, fit.N) + "   B " + value(fit.B > 0, fit.B) + "   K " + value(fit.K_found, fit.K),
            style(10, kSoftInk));
  }
  cv.end_group();
}

void draw(Canvas& cv, const AdevLayout& layout, std::span<const AdevCurve> curves, const std::string& subtitle) {
  cv.text({kLeft, 30}, "Overlapping Allan deviation", style(17, kInk, Anchor::Start, true));
  cv.text({kLeft, 50}, subtitle, style(11.5, kSoftInk));
  const double fh = frame_height(layout.panels.size());
  double top = kTop;
  for (const PanelPlan& p : layout.panels) {
    const Frame f{kLeft, top + kPanelHead, kWidth - kRight, top + kPanelHead + fh, layout.x, p.y};
    cv.begin_group("panel", p.unit.empty() ? "no unit" : p.unit);
    cv.text({f.x0, f.y0 - 10}, p.title, style(13, kInk, Anchor::Start, true));
    cv.fill_rect({f.x0, f.y0, f.x1 - f.x0, f.y1 - f.y0}, kWhite);
    draw_grid_and_axes(cv, f, p);
    draw_curves(cv, f, p, curves);
    draw_legend(cv, f, p, curves);
    cv.end_group();
    top += kPanelHead + fh + kPanelFoot + kPanelGap;
  }
}

}  // namespace

std::optional<PlotFormat> plot_format_for(const std::string& path) {
  const auto dot = path.rfind('.');
  if (dot == std::string::npos) return std::nullopt;
  std::string ext = path.substr(dot + 1);
  for (auto& ch : ext) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
  if (ext == "svg") return PlotFormat::Svg;
  if (ext == "png") return PlotFormat::Png;
  return std::nullopt;
}

bool render_adev_plot(PlotFormat format, std::span<const AdevCurve> curves, const std::string& subtitle,
                      std::string& bytes, std::string* err, const PlotFonts& fonts) {
  bytes.clear();
  const auto layout = layout_adev_plot(curves);
  if (!layout) {
    *err = "nothing to plot (no positive Allan deviation)";
    return false;
  }
  const double height = page_height(layout->panels.size());
  if (format == PlotFormat::Svg) {
    plot::SvgCanvas cv(kWidth, height, kPage);
    draw(cv, *layout, curves, subtitle);
    bytes = cv.finish();
    return true;
  }
  plot::TextRasterizer text;
  if (!text.open(fonts.regular, fonts.bold, err)) return false;
  plot::RasterCanvas cv(kWidth, height, kPngScale, kPage, text);
  draw(cv, *layout, curves, subtitle);
  return plot::encode_png(cv.rgb(), cv.width_px(), cv.height_px(), bytes, err);
}

}  // namespace imufuse::tools

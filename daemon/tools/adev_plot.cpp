#include "adev_plot.hpp"

#include <cairo-svg.h>
#include <cairo.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>

namespace imufuse::tools {
namespace {

// Page in points (SVG) or pixels / kPngScale (PNG).
constexpr double kWidth = 960, kHeight = 620;
constexpr double kLeft = 92, kRight = 250, kTop = 66, kBottom = 62;
constexpr double kPngScale = 1.5;  // crisp on high-density screens
constexpr const char* kFont = "DejaVu Sans";

struct Rgb {
  double r, g, b;
};
// Tableau 10: distinct for the usual 3 or 6 axes and kind to colour-blind readers.
constexpr Rgb kPalette[] = {{0.306, 0.475, 0.655}, {0.949, 0.557, 0.169}, {0.882, 0.341, 0.349},
                            {0.463, 0.718, 0.698}, {0.349, 0.631, 0.310}, {0.929, 0.788, 0.282},
                            {0.690, 0.478, 0.631}, {1.000, 0.616, 0.655}, {0.612, 0.459, 0.373},
                            {0.729, 0.690, 0.675}};

struct Frame {
  double x0 = kLeft, x1 = kWidth - kRight, y0 = kTop, y1 = kHeight - kBottom;
  int dx0 = 0, dx1 = 1, dy0 = 0, dy1 = 1;  // decades shown
  double px(double tau) const { return x0 + (std::log10(tau) - dx0) / (dx1 - dx0) * (x1 - x0); }
  double py(double s) const { return y1 - (std::log10(s) - dy0) / (dy1 - dy0) * (y1 - y0); }
  bool has_tau(double tau) const { return std::log10(tau) >= dx0 && std::log10(tau) <= dx1; }
};

bool usable(const fusion::allan::Point& p) {
  return p.tau_s > 0 && p.value > 0 && std::isfinite(p.value) && std::isfinite(p.tau_s);
}

// Whole decades around the data, at least one each way.
bool frame_for(std::span<const AdevCurve> curves, Frame& f) {
  double tmin = INFINITY, tmax = 0, smin = INFINITY, smax = 0;
  for (const auto& c : curves)
    for (const auto& p : c.points)
      if (usable(p)) {
        tmin = std::min(tmin, p.tau_s), tmax = std::max(tmax, p.tau_s);
        smin = std::min(smin, p.value), smax = std::max(smax, p.value);
      }
  if (!(tmax > 0)) return false;
  f.dx0 = static_cast<int>(std::floor(std::log10(tmin) + 1e-9));
  f.dx1 = std::max(f.dx0 + 1, static_cast<int>(std::ceil(std::log10(tmax) - 1e-9)));
  f.dy0 = static_cast<int>(std::floor(std::log10(smin) + 1e-9));
  f.dy1 = std::max(f.dy0 + 1, static_cast<int>(std::ceil(std::log10(smax) - 1e-9)));
  return true;
}

void set_color(cairo_t* cr, Rgb c, double alpha = 1) { cairo_set_source_rgba(cr, c.r, c.g, c.b, alpha); }

void text_at(cairo_t* cr, double x, double y, const std::string& s, double size, double align = 0,
             bool bold = false) {
  cairo_select_font_face(cr, kFont, CAIRO_FONT_SLANT_NORMAL,
                         bold ? CAIRO_FONT_WEIGHT_BOLD : CAIRO_FONT_WEIGHT_NORMAL);
  cairo_set_font_size(cr, size);
  cairo_text_extents_t e;
  cairo_text_extents(cr, s.c_str(), &e);
  cairo_move_to(cr, x - align * e.x_advance, y);
  cairo_show_text(cr, s.c_str());
}

double text_width(cairo_t* cr, const std::string& s, double size) {
  cairo_select_font_face(cr, kFont, CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_NORMAL);
  cairo_set_font_size(cr, size);
  cairo_text_extents_t e;
  cairo_text_extents(cr, s.c_str(), &e);
  return e.x_advance;
}

// "10" with a raised exponent; align 0 left, 0.5 centre, 1 right of x.
void pow10_label(cairo_t* cr, double x, double y, int exponent, double align) {
  const std::string base = "10", exp = std::to_string(exponent);
  const double w = text_width(cr, base, 12) + text_width(cr, exp, 9) + 1;
  const double left = x - align * w;
  text_at(cr, left, y, base, 12);
  text_at(cr, left + text_width(cr, base, 12) + 1, y - 5.5, exp, 9);
}

std::string sci(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.3e", v);
  return buf;
}

void draw_grid(cairo_t* cr, const Frame& f) {
  cairo_set_source_rgb(cr, 1, 1, 1);
  cairo_rectangle(cr, f.x0, f.y0, f.x1 - f.x0, f.y1 - f.y0);
  cairo_fill(cr);
  cairo_set_line_width(cr, 0.6);
  cairo_set_source_rgb(cr, 0.92, 0.92, 0.92);
  for (int d = f.dx0; d < f.dx1; ++d)
    for (int k = 2; k <= 9; ++k) {
      const double x = f.px(k * std::pow(10.0, d));
      cairo_move_to(cr, x, f.y0), cairo_line_to(cr, x, f.y1);
    }
  for (int d = f.dy0; d < f.dy1; ++d)
    for (int k = 2; k <= 9; ++k) {
      const double y = f.py(k * std::pow(10.0, d));
      cairo_move_to(cr, f.x0, y), cairo_line_to(cr, f.x1, y);
    }
  cairo_stroke(cr);
  cairo_set_line_width(cr, 0.9);
  cairo_set_source_rgb(cr, 0.76, 0.76, 0.76);
  for (int d = f.dx0; d <= f.dx1; ++d) {
    const double x = f.px(std::pow(10.0, d));
    cairo_move_to(cr, x, f.y0), cairo_line_to(cr, x, f.y1);
  }
  for (int d = f.dy0; d <= f.dy1; ++d) {
    const double y = f.py(std::pow(10.0, d));
    cairo_move_to(cr, f.x0, y), cairo_line_to(cr, f.x1, y);
  }
  cairo_stroke(cr);
  // tau = 1 s, where N is read.
  if (f.has_tau(1.0)) {
    const double dash[] = {2, 3};
    cairo_set_dash(cr, dash, 2, 0);
    cairo_set_source_rgb(cr, 0.45, 0.45, 0.45);
    cairo_set_line_width(cr, 0.8);
    cairo_move_to(cr, f.px(1), f.y0), cairo_line_to(cr, f.px(1), f.y1);
    cairo_stroke(cr);
    cairo_set_dash(cr, nullptr, 0, 0);
  }
  cairo_set_source_rgb(cr, 0.2, 0.2, 0.2);
  cairo_set_line_width(cr, 1.0);
  cairo_rectangle(cr, f.x0, f.y0, f.x1 - f.x0, f.y1 - f.y0);
  cairo_stroke(cr);
  for (int d = f.dx0; d <= f.dx1; ++d) pow10_label(cr, f.px(std::pow(10.0, d)), f.y1 + 18, d, 0.5);
  for (int d = f.dy0; d <= f.dy1; ++d) pow10_label(cr, f.x0 - 7, f.py(std::pow(10.0, d)) + 4, d, 1);
}

void draw_axis_titles(cairo_t* cr, const Frame& f, const std::string& unit) {
  cairo_set_source_rgb(cr, 0.15, 0.15, 0.15);
  text_at(cr, (f.x0 + f.x1) / 2, f.y1 + 44, "averaging time \u03c4 (s)", 13, 0.5);
  cairo_save(cr);
  cairo_translate(cr, f.x0 - 62, (f.y0 + f.y1) / 2);
  cairo_rotate(cr, -M_PI / 2);
  const std::string label = "Allan deviation \u03c3(\u03c4)" + (unit.empty() ? "" : " (" + unit + ")");
  text_at(cr, 0, 0, label, 13, 0.5);
  cairo_restore(cr);
}

void draw_curve(cairo_t* cr, const Frame& f, const AdevCurve& c, Rgb color) {
  const double ta = std::pow(10.0, f.dx0), tb = std::pow(10.0, f.dx1);
  cairo_save(cr);
  cairo_rectangle(cr, f.x0, f.y0, f.x1 - f.x0, f.y1 - f.y0);
  cairo_clip(cr);
  if (c.fit.N_found) {
    const double dash[] = {7, 4};
    cairo_set_dash(cr, dash, 2, 0);
    cairo_set_line_width(cr, 1.3);
    set_color(cr, color, 0.85);
    cairo_move_to(cr, f.px(ta), f.py(c.fit.N / std::sqrt(ta)));
    cairo_line_to(cr, f.px(tb), f.py(c.fit.N / std::sqrt(tb)));
    cairo_stroke(cr);
  }
  if (c.fit.K_found) {
    const double dash[] = {1.5, 3.5};
    cairo_set_dash(cr, dash, 2, 0);
    cairo_set_line_cap(cr, CAIRO_LINE_CAP_ROUND);
    cairo_set_line_width(cr, 1.5);
    set_color(cr, color, 0.85);
    cairo_move_to(cr, f.px(ta), f.py(c.fit.K * std::sqrt(ta / 3)));
    cairo_line_to(cr, f.px(tb), f.py(c.fit.K * std::sqrt(tb / 3)));
    cairo_stroke(cr);
    cairo_set_line_cap(cr, CAIRO_LINE_CAP_BUTT);
  }
  cairo_set_dash(cr, nullptr, 0, 0);
  set_color(cr, color);
  cairo_set_line_width(cr, 1.9);
  cairo_set_line_join(cr, CAIRO_LINE_JOIN_ROUND);
  bool first = true;
  std::size_t shown = 0;
  for (const auto& p : c.points) {
    if (!usable(p)) continue;
    ++shown;
    if (first) cairo_move_to(cr, f.px(p.tau_s), f.py(p.value));
    else cairo_line_to(cr, f.px(p.tau_s), f.py(p.value));
    first = false;
  }
  cairo_stroke(cr);
  // Markers only where they stay apart (octave / decade grids); hollow where
  // too few clusters stand behind the point for the fits to use it.
  if (shown <= 80)
    for (const auto& p : c.points) {
      if (!usable(p)) continue;
      const double n = static_cast<double>(p.terms + 2 * p.m - 1);
      cairo_new_sub_path(cr);
      if (n / static_cast<double>(p.m) >= fusion::allan::kMinFitClusters) {
        cairo_arc(cr, f.px(p.tau_s), f.py(p.value), 2.7, 0, 2 * M_PI);
        cairo_fill(cr);
      } else {
        cairo_arc(cr, f.px(p.tau_s), f.py(p.value), 3.0, 0, 2 * M_PI);
        cairo_set_source_rgb(cr, 1, 1, 1);
        cairo_fill_preserve(cr);
        set_color(cr, color);
        cairo_set_line_width(cr, 1.3);
        cairo_stroke(cr);
      }
    }
  if (c.fit.N_found && f.has_tau(1.0)) {
    const double x = f.px(1), y = f.py(c.fit.N), r = 6;
    cairo_move_to(cr, x, y - r), cairo_line_to(cr, x + r, y), cairo_line_to(cr, x, y + r);
    cairo_line_to(cr, x - r, y), cairo_close_path(cr);
    set_color(cr, color);
    cairo_fill_preserve(cr);
    cairo_set_source_rgb(cr, 1, 1, 1);
    cairo_set_line_width(cr, 1.2);
    cairo_stroke(cr);
  }
  cairo_restore(cr);
}

void draw_legend(cairo_t* cr, const Frame& f, std::span<const AdevCurve> curves) {
  const double x = f.x1 + 18;
  double y = f.y0 + 8;
  const bool full = curves.size() <= 7;  // room for the fitted values
  for (std::size_t i = 0; i < curves.size(); ++i) {
    const AdevCurve& c = curves[i];
    const Rgb color = kPalette[i % std::size(kPalette)];
    set_color(cr, color);
    cairo_set_line_width(cr, 2.4);
    cairo_move_to(cr, x, y - 4), cairo_line_to(cr, x + 22, y - 4);
    cairo_stroke(cr);
    cairo_set_source_rgb(cr, 0.1, 0.1, 0.1);
    text_at(cr, x + 30, y, c.name, 12.5, 0, true);
    y += 16;
    if (full) {
      const std::string uk = !c.unit_per_s.empty() ? c.unit_per_s : c.unit + "/s";
      const auto value = [](bool found, double v) { return std::string(found ? "= " : "< ") + sci(v); };
      cairo_set_source_rgb(cr, 0.3, 0.3, 0.3);
      text_at(cr, x + 30, y, "N " + value(c.fit.N_found, c.fit.N) + " " + c.unit + "/\u221aHz", 10.5);
      y += 14;
      text_at(cr, x + 30, y, "K " + value(c.fit.K_found, c.fit.K) + " " + uk + "/\u221aHz", 10.5);
      y += 14;
      text_at(cr, x + 30, y, "B = " + sci(c.fit.B) + " " + c.unit, 10.5);
      y += 20;
    }
  }
  // Key to the line styles, in neutral grey.
  y = std::max(y + 6, f.y1 - 74);
  const Rgb grey = {0.35, 0.35, 0.35};
  set_color(cr, grey);
  cairo_set_line_width(cr, 1.9);
  cairo_move_to(cr, x, y - 4), cairo_line_to(cr, x + 22, y - 4);
  cairo_stroke(cr);
  text_at(cr, x + 30, y, "measured (overlapping)", 10.5);
  y += 16;
  cairo_new_sub_path(cr);
  cairo_arc(cr, x + 11, y - 4, 3.0, 0, 2 * M_PI);
  cairo_set_line_width(cr, 1.3);
  cairo_stroke(cr);
  text_at(cr, x + 30, y,
          "< " + std::to_string(static_cast<int>(fusion::allan::kMinFitClusters)) + " clusters, not fitted", 10.5);
  y += 16;
  const double dash[] = {7, 4};
  cairo_set_dash(cr, dash, 2, 0);
  cairo_set_line_width(cr, 1.3);
  cairo_move_to(cr, x, y - 4), cairo_line_to(cr, x + 22, y - 4);
  cairo_stroke(cr);
  cairo_set_dash(cr, nullptr, 0, 0);
  text_at(cr, x + 30, y, "\u2212\u00bd fit, \u25c6 N at \u03c4 = 1 s", 10.5);
  y += 16;
  const double dot[] = {1.5, 3.5};
  cairo_set_dash(cr, dot, 2, 0);
  cairo_set_line_cap(cr, CAIRO_LINE_CAP_ROUND);
  cairo_set_line_width(cr, 1.5);
  cairo_move_to(cr, x, y - 4), cairo_line_to(cr, x + 22, y - 4);
  cairo_stroke(cr);
  cairo_set_dash(cr, nullptr, 0, 0);
  cairo_set_line_cap(cr, CAIRO_LINE_CAP_BUTT);
  text_at(cr, x + 30, y, "+\u00bd fit (K, at \u03c4 = 3 s)", 10.5);
}

void draw(cairo_t* cr, std::span<const AdevCurve> curves, const Frame& f, const std::string& subtitle) {
  cairo_set_source_rgb(cr, 0.97, 0.97, 0.965);
  cairo_paint(cr);
  cairo_set_source_rgb(cr, 0.1, 0.1, 0.1);
  text_at(cr, f.x0, 30, "Overlapping Allan deviation", 17, 0, true);
  cairo_set_source_rgb(cr, 0.4, 0.4, 0.4);
  text_at(cr, f.x0, 49, subtitle, 11.5);
  draw_grid(cr, f);
  // One unit on the axis title when every curve shares it.
  std::string unit = curves.empty() ? "" : curves[0].unit;
  for (const auto& c : curves)
    if (c.unit != unit) unit.clear();
  draw_axis_titles(cr, f, unit);
  for (std::size_t i = 0; i < curves.size(); ++i)
    draw_curve(cr, f, curves[i], kPalette[i % std::size(kPalette)]);
  draw_legend(cr, f, curves);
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

namespace {

// Cairo's stream writer: the bytes go into a string.
cairo_status_t append_bytes(void* closure, const unsigned char* data, unsigned int length) {
  static_cast<std::string*>(closure)->append(reinterpret_cast<const char*>(data), length);
  return CAIRO_STATUS_SUCCESS;
}

}  // namespace

bool render_adev_plot(PlotFormat format, std::span<const AdevCurve> curves, const std::string& subtitle,
                      std::string& bytes, std::string* err) {
  bytes.clear();
  Frame f;
  if (!frame_for(curves, f)) {
    *err = "nothing to plot (no positive Allan deviation)";
    return false;
  }
  cairo_surface_t* surface =
      format == PlotFormat::Svg
          ? cairo_svg_surface_create_for_stream(append_bytes, &bytes, kWidth, kHeight)
          : cairo_image_surface_create(CAIRO_FORMAT_ARGB32, static_cast<int>(kWidth * kPngScale),
                                       static_cast<int>(kHeight * kPngScale));
  cairo_t* cr = cairo_create(surface);
  if (format == PlotFormat::Png) cairo_scale(cr, kPngScale, kPngScale);
  draw(cr, curves, f, subtitle);
  cairo_status_t status = cairo_status(cr);
  cairo_destroy(cr);
  if (status == CAIRO_STATUS_SUCCESS && format == PlotFormat::Png)
    status = cairo_surface_write_to_png_stream(surface, append_bytes, &bytes);
  cairo_surface_finish(surface);
  if (status == CAIRO_STATUS_SUCCESS) status = cairo_surface_status(surface);
  cairo_surface_destroy(surface);
  if (status != CAIRO_STATUS_SUCCESS) {
    *err = std::string("cannot draw the plot: ") + cairo_status_to_string(status);
    return false;
  }
  return true;
}

}  // namespace imufuse::tools

// The drawing surface the plots are laid out on, with two backends: SVG text
// (svg_canvas.hpp) and an RGB raster for PNG (raster_canvas.hpp). A plot is
// computed once and drawn through this interface, so both files show the
// same thing.
//
// Coordinates are points, origin top left, y down. Strokes always have round
// caps and joins (what the raster backend draws, and the SVG one asks for).
// Text is UTF-8; bytes that are not valid UTF-8, and control characters, are
// drawn as U+FFFD. A text position is the baseline point named by the anchor.
#pragma once

#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace imufuse::tools::plot {

struct Rgb {
  double r = 0, g = 0, b = 0;  // 0..1
};

struct Pt {
  double x = 0, y = 0;
};

struct Rect {
  double x = 0, y = 0, w = 0, h = 0;
};

struct Stroke {
  Rgb colour;
  double width = 1;
  double opacity = 1;
  std::vector<double> dash;  // on, off, on, ... lengths along the line; empty: solid
};

enum class Marker { Circle, Square, Triangle, Diamond, Star };

enum class Anchor { Start, Middle, End };

struct TextStyle {
  double size = 12;  // em, points
  Rgb colour;
  bool bold = false;
  Anchor anchor = Anchor::Start;
  bool vertical = false;  // turned 90 degrees counter-clockwise: reads upwards
};

class Canvas {
 public:
  virtual ~Canvas() = default;

  virtual void fill_rect(const Rect& r, Rgb colour) = 0;
  virtual void polyline(std::span<const Pt> points, const Stroke& stroke) = 0;
  // A marker of `radius` centred on `at`: filled with `fill` (none: hollow,
  // the background shows through), outlined with `edge` when its width > 0.
  virtual void marker(Marker shape, Pt at, double radius, std::optional<Rgb> fill, const Stroke& edge) = 0;
  virtual void text(Pt at, std::string_view utf8, const TextStyle& style) = 0;

  // Groups nest. A group is named for readers of the SVG (class, and a
  // data-label) and may clip what is drawn inside it to a rectangle.
  virtual void begin_group(std::string_view cls, std::string_view label = {},
                           const std::optional<Rect>& clip = std::nullopt) = 0;
  virtual void end_group() = 0;
};

// The outline of a marker as a closed polygon (last point not repeated). A
// circle comes out as a 32-gon.
std::vector<Pt> marker_outline(Marker shape, Pt at, double radius);

// UTF-8 to code points; each invalid byte, and each control character
// (C0, DEL, C1), becomes U+FFFD.
std::u32string decode_utf8(std::string_view utf8);
void append_utf8(char32_t cp, std::string& out);

}  // namespace imufuse::tools::plot

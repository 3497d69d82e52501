// The SVG backend of the plot canvas: plain SVG 1.1 text, one element per
// drawing call, text as <text> elements (searchable, copyable), groups as
// <g class="..."> so that a reader or a test can find a panel, a legend
// entry or a marker. No font is needed to write it; it names DejaVu Sans,
// with the generic sans-serif after it.
#pragma once

#include <string>

#include "plot_canvas.hpp"

namespace imufuse::tools::plot {

class SvgCanvas final : public Canvas {
 public:
  // A page of width x height points, with a background colour.
  SvgCanvas(double width, double height, Rgb background);

  void fill_rect(const Rect& r, Rgb colour) override;
  void polyline(std::span<const Pt> points, const Stroke& stroke) override;
  void marker(Marker shape, Pt at, double radius, std::optional<Rgb> fill, const Stroke& edge) override;
  void text(Pt at, std::string_view utf8, const TextStyle& style) override;
  void begin_group(std::string_view cls, std::string_view label = {},
                   const std::optional<Rect>& clip = std::nullopt) override;
  void end_group() override;

  // The document, closed: any group left open is closed first.
  std::string finish();

 private:
  void indent();

  std::string out_;
  int depth_ = 1;
  int clips_ = 0;
};

}  // namespace imufuse::tools::plot

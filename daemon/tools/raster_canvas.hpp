// The raster backend of the plot canvas: an 8-bit RGB buffer drawn with
// anti-aliasing by coverage. A stroke is the union of round-capped capsules
// around its (dashed) segments, each pixel covered by how far its centre is
// inside the stroke's edge; the union is built in a mask first, so a
// translucent polyline is not darker where its segments overlap. Polygons
// are covered by 4x4 samples a pixel, rectangles exactly. Text comes from a
// TextRasterizer (FreeType). png_writer.hpp turns the buffer into a file.
#pragma once

#include <cstdint>
#include <vector>

#include "plot_canvas.hpp"
#include "text_rasterizer.hpp"

namespace imufuse::tools::plot {

class RasterCanvas final : public Canvas {
 public:
  // A page of width x height points at `scale` pixels a point. `text` must
  // be open and outlive the canvas.
  RasterCanvas(double width, double height, double scale, Rgb background, const TextRasterizer& text);

  void fill_rect(const Rect& r, Rgb colour) override;
  void polyline(std::span<const Pt> points, const Stroke& stroke) override;
  void marker(Marker shape, Pt at, double radius, std::optional<Rgb> fill, const Stroke& edge) override;
  void text(Pt at, std::string_view utf8, const TextStyle& style) override;
  void begin_group(std::string_view cls, std::string_view label = {},
                   const std::optional<Rect>& clip = std::nullopt) override;
  void end_group() override;

  int width_px() const { return w_; }
  int height_px() const { return h_; }
  // Row-major, 3 bytes (R, G, B) a pixel.
  const std::vector<std::uint8_t>& rgb() const { return rgb_; }

 private:
  // A box of whole pixels, x0 <= x < x1, y0 <= y < y1.
  struct Box {
    int x0 = 0, y0 = 0, x1 = 0, y1 = 0;
    bool empty() const { return x1 <= x0 || y1 <= y0; }
  };
  // In pixels, of the innermost clip.
  struct Clip {
    double x0, y0, x1, y1;
  };

  Box box_around(double x0, double y0, double x1, double y1) const;
  double clip_coverage(int x, int y) const;
  void blend(int x, int y, Rgb c, double alpha);
  void fill_polygon(std::span<const Pt> px, Rgb colour);
  // Adds the capsule a..b (pixels, half-width hw) to the stroke mask.
  void add_capsule(Pt a, Pt b, double hw, Box& touched);

  int w_, h_;
  double scale_;
  const TextRasterizer& text_;
  std::vector<std::uint8_t> rgb_;
  std::vector<float> mask_;  // stroke coverage, zero between strokes
  std::vector<Clip> clips_;  // one per open group (the enclosing clip when it has none)
};

}  // namespace imufuse::tools::plot

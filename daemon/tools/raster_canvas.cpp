#include "raster_canvas.hpp"

#include <algorithm>
#include <cmath>
#include <utility>

namespace imufuse::tools::plot {
namespace {

using Piece = std::pair<Pt, Pt>;

Pt lerp(Pt a, Pt b, double t) { return {a.x + (b.x - a.x) * t, a.y + (b.y - a.y) * t}; }

// The drawn ("on") pieces of a polyline under a dash pattern that runs on
// across its vertices, as SVG's stroke-dasharray does (an odd-length
// pattern is repeated to make it even).
std::vector<Piece> dash_pieces(std::span<const Pt> p, std::vector<double> dash) {
  std::vector<Piece> out;
  double period = 0;
  for (double& d : dash) period += (d = std::max(d, 0.0));
  if (dash.empty() || !(period > 0)) {
    for (std::size_t i = 1; i < p.size(); ++i) out.push_back({p[i - 1], p[i]});
    return out;
  }
  if (dash.size() % 2) dash.insert(dash.end(), dash.begin(), dash.end());
  std::size_t k = 0;
  double left = dash[0];
  for (std::size_t i = 1; i < p.size(); ++i) {
    const Pt a = p[i - 1], b = p[i];
    const double len = std::hypot(b.x - a.x, b.y - a.y);
    double s = 0;
    while (s < len) {
      const double step = std::min(left, len - s);
      if (k % 2 == 0) out.push_back({lerp(a, b, s / len), lerp(a, b, (s + step) / len)});
      s += step, left -= step;
      if (left <= 1e-9) k = (k + 1) % dash.size(), left = dash[k];
    }
  }
  return out;
}

bool inside(std::span<const Pt> poly, double x, double y) {
  bool in = false;
  for (std::size_t i = 0, j = poly.size() - 1; i < poly.size(); j = i++) {
    const Pt a = poly[i], b = poly[j];
    if ((a.y > y) != (b.y > y) && x < (b.x - a.x) * (y - a.y) / (b.y - a.y) + a.x) in = !in;
  }
  return in;
}

// Length of [a0, a1) inside [b0, b1).
double overlap(double a0, double a1, double b0, double b1) {
  return std::max(0.0, std::min(a1, b1) - std::max(a0, b0));
}

}  // namespace

RasterCanvas::RasterCanvas(double width, double height, double scale, Rgb background, const TextRasterizer& text)
    : w_(std::max(1, static_cast<int>(std::lround(width * scale)))),
      h_(std::max(1, static_cast<int>(std::lround(height * scale)))),
      scale_(scale),
      text_(text),
      rgb_(static_cast<std::size_t>(w_) * static_cast<std::size_t>(h_) * 3),
      mask_(static_cast<std::size_t>(w_) * static_cast<std::size_t>(h_), 0.0f) {
  for (std::size_t i = 0; i < rgb_.size(); i += 3) {
    rgb_[i] = static_cast<std::uint8_t>(std::lround(std::clamp(background.r, 0.0, 1.0) * 255));
    rgb_[i + 1] = static_cast<std::uint8_t>(std::lround(std::clamp(background.g, 0.0, 1.0) * 255));
    rgb_[i + 2] = static_cast<std::uint8_t>(std::lround(std::clamp(background.b, 0.0, 1.0) * 255));
  }
}

RasterCanvas::Box RasterCanvas::box_around(double x0, double y0, double x1, double y1) const {
  double cx0 = 0, cy0 = 0, cx1 = w_, cy1 = h_;
  if (!clips_.empty()) {
    const Clip& c = clips_.back();
    cx0 = std::max(cx0, c.x0), cy0 = std::max(cy0, c.y0), cx1 = std::min(cx1, c.x1), cy1 = std::min(cy1, c.y1);
  }
  // NaN coordinates (a curve's non-finite point) give an empty box.
  // Clamped before the conversion: a far-off point must not overflow an int.
  const auto lo = [](double v, double a, double b) {
    return std::isnan(v) ? 0 : static_cast<int>(std::floor(std::clamp(v, a, b)));
  };
  const auto hi = [](double v, double a, double b) {
    return std::isnan(v) ? 0 : static_cast<int>(std::ceil(std::clamp(v, a, b)));
  };
  if (cx1 < cx0 || cy1 < cy0) return {};
  return {lo(x0, cx0, cx1), lo(y0, cy0, cy1), hi(x1, cx0, cx1), hi(y1, cy0, cy1)};
}

double RasterCanvas::clip_coverage(int x, int y) const {
  if (clips_.empty()) return 1;
  const Clip& c = clips_.back();
  return std::min(1.0, overlap(x, x + 1, c.x0, c.x1)) * std::min(1.0, overlap(y, y + 1, c.y0, c.y1));
}

void RasterCanvas::blend(int x, int y, Rgb c, double alpha) {
  if (!(alpha > 0) || x < 0 || y < 0 || x >= w_ || y >= h_) return;
  alpha = std::min(alpha, 1.0);
  const std::size_t at = static_cast<std::size_t>(y) * static_cast<std::size_t>(w_) + static_cast<std::size_t>(x);
  std::uint8_t* p = &rgb_[at * 3];
  const double target[3] = {c.r, c.g, c.b};
  for (int i = 0; i < 3; ++i) {
    const double v = p[i] + (std::clamp(target[i], 0.0, 1.0) * 255 - p[i]) * alpha;
    p[i] = static_cast<std::uint8_t>(std::lround(std::clamp(v, 0.0, 255.0)));
  }
}

void RasterCanvas::fill_rect(const Rect& r, Rgb colour) {
  const double x0 = r.x * scale_, y0 = r.y * scale_, x1 = (r.x + r.w) * scale_, y1 = (r.y + r.h) * scale_;
  const Box b = box_around(x0, y0, x1, y1);
  for (int y = b.y0; y < b.y1; ++y)
    for (int x = b.x0; x < b.x1; ++x)
      blend(x, y, colour, overlap(x, x + 1, x0, x1) * overlap(y, y + 1, y0, y1) * clip_coverage(x, y));
}

void RasterCanvas::add_capsule(Pt a, Pt b, double hw, Box& touched) {
  const Box box = box_around(std::min(a.x, b.x) - hw - 1, std::min(a.y, b.y) - hw - 1,
                             std::max(a.x, b.x) + hw + 1, std::max(a.y, b.y) + hw + 1);
  if (box.empty()) return;
  const double dx = b.x - a.x, dy = b.y - a.y, len2 = dx * dx + dy * dy;
  for (int y = box.y0; y < box.y1; ++y)
    for (int x = box.x0; x < box.x1; ++x) {
      const double cx = x + 0.5 - a.x, cy = y + 0.5 - a.y;
      const double t = len2 > 0 ? std::clamp((cx * dx + cy * dy) / len2, 0.0, 1.0) : 0.0;
      const double d = std::hypot(cx - t * dx, cy - t * dy);
      const double cover = std::clamp(hw + 0.5 - d, 0.0, 1.0);
      if (cover <= 0) continue;
      float& m = mask_[static_cast<std::size_t>(y) * static_cast<std::size_t>(w_) + static_cast<std::size_t>(x)];
      m = std::max(m, static_cast<float>(cover));
    }
  if (touched.empty()) {
    touched = box;
  } else {
    touched = {std::min(touched.x0, box.x0), std::min(touched.y0, box.y0), std::max(touched.x1, box.x1),
               std::max(touched.y1, box.y1)};
  }
}

void RasterCanvas::polyline(std::span<const Pt> points, const Stroke& stroke) {
  if (points.size() < 2 || !(stroke.width > 0) || !(stroke.opacity > 0)) return;
  std::vector<Pt> px;
  px.reserve(points.size());
  for (const Pt& p : points) px.push_back({p.x * scale_, p.y * scale_});
  std::vector<double> dash = stroke.dash;
  for (double& d : dash) d *= scale_;
  // Hairlines are drawn one pixel wide and as much fainter.
  double hw = stroke.width * scale_ / 2, faint = 1;
  if (hw < 0.5) faint = hw / 0.5, hw = 0.5;
  Box touched;
  for (const auto& [a, b] : dash_pieces(px, std::move(dash))) add_capsule(a, b, hw, touched);
  const double alpha = std::min(1.0, stroke.opacity) * faint;
  for (int y = touched.y0; y < touched.y1; ++y)
    for (int x = touched.x0; x < touched.x1; ++x) {
      float& m = mask_[static_cast<std::size_t>(y) * static_cast<std::size_t>(w_) + static_cast<std::size_t>(x)];
      if (m > 0) blend(x, y, stroke.colour, m * alpha * clip_coverage(x, y));
      m = 0;
    }
}

void RasterCanvas::fill_polygon(std::span<const Pt> poly, Rgb colour) {
  if (poly.size() < 3) return;
  double x0 = poly[0].x, x1 = x0, y0 = poly[0].y, y1 = y0;
  for (const Pt& p : poly)
    x0 = std::min(x0, p.x), x1 = std::max(x1, p.x), y0 = std::min(y0, p.y), y1 = std::max(y1, p.y);
  const Box b = box_around(x0, y0, x1, y1);
  constexpr int kSub = 4;
  for (int y = b.y0; y < b.y1; ++y)
    for (int x = b.x0; x < b.x1; ++x) {
      int hits = 0;
      for (int sy = 0; sy < kSub; ++sy)
        for (int sx = 0; sx < kSub; ++sx)
          hits += inside(poly, x + (sx + 0.5) / kSub, y + (sy + 0.5) / kSub);
      if (hits) blend(x, y, colour, hits / double(kSub * kSub) * clip_coverage(x, y));
    }
}

void RasterCanvas::marker(Marker shape, Pt at, double radius, std::optional<Rgb> fill, const Stroke& edge) {
  std::vector<Pt> outline = marker_outline(shape, at, radius);
  if (fill) {
    std::vector<Pt> px;
    for (const Pt& p : outline) px.push_back({p.x * scale_, p.y * scale_});
    fill_polygon(px, *fill);
  }
  if (edge.width > 0) {
    outline.push_back(outline.front());
    polyline(outline, edge);
  }
}

void RasterCanvas::text(Pt at, std::string_view utf8, const TextStyle& style) {
  const TextBitmap bm = text_.render(decode_utf8(utf8), style.size * scale_, style.bold);
  const int shift = style.anchor == Anchor::Start ? 0 : style.anchor == Anchor::Middle ? bm.advance / 2 : bm.advance;
  const int ox = static_cast<int>(std::lround(at.x * scale_)), oy = static_cast<int>(std::lround(at.y * scale_));
  for (int j = 0; j < bm.height; ++j)
    for (int i = 0; i < bm.width; ++i) {
      const std::uint8_t c = bm.coverage[static_cast<std::size_t>(j * bm.width + i)];
      if (!c) continue;
      const int along = i - bm.origin_x - shift, down = j - bm.baseline;
      // Turned counter-clockwise, the line runs up the page and its "down" points right.
      const int x = style.vertical ? ox + down : ox + along;
      const int y = style.vertical ? oy - along - 1 : oy + down;
      if (x < 0 || y < 0 || x >= w_ || y >= h_) continue;
      blend(x, y, style.colour, c / 255.0 * clip_coverage(x, y));
    }
}

void RasterCanvas::begin_group(std::string_view, std::string_view, const std::optional<Rect>& clip) {
  Clip c = clips_.empty() ? Clip{0, 0, double(w_), double(h_)} : clips_.back();
  if (clip) {
    c.x0 = std::max(c.x0, clip->x * scale_), c.y0 = std::max(c.y0, clip->y * scale_);
    c.x1 = std::min(c.x1, (clip->x + clip->w) * scale_), c.y1 = std::min(c.y1, (clip->y + clip->h) * scale_);
  }
  clips_.push_back(c);
}

void RasterCanvas::end_group() {
  if (!clips_.empty()) clips_.pop_back();
}

}  // namespace imufuse::tools::plot

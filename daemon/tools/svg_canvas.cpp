#include "svg_canvas.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace imufuse::tools::plot {
namespace {

// Two decimals at most, no trailing zeros: "12", "12.5", "-0.25".
std::string num(double v) {
  if (!std::isfinite(v)) v = 0;
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.2f", v);
  std::string s = buf;
  while (!s.empty() && s.back() == '0') s.pop_back();
  if (!s.empty() && s.back() == '.') s.pop_back();
  if (s == "-0") s = "0";
  return s;
}

std::string hex(Rgb c) {
  const auto byte = [](double v) { return static_cast<unsigned>(std::lround(std::clamp(v, 0.0, 1.0) * 255)); };
  char buf[8];
  std::snprintf(buf, sizeof buf, "#%02x%02x%02x", byte(c.r), byte(c.g), byte(c.b));
  return buf;
}

// Character data or an attribute value: valid UTF-8, markup escaped.
std::string xml(std::string_view utf8) {
  std::string out;
  for (const char32_t cp : decode_utf8(utf8)) {
    switch (cp) {
      case '&': out += "&amp;"; break;
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '"': out += "&quot;"; break;
      case '\'': out += "&apos;"; break;
      default: append_utf8(cp, out);
    }
  }
  return out;
}

std::string stroke_attributes(const Stroke& s) {
  std::string a = " stroke=\"" + hex(s.colour) + "\" stroke-width=\"" + num(s.width) + "\"";
  if (s.opacity < 1) a += " stroke-opacity=\"" + num(s.opacity) + "\"";
  if (!s.dash.empty()) {
    a += " stroke-dasharray=\"";
    for (std::size_t i = 0; i < s.dash.size(); ++i) {
      if (i) a += ',';
      a += num(s.dash[i]);
    }
    a += "\"";
  }
  return a + " stroke-linecap=\"round\" stroke-linejoin=\"round\"";
}

}  // namespace

SvgCanvas::SvgCanvas(double width, double height, Rgb background) {
  out_ = "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n"
         "<svg xmlns=\"http://www.w3.org/2000/svg\" version=\"1.1\" width=\"" + num(width) + "\" height=\"" +
         num(height) + "\" viewBox=\"0 0 " + num(width) + " " + num(height) +
         "\" font-family=\"DejaVu Sans, sans-serif\">\n";
  fill_rect({0, 0, width, height}, background);
}

void SvgCanvas::indent() { out_.append(static_cast<std::size_t>(2 * depth_), ' '); }

void SvgCanvas::fill_rect(const Rect& r, Rgb colour) {
  indent();
  out_ += "<rect x=\"" + num(r.x) + "\" y=\"" + num(r.y) + "\" width=\"" + num(r.w) + "\" height=\"" + num(r.h) +
          "\" fill=\"" + hex(colour) + "\"/>\n";
}

void SvgCanvas::polyline(std::span<const Pt> points, const Stroke& stroke) {
  if (points.size() < 2) return;
  indent();
  out_ += "<polyline fill=\"none\"" + stroke_attributes(stroke) + " points=\"";
  for (std::size_t i = 0; i < points.size(); ++i) {
    if (i) out_ += ' ';
    out_ += num(points[i].x);
    out_ += ',';
    out_ += num(points[i].y);
  }
  out_ += "\"/>\n";
}

void SvgCanvas::marker(Marker shape, Pt at, double radius, std::optional<Rgb> fill, const Stroke& edge) {
  indent();
  const std::string paint = " fill=\"" + (fill ? hex(*fill) : std::string("none")) + "\"" +
                            (edge.width > 0 ? stroke_attributes(edge) : std::string());
  if (shape == Marker::Circle) {
    out_ += "<circle cx=\"" + num(at.x) + "\" cy=\"" + num(at.y) + "\" r=\"" + num(radius) + "\"" + paint + "/>\n";
    return;
  }
  out_ += "<path d=\"";
  const auto outline = marker_outline(shape, at, radius);
  for (std::size_t i = 0; i < outline.size(); ++i)
    out_ += (i ? " L" : "M") + num(outline[i].x) + "," + num(outline[i].y);
  out_ += " Z\"" + paint + "/>\n";
}

void SvgCanvas::text(Pt at, std::string_view utf8, const TextStyle& style) {
  static constexpr const char* kAnchor[] = {"start", "middle", "end"};
  indent();
  out_ += "<text x=\"" + num(at.x) + "\" y=\"" + num(at.y) + "\" font-size=\"" + num(style.size) + "\" fill=\"" +
          hex(style.colour) + "\"";
  if (style.anchor != Anchor::Start)
    out_ += std::string(" text-anchor=\"") + kAnchor[static_cast<int>(style.anchor)] + "\"";
  if (style.bold) out_ += " font-weight=\"bold\"";
  if (style.vertical) out_ += " transform=\"rotate(-90 " + num(at.x) + " " + num(at.y) + ")\"";
  out_ += '>';
  out_ += xml(utf8);
  out_ += "</text>\n";
}

void SvgCanvas::begin_group(std::string_view cls, std::string_view label, const std::optional<Rect>& clip) {
  std::string clip_ref;
  if (clip) {
    const std::string id = "clip" + std::to_string(++clips_);
    indent();
    out_ += "<clipPath id=\"" + id + "\"><rect x=\"" + num(clip->x) + "\" y=\"" + num(clip->y) + "\" width=\"" +
            num(clip->w) + "\" height=\"" + num(clip->h) + "\"/></clipPath>\n";
    clip_ref = " clip-path=\"url(#" + id + ")\"";
  }
  indent();
  out_ += "<g class=\"" + xml(cls) + "\"";
  if (!label.empty()) out_ += " data-label=\"" + xml(label) + "\"";
  out_ += clip_ref + ">\n";
  ++depth_;
}

void SvgCanvas::end_group() {
  if (depth_ <= 1) return;
  --depth_;
  indent();
  out_ += "</g>\n";
}

std::string SvgCanvas::finish() {
  while (depth_ > 1) end_group();
  out_ += "</svg>\n";
  return std::move(out_);
}

}  // namespace imufuse::tools::plot

// What the two canvas backends share: marker shapes and UTF-8 decoding.
#include "plot_canvas.hpp"

#include <cmath>
#include <numbers>

namespace imufuse::tools::plot {

std::vector<Pt> marker_outline(Marker shape, Pt at, double radius) {
  std::vector<Pt> p;
  const auto ring = [&](int n, double r_outer, double r_inner, double start) {
    const int k = r_inner > 0 ? 2 * n : n;
    for (int i = 0; i < k; ++i) {
      const double r = (r_inner > 0 && i % 2) ? r_inner : r_outer;
      const double a = start + 2 * std::numbers::pi * i / k;
      p.push_back({at.x + r * std::cos(a), at.y + r * std::sin(a)});
    }
  };
  const double up = -std::numbers::pi / 2;  // y grows downwards
  switch (shape) {
    case Marker::Circle: ring(32, radius, 0, 0); break;
    // Sizes chosen so that the shapes look about as heavy as the circle.
    case Marker::Square: {
      const double h = 0.88 * radius;
      p = {{at.x - h, at.y - h}, {at.x + h, at.y - h}, {at.x + h, at.y + h}, {at.x - h, at.y + h}};
      break;
    }
    case Marker::Triangle: ring(3, 1.3 * radius, 0, up); break;
    case Marker::Diamond: ring(4, 1.3 * radius, 0, up); break;
    case Marker::Star: ring(5, 1.35 * radius, 0.55 * radius, up); break;
  }
  return p;
}

std::u32string decode_utf8(std::string_view s) {
  constexpr char32_t kBad = 0xFFFD;
  std::u32string out;
  out.reserve(s.size());
  std::size_t i = 0;
  while (i < s.size()) {
    const auto b0 = static_cast<unsigned char>(s[i]);
    int len = 0;
    char32_t cp = 0, min = 0;
    if (b0 < 0x80) len = 1, cp = b0;
    else if ((b0 & 0xE0) == 0xC0) len = 2, cp = b0 & 0x1F, min = 0x80;
    else if ((b0 & 0xF0) == 0xE0) len = 3, cp = b0 & 0x0F, min = 0x800;
    else if ((b0 & 0xF8) == 0xF0) len = 4, cp = b0 & 0x07, min = 0x10000;
    bool ok = len > 0 && i + static_cast<std::size_t>(len) <= s.size();
    for (int k = 1; ok && k < len; ++k) {
      const auto b = static_cast<unsigned char>(s[i + static_cast<std::size_t>(k)]);
      ok = (b & 0xC0) == 0x80;
      cp = (cp << 6) | (b & 0x3F);
    }
    // Overlong forms, surrogates and values past U+10FFFF are not UTF-8.
    ok = ok && cp >= min && cp <= 0x10FFFF && !(cp >= 0xD800 && cp <= 0xDFFF);
    if (!ok) {
      out.push_back(kBad);
      ++i;
      continue;
    }
    const bool control = cp < 0x20 || (cp >= 0x7F && cp <= 0x9F);
    out.push_back(control ? kBad : cp);
    i += static_cast<std::size_t>(len);
  }
  return out;
}

void append_utf8(char32_t cp, std::string& out) {
  const auto put = [&](unsigned v) { out.push_back(static_cast<char>(v)); };
  if (cp < 0x80) {
    put(static_cast<unsigned>(cp));
  } else if (cp < 0x800) {
    put(0xC0 | (cp >> 6)), put(0x80 | (cp & 0x3F));
  } else if (cp < 0x10000) {
    put(0xE0 | (cp >> 12)), put(0x80 | ((cp >> 6) & 0x3F)), put(0x80 | (cp & 0x3F));
  } else {
    put(0xF0 | (cp >> 18)), put(0x80 | ((cp >> 12) & 0x3F)), put(0x80 | ((cp >> 6) & 0x3F)),
        put(0x80 | (cp & 0x3F));
  }
}

}  // namespace imufuse::tools::plot

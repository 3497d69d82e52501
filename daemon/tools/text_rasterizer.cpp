#include "text_rasterizer.hpp"

#include <ft2build.h>
#include FT_FREETYPE_H

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>

namespace imufuse::tools::plot {
namespace {

// A glyph's coverage where the pen put it, relative to the line's origin.
struct Placed {
  int left = 0, top = 0, width = 0, height = 0;
  std::vector<std::uint8_t> coverage;
};

}  // namespace

TextRasterizer::~TextRasterizer() { close(); }

void TextRasterizer::close() {
  for (auto*& face : faces_) {
    if (face) FT_Done_Face(face);
    face = nullptr;
  }
  if (library_) FT_Done_FreeType(library_);
  library_ = nullptr;
}

bool TextRasterizer::open(const std::string& regular_path, const std::string& bold_path, std::string* err) {
  close();
  const std::string hint = " (package fonts-dejavu-core; or plot to .svg, which needs no font)";
  // FreeType only says "cannot open resource": ask the system first, for errno.
  for (const std::string* path : {&regular_path, &bold_path})
    if (std::FILE* f = std::fopen(path->c_str(), "rb")) {
      std::fclose(f);
    } else {
      *err = "the PNG's text needs the font " + *path + ": " + std::strerror(errno) + hint;
      return false;
    }
  FT_Library library = nullptr;
  if (FT_Init_FreeType(&library) != 0) {
    *err = "cannot start FreeType to draw the PNG's text";
    return false;
  }
  FT_Face faces[2] = {nullptr, nullptr};
  const std::string* paths[2] = {&regular_path, &bold_path};
  for (int i = 0; i < 2; ++i)
    if (const FT_Error e = FT_New_Face(library, paths[i]->c_str(), 0, &faces[i]); e != 0) {
      *err = "the PNG's text needs the font " + *paths[i] + ": FreeType cannot load it (error " +
             std::to_string(e) + ")" + hint;
      for (FT_Face f : faces)
        if (f) FT_Done_Face(f);
      FT_Done_FreeType(library);
      return false;
    }
  library_ = library;
  faces_[0] = faces[0], faces_[1] = faces[1];
  return true;
}

TextBitmap TextRasterizer::render(std::u32string_view text, double pixels, bool bold) const {
  TextBitmap out;
  FT_Face face = faces_[bold ? 1 : 0];
  if (!face || text.empty() || !(pixels > 0)) return out;
  FT_Set_Char_Size(face, 0, static_cast<FT_F26Dot6>(std::lround(pixels * 64)), 72, 72);
  std::vector<Placed> glyphs;
  FT_Pos pen = 0;  // 26.6
  FT_UInt previous = 0;
  for (const char32_t cp : text) {
    const FT_UInt index = FT_Get_Char_Index(face, cp);
    if (previous && index && FT_HAS_KERNING(face)) {
      FT_Vector delta;
      if (FT_Get_Kerning(face, previous, index, FT_KERNING_DEFAULT, &delta) == 0) pen += delta.x;
    }
    previous = index;
    if (FT_Load_Glyph(face, index, FT_LOAD_TARGET_LIGHT) != 0) continue;
    FT_GlyphSlot slot = face->glyph;
    if (FT_Render_Glyph(slot, FT_RENDER_MODE_NORMAL) != 0) continue;
    const FT_Bitmap& bm = slot->bitmap;
    if (bm.pixel_mode == FT_PIXEL_MODE_GRAY && bm.width > 0 && bm.rows > 0) {
      Placed g;
      g.left = static_cast<int>((pen + 32) >> 6) + slot->bitmap_left;
      g.top = -slot->bitmap_top;
      g.width = static_cast<int>(bm.width), g.height = static_cast<int>(bm.rows);
      g.coverage.resize(static_cast<std::size_t>(g.width) * static_cast<std::size_t>(g.height));
      for (int y = 0; y < g.height; ++y)
        std::memcpy(&g.coverage[static_cast<std::size_t>(y * g.width)], bm.buffer + y * bm.pitch,
                    static_cast<std::size_t>(g.width));
      glyphs.push_back(std::move(g));
    }
    pen += slot->advance.x;
  }
  out.advance = static_cast<int>((pen + 32) >> 6);
  // The box around the pen's path and every glyph.
  int x0 = 0, x1 = out.advance, y0 = 0, y1 = 0;
  for (const Placed& g : glyphs) {
    x0 = std::min(x0, g.left), x1 = std::max(x1, g.left + g.width);
    y0 = std::min(y0, g.top), y1 = std::max(y1, g.top + g.height);
  }
  out.width = x1 - x0, out.height = y1 - y0;
  out.origin_x = -x0, out.baseline = -y0;
  out.coverage.assign(static_cast<std::size_t>(out.width) * static_cast<std::size_t>(out.height), 0);
  for (const Placed& g : glyphs)
    for (int y = 0; y < g.height; ++y)
      for (int x = 0; x < g.width; ++x) {
        std::uint8_t& dst = out.coverage[static_cast<std::size_t>((g.top - y0 + y) * out.width + g.left - x0 + x)];
        dst = std::max(dst, g.coverage[static_cast<std::size_t>(y * g.width + x)]);
      }
  return out;
}

}  // namespace imufuse::tools::plot

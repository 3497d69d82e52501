// Lines of text rasterised with FreeType into 8-bit coverage, for the raster
// plot canvas: one regular and one bold face, loaded from font files (the
// plot uses DejaVu Sans from fonts-dejavu-core). open() and the destructor
// are the paired lifetime of the FreeType library and its faces.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

struct FT_LibraryRec_;
struct FT_FaceRec_;

namespace imufuse::tools::plot {

// One line of text. The pen starts at (origin_x, baseline) inside the bitmap
// and ends `advance` pixels to the right of it; glyphs may reach outside
// [origin_x, origin_x + advance] (a j's tail, an italic overhang).
struct TextBitmap {
  int width = 0, height = 0;
  int origin_x = 0, baseline = 0;
  int advance = 0;
  std::vector<std::uint8_t> coverage;  // width * height, row-major, 0..255
};

class TextRasterizer {
 public:
  TextRasterizer() = default;
  ~TextRasterizer();
  TextRasterizer(const TextRasterizer&) = delete;
  TextRasterizer& operator=(const TextRasterizer&) = delete;

  // Loads both faces. False with one line in *err naming the file that is
  // missing or unreadable; the object is then as if never opened.
  bool open(const std::string& regular_path, const std::string& bold_path, std::string* err);
  bool is_open() const { return library_ != nullptr; }

  // `pixels` is the em size. A code point the font lacks draws its .notdef box.
  TextBitmap render(std::u32string_view text, double pixels, bool bold) const;

 private:
  void close();

  FT_LibraryRec_* library_ = nullptr;
  FT_FaceRec_* faces_[2] = {nullptr, nullptr};  // regular, bold
};

}  // namespace imufuse::tools::plot

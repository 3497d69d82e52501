#include "png_writer.hpp"

#include <png.h>

namespace imufuse::tools::plot {

// libpng's simplified API: no setjmp/longjmp across our frames; errors come
// back in image.message.
bool encode_png(std::span<const std::uint8_t> rgb, int width, int height, std::string& out, std::string* err) {
  out.clear();
  if (width <= 0 || height <= 0 ||
      rgb.size() != static_cast<std::size_t>(width) * static_cast<std::size_t>(height) * 3) {
    *err = "cannot write the PNG: the image has no pixels or the wrong number of them";
    return false;
  }
  png_image image{};
  image.version = PNG_IMAGE_VERSION;
  image.width = static_cast<png_uint_32>(width);
  image.height = static_cast<png_uint_32>(height);
  image.format = PNG_FORMAT_RGB;
  const auto stride = static_cast<png_int_32>(3 * width);
  // Once for the size, once for the bytes.
  png_alloc_size_t size = 0;
  if (png_image_write_to_memory(&image, nullptr, &size, 0, rgb.data(), stride, nullptr)) {
    out.resize(size);
    if (png_image_write_to_memory(&image, out.data(), &size, 0, rgb.data(), stride, nullptr)) {
      out.resize(size);
      return true;
    }
  }
  *err = std::string("cannot write the PNG: ") + image.message;
  png_image_free(&image);
  out.clear();
  return false;
}

}  // namespace imufuse::tools::plot

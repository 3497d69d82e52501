// An 8-bit RGB image to the bytes of a PNG file, with libpng.
#pragma once

#include <cstdint>
#include <span>
#include <string>

namespace imufuse::tools::plot {

// `rgb` holds width * height pixels, row-major, 3 bytes each (R, G, B).
// False with libpng's reason in *err.
bool encode_png(std::span<const std::uint8_t> rgb, int width, int height, std::string& out, std::string* err);

}  // namespace imufuse::tools::plot

// The Allan deviation plot of `imufuse allan --plot`: one log-log panel per
// quantity (gyro in rad/s, accel in m/s², columns without a unit), the
// fitted -1/2 and +1/2 lines, N marked at tau = 1 s and B at the flat
// minimum it is read from. SVG or PNG, chosen by the file name, from one
// layout (adev_layout.hpp) drawn on one canvas interface (plot_canvas.hpp):
// SVG text of our own, or a raster with FreeType text written by libpng. No
// X11 anywhere. Drawn into memory: the caller writes the bytes out with the
// command's other outputs, all or none.
#pragma once

#include <optional>
#include <span>
#include <string>
#include <vector>

#include "imufuse/fusion/allan.hpp"

namespace imufuse::tools {

enum class PlotFormat { Svg, Png };

// By extension (.svg / .png, any case); nullopt for anything else.
std::optional<PlotFormat> plot_format_for(const std::string& path);

struct AdevCurve {
  std::string name;
  std::vector<fusion::allan::Point> points;
  fusion::allan::NoiseFit fit;
  std::string unit;        // of the column ("rad/s"), empty when unknown: the panel it goes in
  std::string unit_per_s;  // its rate of change ("rad/s\u00b2"), for K
};

// The PNG's text faces (fonts-dejavu-core). SVG names the family and needs no file.
struct PlotFonts {
  std::string regular = "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf";
  std::string bold = "/usr/share/fonts/truetype/dejavu/DejaVuSans-Bold.ttf";
};

// Draws the plot into `bytes`. `subtitle` goes under the title (file, rate,
// grid). Returns false with a one-line reason in *err (nothing to plot; for
// PNG, a font file that is missing).
bool render_adev_plot(PlotFormat format, std::span<const AdevCurve> curves, const std::string& subtitle,
                      std::string& bytes, std::string* err, const PlotFonts& fonts = {});

}  // namespace imufuse::tools

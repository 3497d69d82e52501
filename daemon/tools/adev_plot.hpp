// The Allan deviation plot of `imufuse allan --plot`: log-log, one curve per
// column with its fitted -1/2 line and N marked at tau = 1 s. Cairo, SVG or
// PNG chosen by the file name. Drawn into memory: the caller writes the
// bytes out with the command's other outputs, all or none.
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
  std::string unit;        // of the column ("rad/s"), empty when unknown
  std::string unit_per_s;  // its rate of change ("rad/s\u00b2"), for K
};

// Draws the plot into `bytes`. `subtitle` goes under the title (file, rate,
// grid). Returns false with a one-line reason in *err.
bool render_adev_plot(PlotFormat format, std::span<const AdevCurve> curves, const std::string& subtitle,
                      std::string& bytes, std::string* err);

}  // namespace imufuse::tools

// The Allan deviation plot of `imufuse allan --plot` (adev_plot, adev_layout
// and the two canvases): read back as SVG elements and as decoded PNG pixels,
// not compared with a stored picture.
#include <gtest/gtest.h>
#include <png.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <map>
#include <random>
#include <set>
#include <span>
#include <stdexcept>
#include <string>
#include <vector>

#include "adev_layout.hpp"
#include "adev_plot.hpp"
#include "imufuse/fusion/allan.hpp"

namespace {

namespace allan = imufuse::fusion::allan;
using imufuse::tools::AdevCurve;
using imufuse::tools::Component;
using imufuse::tools::LegendEntry;
using imufuse::tools::PlotFormat;
using imufuse::tools::render_adev_plot;

const std::string kRad = "rad/s", kAccel = "m/s\u00b2";

// The ADEV of white noise of `sd` at `fs` over n samples, octave taus, fitted.
AdevCurve white_curve(const std::string& name, const std::string& unit, double sd, std::size_t n,
                      std::uint64_t seed, double fs = 100) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> g(0, sd);
  std::vector<double> y(n);
  for (auto& v : y) v = g(rng);
  AdevCurve c;
  c.name = name, c.unit = unit;
  c.unit_per_s = unit.empty() ? "" : unit + "/s";
  c.points = allan::overlapping_adev(y, fs, allan::cluster_sizes(n, allan::TauGrid::Octave));
  c.fit = allan::fit_noise(c.points);
  return c;
}

// ---- a small XML reader: enough to check that the SVG is well formed and to query it

struct Element {
  std::string name;
  std::map<std::string, std::string> attrs;
  std::string text;        // character data directly inside
  std::vector<int> parents;  // indices of the enclosing elements, outermost first
  std::string attr(const std::string& k) const {
    auto it = attrs.find(k);
    return it == attrs.end() ? "" : it->second;
  }
};

std::string unescape(const std::string& s) {
  std::string out;
  for (std::size_t i = 0; i < s.size(); ++i) {
    if (s[i] != '&') {
      out += s[i];
      continue;
    }
    const auto semi = s.find(';', i);
    const std::string ent = s.substr(i + 1, semi - i - 1);
    static const std::map<std::string, char> kEnt = {{"lt", '<'}, {"gt", '>'}, {"amp", '&'}, {"quot", '"'},
                                                     {"apos", '\''}};
    if (semi == std::string::npos || !kEnt.count(ent)) throw std::runtime_error("bad entity at " + std::to_string(i));
    out += kEnt.at(ent);
    i = semi;
  }
  return out;
}

// Throws on anything that is not well formed: unbalanced or mismatched tags,
// a raw '<' or '&' in text, a second root.
std::vector<Element> parse_xml(const std::string& s) {
  std::vector<Element> out;
  std::vector<int> open;
  int roots = 0;
  std::size_t i = 0;
  while (i < s.size()) {
    const auto lt = s.find('<', i);
    const std::string text = s.substr(i, lt == std::string::npos ? std::string::npos : lt - i);
    if (!open.empty()) out[static_cast<std::size_t>(open.back())].text += unescape(text);
    else if (text.find_first_not_of(" \n\r\t") != std::string::npos) throw std::runtime_error("text outside the root");
    if (lt == std::string::npos) break;
    if (s.compare(lt, 2, "<?") == 0) {
      i = s.find("?>", lt) + 2;
      continue;
    }
    const auto gt = s.find('>', lt);
    if (gt == std::string::npos) throw std::runtime_error("unclosed tag");
    std::string tag = s.substr(lt + 1, gt - lt - 1);
    i = gt + 1;
    if (tag[0] == '/') {
      if (open.empty() || out[static_cast<std::size_t>(open.back())].name != tag.substr(1))
        throw std::runtime_error("mismatched </" + tag.substr(1) + ">");
      open.pop_back();
      continue;
    }
    const bool empty = tag.back() == '/';
    if (empty) tag.pop_back();
    Element e;
    std::size_t k = tag.find_first_of(" \n");
    e.name = tag.substr(0, k);
    while (k != std::string::npos && k < tag.size()) {
      k = tag.find_first_not_of(" \n", k);
      if (k == std::string::npos) break;
      const auto eq = tag.find('=', k);
      if (eq == std::string::npos || tag[eq + 1] != '"') throw std::runtime_error("bad attribute in <" + e.name);
      const auto end = tag.find('"', eq + 2);
      if (end == std::string::npos) throw std::runtime_error("unterminated attribute");
      const std::string value = tag.substr(eq + 2, end - eq - 2);
      if (value.find('<') != std::string::npos) throw std::runtime_error("'<' in an attribute");
      e.attrs[tag.substr(k, eq - k)] = unescape(value);
      k = end + 1;
    }
    e.parents = open;
    if (open.empty()) ++roots;
    out.push_back(std::move(e));
    if (!empty) open.push_back(static_cast<int>(out.size() - 1));
  }
  if (!open.empty()) throw std::runtime_error("unclosed <" + out[static_cast<std::size_t>(open.back())].name + ">");
  if (roots != 1 || out.empty() || out[0].name != "svg") throw std::runtime_error("not one <svg> root");
  return out;
}

struct Svg {
  std::vector<Element> el;
  // Elements named `name` inside a <g class="cls"> (any depth; "" for anywhere).
  std::vector<const Element*> find(const std::string& name, const std::string& cls = "") const {
    std::vector<const Element*> r;
    for (const auto& e : el) {
      if (e.name != name) continue;
      const bool inside = cls.empty() || std::any_of(e.parents.begin(), e.parents.end(), [&](int p) {
                            return el[static_cast<std::size_t>(p)].attr("class") == cls;
                          });
      if (inside) r.push_back(&e);
    }
    return r;
  }
  std::vector<const Element*> groups(const std::string& cls) const {
    std::vector<const Element*> r;
    for (const auto& e : el)
      if (e.name == "g" && e.attr("class") == cls) r.push_back(&e);
    return r;
  }
  // The elements inside the group g (any depth).
  std::vector<const Element*> inside(const Element* g, const std::string& name) const {
    const int gi = static_cast<int>(g - el.data());
    std::vector<const Element*> r;
    for (const auto& e : el)
      if (e.name == name && std::find(e.parents.begin(), e.parents.end(), gi) != e.parents.end()) r.push_back(&e);
    return r;
  }
  std::set<std::string> texts(const std::string& cls = "") const {
    std::set<std::string> r;
    for (const Element* e : find("text", cls)) r.insert(e->text);
    return r;
  }
};

Svg svg_of(const std::vector<AdevCurve>& curves) {
  std::string bytes, err;
  EXPECT_TRUE(render_adev_plot(PlotFormat::Svg, curves, "test", bytes, &err)) << err;
  Svg s;
  try {
    s.el = parse_xml(bytes);
  } catch (const std::exception& e) {
    ADD_FAILURE() << "the SVG is not well formed: " << e.what();
  }
  return s;
}

std::set<std::string> legend_labels(const Svg& s) {
  std::set<std::string> r;
  for (const Element* g : s.groups("legend-entry")) r.insert(g->attr("data-label"));
  return r;
}

// ---- the SVG ----------------------------------------------------------------

TEST(AdevPlot, GyroAndAccelGetOnePanelEachWithTheUnitOnItsAxis) {
  const std::vector<AdevCurve> curves = {white_curve("gyro0_x", kRad, 1e-3, 20000, 1),
                                         white_curve("accel0_x", kAccel, 2e-2, 20000, 2)};
  const Svg s = svg_of(curves);
  const auto panels = s.groups("panel");
  ASSERT_EQ(panels.size(), 2u);
  EXPECT_EQ(panels[0]->attr("data-label"), kRad);
  EXPECT_EQ(panels[1]->attr("data-label"), kAccel);
  const auto texts = s.texts();
  EXPECT_TRUE(texts.count("\u03c3(\u03c4) (rad/s)"));
  EXPECT_TRUE(texts.count("\u03c3(\u03c4) (m/s\u00b2)"));
  EXPECT_TRUE(texts.count("\u03c4 (s)"));
  // Each unit is on its own panel's axis, and there only.
  for (std::size_t p = 0; p < 2; ++p) {
    std::set<std::string> mine;
    for (const Element* t : s.inside(panels[p], "text")) mine.insert(t->text);
    EXPECT_EQ(mine.count("\u03c3(\u03c4) (rad/s)"), p == 0 ? 1u : 0u);
    EXPECT_EQ(mine.count("\u03c3(\u03c4) (m/s\u00b2)"), p == 1 ? 1u : 0u);
    // The y label is the turned one.
    for (const Element* t : s.inside(panels[p], "text"))
      if (t->text.rfind("\u03c3(\u03c4)", 0) == 0) {
        EXPECT_NE(t->attr("transform").find("rotate(-90"), std::string::npos);
      }
  }
}

TEST(AdevPlot, OnlyGyroColumnsGiveOnlyTheGyroPanel) {
  const std::vector<AdevCurve> curves = {white_curve("gyro_x", kRad, 1e-3, 5000, 3),
                                         white_curve("gyro_y", kRad, 1e-3, 5000, 4),
                                         white_curve("gyro_z", kRad, 1e-3, 5000, 5)};
  const Svg s = svg_of(curves);
  EXPECT_EQ(s.groups("panel").size(), 1u);
  EXPECT_EQ(s.groups("curve").size(), 3u);
  for (const auto& t : s.texts()) EXPECT_EQ(t.find("m/s"), std::string::npos) << t;
}

TEST(AdevPlot, TheXAxisEndsWhereTheDataEnd) {
  // 16000 samples at 100 Hz: the octave grid ends at m = 4096, tau = 40.96 s.
  const std::vector<AdevCurve> curves = {white_curve("gyro_x", kRad, 1e-3, 16000, 6)};
  const double last = curves[0].points.back().tau_s;
  ASSERT_NEAR(last, 40.96, 1e-9);
  const auto layout = imufuse::tools::layout_adev_plot(curves);
  ASSERT_TRUE(layout);
  EXPECT_GE(layout->x.hi, last);
  EXPECT_LE(layout->x.hi, 1.1 * last);  // not the next decade, 100 s
  EXPECT_LE(layout->x.lo, 0.01);
  EXPECT_GE(layout->x.lo, 0.01 / 1.1);
  for (const auto& t : layout->x.ticks) EXPECT_LE(t.value, layout->x.hi);
  // In the file: 10^1 is the last decade labelled, and the minor ticks go on to 40.
  const Svg s = svg_of(curves);
  const auto texts = s.texts("axes");
  EXPECT_TRUE(texts.count("10\u00b9"));
  EXPECT_FALSE(texts.count("10\u00b2"));
  EXPECT_TRUE(std::any_of(layout->x.ticks.begin(), layout->x.ticks.end(),
                          [](const auto& t) { return std::abs(t.value - 40) < 1e-9; }));
}

TEST(AdevPlot, TheLegendHoldsExactlyTheStylesDrawn) {
  const std::vector<AdevCurve> curves = {white_curve("gyro0_x", kRad, 1e-3, 20000, 7),
                                         white_curve("gyro0_y", kRad, 1e-3, 20000, 8),
                                         white_curve("gyro1_x", kRad, 2e-3, 20000, 9)};
  for (const auto& c : curves) ASSERT_TRUE(c.fit.N_found) << c.name;
  const Svg s = svg_of(curves);
  const auto labels = legend_labels(s);
  // Two sensors, two axes, the -1/2 fit and N, B; white noise has no +1/2 region.
  EXPECT_TRUE(labels.count("sensor 0"));
  EXPECT_TRUE(labels.count("sensor 1"));
  EXPECT_TRUE(labels.count("x axis"));
  EXPECT_TRUE(labels.count("y axis"));
  EXPECT_FALSE(labels.count("z axis"));
  EXPECT_FALSE(labels.count("fused"));
  EXPECT_FALSE(labels.count("sensor 2"));
  const auto has_prefix = [&](const std::string& p) {
    return std::any_of(labels.begin(), labels.end(), [&](const std::string& l) { return l.rfind(p, 0) == 0; });
  };
  EXPECT_TRUE(has_prefix("\u2212\u00bd fit"));
  EXPECT_FALSE(has_prefix("+\u00bd fit"));
  EXPECT_TRUE(has_prefix("B "));
  // The hollow "not fitted" key is there exactly when a hollow marker is drawn.
  bool hollow = false;
  for (const Element* g : s.groups("curve"))
    for (const Element* m : s.inside(g, "path"))
      hollow = hollow || m->attr("fill") == "#ffffff";
  for (const Element* g : s.groups("curve"))
    for (const Element* m : s.inside(g, "circle"))
      hollow = hollow || m->attr("fill") == "#ffffff";
  EXPECT_EQ(has_prefix("< 8 clusters"), hollow);
  EXPECT_EQ(labels.size(), 6u + (hollow ? 1u : 0u));

  // The curves are told apart: colour by sensor, dash by axis, all three distinct,
  // and the legend's samples are the curves' styles.
  std::map<std::string, std::pair<std::string, std::string>> style;  // name -> colour, dash
  for (const Element* g : s.groups("curve")) {
    const auto lines = s.inside(g, "polyline");
    ASSERT_EQ(lines.size(), 1u);
    style[g->attr("data-label")] = {lines[0]->attr("stroke"), lines[0]->attr("stroke-dasharray")};
  }
  ASSERT_EQ(style.size(), 3u);
  EXPECT_EQ(style["gyro0_x"].first, style["gyro0_y"].first);
  EXPECT_NE(style["gyro0_x"].first, style["gyro1_x"].first);
  EXPECT_NE(style["gyro0_x"].second, style["gyro0_y"].second);
  EXPECT_EQ(style["gyro0_x"].second, style["gyro1_x"].second);
  for (const Element* g : s.groups("legend-entry")) {
    const auto sample = s.inside(g, "polyline");
    if (g->attr("data-label") == "y axis") {
      ASSERT_EQ(sample.size(), 1u);
      EXPECT_EQ(sample[0]->attr("stroke-dasharray"), style["gyro0_y"].second);
    }
    if (g->attr("data-label") == "sensor 1") {
      ASSERT_EQ(sample.size(), 1u);
      EXPECT_EQ(sample[0]->attr("stroke"), style["gyro1_x"].first);
    }
  }
}

TEST(AdevPlot, BIsMarkedAndLabelledWhereItIsRead) {
  const std::vector<AdevCurve> curves = {white_curve("gyro_x", kRad, 1e-3, 20000, 10),
                                         white_curve("accel_x", kAccel, 1e-2, 20000, 11)};
  const auto layout = imufuse::tools::layout_adev_plot(curves);
  ASSERT_TRUE(layout);
  ASSERT_EQ(layout->panels.size(), 2u);
  for (const auto& panel : layout->panels) {
    ASSERT_EQ(panel.curves.size(), 1u);
    const auto& plan = panel.curves[0];
    const auto& fit = curves[plan.curve].fit;
    ASSERT_GT(fit.B, 0);
    EXPECT_TRUE(plan.b_mark);
    EXPECT_EQ(plan.b_tau, fit.tau_B);
    EXPECT_NEAR(plan.b_adev, 0.664 * fit.B, 1e-12 * fit.B);
    // ... which is a point of the curve: its minimum from the white region on.
    EXPECT_TRUE(std::any_of(curves[plan.curve].points.begin(), curves[plan.curve].points.end(),
                            [&](const allan::Point& p) { return p.tau_s == plan.b_tau && p.value == plan.b_adev; }));
  }
  const Svg s = svg_of(curves);
  const auto marks = s.groups("b-mark");
  ASSERT_EQ(marks.size(), 2u);
  std::set<std::string> named;
  for (const Element* g : marks) {
    named.insert(g->attr("data-label"));
    EXPECT_EQ(s.inside(g, "path").size(), 1u);  // the star
    const auto label = s.inside(g, "text");
    ASSERT_EQ(label.size(), 1u);
    EXPECT_EQ(label[0]->text, "B");
  }
  EXPECT_EQ(named, (std::set<std::string>{"gyro_x", "accel_x"}));
}

TEST(AdevPlot, ColumnsWithoutAUnitGetAPanelOfTheirOwn) {
  // A headerless file's columns (cmd_allan names them col1, col2, ...): no unit.
  const std::vector<AdevCurve> curves = {white_curve("col1", "", 1, 5000, 12), white_curve("col2", "", 2, 5000, 13),
                                         white_curve("gyro_x", kRad, 1e-3, 5000, 14)};
  const Svg s = svg_of(curves);
  const auto panels = s.groups("panel");
  ASSERT_EQ(panels.size(), 2u);
  EXPECT_EQ(panels[0]->attr("data-label"), kRad);  // known units first
  EXPECT_EQ(panels[1]->attr("data-label"), "no unit");
  std::set<std::string> texts;
  for (const Element* t : s.inside(panels[1], "text")) texts.insert(t->text);
  EXPECT_TRUE(texts.count("\u03c3(\u03c4)"));
  for (const auto& t : texts) EXPECT_EQ(t.find("rad/s"), std::string::npos) << t;
  const auto labels = legend_labels(s);
  EXPECT_TRUE(labels.count("col1"));
  EXPECT_TRUE(labels.count("col2"));
}

TEST(AdevPlot, ColumnNamesAreEscapedAndTheSvgStaysWellFormed) {
  const std::vector<AdevCurve> curves = {white_curve("a<b>&\"c'\x1b[2J\xff", "", 1, 2000, 15)};
  const Svg s = svg_of(curves);  // fails on anything malformed
  const auto curve = s.groups("curve");
  ASSERT_EQ(curve.size(), 1u);
  EXPECT_EQ(curve[0]->attr("data-label"), "a<b>&\"c'\ufffd[2J\ufffd");
}

TEST(AdevPlot, NothingToPlotIsAnError) {
  AdevCurve empty;
  empty.name = "gyro_x";
  std::string bytes, err;
  EXPECT_FALSE(render_adev_plot(PlotFormat::Svg, std::vector<AdevCurve>{empty}, "", bytes, &err));
  EXPECT_NE(err.find("nothing to plot"), std::string::npos);
}

// ---- layout details -------------------------------------------------------------

TEST(AdevLayout, ColumnNamesTellSensorAndAxis) {
  using imufuse::tools::identify_column;
  EXPECT_EQ(identify_column("gyro2_z").group, "sensor 2");
  EXPECT_EQ(identify_column("gyro2_z").component, Component::Z);
  EXPECT_EQ(identify_column("accel0_x").sensor, 0);
  EXPECT_EQ(identify_column("accel_y").group, "fused");
  EXPECT_EQ(identify_column("accel_y").component, Component::Y);
  for (const char* other : {"col1", "gyro0_q", "gyro0_xx", "temp0", "true_gyro_x", "gyro"})
    EXPECT_EQ(identify_column(other).component, Component::None) << other;
}

TEST(AdevLayout, ANarrowAxisLabelsPlainNumbers) {
  const auto a = imufuse::tools::log_axis(2e-4, 6e-4, 0.05, 1.0);
  std::vector<std::string> labels;
  for (const auto& t : a.ticks)
    if (!t.label.empty()) labels.push_back(t.label);
  EXPECT_GE(labels.size(), 2u);
  EXPECT_NE(std::find(labels.begin(), labels.end(), "0.0005"), labels.end());
  const auto wide = imufuse::tools::log_axis(1e-3, 5, 0, 1);
  EXPECT_EQ(wide.ticks.front().label, "10\u207b\u00b3");
}

// ---- the PNG ------------------------------------------------------------------

struct Decoded {
  int width = 0, height = 0;
  std::vector<std::uint8_t> rgb;
};

// With libpng itself, not our writer's assumptions.
Decoded decode(const std::string& bytes) {
  Decoded d;
  png_image image{};
  image.version = PNG_IMAGE_VERSION;
  if (!png_image_begin_read_from_memory(&image, bytes.data(), bytes.size())) {
    ADD_FAILURE() << "libpng: " << image.message;
    return d;
  }
  image.format = PNG_FORMAT_RGB;
  d.rgb.resize(PNG_IMAGE_SIZE(image));
  if (!png_image_finish_read(&image, nullptr, d.rgb.data(), 0, nullptr)) {
    ADD_FAILURE() << "libpng: " << image.message;
    d.rgb.clear();
    return d;
  }
  d.width = static_cast<int>(image.width), d.height = static_cast<int>(image.height);
  return d;
}

std::uint32_t be32(const std::string& s, std::size_t at) {
  std::uint32_t v = 0;
  for (std::size_t i = 0; i < 4; ++i) v = v << 8 | static_cast<unsigned char>(s[at + i]);
  return v;
}

// Pixels within `tol` of the colour on every channel.
std::size_t count_near(const Decoded& d, imufuse::tools::plot::Rgb c, int tol) {
  const int want[3] = {static_cast<int>(std::lround(c.r * 255)), static_cast<int>(std::lround(c.g * 255)),
                       static_cast<int>(std::lround(c.b * 255))};
  std::size_t n = 0;
  for (std::size_t i = 0; i + 2 < d.rgb.size(); i += 3)
    n += std::abs(d.rgb[i] - want[0]) <= tol && std::abs(d.rgb[i + 1] - want[1]) <= tol &&
         std::abs(d.rgb[i + 2] - want[2]) <= tol;
  return n;
}

TEST(AdevPlot, PngIsAnImageOfTheCurves) {
  const std::vector<AdevCurve> curves = {white_curve("gyro_x", kRad, 1e-3, 20000, 16),
                                         white_curve("gyro_y", kRad, 1e-3, 20000, 17),
                                         white_curve("accel_z", kAccel, 1e-2, 20000, 18)};
  std::string bytes, err;
  ASSERT_TRUE(render_adev_plot(PlotFormat::Png, curves, "test", bytes, &err)) << err;
  ASSERT_GT(bytes.size(), 33u);
  EXPECT_EQ(bytes.substr(0, 8), std::string("\x89PNG\r\n\x1a\n", 8));
  EXPECT_EQ(bytes.substr(12, 4), "IHDR");
  const std::uint32_t w = be32(bytes, 16), h = be32(bytes, 20);
  EXPECT_EQ(w, 1500u);  // 1000 points at 1.5 pixels a point
  // Two panels stacked: taller than the page of one.
  std::string one;
  ASSERT_TRUE(render_adev_plot(PlotFormat::Png, std::span(curves).first(2), "test", one, &err)) << err;
  EXPECT_GT(h, be32(one, 20) * 5 / 4);
  const Decoded d = decode(bytes);
  ASSERT_EQ(d.width, static_cast<int>(w));
  ASSERT_EQ(d.height, static_cast<int>(h));
  std::set<std::uint32_t> colours;
  for (std::size_t i = 0; i + 2 < d.rgb.size(); i += 3)
    colours.insert(std::uint32_t(d.rgb[i]) << 16 | std::uint32_t(d.rgb[i + 1]) << 8 | d.rgb[i + 2]);
  EXPECT_GT(colours.size(), 50u);  // anti-aliased lines and text, not a blank page
  // Each curve's own colour is on the page, solidly (a line's core, not a blended edge).
  const auto layout = imufuse::tools::layout_adev_plot(curves);
  ASSERT_TRUE(layout);
  for (const auto& panel : layout->panels)
    for (const auto& plan : panel.curves)
      EXPECT_GT(count_near(d, plan.line.colour, 6), 100u) << curves[plan.curve].name;
}

TEST(AdevPlot, PngWithoutItsFontSaysWhichFileAndPackage) {
  const std::vector<AdevCurve> curves = {white_curve("gyro_x", kRad, 1e-3, 2000, 19)};
  imufuse::tools::PlotFonts fonts;
  fonts.regular = "/nonexistent/DejaVuSans.ttf";
  std::string bytes, err;
  EXPECT_FALSE(render_adev_plot(PlotFormat::Png, curves, "test", bytes, &err, fonts));
  EXPECT_NE(err.find("/nonexistent/DejaVuSans.ttf"), std::string::npos) << err;
  EXPECT_NE(err.find("fonts-dejavu-core"), std::string::npos) << err;
  EXPECT_EQ(err.find('\n'), std::string::npos);
  // SVG needs no font file.
  EXPECT_TRUE(render_adev_plot(PlotFormat::Svg, curves, "test", bytes, &err, fonts)) << err;
}

}  // namespace

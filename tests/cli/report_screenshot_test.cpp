// The report as a reader sees it: headless Chromium renders report.html, and every plot on a
// page of its own at 1:1 scale; the screenshots are decoded and each curve of each plot must
// put pixels of its own colour inside the plot frame, and no curve may draw outside the frame
// except for its key sample. Runs where /usr/bin/chromium is installed (scripts/install-deps.sh
// installs it, so CI runs it) and skips elsewhere.
#include <gtest/gtest.h>

#if KESTREL_HAVE_PNG
#include <png.h>
#endif

#include <algorithm>
#include <array>
#include <cstdlib>
#include <optional>
#include <regex>
#include <sstream>

#include "cli_fixture.hpp"

#ifndef KESTREL_HAVE_PNG
#define KESTREL_HAVE_PNG 0
#endif

namespace kestrel {
namespace {

const char* const kChromium = "/usr/bin/chromium";

struct Image {
  int width = 0, height = 0;
  std::vector<std::uint8_t> rgba;
  std::array<int, 3> at(int x, int y) const {
    const std::size_t k = 4 * (static_cast<std::size_t>(y) * width + x);
    return {rgba[k], rgba[k + 1], rgba[k + 2]};
  }
};

Image read_png(const fs::path& path) {
#if !KESTREL_HAVE_PNG
  throw std::runtime_error("built without libpng: cannot read " + path.string());
#else
  png_image image{};
  image.version = PNG_IMAGE_VERSION;
  if (!png_image_begin_read_from_file(&image, path.c_str()))
    throw std::runtime_error(path.string() + ": " + image.message);
  image.format = PNG_FORMAT_RGBA;
  Image out;
  out.width = static_cast<int>(image.width);
  out.height = static_cast<int>(image.height);
  out.rgba.resize(PNG_IMAGE_SIZE(image));
  if (!png_image_finish_read(&image, nullptr, out.rgba.data(), 0, nullptr))
    throw std::runtime_error(path.string() + ": " + image.message);
  return out;
#endif
}

struct Box {
  double x0, y0, x1, y1;
  bool contains(double x, double y, double pad = 0) const {
    return x >= x0 - pad && x <= x1 + pad && y >= y0 - pad && y <= y1 + pad;
  }
};

// One curve of a gnuplot SVG: its colour and the region of its key entry (title and sample),
// if it has one.
struct Curve {
  std::string title;
  std::array<int, 3> rgb;
  std::optional<Box> key;
};

struct SvgPlot {
  std::string name;
  int width = 0, height = 0;
  std::vector<Box> frames;
  std::vector<Curve> curves;
  bool in_frame(double x, double y, double pad) const {
    return std::any_of(frames.begin(), frames.end(),
                       [&](const Box& f) { return f.contains(x, y, pad); });
  }
};

std::vector<double> numbers_in(const std::string& text) {
  std::vector<double> out;
  static const std::regex number(R"(-?[0-9]+(\.[0-9]+)?)");
  for (auto it = std::sregex_iterator(text.begin(), text.end(), number);
       it != std::sregex_iterator(); ++it)
    out.push_back(std::stod(it->str()));
  return out;
}

SvgPlot parse_svg(const fs::path& path) {
  const std::string text = io::read_file(path);
  SvgPlot plot;
  plot.name = path.stem().string();
  std::smatch m;
  if (!std::regex_search(text, m, std::regex(R"re(viewBox="0 0 ([0-9]+) ([0-9]+)")re")))
    throw std::runtime_error(path.string() + ": no viewBox");
  plot.width = std::stoi(m[1]);
  plot.height = std::stoi(m[2]);
  // The borders: closed black rectangles "M x0,y0 L x0,y1 L x1,y1 L x1,y0 L x0,y0 Z" (one per
  // panel of a multiplot).
  static const std::regex border(
      R"(d='M([0-9.]+),([0-9.]+) L([0-9.]+),([0-9.]+) L([0-9.]+),([0-9.]+) L([0-9.]+),([0-9.]+) L([0-9.]+),([0-9.]+) Z)");
  for (auto it = std::sregex_iterator(text.begin(), text.end(), border);
       it != std::sregex_iterator(); ++it) {
    const std::smatch& b = *it;
    const double xa = std::stod(b[1]), ya = std::stod(b[2]), yb = std::stod(b[4]),
                 xb = std::stod(b[5]);
    const Box frame{std::min(xa, xb), std::min(ya, yb), std::max(xa, xb), std::max(ya, yb)};
    if (std::none_of(plot.frames.begin(), plot.frames.end(), [&](const Box& f) {
          return f.x0 == frame.x0 && f.y0 == frame.y0 && f.x1 == frame.x1 && f.y1 == frame.y1;
        }))
      plot.frames.push_back(frame);
  }
  if (plot.frames.empty()) throw std::runtime_error(path.string() + ": no plot border");
  // Each <g id="gnuplot_plot_N"> is one curve: its title and its first rgb stroke or fill.
  const std::string open = "<g id=\"gnuplot_plot_";
  for (std::size_t at = text.find(open); at != std::string::npos; at = text.find(open, at + 1)) {
    const std::size_t end = text.find("<g id=\"gnuplot_plot_", at + 1);
    const std::string group = text.substr(at, end == std::string::npos ? std::string::npos
                                                                        : end - at);
    Curve curve;
    if (std::regex_search(group, m, std::regex("<title>([^<]*)</title>"))) curve.title = m[1];
    if (!std::regex_search(group, m, std::regex(R"((stroke|fill)='rgb\(([ 0-9]+),([ 0-9]+),([ 0-9]+)\))")))
      continue;  // no colour of its own (e.g. a black reference line)
    curve.rgb = {std::stoi(m[2]), std::stoi(m[3]), std::stoi(m[4])};
    // Black and grey curves cannot be told from the axes, ticks and text: not checked.
    const int spread = *std::max_element(curve.rgb.begin(), curve.rgb.end()) -
                       *std::min_element(curve.rgb.begin(), curve.rgb.end());
    if (spread < 60) continue;
    // The key entry: the title's text anchor, with the sample line to its right.
    if (std::regex_search(group, m, std::regex(R"(translate\(([0-9.]+),([0-9.]+)\))"))) {
      const double x = std::stod(m[1]), y = std::stod(m[2]);
      curve.key = Box{x - 220, y - 14, x + 70, y + 6};
    }
    plot.curves.push_back(curve);
  }
  return plot;
}

// A pixel of this colour, or of this colour anti-aliased over the white background: the
// pixel's darkening from white is at least 35 % of the colour's and proportional to it.
bool shows_colour(const std::array<int, 3>& pixel, const std::array<int, 3>& colour) {
  double dot = 0, norm = 0;
  for (int c = 0; c < 3; ++c) {
    dot += double(255 - pixel[c]) * (255 - colour[c]);
    norm += double(255 - colour[c]) * (255 - colour[c]);
  }
  const double share = dot / norm;
  if (share < 0.35 || share > 1.15) return false;
  for (int c = 0; c < 3; ++c)
    if (std::abs((255 - pixel[c]) - share * (255 - colour[c])) > 24) return false;
  return true;
}

std::string chromium_screenshot(const fs::path& html, const fs::path& png, int width, int height,
                                const fs::path& profile) {
  fs::create_directories(profile);
  std::ostringstream command;
  command << kChromium
          << " --headless --no-sandbox --disable-gpu --disable-quic --no-first-run"
             " --disable-background-networking --disable-component-update --disable-sync"
             " --hide-scrollbars --force-device-scale-factor=1 --user-data-dir="
          << profile.string() << " --window-size=" << width << "," << height
          << " --screenshot=" << png.string() << " file://" << html.string() << " > "
          << (profile / "chromium.log").string() << " 2>&1";
  return command.str();
}

class ReportScreenshot : public Cli {};

TEST_F(ReportScreenshot, EveryPlotDrawsItsCurvesInsideItsFrame) {
  if (!fs::exists(kChromium)) GTEST_SKIP() << "no " << kChromium;
  if (!KESTREL_HAVE_PNG) GTEST_SKIP() << "built without libpng";
  const fs::path out = dir_ / "out";
  const RunResult r = run("design --out " + out.string() + " --runs 3 --duration 1.5");
  ASSERT_EQ(r.exit_code, 0) << r.err;

  // The whole page: rendered, and not blank.
  const fs::path page_png = dir_ / "report.png";
  ASSERT_EQ(std::system(chromium_screenshot(out / "report.html", page_png, 1100, 6000,
                                            dir_ / "profile-page")
                            .c_str()),
            0);
  const Image page = read_png(page_png);
  ASSERT_EQ(page.width, 1100);
  int inked = 0;
  for (int y = 0; y < page.height; ++y)
    for (int x = 0; x < page.width; ++x) {
      const auto p = page.at(x, y);
      inked += p[0] + p[1] + p[2] < 600;
    }
  EXPECT_GT(inked, page.width * page.height / 100) << "the rendered report is nearly blank";

  // Every plot, stacked on one page at 1:1 scale.
  std::vector<SvgPlot> plots;
  for (const auto& entry : fs::directory_iterator(out / "report"))
    if (entry.path().extension() == ".svg") plots.push_back(parse_svg(entry.path()));
  std::sort(plots.begin(), plots.end(),
            [](const SvgPlot& a, const SvgPlot& b) { return a.name < b.name; });
  ASSERT_GE(plots.size(), 8u);
  std::ostringstream html;
  html << "<!doctype html><html><body style=\"margin:0;background:white\">";
  int width = 0, height = 0;
  std::vector<int> top;
  for (const SvgPlot& plot : plots) {
    top.push_back(height);
    html << "<img style=\"display:block;width:" << plot.width << "px;height:" << plot.height
         << "px\" src=\"" << (out / "report" / (plot.name + ".svg")).string() << "\">";
    width = std::max(width, plot.width);
    height += plot.height;
  }
  html << "</body></html>";
  const fs::path stack = dir_ / "plots.html";
  io::write_file_atomically(stack, html.str());
  const fs::path stack_png = dir_ / "plots.png";
  ASSERT_EQ(std::system(chromium_screenshot(stack, stack_png, width, height, dir_ / "profile-plots")
                            .c_str()),
            0);
  const Image image = read_png(stack_png);
  ASSERT_EQ(image.width, width);
  ASSERT_GE(image.height, height);

  for (std::size_t k = 0; k < plots.size(); ++k) {
    const SvgPlot& plot = plots[k];
    ASSERT_FALSE(plot.curves.empty()) << plot.name << ": no coloured curve";
    SCOPED_TRACE(plot.name);
    for (const Curve& curve : plot.curves) {
      int inside = 0, outside = 0;
      for (int y = 0; y < plot.height; ++y)
        for (int x = 0; x < plot.width; ++x) {
          if (!shows_colour(image.at(x, top[k] + y), curve.rgb)) continue;
          const bool in_key = [&] {
            for (const Curve& c : plot.curves)
              if (c.key && c.key->contains(x, y, 4)) return true;
            return false;
          }();
          if (in_key) continue;
          if (plot.in_frame(x, y, -2))
            ++inside;
          else if (!plot.in_frame(x, y, 3))
            ++outside;
        }
      EXPECT_GE(inside, 20) << plot.name << ": curve '" << curve.title
                            << "' draws no data inside the frame";
      EXPECT_LE(outside, 5) << plot.name << ": curve '" << curve.title << "' draws " << outside
                            << " pixels outside the frame";
    }
  }
}

}  // namespace
}  // namespace kestrel

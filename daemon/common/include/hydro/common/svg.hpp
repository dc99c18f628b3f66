#pragma once
// A small SVG writer for the pictures hydroctl draws (FIS surfaces and
// membership functions, history plots): data-coordinate panels with nice
// ticks, polylines, markers, heat map cells and colour bars. Text out only;
// callers decide where it goes.
#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace hydro::svg {

struct Color {
  std::uint8_t r = 0, g = 0, b = 0;
  [[nodiscard]] std::string hex() const;
};
inline constexpr Color kBlack{0, 0, 0};
inline constexpr Color kGrey{120, 120, 120};
inline constexpr Color kLightGrey{225, 225, 225};
inline constexpr Color kWhite{255, 255, 255};

Color viridis(double t);      // t in [0, 1] (clamped): dark blue -> green -> yellow
Color diverging(double t);    // t in [-1, 1] (clamped): red -> near white -> blue
Color category(std::size_t i);  // distinct colours for lines, cycling

struct Range {
  double lo = 0, hi = 1;
};
// About `approx` round-numbered ticks covering [lo, hi] (1, 2, 2.5, 5 x 10^k steps).
std::vector<double> nice_ticks(double lo, double hi, int approx = 6);
// A tick value with as many decimals as the tick step needs.
std::string format_number(double v, double step);

enum class Anchor { start, middle, end };

struct TextStyle {
  double size = 12;
  Anchor anchor = Anchor::start;
  double rotate_deg = 0;
  Color color = kBlack;
  bool bold = false;
  const char* css_class = nullptr;  // class="..." so tests can find the element
};

// The width `s` takes in the document's font (DejaVu Sans), from its advance
// widths per character, rounded up: layout that keeps these boxes apart keeps
// the rendered text apart.
double text_width(std::string_view s, double size, bool bold = false);

// The box a text occupies (pixels, y down), for layout and for tests.
struct Box {
  double left = 0, top = 0, right = 0, bottom = 0;
  [[nodiscard]] bool intersects(const Box& o) const {
    return left < o.right && o.left < right && top < o.bottom && o.top < bottom;
  }
};
Box text_box(double x, double y, std::string_view s, const TextStyle& style);

// An axis tick at a data value with its own label (e.g. a clock time).
struct Tick {
  double value = 0;
  std::string label;
};

using XY = std::pair<double, double>;

class Document {
 public:
  Document(double width, double height);
  [[nodiscard]] double width() const { return width_; }
  [[nodiscard]] double height() const { return height_; }
  // crisp: no anti-aliasing, so abutting heat map cells show no seams.
  void rect(double x, double y, double w, double h, Color fill,
            std::optional<Color> stroke = std::nullopt, double stroke_width = 1, bool crisp = false,
            const char* css_class = nullptr);
  void line(double x1, double y1, double x2, double y2, Color c, double width = 1,
            bool dashed = false);
  void polyline(const std::vector<XY>& pixels, Color c, double width = 2, bool dashed = false);
  void circle(double cx, double cy, double r, Color fill, std::optional<Color> stroke = std::nullopt);
  void text(double x, double y, std::string_view s, const TextStyle& style = {});
  [[nodiscard]] std::string str() const;

 private:
  double width_, height_;
  std::string body_;
};

// A panel of `doc` at pixel rectangle (left, top, width, height) showing
// data ranges x and y (y grows upwards).
class Plot {
 public:
  Plot(Document& doc, double left, double top, double width, double height, Range x, Range y);
  [[nodiscard]] double px(double x) const;
  [[nodiscard]] double py(double y) const;
  [[nodiscard]] double left() const { return left_; }
  [[nodiscard]] double top() const { return top_; }
  [[nodiscard]] double right() const { return left_ + width_; }
  [[nodiscard]] double bottom() const { return top_ + height_; }
  // Frame, ticks with labels, optional grid, axis labels.
  void axes(std::string_view x_label, std::string_view y_label, int x_ticks = 8, int y_ticks = 6,
            bool grid = true);
  // The same with the x ticks given (values in the x range, with labels).
  void axes(std::string_view x_label, std::string_view y_label, const std::vector<Tick>& x_ticks,
            int y_ticks = 6, bool grid = true);
  void title(std::string_view s);
  void polyline(const std::vector<XY>& data, Color c, double width = 2, bool dashed = false);
  void marker(double x, double y, Color c, double radius = 4, std::string_view label = {});
  // Heat map cell spanning [x0, x1] x [y0, y1] in data coordinates.
  void cell(double x0, double y0, double x1, double y1, Color fill);
  void label(double x, double y, std::string_view s, const TextStyle& style = {});

 private:
  Document& doc_;
  double left_, top_, width_, height_;
  Range x_, y_;
};

// Vertical colour bar at pixel rectangle (left, top, width, height) for values
// [lo, hi] (hi at the top). Tick labels default to the values; `tick_text` can
// relabel them (e.g. a signed scale shown as "pH Down 1500").
void colour_bar(Document& doc, double left, double top, double width, double height, Range values,
                const std::function<Color(double)>& colour, std::string_view label,
                const std::function<std::string(double)>& tick_text = {});

}  // namespace hydro::svg

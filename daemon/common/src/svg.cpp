#include "hydro/common/svg.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>

namespace hydro::svg {
namespace {

std::string n(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.2f", v);
  std::string s = buf;
  while (!s.empty() && s.back() == '0') s.pop_back();
  if (!s.empty() && s.back() == '.') s.pop_back();
  return s == "-0" ? "0" : s;
}

std::string escape(std::string_view s) {
  std::string out;
  for (char c : s) {
    switch (c) {
      case '&': out += "&amp;"; break;
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '"': out += "&quot;"; break;
      default: out += c;
    }
  }
  return out;
}

Color mix(Color a, Color b, double t) {
  auto ch = [t](std::uint8_t x, std::uint8_t y) {
    return static_cast<std::uint8_t>(std::lround(x + (y - x) * t));
  };
  return {ch(a.r, b.r), ch(a.g, b.g), ch(a.b, b.b)};
}

template <std::size_t N>
Color ramp(const std::array<Color, N>& stops, double t) {
  t = std::clamp(t, 0.0, 1.0) * static_cast<double>(N - 1);
  const auto i = std::min(static_cast<std::size_t>(t), N - 2);
  return mix(stops[i], stops[i + 1], t - static_cast<double>(i));
}

const char* anchor_name(Anchor a) {
  switch (a) {
    case Anchor::start: return "start";
    case Anchor::middle: return "middle";
    case Anchor::end: return "end";
  }
  return "start";
}

}  // namespace

std::string Color::hex() const {
  char buf[8];
  std::snprintf(buf, sizeof buf, "#%02x%02x%02x", r, g, b);
  return buf;
}

Color viridis(double t) {
  static constexpr std::array<Color, 9> stops{{{68, 1, 84},
                                               {71, 44, 122},
                                               {59, 81, 139},
                                               {44, 113, 142},
                                               {33, 144, 141},
                                               {39, 173, 129},
                                               {92, 200, 99},
                                               {170, 220, 50},
                                               {253, 231, 37}}};
  return ramp(stops, t);
}

Color diverging(double t) {
  static constexpr std::array<Color, 7> stops{{{103, 0, 31},
                                               {214, 96, 77},
                                               {244, 165, 130},
                                               {247, 247, 247},
                                               {146, 197, 222},
                                               {67, 147, 195},
                                               {5, 48, 97}}};
  return ramp(stops, (t + 1) / 2);
}

Color category(std::size_t i) {
  static constexpr std::array<Color, 8> c{{{31, 119, 180},
                                           {214, 39, 40},
                                           {44, 160, 44},
                                           {255, 127, 14},
                                           {148, 103, 189},
                                           {140, 86, 75},
                                           {227, 119, 194},
                                           {23, 190, 207}}};
  return c[i % c.size()];
}

std::vector<double> nice_ticks(double lo, double hi, int approx) {
  std::vector<double> out;
  if (!(hi > lo) || approx < 1) return {lo};
  const double raw = (hi - lo) / approx;
  const double mag = std::pow(10.0, std::floor(std::log10(raw)));
  double step = mag;
  for (double m : {1.0, 2.0, 2.5, 5.0, 10.0}) {
    step = m * mag;
    if (step >= raw) break;
  }
  const double eps = step * 1e-9;
  for (double v = std::ceil((lo - eps) / step) * step; v <= hi + eps; v += step)
    out.push_back(std::abs(v) < eps ? 0.0 : v);
  return out;
}

std::string format_number(double v, double step) {
  int decimals = 0;
  while (decimals < 6 && std::abs(step * std::pow(10.0, decimals) -
                                  std::round(step * std::pow(10.0, decimals))) > 1e-6)
    ++decimals;
  char buf[48];
  std::snprintf(buf, sizeof buf, "%.*f", decimals, v);
  return buf;
}

double text_width(std::string_view s, double size, bool bold) {
  // DejaVu Sans advance widths in em, grouped, each group at its widest
  // member (digits are all 0.636). Other bytes of a UTF-8 sequence add
  // nothing; a non-ASCII character counts as a wide letter.
  double em = 0;
  for (const char ch : s) {
    const auto c = static_cast<unsigned char>(ch);
    if ((c & 0xC0) == 0x80) continue;
    if (c >= '0' && c <= '9') em += 0.64;
    else if (std::string_view(" .,:;'|!()[]/-").find(ch) != std::string_view::npos) em += 0.40;
    else if (std::string_view("ijlft").find(ch) != std::string_view::npos) em += 0.40;
    else if (c == 'm' || c == 'w' || c == 'M' || c == 'W' || c == '%') em += 1.0;
    else if (c >= 'A' && c <= 'Z') em += 0.78;
    else em += 0.66;
  }
  return em * size * (bold ? 1.1 : 1.0);
}

Box text_box(double x, double y, std::string_view s, const TextStyle& style) {
  const double w = text_width(s, style.size, style.bold);
  const double left = style.anchor == Anchor::start    ? x
                      : style.anchor == Anchor::middle ? x - w / 2
                                                       : x - w;
  // Ascenders reach about 0.76 em above the baseline, descenders 0.24 below.
  return {left, y - 0.76 * style.size, left + w, y + 0.24 * style.size};
}

Document::Document(double width, double height) : width_(width), height_(height) {}

void Document::rect(double x, double y, double w, double h, Color fill, std::optional<Color> stroke,
                    double stroke_width, bool crisp, const char* css_class) {
  body_ += "<rect";
  if (css_class) body_ += std::string(" class=\"") + css_class + "\"";
  body_ += " x=\"" + n(x) + "\" y=\"" + n(y) + "\" width=\"" + n(w) + "\" height=\"" + n(h) +
           "\" fill=\"" + fill.hex() + "\"";
  if (crisp) body_ += " shape-rendering=\"crispEdges\"";
  if (stroke) body_ += " stroke=\"" + stroke->hex() + "\" stroke-width=\"" + n(stroke_width) + "\"";
  body_ += "/>\n";
}

void Document::line(double x1, double y1, double x2, double y2, Color c, double width, bool dashed) {
  body_ += "<line x1=\"" + n(x1) + "\" y1=\"" + n(y1) + "\" x2=\"" + n(x2) + "\" y2=\"" + n(y2) +
           "\" stroke=\"" + c.hex() + "\" stroke-width=\"" + n(width) + "\"" +
           (dashed ? " stroke-dasharray=\"4 3\"" : "") + "/>\n";
}

void Document::polyline(const std::vector<XY>& pixels, Color c, double width, bool dashed) {
  body_ += "<polyline fill=\"none\" stroke=\"" + c.hex() + "\" stroke-width=\"" + n(width) +
           "\" stroke-linejoin=\"round\"" + (dashed ? " stroke-dasharray=\"6 4\"" : "") +
           " points=\"";
  for (const auto& [x, y] : pixels) body_ += n(x) + "," + n(y) + " ";
  body_ += "\"/>\n";
}

void Document::circle(double cx, double cy, double r, Color fill, std::optional<Color> stroke) {
  body_ += "<circle cx=\"" + n(cx) + "\" cy=\"" + n(cy) + "\" r=\"" + n(r) + "\" fill=\"" +
           fill.hex() + "\"";
  if (stroke) body_ += " stroke=\"" + stroke->hex() + "\" stroke-width=\"1.5\"";
  body_ += "/>\n";
}

void Document::text(double x, double y, std::string_view s, const TextStyle& st) {
  body_ += "<text";
  if (st.css_class) body_ += std::string(" class=\"") + st.css_class + "\"";
  body_ += " x=\"" + n(x) + "\" y=\"" + n(y) + "\" font-size=\"" + n(st.size) +
           "\" text-anchor=\"" + anchor_name(st.anchor) + "\" fill=\"" + st.color.hex() + "\"";
  if (st.bold) body_ += " font-weight=\"bold\"";
  if (st.rotate_deg != 0)
    body_ += " transform=\"rotate(" + n(st.rotate_deg) + " " + n(x) + " " + n(y) + ")\"";
  body_ += ">" + escape(s) + "</text>\n";
}

std::string Document::str() const {
  return "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n"
         "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" + n(width_) + "\" height=\"" +
         n(height_) + "\" viewBox=\"0 0 " + n(width_) + " " + n(height_) +
         "\" font-family=\"DejaVu Sans, Arial, sans-serif\">\n"
         "<rect width=\"100%\" height=\"100%\" fill=\"#ffffff\"/>\n" +
         body_ + "</svg>\n";
}

Plot::Plot(Document& doc, double left, double top, double width, double height, Range x, Range y)
    : doc_(doc), left_(left), top_(top), width_(width), height_(height), x_(x), y_(y) {}

double Plot::px(double x) const { return left_ + (x - x_.lo) / (x_.hi - x_.lo) * width_; }
double Plot::py(double y) const { return top_ + height_ - (y - y_.lo) / (y_.hi - y_.lo) * height_; }

void Plot::axes(std::string_view x_label, std::string_view y_label, int x_ticks, int y_ticks,
                bool grid) {
  const auto xt = nice_ticks(x_.lo, x_.hi, x_ticks);
  const double xstep = xt.size() > 1 ? xt[1] - xt[0] : 1;
  std::vector<Tick> ticks;
  for (double v : xt) ticks.push_back({v, format_number(v, xstep)});
  axes(x_label, y_label, ticks, y_ticks, grid);
}

void Plot::axes(std::string_view x_label, std::string_view y_label, const std::vector<Tick>& xt,
                int y_ticks, bool grid) {
  const auto yt = nice_ticks(y_.lo, y_.hi, y_ticks);
  const double ystep = yt.size() > 1 ? yt[1] - yt[0] : 1;
  for (const auto& t : xt) {
    if (grid) doc_.line(px(t.value), top_, px(t.value), bottom(), kLightGrey, 1);
    doc_.line(px(t.value), bottom(), px(t.value), bottom() + 5, kBlack, 1);
    doc_.text(px(t.value), bottom() + 18, t.label, {11, Anchor::middle});
  }
  for (double v : yt) {
    if (grid) doc_.line(left_, py(v), right(), py(v), kLightGrey, 1);
    doc_.line(left_ - 5, py(v), left_, py(v), kBlack, 1);
    doc_.text(left_ - 8, py(v) + 4, format_number(v, ystep), {11, Anchor::end});
  }
  // Lines, not a filled rect: heat maps are drawn before their axes.
  doc_.line(left_, top_, right(), top_, kBlack);
  doc_.line(left_, bottom(), right(), bottom(), kBlack);
  doc_.line(left_, top_, left_, bottom(), kBlack);
  doc_.line(right(), top_, right(), bottom(), kBlack);
  if (!x_label.empty())
    doc_.text(left_ + width_ / 2, bottom() + 38, x_label, {12, Anchor::middle});
  if (!y_label.empty())
    doc_.text(left_ - 44, top_ + height_ / 2, y_label, {12, Anchor::middle, -90});
}

void Plot::title(std::string_view s) {
  doc_.text(left_, top_ - 10, s, {14, Anchor::start, 0, kBlack, true});
}

void Plot::polyline(const std::vector<XY>& data, Color c, double width, bool dashed) {
  std::vector<XY> pix;
  pix.reserve(data.size());
  for (const auto& [x, y] : data) pix.emplace_back(px(x), py(y));
  doc_.polyline(pix, c, width, dashed);
}

void Plot::marker(double x, double y, Color c, double radius, std::string_view label) {
  doc_.circle(px(x), py(y), radius, c, kBlack);
  if (!label.empty()) doc_.text(px(x) + radius + 3, py(y) - radius - 1, label, {10});
}

void Plot::cell(double x0, double y0, double x1, double y1, Color fill) {
  // A quarter-pixel overlap hides anti-aliasing seams between neighbours.
  const double l = px(std::min(x0, x1)), r = px(std::max(x0, x1));
  const double t = py(std::max(y0, y1)), b = py(std::min(y0, y1));
  doc_.rect(l - 0.25, t - 0.25, r - l + 0.5, b - t + 0.5, fill, std::nullopt, 1, true);
}

void Plot::label(double x, double y, std::string_view s, const TextStyle& style) {
  doc_.text(px(x), py(y), s, style);
}

void colour_bar(Document& doc, double left, double top, double width, double height, Range values,
                const std::function<Color(double)>& colour, std::string_view label,
                const std::function<std::string(double)>& tick_text) {
  constexpr int kBands = 120;
  const double band = height / kBands;
  for (int i = 0; i < kBands; ++i) {
    const double v = values.lo + (values.hi - values.lo) * (i + 0.5) / kBands;
    doc.rect(left, top + height - (i + 1) * band - 0.25, width, band + 0.5, colour(v), std::nullopt, 1, true);
  }
  doc.line(left, top, left + width, top, kBlack);
  doc.line(left, top + height, left + width, top + height, kBlack);
  doc.line(left, top, left, top + height, kBlack);
  doc.line(left + width, top, left + width, top + height, kBlack);
  const auto ticks = nice_ticks(values.lo, values.hi, 6);
  const double step = ticks.size() > 1 ? ticks[1] - ticks[0] : 1;
  for (double v : ticks) {
    const double y = top + height - (v - values.lo) / (values.hi - values.lo) * height;
    doc.line(left + width, y, left + width + 5, y, kBlack);
    doc.text(left + width + 8, y + 4, tick_text ? tick_text(v) : format_number(v, step), {11});
  }
  doc.text(left + width / 2, top - 10, label, {12, Anchor::middle});
}

}  // namespace hydro::svg

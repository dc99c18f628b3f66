#include "hydro/common/json_text.hpp"

#include <cstdio>
#include <iterator>
#include <utility>

namespace hydro::json_text {

using nlohmann::json;

namespace {

// An input iterator that remembers how far the lexer has read, so an error
// raised from a SAX callback (which nlohmann gives no position) still gets one.
class Tracked {
 public:
  using iterator_category = std::input_iterator_tag;
  using value_type = char;
  using difference_type = std::ptrdiff_t;
  using pointer = const char*;
  using reference = const char&;

  Tracked(const char* p, const char** furthest) : p_(p), furthest_(furthest) {}
  reference operator*() const { return *p_; }
  Tracked& operator++() {
    ++p_;
    if (p_ > *furthest_) *furthest_ = p_;
    return *this;
  }
  Tracked operator++(int) {
    Tracked old = *this;
    ++*this;
    return old;
  }
  bool operator==(const Tracked& o) const { return p_ == o.p_; }

 private:
  const char* p_;
  const char** furthest_;
};

// nlohmann's DOM builder with a depth limit and errors captured instead of thrown.
class Builder : public nlohmann::detail::json_sax_dom_parser<json> {
  using Base = nlohmann::detail::json_sax_dom_parser<json>;

 public:
  Builder(json& result, std::size_t max_depth) : Base(result, false), max_depth_(max_depth) {}

  bool start_object(std::size_t len) { return enter() && Base::start_object(len); }
  bool start_array(std::size_t len) { return enter() && Base::start_array(len); }
  bool end_object() {
    --depth_;
    return Base::end_object();
  }
  bool end_array() {
    --depth_;
    return Base::end_array();
  }

  template <class Exception>
  bool parse_error(std::size_t byte, const std::string& /*token*/, const Exception& ex) {
    byte_ = byte;
    message_ = strip_prefix(ex.what());
    return false;
  }

  [[nodiscard]] std::optional<std::size_t> byte() const { return byte_; }
  [[nodiscard]] const std::string& message() const { return message_; }

 private:
  bool enter() {
    if (++depth_ <= max_depth_) return true;
    message_ = "nested deeper than " + std::to_string(max_depth_) + " levels";
    return false;
  }

  // "[json.exception.parse_error.101] parse error at line 1, column 2: syntax
  // error ..." -> "syntax error ..."; "[json.exception.out_of_range.406] number
  // overflow parsing '1e999'" -> "number overflow parsing '1e999'". We add our
  // own line and column (nlohmann's count only for parse_error).
  static std::string strip_prefix(std::string what) {
    if (what.starts_with("[json.exception.")) {
      if (auto close = what.find("] "); close != std::string::npos) what.erase(0, close + 2);
    }
    if (what.starts_with("parse error")) {
      if (auto colon = what.find(": "); colon != std::string::npos) what.erase(0, colon + 2);
    }
    return what;
  }

  std::size_t max_depth_;
  std::size_t depth_ = 0;
  std::optional<std::size_t> byte_;
  std::string message_;
};

// The length of the valid UTF-8 character (RFC 3629: no overlong forms, no
// surrogates, nothing past U+10FFFF) starting at text[i], or 0.
std::size_t char_length(std::string_view text, std::size_t i) {
  const auto at = [&](std::size_t k) { return static_cast<unsigned char>(text[i + k]); };
  const unsigned char b = at(0);
  if (b < 0x80) return 1;
  // RFC 3629's table: the lead bytes, the length, the range of the second byte.
  struct Lead {
    unsigned char first, last;
    std::size_t n;
    unsigned char lo, hi;
  };
  static constexpr Lead kLeads[] = {{0xc2, 0xdf, 2, 0x80, 0xbf}, {0xe0, 0xe0, 3, 0xa0, 0xbf},
                                    {0xe1, 0xec, 3, 0x80, 0xbf}, {0xed, 0xed, 3, 0x80, 0x9f},
                                    {0xee, 0xef, 3, 0x80, 0xbf}, {0xf0, 0xf0, 4, 0x90, 0xbf},
                                    {0xf1, 0xf3, 4, 0x80, 0xbf}, {0xf4, 0xf4, 4, 0x80, 0x8f}};
  const Lead* lead = nullptr;
  for (const auto& l : kLeads)
    if (b >= l.first && b <= l.last) lead = &l;
  if (lead == nullptr) return 0;
  const std::size_t n = lead->n;
  if (i + n > text.size() || at(1) < lead->lo || at(1) > lead->hi) return 0;
  for (std::size_t k = 2; k < n; ++k)
    if (at(k) < 0x80 || at(k) > 0xbf) return 0;
  return n;
}

Error located(std::string_view text, std::size_t end, std::string message) {
  Error e;
  e.message = std::move(message);
  end = std::min(end, text.size());
  for (std::size_t i = 0; i < end; ++i) {
    if (text[i] == '\n') {
      ++e.line;
      e.column = 1;
    } else {
      ++e.column;
    }
  }
  return e;
}

}  // namespace

std::string Error::str() const {
  return "line " + std::to_string(line) + ", column " + std::to_string(column) + ": " + message;
}

Parsed parse(std::string_view text, const Options& options) {
  Parsed out;
  // nlohmann's lexer takes a NUL for the end of the input, so whatever
  // followed one would be dropped unread; JSON text never holds a raw NUL.
  if (const auto nul = text.find('\0'); nul != std::string_view::npos) {
    out.error = located(text, nul, "NUL byte in JSON text");
    return out;
  }
  Builder builder(out.value, options.max_depth);
  const char* furthest = text.data();
  const bool ok = json::sax_parse(Tracked(text.data(), &furthest),
                                  Tracked(text.data() + text.size(), &furthest), &builder,
                                  json::input_format_t::json, /*strict=*/true, options.comments);
  if (ok) return out;
  // nlohmann's byte is one past the offending character; the tracked position
  // is where the lexer stood when a callback refused (just after the bracket).
  const std::size_t after =
      builder.byte() ? *builder.byte() : static_cast<std::size_t>(furthest - text.data());
  out.error =
      located(text, after == 0 ? 0 : after - 1,
              builder.message().empty() ? "invalid JSON" : printable(builder.message(), 256));
  out.value = nullptr;
  return out;
}

std::string dump(const json& value, int indent) {
  return value.dump(indent, ' ', false, json::error_handler_t::replace);
}

std::string_view utf8_prefix(std::string_view text, std::size_t max_bytes) {
  std::size_t end = 0;
  while (end < text.size()) {
    const std::size_t n = std::max<std::size_t>(char_length(text, end), 1);
    if (end + n > max_bytes) break;
    end += n;
  }
  return text.substr(0, end);
}

std::string printable(std::string_view text, std::size_t max_bytes) {
  std::string out;
  std::size_t i = 0;
  while (i < text.size()) {
    const std::size_t n = char_length(text, i);
    if (i + std::max<std::size_t>(n, 1) > max_bytes) {
      out += "...";
      break;
    }
    const auto b = static_cast<unsigned char>(text[i]);
    // C0 controls, DEL and the C1 controls (U+0080..U+009F, C2 80..C2 9F).
    const bool control =
        n == 1 ? (b < 0x20 || b == 0x7f)
               : n == 2 && b == 0xc2 && static_cast<unsigned char>(text[i + 1]) < 0xa0;
    if (n == 0 || control) {
      for (std::size_t k = 0; k < std::max<std::size_t>(n, 1); ++k) {
        char hex[8];
        std::snprintf(hex, sizeof hex, "\\x%02x", static_cast<unsigned char>(text[i + k]));
        out += hex;
      }
    } else {
      out.append(text.substr(i, n));
    }
    i += std::max<std::size_t>(n, 1);
  }
  return out;
}

}  // namespace hydro::json_text

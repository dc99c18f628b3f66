// `hydroctl fis eval --batch`: CSV readings in, CSV doses out.
//
// Why it is written this way: the inference takes ~125 ns per line, so the
// process is bound by its I/O. Reading line by line from std::cin flushes
// std::cout before every read (cin is tied to cout), one write(2) per output
// line, and snprintf costs more than the inference. So the input is read in
// blocks, lines are cut out of the block as string_views, numbers are parsed
// and printed with <charconv> (std::to_chars with a precision prints exactly
// what printf("%.6f") prints), and the output is written a block at a time.
// Semantics (trimming, the header, comments, every error message) are those
// of the line-by-line version; tests/hydroctl/fis_cli_test.cpp compares it
// byte for byte against printf on random readings.
#include "fis_batch.hpp"

#include <array>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <istream>
#include <ostream>
#include <string>
#include <string_view>

namespace hydro::fis {
namespace {

constexpr std::size_t kBlock = 1 << 16;

std::string_view trim(std::string_view s) {
  const auto b = s.find_first_not_of(" \t\r");
  if (b == std::string_view::npos) return {};
  const auto e = s.find_last_not_of(" \t\r");
  return s.substr(b, e - b + 1);
}

bool parse(std::string_view s, double& v) {
  const char* end = s.data() + s.size();
  auto [p, ec] = std::from_chars(s.data(), end, v);
  return ec == std::errc() && p == end && std::isfinite(v);
}

std::string shortest(double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%g", v);
  return buf;
}

// Appends v as printf("%.6f") would.
void append_fixed6(std::string& out, double v) {
  std::array<char, 64> buf;
  const auto r = std::to_chars(buf.data(), buf.data() + buf.size(), v, std::chars_format::fixed, 6);
  out.append(buf.data(), r.ptr);
}

class Batch {
 public:
  Batch(const DosingFis& fis, std::ostream& out, std::ostream& err)
      : fis_(fis),
        phv_(fis.fis().inputs()[fis.ph_input()]),
        tdsv_(fis.fis().inputs()[fis.tds_input()]),
        out_(out),
        err_(err) {
    buf_.reserve(kBlock + 256);
  }

  void line(std::string_view raw) {
    ++line_no_;
    const std::string_view line = trim(raw);
    if (line.empty() || line[0] == '#') return;
    const auto comma = line.find(',');
    const std::string_view a = trim(line.substr(0, comma));
    const std::string_view b = comma == std::string_view::npos ? std::string_view() : trim(line.substr(comma + 1));
    if (!seen_data_ && (a == "ph" || a == "pH") && (b == "tds" || b == "tds_ppm")) {
      seen_data_ = true;  // the header
      return;
    }
    seen_data_ = true;
    if (comma == std::string_view::npos || b.find(',') != std::string_view::npos)
      return fail("expected two fields 'ph,tds'", line);
    double ph = 0, tds = 0;
    if (!parse(a, ph)) return fail("ph '" + std::string(a) + "' is not a number", line);
    if (!parse(b, tds)) return fail("tds '" + std::string(b) + "' is not a number", line);
    if (ph < phv_.min || ph > phv_.max)
      return fail("ph " + std::string(a) + " is outside [" + shortest(phv_.min) + ", " + shortest(phv_.max) + "]",
                  line);
    if (tds < tdsv_.min || tds > tdsv_.max)
      return fail("tds " + std::string(b) + " is outside [" + shortest(tdsv_.min) + ", " + shortest(tdsv_.max) +
                      "]",
                  line);
    const Dose d = fis_(ph, tds);
    buf_.append(a).append(1, ',').append(b).append(1, ',');
    append_fixed6(buf_, d.ph_up_ms);
    buf_.push_back(',');
    append_fixed6(buf_, d.ph_down_ms);
    buf_.push_back(',');
    append_fixed6(buf_, d.ab_mix_ms);
    buf_.push_back('\n');
    if (buf_.size() >= kBlock) flush();
  }

  void flush() {
    out_.write(buf_.data(), static_cast<std::streamsize>(buf_.size()));
    buf_.clear();
  }
  [[nodiscard]] std::size_t bad() const { return bad_; }

 private:
  void fail(const std::string& why, std::string_view line) {
    err_ << "line " << line_no_ << ": " << why << ": " << line << '\n';
    ++bad_;
  }

  const DosingFis& fis_;
  const Variable& phv_;
  const Variable& tdsv_;
  std::ostream& out_;
  std::ostream& err_;
  std::string buf_;
  std::size_t line_no_ = 0, bad_ = 0;
  bool seen_data_ = false;
};

}  // namespace

int eval_batch(const DosingFis& fis, std::istream& in, std::ostream& out, std::ostream& err) {
  out << "ph,tds,ph_up_ms,ph_down_ms,ab_mix_ms\n";
  Batch batch(fis, out, err);
  // Lines are cut from `pending`; a line split by the block's end waits there
  // for the next block.
  std::string pending;
  std::string block(kBlock, '\0');
  while (in) {
    in.read(block.data(), static_cast<std::streamsize>(block.size()));
    const auto n = static_cast<std::size_t>(in.gcount());
    if (n == 0) break;
    pending.append(block.data(), n);
    std::string_view rest(pending);
    for (auto nl = rest.find('\n'); nl != std::string_view::npos; nl = rest.find('\n')) {
      batch.line(rest.substr(0, nl));
      rest.remove_prefix(nl + 1);
    }
    pending.erase(0, pending.size() - rest.size());
  }
  if (!pending.empty()) batch.line(pending);  // the last line, without its '\n'
  batch.flush();
  out.flush();
  if (batch.bad()) err << batch.bad() << " bad line" << (batch.bad() == 1 ? "" : "s") << " (not evaluated)\n";
  return batch.bad() ? 1 : 0;
}

}  // namespace hydro::fis

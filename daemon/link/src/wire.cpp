#include "hydro/link/wire.hpp"

#include <array>
#include <charconv>

namespace hydro::link::wire {
namespace {

constexpr std::array<std::string_view, 8> kCommandNames{"HELLO",  "READ",  "PULSE", "STOP",
                                                        "STATUS", "CLEAR", "PING",  "RESET"};

std::uint16_t crc16(std::string_view data) {
  std::uint16_t crc = 0xFFFF;
  for (char ch : data) {
    crc = static_cast<std::uint16_t>(crc ^ (static_cast<std::uint8_t>(ch) << 8));
    for (int i = 0; i < 8; ++i) {
      crc = (crc & 0x8000) != 0 ? static_cast<std::uint16_t>((crc << 1) ^ 0x1021)
                                : static_cast<std::uint16_t>(crc << 1);
    }
  }
  return crc;
}

std::string hex4(std::uint16_t v) {
  static constexpr char kHex[] = "0123456789ABCDEF";
  std::string s(4, '0');
  for (int i = 3; i >= 0; --i) {
    s[static_cast<std::size_t>(i)] = kHex[v & 0xF];
    v = static_cast<std::uint16_t>(v >> 4);
  }
  return s;
}

std::vector<std::string_view> split(std::string_view s) {
  std::vector<std::string_view> out;
  std::size_t pos = 0;
  while (pos <= s.size()) {
    std::size_t sp = s.find(' ', pos);
    if (sp == std::string_view::npos) sp = s.size();
    out.push_back(s.substr(pos, sp - pos));
    pos = sp + 1;
  }
  return out;
}

}  // namespace

std::string_view command_name(Command c) { return kCommandNames[static_cast<std::size_t>(c)]; }

std::string encode_request(std::uint16_t seq, Command cmd, const std::vector<std::string>& args) {
  std::string body = std::to_string(seq);
  body += ' ';
  body += command_name(cmd);
  for (const auto& a : args) {
    body += ' ';
    body += a;
  }
  return body + '*' + hex4(crc16(body)) + '\n';
}

const std::string* Line::field(std::string_view key) const {
  for (const auto& [k, v] : fields) {
    if (k == key) return &v;
  }
  return nullptr;
}

std::variant<Line, LineError> decode_line(std::string_view line) {
  const std::size_t star = line.rfind('*');
  if (star == std::string_view::npos || line.size() - star != 5) return LineError::syntax;
  std::uint16_t crc = 0;
  const auto* first = line.data() + star + 1;
  const auto [end, ec] = std::from_chars(first, first + 4, crc, 16);
  if (ec != std::errc{} || end != first + 4) return LineError::syntax;
  const std::string_view body = line.substr(0, star);
  if (crc16(body) != crc) return LineError::crc;

  const auto tok = split(body);
  if (tok.size() < 2 || tok[1].empty()) return LineError::syntax;
  Line out;
  std::size_t next = 2;
  if (tok[0] == "!") {
    out.kind = Line::Kind::event;
    out.word = tok[1];
  } else {
    if (tok[0] != "?") {
      unsigned seq = 0;
      const auto [p, e] = std::from_chars(tok[0].data(), tok[0].data() + tok[0].size(), seq);
      if (e != std::errc{} || p != tok[0].data() + tok[0].size() || seq == 0 || seq > 0xFFFF) {
        return LineError::syntax;
      }
      out.seq = static_cast<std::uint16_t>(seq);
    }
    if (tok[1] == "NAK") {
      if (tok.size() != 3 || tok[2].empty()) return LineError::syntax;
      out.kind = Line::Kind::nak;
      out.code = tok[2];
      return out;
    }
    if (tok[1] != "OK" && tok[1] != "ERR") return LineError::syntax;
    if (!out.seq || tok.size() < 3 || tok[2].empty()) return LineError::syntax;
    out.kind = tok[1] == "OK" ? Line::Kind::ok : Line::Kind::err;
    out.word = tok[2];
    next = 3;
    if (out.kind == Line::Kind::err) {
      if (tok.size() < 4 || tok[3].empty()) return LineError::syntax;
      out.code = tok[3];
      next = 4;
    }
  }
  for (std::size_t i = next; i < tok.size(); ++i) {
    const std::size_t eq = tok[i].find('=');
    if (eq == std::string_view::npos || eq == 0) return LineError::syntax;
    out.fields.emplace_back(tok[i].substr(0, eq), tok[i].substr(eq + 1));
  }
  return out;
}

std::vector<LineSplitter::Piece> LineSplitter::feed(std::string_view bytes) {
  std::vector<Piece> out;
  for (char ch : bytes) {
    if (ch == '\n') {
      if (!buf_.empty() && buf_.back() == '\r') buf_.pop_back();
      out.push_back({overflow_ ? std::string{} : std::move(buf_), overflow_});
      buf_.clear();
      overflow_ = false;
    } else if (!overflow_) {
      // One byte of slack for a '\r' before the '\n'.
      if (buf_.size() > kMaxLine) {
        overflow_ = true;
        buf_.clear();
      } else {
        buf_.push_back(ch);
      }
    }
  }
  return out;
}

void LineSplitter::reset() {
  buf_.clear();
  overflow_ = false;
}

}  // namespace hydro::link::wire

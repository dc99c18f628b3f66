#include "hydro/link/wire.hpp"

namespace hydro::link::wire {
namespace {

std::string text(protocol::Token t) { return {t.data, t.size}; }

}  // namespace

std::string encode_request(std::uint16_t seq, Command cmd, const std::vector<std::string>& args) {
  char buf[protocol::kMaxFrame];
  protocol::FrameWriter w(buf, sizeof buf);
  w.begin(seq).word(protocol::name(cmd));
  for (const auto& a : args) w.word(a.c_str());
  const std::size_t n = w.finish();
  return {buf, n};  // empty if over-long: only our own short requests get here
}

const std::string* Line::field(std::string_view key) const {
  for (const auto& [k, v] : fields) {
    if (k == key) return &v;
  }
  return nullptr;
}

std::variant<Line, LineError> decode_line(std::string_view line) {
  protocol::Frame f;
  switch (protocol::parse_frame(line.data(), line.size(), f)) {
    case protocol::ParseStatus::ok: break;
    case protocol::ParseStatus::bad_crc: return LineError::crc;
    case protocol::ParseStatus::bad_syntax: return LineError::syntax;
  }
  Line out;
  std::uint8_t next = 0;
  if (f.kind == protocol::FrameKind::event) {
    out.kind = Line::Kind::event;
    out.word = text(f.word);
  } else {
    if (f.kind == protocol::FrameKind::numbered) out.seq = f.seq;
    if (f.word.equals(protocol::name(protocol::Reply::nak))) {
      // "NAK crc want=XXXX": the reason, then fields like any reply's.
      if (f.argc < 1) return LineError::syntax;
      out.kind = Line::Kind::nak;
      out.code = text(f.args[0]);
      next = 1;
    } else {
      const bool ok = f.word.equals(protocol::name(protocol::Reply::ok));
      if ((!ok && !f.word.equals(protocol::name(protocol::Reply::err))) || !out.seq || f.argc < (ok ? 1 : 2)) {
        return LineError::syntax;
      }
      out.kind = ok ? Line::Kind::ok : Line::Kind::err;
      out.word = text(f.args[0]);
      next = 1;
      if (!ok) {
        out.code = text(f.args[1]);
        next = 2;
      }
    }
  }
  for (std::uint8_t i = next; i < f.argc; ++i) {
    const std::string_view tok(f.args[i].data, f.args[i].size);
    const std::size_t eq = tok.find('=');
    if (eq == std::string_view::npos || eq == 0) return LineError::syntax;
    out.fields.emplace_back(tok.substr(0, eq), tok.substr(eq + 1));
  }
  return out;
}

std::vector<LineSplitter::Piece> LineSplitter::feed(std::string_view bytes) {
  std::vector<Piece> out;
  for (char ch : bytes) {
    switch (assembler_.feed(ch)) {
      case protocol::LineAssembler::Result::pending: break;
      case protocol::LineAssembler::Result::line:
        out.push_back({std::string(assembler_.data(), assembler_.size()), false});
        break;
      case protocol::LineAssembler::Result::too_long: out.push_back({{}, true}); break;
    }
  }
  return out;
}

}  // namespace hydro::link::wire

// The link's pure core (daemon/link Session) driven by a fuzzed firmware:
// replies, events, garbage, silence, I/O errors and owner requests in any
// order, under virtual time. Every owner request completes exactly once, the
// host only writes valid frames, and a PULSE goes out under one seq only
// (retransmitted with the same seq, never re-sent as a new command).
// Input lines (after the mode byte of fuzz_input.hpp):
//   #N        N ms pass (deadlines fire)        -      an I/O error
//   +WORD a b the owner submits WORD a b        x      the port fails to open
//   =rest     "<seq of the last frame written> rest"  (a reply to it)
//   anything else: a line from the firmware
#include <algorithm>
#include <charconv>
#include <deque>
#include <map>
#include <set>
#include <string>

#include "protocol_input.hpp"
#include "virtual_time.hpp"
#include "hydro/link/session.hpp"

namespace hl = hydro::link;
namespace hp = hydro::protocol;
using namespace std::chrono_literals;

namespace {

struct Rig {
  hl::Session::Time now{};
  hl::Session session;
  std::uint16_t last_seq = 0;
  std::deque<int> completions;  // per submission: how often its callback ran
  std::set<std::uint16_t> pulse_seqs;
  int pulses_submitted = 0;
  bool open_fails = false;

  Rig()
      : session(hl::SessionConfig{}, {[](const hl::HelloInfo&, const hl::StatusInfo&) {},
                                      [](const std::string&) {}, [](const hl::Event&) {}},
                1) {}

  void run() {
    // Effects may call back into the owner, which may not re-enter here.
    for (int round = 0; round < 100; ++round) {
      auto effects = session.take_effects();
      if (effects.empty()) return;
      for (auto& e : effects) {
        if (std::holds_alternative<hl::effect::Open>(e)) {
          if (open_fails) session.open_failed(now, "fuzz: open failed");
          else session.opened(now);
        } else if (auto* w = std::get_if<hl::effect::Write>(&e)) {
          written(w->bytes);
        } else if (auto* c = std::get_if<hl::effect::Call>(&e)) {
          c->fn();
        }
      }
    }
  }

  void written(const std::string& bytes) {
    HYDRO_FUZZ_CHECK(!bytes.empty() && bytes.back() == '\n', "write without a newline");
    hp::Frame f;
    HYDRO_FUZZ_CHECK(hp::parse_frame(bytes.data(), bytes.size() - 1, f) == hp::ParseStatus::ok &&
                         f.kind == hp::FrameKind::numbered,
                     "the host wrote an invalid frame: %s", bytes.c_str());
    last_seq = f.seq;
    if (f.word.equals("PULSE")) pulse_seqs.insert(f.seq);
    HYDRO_FUZZ_CHECK(static_cast<int>(pulse_seqs.size()) <= pulses_submitted,
                     "%zu PULSE seqs for %d PULSE requests", pulse_seqs.size(), pulses_submitted);
  }

  void advance(std::chrono::milliseconds d) {
    hl::test::advance(session, now, d, [this] { run(); });
  }

  void submit(std::string_view text) {
    std::vector<std::string> words;
    for (std::size_t i = 0; i < text.size();) {
      const std::size_t sp = std::min(text.find(' ', i), text.size());
      if (sp > i) words.emplace_back(text.substr(i, sp - i));
      i = sp + 1;
    }
    hp::Command cmd;
    if (words.empty() || words[0].size() > 255 ||
        !hp::find_command({words[0].data(), static_cast<std::uint8_t>(words[0].size())}, cmd))
      return;
    words.erase(words.begin());
    // The owner only sends well-formed arguments (tokens of the protocol).
    for (const auto& w : words)
      for (char c : w)
        if (c <= ' ' || c > '~' || c == '*') return;
    if (cmd == hp::Command::pulse) ++pulses_submitted;
    completions.push_back(0);
    int* count = &completions.back();
    session.submit(now, cmd, std::move(words), [count](hl::Result<hl::wire::Line>) { ++*count; });
    run();
  }
};

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const auto in = hydro::fuzz::split_mode(hydro::fuzz::as_text(data, size));
  Rig rig;
  rig.session.start(rig.now);
  rig.run();
  hydro::fuzz::for_each_line(in.body, [&](std::string_view line) {
    if (line.size() > 1 && line[0] == '#') {
      std::uint32_t ms = 0;
      std::from_chars(line.data() + 1, line.data() + line.size(), ms);
      rig.advance(std::chrono::milliseconds(std::min<std::uint32_t>(ms, 60'000)));
    } else if (line.size() > 1 && line[0] == '+') {
      rig.submit(line.substr(1));
    } else if (line == "-") {
      rig.session.io_error(rig.now, "fuzz: I/O error");
      rig.run();
    } else if (line == "x") {
      rig.open_fails = !rig.open_fails;
    } else {
      std::string text(line);
      if (!text.empty() && text[0] == '=') text = std::to_string(rig.last_seq) + text.substr(1);
      rig.session.received(rig.now, hydro::fuzz::seal(text, in.raw));
      rig.run();
    }
  });
  bool stopped = false;
  rig.session.stop(rig.now, [&] { stopped = true; });
  rig.run();
  rig.advance(30s);
  HYDRO_FUZZ_CHECK(stopped, "stop() never finished (state %s)",
                   std::string(hl::state_name(rig.session.state())).c_str());
  for (std::size_t i = 0; i < rig.completions.size(); ++i)
    HYDRO_FUZZ_CHECK(rig.completions[i] == 1, "request %zu completed %d times", i, rig.completions[i]);
  return 0;
}

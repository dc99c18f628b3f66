// `hydroctl alerts`: the alert channels, what was sent and what is queued;
// `hydroctl alerts test [CHANNEL]`: a test notification and each channel's
// real outcome (docs/alerts.md, docs/socket.md `alerts`, `alerts_test`).
#include <iomanip>
#include <ostream>

#include "commands.hpp"

namespace hydro::cli {

using nlohmann::json;

namespace {

std::string when(const json& ms) {
  return ms.is_number() ? local_datetime(ms.get<std::int64_t>()) : "-";
}

std::string text_or(const json& v, const char* none) {
  return v.is_string() ? v.get<std::string>() : none;
}

void print_channels(const json& r, std::ostream& o) {
  o << std::left << std::setw(14) << "CHANNEL" << std::setw(9) << "TYPE" << std::setw(8)
    << "QUEUED" << std::setw(6) << "SENT" << std::setw(9) << "DROPPED" << std::setw(21)
    << "LAST SUCCESS" << "LAST ERROR\n";
  for (const auto& c : field(r, "channels")) {
    o << std::left << std::setw(14) << c.value("name", "?") << std::setw(9)
      << c.value("type", "?") << std::setw(8) << field(c, "queued").dump() << std::setw(6)
      << field(c, "sent").dump() << std::setw(9) << field(c, "dropped").dump() << std::setw(21)
      << when(field(c, "last_success_ms"));
    if (field(c, "last_error").is_string())
      o << c["last_error"].get<std::string>() << " (" << when(field(c, "last_error_ms")) << ")";
    else
      o << "-";
    if (field(c, "rejected") == true) o << "  REJECTED: fix the config and restart or reload";
    o << '\n';
  }
  if (field(r, "held").is_number() && r["held"].get<int>() > 0)
    o << r["held"].get<int>() << " alert(s) held by quiet hours\n";
}

void print_rows(const json& rows, const char* heading, bool queued, std::ostream& o) {
  o << '\n' << heading;
  if (!rows.is_array() || rows.empty()) {
    o << " none\n";
    return;
  }
  o << '\n';
  for (const auto& row : rows) {
    o << "  " << when(field(row, "created_ms")) << "  " << std::left << std::setw(12)
      << row.value("channel", "?") << std::setw(9) << row.value("state", "?")
      << row.value("title", "");
    if (queued) {
      o << "  (attempts " << field(row, "attempts").dump() << ", next try "
        << when(field(row, "next_try_ms")) << ")";
    }
    if (field(row, "last_error").is_string())
      o << "  last error: " << row["last_error"].get<std::string>();
    o << '\n';
  }
}

// One line a channel; true when every channel accepted.
bool print_test(const json& r, std::ostream& o) {
  for (const auto& c : field(r, "channels")) {
    const auto outcome = c.value("outcome", "?");
    o << std::left << std::setw(14) << c.value("name", "?") << std::setw(9)
      << c.value("type", "?") << (outcome == "accepted" ? "ok" : "FAILED") << " ("
      << outcome << ": " << text_or(field(c, "detail"), "?") << ", "
      << fixed_text(field(c, "elapsed_ms"), 0) << " ms)\n";
  }
  return field(r, "all_accepted") == true;
}

}  // namespace

int cmd_alerts(const Args& args, Context& ctx) {
  bool as_json = false;
  std::string action, channel;
  auto cli = command_parser(
      "alerts [--json] | hydroctl alerts test [CHANNEL] [--json]",
      "Lists the alert channels (last success, last error, queue length), the\n"
      "alerts sent lately and those still queued in the outbox. 'test' sends a\n"
      "test notification through every channel, or CHANNEL, and prints what each\n"
      "receiver answered; the exit code is 1 unless every channel accepted it.");
  cli.flag("--json", "the daemon's reply as is", as_json);
  cli.positional("test", "send a test notification", action);
  cli.positional("CHANNEL", "the channel's name (default: every channel)", channel);
  if (!parse_args(cli, args, ctx)) return kOk;
  if (!action.empty() && action != "test") throw UsageError("expected 'alerts' or 'alerts test [CHANNEL]'");
  if (action == "test") {
    json req = {{"cmd", "alerts_test"}};
    if (!channel.empty()) req["channel"] = channel;
    const json r = call(ctx, req);
    const bool all = print_json(r, as_json, ctx) ? field(r, "all_accepted") == true
                                                 : print_test(r, ctx.out);
    return all ? kOk : kFailed;
  }
  const json r = call(ctx, {{"cmd", "alerts"}});
  if (print_json(r, as_json, ctx)) return kOk;
  print_channels(r, ctx.out);
  print_rows(field(r, "queued"), "Queued (oldest first):", true, ctx.out);
  print_rows(field(r, "recent"), "Recent (newest first):", false, ctx.out);
  if (field(r, "last_test").is_object()) {
    ctx.out << "\nLast test (" << when(field(r["last_test"], "at_ms")) << "):\n";
    print_test(r["last_test"], ctx.out);
  }
  return kOk;
}

}  // namespace hydro::cli

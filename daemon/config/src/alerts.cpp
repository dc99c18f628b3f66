#include "hydro/config/alerts.hpp"

#include <algorithm>
#include <cctype>
#include <set>

#include "hydro/config/secret.hpp"

namespace hydro::alerts {
namespace {

using config::ObjectReader;

constexpr std::size_t kMaxUrlLength = 2048;

bool plain_name(std::string_view s, std::size_t max) {
  return !s.empty() && s.size() <= max && std::all_of(s.begin(), s.end(), [](char c) {
    return std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-';
  });
}

// An address for an SMTP envelope and header: one @, no spaces, no control
// characters (a CR LF would inject a header), no angle brackets or commas.
bool mail_address(std::string_view s) {
  if (s.empty() || s.size() > 254) return false;
  const auto at = s.find('@');
  if (at == 0 || at == std::string_view::npos || at + 1 == s.size() ||
      s.find('@', at + 1) != std::string_view::npos)
    return false;
  return std::none_of(s.begin(), s.end(), [](char c) {
    const auto u = static_cast<unsigned char>(c);
    return u <= 0x20 || u == 0x7f || c == '<' || c == '>' || c == ',' || c == '"' || c == ';';
  });
}

void read_url(ObjectReader& r, std::string_view key, std::string& out,
              std::initializer_list<std::string_view> schemes) {
  out = r.required_string(key);
  if (out.empty()) return;
  if (auto why = url_problem(out, schemes); !why.empty()) r.error(key, why);
}

void read_token(ObjectReader& r, std::string& out) {
  const auto file = r.string("token_file", "");
  if (!file.empty()) out = config::read_secret_file(r, "token_file", file);
}

ChannelConfig parse_channel(ObjectReader r) {
  ChannelConfig c;
  const auto type = r.choice("type", "", {"ntfy", "webhook", "email", "blynk"});
  c.name = r.string("name", "");
  if (!c.name.empty() && !plain_name(c.name, 32))
    r.error("name", "must be 1-32 letters, digits, _ or -");
  if (const auto sev = r.choice("min_severity", "info", {"info", "warning", "critical"});
      auto s = parse_severity(sev))
    c.min_severity = *s;
  if (type == "ntfy") {
    c.type = ChannelType::ntfy;
    read_url(r, "url", c.url, {"http", "https"});
    c.topic = r.required_string("topic");
    if (!c.topic.empty() && !plain_name(c.topic, 64))
      r.error("topic", "must be 1-64 letters, digits, _ or - (an ntfy topic)");
    read_token(r, c.token);
  } else if (type == "webhook") {
    c.type = ChannelType::webhook;
    read_url(r, "url", c.url, {"http", "https"});
    read_token(r, c.token);
  } else if (type == "email") {
    c.type = ChannelType::email;
    read_url(r, "smtp_url", c.smtp_url, {"smtp", "smtps"});
    c.from = r.required_string("from");
    if (!c.from.empty() && !mail_address(c.from))
      r.error("from", "must be one e-mail address such as hydroctl@example.org");
    if (const auto* to = r.array("to", true)) {
      if (to->empty()) r.error("to", "must name at least one recipient");
      for (std::size_t i = 0; i < to->size(); ++i) {
        const auto& v = (*to)[i];
        if (!v.is_string() || !mail_address(v.get<std::string>()))
          r.error(config::index("to", i), "must be one e-mail address");
        else
          c.to.push_back(v.get<std::string>());
      }
    }
    c.user = r.string("user", "");
    const auto file = r.string("password_file", "");
    if (!file.empty()) {
      c.password = config::read_secret_file(r, "password_file", file);
      if (c.user.empty()) r.error("user", "is required when a password_file is given");
    }
  } else if (type == "blynk") {
    // No keys of its own: it publishes through the `blynk` section's link
    // (hydrod.cpp checks that it is enabled).
    c.type = ChannelType::blynk;
  }
  r.finish();
  return c;
}

// "HH:MM" -> minutes since midnight.
int read_clock(ObjectReader& r, std::string_view key) {
  const auto text = r.required_string(key);
  if (text.empty()) return 0;
  if (text.size() == 5 && text[2] == ':' && std::isdigit(static_cast<unsigned char>(text[0])) &&
      std::isdigit(static_cast<unsigned char>(text[1])) &&
      std::isdigit(static_cast<unsigned char>(text[3])) &&
      std::isdigit(static_cast<unsigned char>(text[4]))) {
    const int h = (text[0] - '0') * 10 + (text[1] - '0');
    const int m = (text[3] - '0') * 10 + (text[4] - '0');
    if (h < 24 && m < 60) return h * 60 + m;
  }
  r.error(key, "must be a local time \"HH:MM\" (00:00 to 23:59), got \"" + text + "\"");
  return 0;
}

}  // namespace

std::string url_problem(std::string_view url, std::initializer_list<std::string_view> schemes) {
  std::string allowed;
  for (const auto s : schemes) allowed += (allowed.empty() ? "" : " or ") + std::string(s) + "://";
  if (url.size() > kMaxUrlLength)
    return "is longer than " + std::to_string(kMaxUrlLength) + " characters";
  if (std::any_of(url.begin(), url.end(), [](char c) {
        const auto u = static_cast<unsigned char>(c);
        return u <= 0x20 || u >= 0x7f;
      }))
    return "must not contain spaces or control characters";
  const auto sep = url.find("://");
  const auto scheme = url.substr(0, sep == std::string_view::npos ? 0 : sep);
  if (sep == std::string_view::npos ||
      std::find(schemes.begin(), schemes.end(), scheme) == schemes.end())
    return "must start with " + allowed;
  const auto rest = url.substr(sep + 3);
  const auto host_end = rest.find_first_of("/?#");
  const auto authority = rest.substr(0, host_end);
  if (authority.find('@') != std::string_view::npos)
    return "must not carry credentials (user:password@); use the channel's secret file";
  if (authority.empty() || authority.front() == ':') return "must name a host";
  return {};
}

AlertsConfig parse_alerts_config(ObjectReader r, config::Issues& issues) {
  AlertsConfig cfg;
  if (const auto* list = r.array("channels")) {
    std::set<std::string> names;
    for (std::size_t i = 0; i < list->size(); ++i) {
      const auto path = config::index(r.child_path("channels"), i);
      const auto& entry = (*list)[i];
      if (!entry.is_object()) {
        issues.error(path, "must be an object with a \"type\"");
        continue;
      }
      auto c = parse_channel(ObjectReader(&entry, path, issues));
      if (c.name.empty()) {
        c.name = to_string(c.type);
        for (int n = 2; names.contains(c.name); ++n)
          c.name = std::string(to_string(c.type)) + "_" + std::to_string(n);
      } else if (names.contains(c.name)) {
        issues.error(config::join(path, "name"), "\"" + c.name + "\" names two channels");
      }
      names.insert(c.name);
      cfg.channels.push_back(std::move(c));
    }
  }
  cfg.send_clears = r.boolean("send_clears", cfg.send_clears);
  cfg.repeat_h = r.number("repeat_h", cfg.repeat_h, 0, 24 * 30);
  cfg.max_age_h = r.number("max_age_h", cfg.max_age_h, 0.1, 24 * 30);
  cfg.throttle_per_hour =
      static_cast<int>(r.integer("throttle_per_hour", cfg.throttle_per_hour, 1, 1000));
  cfg.throttle_window_s =
      static_cast<int>(r.integer("throttle_window_s", cfg.throttle_window_s, 1, 86'400));
  if (auto q = r.object("quiet_hours"); q.present()) {
    QuietHours qh;
    const auto before = issues.errors().size();
    qh.start_min = read_clock(q, "start");
    qh.end_min = read_clock(q, "end");
    if (qh.start_min == qh.end_min && issues.errors().size() == before)
      q.error("end", "must differ from start");
    q.finish();
    cfg.quiet_hours = qh;
  }
  if (auto d = r.object("digest"); d.present()) {
    DigestConfig dc;
    dc.at_min = read_clock(d, "at");
    d.finish();
    cfg.digest = dc;
  }
  r.finish();
  return cfg;
}

}  // namespace hydro::alerts

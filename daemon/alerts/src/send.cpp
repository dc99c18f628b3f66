#include "hydro/alerts/send.hpp"

#include <curl/curl.h>
#include <unistd.h>

#include <algorithm>
#include <ctime>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>

namespace hydro::alerts {
namespace {

void init_curl_once() {
  static std::once_flag once;
  std::call_once(once, [] { curl_global_init(CURL_GLOBAL_DEFAULT); });
}

// Header values come from the config and the core's text: a CR or LF would
// start a header of its own.
std::string one_line(std::string s) {
  std::replace_if(
      s.begin(), s.end(), [](char c) { return c == '\r' || c == '\n'; }, ' ');
  return s;
}

struct Curl {
  CURL* h = curl_easy_init();
  curl_slist* headers = nullptr;
  curl_slist* rcpt = nullptr;
  ~Curl() {
    curl_slist_free_all(headers);
    curl_slist_free_all(rcpt);
    curl_easy_cleanup(h);
  }
  void header(const std::string& line) { headers = curl_slist_append(headers, line.c_str()); }
};

size_t discard(char*, size_t size, size_t n, void*) { return size * n; }

struct Upload {
  const std::string* text;
  std::size_t at = 0;
};
size_t read_upload(char* buf, size_t size, size_t n, void* user) {
  auto* u = static_cast<Upload*>(user);
  const std::size_t len = std::min(size * n, u->text->size() - u->at);
  std::copy_n(u->text->data() + u->at, len, buf);
  u->at += len;
  return len;
}

int ntfy_priority(Severity s) {
  switch (s) {
    case Severity::critical:
      return 5;
    case Severity::warning:
      return 4;
    case Severity::info:
      return 3;
  }
  return 3;
}

bool loopback_host(const std::string& url) {
  const auto host = url.substr(url.find("://") + 3);
  return host.starts_with("127.") || host.starts_with("localhost") || host.starts_with("[::1]");
}

SendResult run(Curl& c, bool smtp) {
  curl_easy_setopt(c.h, CURLOPT_HTTPHEADER, c.headers);
  curl_easy_setopt(c.h, CURLOPT_NOSIGNAL, 1L);
  curl_easy_setopt(c.h, CURLOPT_WRITEFUNCTION, discard);
  char err[CURL_ERROR_SIZE] = {};
  curl_easy_setopt(c.h, CURLOPT_ERRORBUFFER, err);
  const CURLcode rc = curl_easy_perform(c.h);
  long status = 0;
  curl_easy_getinfo(c.h, CURLINFO_RESPONSE_CODE, &status);
  SendResult r;
  if (smtp) {
    if (rc == CURLE_OK) return {SendResult::Outcome::accepted, "SMTP " + std::to_string(status)};
    r.detail = std::string(curl_easy_strerror(rc)) + (err[0] ? std::string(": ") + err : "");
    if (status > 0) r.detail += " (SMTP " + std::to_string(status) + ")";
    // 5xx is permanent in SMTP (bad login, recipient refused); 4xx transient.
    r.outcome = rc == CURLE_LOGIN_DENIED || (status >= 500 && status < 600)
                    ? SendResult::Outcome::rejected
                    : SendResult::Outcome::retry;
    return r;
  }
  if (rc != CURLE_OK) {
    r.detail = std::string(curl_easy_strerror(rc)) + (err[0] ? std::string(": ") + err : "");
    r.outcome = SendResult::Outcome::retry;
    return r;
  }
  r.outcome = classify_http(status);
  r.detail = "HTTP " + std::to_string(status);
  return r;
}

std::string rfc5322_date(std::int64_t ms) {
  const std::time_t t = static_cast<std::time_t>(ms / 1000);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[64];
  std::strftime(buf, sizeof buf, "%a, %d %b %Y %H:%M:%S +0000", &tm);
  return buf;
}

}  // namespace

const char* to_string(SendResult::Outcome o) {
  switch (o) {
    case SendResult::Outcome::accepted:
      return "accepted";
    case SendResult::Outcome::retry:
      return "retry";
    case SendResult::Outcome::rejected:
      return "rejected";
  }
  return "retry";
}

SendResult::Outcome classify_http(long status) {
  if (status >= 200 && status < 300) return SendResult::Outcome::accepted;
  if (status == 408 || status == 425 || status == 429 || status >= 500 || status == 0)
    return SendResult::Outcome::retry;
  return SendResult::Outcome::rejected;  // 3xx (set the final URL) and the other 4xx
}

std::string webhook_body(const std::string& reservoir, const std::string& channel,
                         const Notification& n) {
  nlohmann::json j{{"reservoir", reservoir},
                   {"channel", channel},
                   {"id", n.key},
                   {"kind", to_string(n.kind)},
                   {"severity", to_string(n.severity)},
                   {"title", n.title},
                   {"message", n.message},
                   {"created_ms", n.created_ms}};
  if (n.alarm_id != 0) {
    j["alarm_id"] = n.alarm_id;
    j["code"] = n.code;
  }
  // Alarm text may quote bytes from outside (a payload): replaced, not thrown on.
  return j.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
}

BlynkEvent blynk_event(const Notification& n) {
  BlynkEvent e;
  switch (n.kind) {
    case Notification::Kind::raised:
    case Notification::Kind::repeat:
      e.code = n.code;
      break;
    case Notification::Kind::cleared:
      e.code = "alarm_cleared";
      break;
    case Notification::Kind::summary:
      e.code = "alert_summary";
      break;
    case Notification::Kind::test:
      e.code = "alert_test";
      break;
    case Notification::Kind::digest:
      e.code = "daily_digest";
      break;
  }
  e.description = one_line(n.title + ": " + n.message);
  if (e.description.size() > kBlynkDescriptionMax) {
    std::size_t cut = kBlynkDescriptionMax;
    // Back off continuation bytes (10xxxxxx) so no character is split.
    while (cut > 0 && (static_cast<unsigned char>(e.description[cut]) & 0xC0) == 0x80) --cut;
    e.description.resize(cut);
  }
  return e;
}

std::string email_message(const ChannelConfig& c, const std::string& reservoir,
                          const Notification& n, std::int64_t now_ms) {
  std::string to;
  for (const auto& a : c.to) to += (to.empty() ? "" : ", ") + a;
  char host[256] = "localhost";
  ::gethostname(host, sizeof host - 1);
  std::string host_part;
  for (const char ch : std::string(host))
    if (std::isalnum(static_cast<unsigned char>(ch)) || ch == '.' || ch == '-') host_part += ch;
  if (host_part.empty()) host_part = "localhost";
  std::string msg_id = reservoir + "." + c.name + "." + n.key + "." + std::to_string(n.created_ms);
  std::replace_if(
      msg_id.begin(), msg_id.end(),
      [](char ch) {
        return !(std::isalnum(static_cast<unsigned char>(ch)) || ch == '.' || ch == '-' ||
                 ch == '_');
      },
      '_');
  std::string m;
  m += "From: hydroctl " + reservoir + " <" + c.from + ">\r\n";
  m += "To: " + to + "\r\n";
  m += "Subject: " + one_line(n.title) + "\r\n";
  m += "Date: " + rfc5322_date(now_ms) + "\r\n";
  m += "Message-ID: <" + msg_id + "@" + host_part + ">\r\n";
  m += "MIME-Version: 1.0\r\n";
  m += "Content-Type: text/plain; charset=utf-8\r\n";
  m += "Content-Transfer-Encoding: 8bit\r\n";
  m += "\r\n";
  std::string body = n.message + "\n\nseverity: " + to_string(n.severity) + "\n";
  if (n.alarm_id != 0) body += "alarm: " + std::to_string(n.alarm_id) + " " + n.code + "\n";
  for (const char ch : body) {
    if (ch == '\r') continue;
    if (ch == '\n')
      m += "\r\n";
    else
      m += ch;
  }
  return m;
}

SendResult send_alert(const ChannelConfig& c, const std::string& reservoir, const Notification& n,
                      std::int64_t now_ms, int timeout_s) {
  init_curl_once();
  Curl curl;
  if (!curl.h) return {SendResult::Outcome::retry, "curl_easy_init failed"};
  curl_easy_setopt(curl.h, CURLOPT_TIMEOUT, static_cast<long>(timeout_s));
  curl_easy_setopt(curl.h, CURLOPT_CONNECTTIMEOUT, static_cast<long>(std::min(timeout_s, 10)));
  curl_easy_setopt(curl.h, CURLOPT_PROTOCOLS_STR, "http,https,smtp,smtps");
  if (!c.token.empty()) curl.header("Authorization: Bearer " + one_line(c.token));
  std::string body;
  switch (c.type) {
    case ChannelType::ntfy: {
      std::string url = c.url;
      if (!url.ends_with("/")) url += "/";
      url += c.topic;
      body = n.message;
      curl.header("Title: " + one_line(n.title));
      curl.header("Priority: " + std::to_string(ntfy_priority(n.severity)));
      curl.header("Tags: " + std::string(to_string(n.severity)) +
                  (n.code.empty() ? "" : "," + one_line(n.code)));
      curl.header("Content-Type: text/plain; charset=utf-8");
      curl_easy_setopt(curl.h, CURLOPT_URL, url.c_str());
      curl_easy_setopt(curl.h, CURLOPT_POSTFIELDS, body.c_str());
      curl_easy_setopt(curl.h, CURLOPT_POSTFIELDSIZE, static_cast<long>(body.size()));
      return run(curl, false);
    }
    case ChannelType::webhook:
      body = webhook_body(reservoir, c.name, n);
      curl.header("Content-Type: application/json");
      curl_easy_setopt(curl.h, CURLOPT_URL, c.url.c_str());
      curl_easy_setopt(curl.h, CURLOPT_POSTFIELDS, body.c_str());
      curl_easy_setopt(curl.h, CURLOPT_POSTFIELDSIZE, static_cast<long>(body.size()));
      return run(curl, false);
    case ChannelType::email: {
      body = email_message(c, reservoir, n, now_ms);
      Upload up{&body};
      curl_easy_setopt(curl.h, CURLOPT_URL, c.smtp_url.c_str());
      // smtp:// must upgrade with STARTTLS, so a password never crosses the
      // network in clear; only a loopback relay may stay plain.
      if (c.smtp_url.starts_with("smtp://"))
        curl_easy_setopt(curl.h, CURLOPT_USE_SSL,
                         loopback_host(c.smtp_url) ? CURLUSESSL_TRY : CURLUSESSL_ALL);
      if (!c.user.empty()) curl_easy_setopt(curl.h, CURLOPT_USERNAME, c.user.c_str());
      if (!c.password.empty()) curl_easy_setopt(curl.h, CURLOPT_PASSWORD, c.password.c_str());
      const std::string from = "<" + c.from + ">";
      curl_easy_setopt(curl.h, CURLOPT_MAIL_FROM, from.c_str());
      for (const auto& a : c.to) curl.rcpt = curl_slist_append(curl.rcpt, ("<" + a + ">").c_str());
      curl_easy_setopt(curl.h, CURLOPT_MAIL_RCPT, curl.rcpt);
      curl_easy_setopt(curl.h, CURLOPT_READFUNCTION, read_upload);
      curl_easy_setopt(curl.h, CURLOPT_READDATA, &up);
      curl_easy_setopt(curl.h, CURLOPT_UPLOAD, 1L);
      return run(curl, true);
    }
    case ChannelType::blynk:
      break;
  }
  return {SendResult::Outcome::rejected, "blynk is sent through the Blynk link, not here"};
}

}  // namespace hydro::alerts

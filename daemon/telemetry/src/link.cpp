#include "link.hpp"

#include <boost/asio/post.hpp>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>
#include <deque>
#include <mutex>
#include <utility>
#include <vector>

namespace hydro::telemetry::detail {
namespace {

// MQTT 3.1.1 CONNACK return codes, as paho reports them in a failed connect.
std::string connect_error(int rc) {
  switch (rc) {
    case 1: return "broker refused the connection: unacceptable protocol version";
    case 2: return "broker refused the connection: client id rejected";
    case 3: return "broker refused the connection: server unavailable";
    case 4: return "broker refused the connection: bad user name or password";
    case 5: return "broker refused the connection: not authorized (check user name and password)";
    default: break;
  }
  std::string s = mqtt::exception::error_str(rc);
  return s.empty() ? "error " + std::to_string(rc) : s;
}

}  // namespace

// Runs on paho's threads: it only posts into the io_context, and only while
// the Link is alive.
class Link::Callback : public mqtt::callback, public mqtt::iaction_listener {
 public:
  Callback(boost::asio::io_context& io, std::weak_ptr<Link> link) : io_(io), link_(std::move(link)) {}

  template <class F>
  void post(F f) {
    boost::asio::post(io_, [w = link_, f = std::move(f)] {
      if (auto l = w.lock(); l && !l->stopping_) f(*l);
    });
  }
  void connection_lost(const std::string& cause) override {
    post([cause](Link& l) { l.on_lost(cause); });
  }
  // Messages wait in a bounded inbox and the loop takes a few a turn: a
  // flood (1,500 queued commands) posted one handler each, and Asio runs
  // every ready handler before it looks at its timers again, so the loop's
  // PINGs and the control socket waited for all of them.
  void message_arrived(mqtt::const_message_ptr msg) override {
    bool schedule = false;
    {
      std::lock_guard lk(mu_);
      if (inbox_.size() >= kMaxInbox) {
        ++overflowed_;
        return;
      }
      inbox_.push_back({msg->get_topic(), msg->to_string(), msg->is_retained()});
      schedule = !drain_posted_;
      drain_posted_ = true;
    }
    if (schedule) post([this](Link& l) { drain(l); });
  }
  // paho calls it when a QoS>0 message is acknowledged or has failed; either
  // way it no longer waits in the buffer.
  void delivery_complete(mqtt::delivery_token_ptr tok) override {
    post([tok = std::move(tok)](Link& l) { l.bounded_.erase(tok); });
  }
  void on_success(const mqtt::token&) override {
    post([](Link& l) { l.on_connect_result(true, 0); });
  }
  void on_failure(const mqtt::token& tok) override {
    post([rc = tok.get_return_code()](Link& l) { l.on_connect_result(false, rc); });
  }

  static constexpr std::size_t kPerTurn = 8;
  static constexpr std::size_t kMaxInbox = 1000;

 private:
  struct Message {
    std::string topic, payload;
    bool retained;
  };
  // On the loop: up to kPerTurn messages, then the rest in a later turn.
  void drain(Link& l) {
    std::vector<Message> batch;
    std::int64_t overflowed = 0;
    bool more = false;  // then this chain posts the next drain, and only it
    {
      std::lock_guard lk(mu_);
      while (!inbox_.empty() && batch.size() < kPerTurn) {
        batch.push_back(std::move(inbox_.front()));
        inbox_.pop_front();
      }
      overflowed = std::exchange(overflowed_, 0);
      more = drain_posted_ = !inbox_.empty();
    }
    if (overflowed > 0)
      l.set_error(std::to_string(overflowed) + " incoming messages dropped: " +
                  std::to_string(kMaxInbox) + " were already waiting");
    for (auto& m : batch)
      if (l.handlers_.message && !l.stopping_) l.handlers_.message(m.topic, m.payload, m.retained);
    if (more) post([this](Link& next) { drain(next); });
  }

  boost::asio::io_context& io_;
  std::weak_ptr<Link> link_;
  std::mutex mu_;
  std::deque<Message> inbox_;
  std::int64_t overflowed_ = 0;
  bool drain_posted_ = false;
};

std::shared_ptr<Link> Link::create(boost::asio::io_context& io, Options opts, Handlers h) {
  std::shared_ptr<Link> l(new Link(io, std::move(opts), std::move(h)));
  l->callback_ = std::make_unique<Callback>(io, l);
  mqtt::create_options co(MQTTVERSION_3_1_1);
  if (l->opts_.persist_dir) {
    std::filesystem::create_directories(*l->opts_.persist_dir);
    std::filesystem::permissions(*l->opts_.persist_dir, std::filesystem::perms::owner_all,
                                 std::filesystem::perm_options::replace);
    co.set_send_while_disconnected(true, true);
    co.set_max_buffered_messages(l->opts_.paho_limit);
    // paho's delete-oldest evicts whatever is queued (availability, discovery
    // and events alike), so when full it must refuse instead.
    co.set_delete_oldest_messages(false);
    co.set_restore_messages(true);
    l->client_ = std::make_unique<mqtt::async_client>(l->server_, l->opts_.conn.client_id, co,
                                                      l->opts_.persist_dir->string());
  } else {
    l->client_ = std::make_unique<mqtt::async_client>(l->server_, l->opts_.conn.client_id, co,
                                                      nullptr);
  }
  l->client_->set_callback(*l->callback_);
  return l;
}

Link::Link(boost::asio::io_context& io, Options opts, Handlers h)
    : io_(io),
      opts_(std::move(opts)),
      handlers_(std::move(h)),
      server_(opts_.conn.url),
      retry_timer_(io),
      backoff_s_(opts_.conn.reconnect_min_s) {}

Link::~Link() {
  stopping_ = true;
  retry_timer_.cancel();
}

void Link::start() {
  if (started_) return;
  started_ = true;
  connect();
}

void Link::connect() {
  if (stopping_ || connecting_ || connected_) return;
  if (!connect_opts_) connect_opts_ = std::make_unique<mqtt::connect_options>(make_connect_options());
  connect_opts_->set_servers(std::make_shared<mqtt::string_collection>(server_));
  connecting_ = true;
  try {
    client_->connect(*connect_opts_, nullptr, *callback_);
  } catch (const mqtt::exception& e) {
    connecting_ = false;
    set_error("connect to " + server_ + " failed: " + e.what());
    schedule_reconnect();
  }
}

// Kept for the client's lifetime: paho refers to it while connecting.
mqtt::connect_options Link::make_connect_options() const {
  const auto& c = opts_.conn;
  mqtt::connect_options co;
  co.set_mqtt_version(MQTTVERSION_3_1_1);
  co.set_clean_session(!opts_.persist_dir.has_value());
  co.set_keep_alive_interval(c.keepalive_s);
  co.set_connect_timeout(10);
  co.set_automatic_reconnect(false);  // our own backoff also covers the first connect
  co.set_max_inflight(100);
  if (!c.username.empty()) co.set_user_name(c.username);
  if (!c.password.empty()) co.set_password(c.password);
  // TLS options are set even for tcp:// so a redirect to ssl:// just works;
  // paho uses them only for ssl:// servers.
  mqtt::ssl_options so;
  if (!c.tls.ca_file.empty()) so.set_trust_store(c.tls.ca_file);
  if (!c.tls.cert_file.empty()) {
    so.set_key_store(c.tls.cert_file);
    so.set_private_key(c.tls.key_file);
  }
  so.set_enable_server_cert_auth(!c.tls.insecure);
  so.set_verify(!c.tls.insecure);
  co.set_ssl(std::move(so));
  if (opts_.will) co.set_will_message(*opts_.will);
  return co;
}

void Link::on_connect_result(bool ok, int rc) {
  if (!connecting_) return;  // paho may report one connect twice
  connecting_ = false;
  if (!ok) {
    std::string e = "connect to " + server_ + " failed: " + connect_error(rc);
    // paho's TLS error callback keeps a pointer into options it copies, so
    // instead of OpenSSL's text we name the likely causes.
    if (rc == MQTTASYNC_FAILURE && server_.rfind("ssl://", 0) == 0)
      e += " (TLS handshake failed: is the broker certificate signed by tls.ca_file and issued for this host name?)";
    set_error(std::move(e));
    schedule_reconnect();
    return;
  }
  connected_ = true;
  ++connects_;
  backoff_s_ = opts_.conn.reconnect_min_s;
  spdlog::info("{}: connected to {}", opts_.name, server_);
  if (handlers_.connected) handlers_.connected();
}

void Link::on_lost(const std::string& cause) {
  if (!connected_) return;
  connected_ = false;
  set_error("connection to " + server_ + " lost" + (cause.empty() ? "" : ": " + cause));
  schedule_reconnect();
}

void Link::schedule_reconnect() {
  if (stopping_) return;
  const int delay = backoff_s_;
  backoff_s_ = std::min(backoff_s_ * 2, opts_.conn.reconnect_max_s);
  spdlog::info("{}: reconnecting in {} s", opts_.name, delay);
  retry_timer_.expires_after(std::chrono::seconds(delay));
  retry_timer_.async_wait([w = weak_from_this()](const boost::system::error_code& ec) {
    if (auto l = w.lock(); l && !ec) l->connect();
  });
}

void Link::set_error(std::string e) {
  spdlog::warn("{}: {}", opts_.name, e);
  last_error_ = std::move(e);
}

bool Link::publish(const std::string& topic, const std::string& payload, int qos, bool retain) {
  return send(topic, payload, qos, retain) != nullptr;
}

bool Link::publish_bounded(const std::string& topic, const std::string& payload) {
  bool full = bounded_.size() >= static_cast<std::size_t>(opts_.buffer_limit);
  if (!full) {
    if (auto tok = send(topic, payload, 1, false, &full)) {
      bounded_.insert(std::move(tok));
      return true;
    }
  }
  if (full) count_drop();
  return false;
}

mqtt::delivery_token_ptr Link::send(const std::string& topic, const std::string& payload, int qos,
                                    bool retain, bool* full) {
  if (!connected_ && !opts_.persist_dir) return nullptr;
  try {
    return client_->publish(topic, payload.data(), payload.size(), qos, retain);
  } catch (const mqtt::exception& e) {
    if (full && e.get_return_code() == MQTTASYNC_MAX_BUFFERED_MESSAGES) *full = true;
    else set_error("publish to " + topic + " failed: " + e.what());
    return nullptr;
  }
}

void Link::count_drop() {
  ++dropped_;
  if (dropped_ == 1 || dropped_ % 100 == 0)
    spdlog::warn("{}: offline buffer full ({} events): the newest are not buffered, {} dropped so far "
                 "(the history database keeps them)",
                 opts_.name, opts_.buffer_limit, dropped_);
}

void Link::subscribe(const std::string& filter, int qos) {
  try {
    client_->subscribe(filter, qos);
  } catch (const mqtt::exception& e) {
    set_error("subscribe to " + filter + " failed: " + e.what());
  }
}

void Link::redirect(const std::string& url) {
  spdlog::info("{}: redirected from {} to {}", opts_.name, server_, url);
  server_ = url;
  backoff_s_ = opts_.conn.reconnect_min_s;
  if (connected_) {
    connected_ = false;
    try {
      client_->disconnect(0);
    } catch (const mqtt::exception&) {
      // Already gone: the reconnect below is all we need.
    }
  }
  retry_timer_.cancel();
  // Give paho a moment to finish the disconnect before connecting again.
  retry_timer_.expires_after(std::chrono::milliseconds(200));
  retry_timer_.async_wait([w = weak_from_this()](const boost::system::error_code& ec) {
    if (auto l = w.lock(); l && !ec) l->connect();
  });
}

void Link::stop(std::optional<mqtt::message> last) {
  if (stopping_) return;
  stopping_ = true;
  retry_timer_.cancel();
  if (!connected_) return;
  try {
    if (last) client_->publish(std::make_shared<mqtt::message>(*last))->wait_for(std::chrono::seconds(1));
    client_->disconnect(std::chrono::milliseconds(1000))->wait_for(std::chrono::milliseconds(1500));
  } catch (const mqtt::exception& e) {
    spdlog::warn("{}: disconnect: {}", opts_.name, e.what());
  }
  connected_ = false;
}

nlohmann::json Link::health() const {
  return {{"connected", connected_},
          {"server", server_},
          {"last_error", last_error_.empty() ? nlohmann::json() : nlohmann::json(last_error_)},
          {"buffered", bounded_.size()},
          {"dropped", dropped_},
          {"connects", connects_}};
}

}  // namespace hydro::telemetry::detail

#include "hydro/app/executor.hpp"

#include <spdlog/spdlog.h>

#include "hydro/history/read.hpp"
#include "record.hpp"

namespace hydro::app {

using nlohmann::json;
using std::chrono::steady_clock;

namespace {
json opt(const std::optional<double>& v) { return v ? json(*v) : json(); }
}  // namespace

json dose_json(const core::SendPulse& p) {
  return {{"dose_id", p.dose_id},
          {"pump", core::to_string(p.pump)},
          {"pulse_ms", p.pulse_ms},
          {"volume_ml", p.volume_ml},
          {"reason", p.reason},
          {"bottle_remaining_ml", opt(p.bottle_remaining_ml)},
          {"bottle_days_left", opt(p.bottle_days_left)}};
}

Executor::Executor(core::Controller& controller, link::PulsePort& link, history::Journal& journal,
                   Clock clock)
    : controller_(controller), link_(link), journal_(journal), clock_(std::move(clock)) {}

void Executor::apply(const core::Actions& actions,
                     std::optional<steady_clock::time_point> reading_arrived) {
  if (reading_arrived) reading_arrived_ = reading_arrived;
  // The core has already counted a planned dose in its totals: they must be
  // durable before the PULSE leaves, so a crash cannot forget it.
  save_state_if_changed();
  bool status_changed = false;
  for (const auto& action : actions) status_changed = apply_one(action) || status_changed;
  save_state_if_changed();
  if (reading_arrived) reading_arrived_.reset();
  if (status_changed && status_changed_) status_changed_();
}

// True when the action changes the status line.
bool Executor::apply_one(const core::Action& action) {
  const auto wall_ms = clock_().wall_ms;
  if (const auto* p = std::get_if<core::SendPulse>(&action)) {
    send_pulse(*p);
  } else if (const auto* s = std::get_if<core::SendStop>(&action)) {
    spdlog::info("STOP: {}", s->reason);
    link_.stop_all([](link::Result<link::Done> r) {
      if (!r) spdlog::warn("STOP not confirmed: {}", r.error().message);
    });
    interrupt_running("stopped: " + s->reason);
  } else if (const auto* a = std::get_if<core::AlarmRaised>(&action)) {
    spdlog::warn("alarm {} raised: {}: {}", a->alarm_id, a->code, a->message);
    record("alarm", [&] { journal_.alarm_raised(a->alarm_id, a->code, a->message, wall_ms); });
    emit({{"type", "alarm_raised"}, {"alarm_id", a->alarm_id}, {"code", a->code},
          {"message", a->message}});
    return true;
  } else if (const auto* c = std::get_if<core::AlarmCleared>(&action)) {
    spdlog::info("alarm {} cleared: {}", c->alarm_id, c->code);
    record("alarm", [&] { journal_.alarm_cleared(c->alarm_id, wall_ms, "condition cleared"); });
    emit({{"type", "alarm_cleared"}, {"alarm_id", c->alarm_id}, {"code", c->code}});
    return true;
  } else if (const auto* e = std::get_if<core::CycleEvent>(&action)) {
    const char* from = core::to_string(e->from);
    const char* to = core::to_string(e->to);
    spdlog::info("cycle: {} -> {} ({})", from, to, e->detail);
    record("cycle", [&] { journal_.cycle_event(wall_ms, from, to, e->detail); });
    emit({{"type", "cycle"}, {"from", from}, {"to", to}, {"detail", e->detail}});
    return true;
  } else if (const auto* f = std::get_if<core::FillStarted>(&action)) {
    record("fill", [&] { fill_id_ = journal_.fill_started(wall_ms, f->volume_l, f->reason); });
    emit({{"type", "fill_started"}, {"volume_l", f->volume_l ? json(*f->volume_l) : json()},
          {"reason", f->reason}});
  } else if (const auto* ff = std::get_if<core::FillFinished>(&action)) {
    const char* outcome = core::to_string(ff->outcome);
    if (fill_id_)
      record("fill", [&] { journal_.fill_finished(*fill_id_, wall_ms, ff->volume_l, outcome); });
    fill_id_.reset();
    emit({{"type", "fill_finished"}, {"volume_l", ff->volume_l ? json(*ff->volume_l) : json()},
          {"outcome", outcome}, {"detail", ff->detail}});
  } else if (const auto* b = std::get_if<core::BottleEvent>(&action)) {
    spdlog::info("bottle {} {}: {:g} mL", core::to_string(b->pump), core::to_string(b->change),
                 b->size_ml);
    emit({{"type", "bottle"}, {"pump", core::to_string(b->pump)},
          {"action", core::to_string(b->change)}, {"size_ml", b->size_ml},
          {"remaining_ml", b->size_ml}, {"use_ml_per_day", opt(b->use_ml_per_day)},
          {"days_left", opt(b->days_left)}});
    return true;
  }
  return false;
}

void Executor::send_pulse(const core::SendPulse& pulse) {
  history::DoseRecord rec;
  rec.id = pulse.dose_id;
  rec.pump = core::to_string(pulse.pump);
  rec.pulse_ms = pulse.pulse_ms;
  rec.volume_ml = pulse.volume_ml;
  rec.reason = pulse.reason;
  rec.created_ms = clock_().wall_ms;
  recording_.push_back({pulse.dose_id, {}});
  journal_.dose_pending(rec, [this, pulse, arrived = reading_arrived_](std::string error) {
    recorded(pulse, error, arrived);
  });
}

// The dose's record is durable (or could not be written): only now may its
// PULSE leave, unless a STOP or the link's loss came in the meantime.
void Executor::recorded(const core::SendPulse& pulse, const std::string& error,
                        std::optional<steady_clock::time_point> arrived) {
  std::string cancelled;
  std::erase_if(recording_, [&](const Recording& r) {
    if (r.dose_id != pulse.dose_id) return false;
    cancelled = r.cancelled;
    return true;
  });
  if (!error.empty()) {
    // No record, no dose: a crash now would leave a dose nobody knows of.
    spdlog::error("history: dose pending: {}", error);
    refuse(pulse, "cannot record the dose in history: " + error,
           core::Controller::Refusal::daemon);
    return;
  }
  if (!cancelled.empty()) {
    spdlog::info("PULSE {} {} ms not sent: {}", core::to_string(pulse.pump), pulse.pulse_ms,
                 cancelled);
    record("dose rejected",
           [&] { journal_.dose_rejected(pulse.dose_id, clock_().wall_ms, cancelled); });
    dose_finished(pulse, "rejected", cancelled);
    refuse(pulse, cancelled, core::Controller::Refusal::cancelled);
    return;
  }
  spdlog::info("PULSE {} {} ms ({:.2f} ml): {}", core::to_string(pulse.pump), pulse.pulse_ms,
               pulse.volume_ml, pulse.reason);
  link_.pulse(core::channel(pulse.pump), pulse.pulse_ms,
              [this, pulse](link::Result<link::PulseReply> r) { pulse_result(pulse, r); });
  if (arrived) {
    const auto ms =
        std::chrono::duration<double, std::milli>(steady_clock::now() - *arrived).count();
    last_reading_to_pulse_ms_ = ms;
    spdlog::debug("reading -> PULSE written: {:.3f} ms", ms);
  }
}

void Executor::refuse(const core::SendPulse& pulse, const std::string& why,
                      core::Controller::Refusal by) {
  settle(pulse.dose_id, {Fate::Kind::refused, why});
  apply(controller_.on_pulse_rejected(clock_(), pulse.dose_id, why, by));
}

void Executor::on_settled(std::int64_t dose_id, Settled done) {
  settled_.emplace_back(dose_id, std::move(done));
}

void Executor::settle(std::int64_t dose_id, const Fate& fate) {
  for (auto it = settled_.begin(); it != settled_.end(); ++it) {
    if (it->first != dose_id) continue;
    auto done = std::move(it->second);
    settled_.erase(it);
    done(fate);
    return;
  }
}

void Executor::pulse_result(const core::SendPulse& pulse, const link::Result<link::PulseReply>& r) {
  const auto n = clock_();
  if (r) {
    record("dose sent", [&] { journal_.dose_sent(pulse.dose_id, n.wall_ms); });
    running_[core::index(pulse.pump)] = pulse;
    settle(pulse.dose_id, {Fate::Kind::running, {}});
    json event = dose_json(pulse);
    event["type"] = "dose_started";
    emit(std::move(event));
    apply(controller_.on_pulse_accepted(n, pulse.dose_id));
    return;
  }
  const auto& err = r.error();
  const auto pump = core::to_string(pulse.pump);
  if (err.maybe_executed) {
    // The frame went out and the reply was lost: it may have run in full,
    // so it stays counted. The link going down is reported separately.
    spdlog::warn("PULSE {} {} ms: outcome unknown ({}); counted as dosed", pump, pulse.pulse_ms,
                 err.message);
    record("dose interrupted",
           [&] { journal_.dose_interrupted(pulse.dose_id, n.wall_ms, err.message); });
    dose_finished(pulse, "interrupted", err.message);
    settle(pulse.dose_id, {Fate::Kind::unknown, err.message});
    return;
  }
  spdlog::warn("PULSE {} {} ms rejected: {}", pump, pulse.pulse_ms, err.message);
  record("dose rejected", [&] { journal_.dose_rejected(pulse.dose_id, n.wall_ms, err.message); });
  dose_finished(pulse, "rejected", err.message);
  if (err.code == "failsafe" && failsafe_refusal_) failsafe_refusal_();
  refuse(pulse, err.message, core::Controller::Refusal::firmware);
}

void Executor::pulse_done(core::Pump pump, int pulse_ms, core::Controller::DoneEnd end) {
  if (auto& running = running_[core::index(pump)]) {
    const auto dose = *running;
    running.reset();
    record("dose done", [&] { journal_.dose_done(dose.dose_id, clock_().wall_ms); });
    // The firmware's count of ms, which a STOP may have cut short.
    auto reported = dose;
    reported.pulse_ms = pulse_ms;
    dose_finished(reported, "done", "");
  }
  apply(controller_.on_pulse_done(clock_(), pump, pulse_ms, end));
}

void Executor::interrupt_running(const std::string& why) {
  cancel_recording(why);
  for (auto& running : running_) {
    if (!running) continue;
    const auto dose = *running;
    running.reset();
    record("dose interrupted",
           [&] { journal_.dose_interrupted(dose.dose_id, clock_().wall_ms, why); });
    dose_finished(dose, "interrupted", why);
  }
}

void Executor::cancel_recording(const std::string& why) {
  for (auto& r : recording_)
    if (r.cancelled.empty()) r.cancelled = why;
}

void Executor::dose_finished(const core::SendPulse& pulse, const char* outcome,
                             const std::string& error) {
  json event = {{"type", "dose_finished"},
                {"dose_id", pulse.dose_id},
                {"pump", core::to_string(pulse.pump)},
                {"pulse_ms", pulse.pulse_ms},
                {"outcome", outcome}};
  if (!error.empty()) event["error"] = error;
  emit(std::move(event));
}

void Executor::emit(json event) {
  if (event_seen_) event_seen_(event);
  json stored;
  if (!record("event", [&] { stored = journal_.append_event(clock_().wall_ms, std::move(event)); }))
    return;
  if (publish_ && handed_seq_ && publish_(stored)) mark_handed(stored);
}

void Executor::mark_handed(const json& event) {
  handed_seq_ = event["seq"].get<std::int64_t>();
  record("mqtt event seq", [&] { journal_.save_state(kMqttHandedKey, *handed_seq_); });
}

// One handed over and then killed before its mark is saved is sent twice;
// QoS 1 is at-least-once anyway and consumers dedupe on seq (docs/mqtt.md).
void Executor::publish_from(Publish publish, std::int64_t handed_seq) {
  publish_ = std::move(publish);
  handed_seq_ = handed_seq;
  for (;;) {
    const auto batch = journal_.events_after(*handed_seq_, 500);
    if (batch.empty()) return;
    for (const auto& e : batch) {
      if (!publish_(e)) return;  // buffer full: counted as dropped
      mark_handed(e);
    }
  }
}

void Executor::save_state_if_changed() {
  const auto rev = controller_.persistent_revision();
  if (saved_revision_ == rev) return;
  if (record("save state", [&] {
        journal_.save_state(history::kCoreStateKey, core::to_json(controller_.persistent()));
      }))
    saved_revision_ = rev;
}

}  // namespace hydro::app

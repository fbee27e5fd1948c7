// The chain's set-up jobs: bring-up and its read-back verification, torque
// on and off, reboot (the recovery after any failure), baud moves and
// scans, run as one transaction per step between the cycle's exchanges
// (chain_plan.h says what each job does). Results wait in take_result().
// Context: the control cycle (cycle_collect/cycle_send drive the steps);
// start_job() and the result are the control side's. Never blocks.
#include "chain.h"

#include <string.h>

#include "chain_plan.h"
#include "link_text.h"

using hostlink::TextBuf;
using namespace chain_plan;
using namespace dxl::xh430;

namespace {

const char* job_name(uint8_t job) {
  switch (job) {
    case JOB_BRINGUP: return "bring-up";
    case JOB_TORQUE_ON: return "torque on";
    case JOB_TORQUE_OFF: return "torque off";
    case JOB_REBOOT: return "reboot";
    case JOB_BAUD: return "baud";
    case JOB_SCAN: return "scan";
    default: return "job";
  }
}

const char* channel_name(uint8_t ch) {
  static const char* const names[PERSEUS_CHANNELS] = {"R0", "R1", "R2", "gripper"};
  return ch < PERSEUS_CHANNELS ? names[ch] : "?";
}

const char* reply_problem(const dxl::Reply& r) {
  switch (r.status) {
    case dxl::REPLY_TIMEOUT: return "no reply";
    case dxl::REPLY_CRC_ERROR: return "corrupt reply (CRC)";
    case dxl::REPLY_MALFORMED: return "malformed reply";
    case dxl::REPLY_SERVO_ERROR: return "servo refused";
    default: return "failed";
  }
}

}  // namespace

// Worked out when a Firmware Version changes, not every cycle.
uint8_t Chain::find_slow_channel() const {
  uint8_t slow = PERSEUS_CHANNELS;
  for (uint8_t i = 0; i < PERSEUS_CHANNELS; ++i)
    if (firmware_[i] < dxl::xh430::FAST_SYNC_READ_MIN_FIRMWARE &&
        (slow == PERSEUS_CHANNELS || firmware_[i] < firmware_[slow]))
      slow = i;
  return slow;
}

bool Chain::start_job(ChainJobKind kind, uint32_t arg, uint8_t id) {
  if (job_ != JOB_NONE || plan_of(kind) == nullptr) return false;
  if (kind == JOB_TORQUE_ON && !online_) return false;  // never torque on an unchecked chain
  job_ = kind;
  plan_ = kind;
  touched_ = false;
  // the configuration is rewritten (or the bus searched): not online until
  // the bring-up has read every value back
  if (kind == JOB_BRINGUP || kind == JOB_REBOOT || kind == JOB_SCAN) {
    was_online_ = online_ && kind == JOB_SCAN;
    online_ = false;
  }
  job_arg_ = arg;
  job_id_ = id;
  step_ = 0;
  sub_ = 0;
  item_ = 0;
  in_flight_ = false;
  retries_ = 0;
  waiting_ = false;
  hit_count_ = kind == JOB_SCAN ? 0 : hit_count_;
  return true;
}

bool Chain::take_result(ChainJobResult* r) {
  if (!result_ready_) return false;
  *r = result_;
  result_ready_ = false;
  return true;
}

uint8_t Chain::scan_hits(const ChainScanHit** hits) const {
  *hits = hits_;
  return hit_count_;
}

void Chain::job_finish(bool ok, uint8_t id, const char* text) {
  // A configuration job that failed on the bus leaves the chain in a state
  // nobody checked (half configured, at another rate): offline until a
  // bring-up (`reboot`) has configured and read back every actuator. A
  // failed torque on/off changed no configuration (and every torque on
  // reads it all back first).
  if (!ok && touched_ && (job_ == JOB_BRINGUP || job_ == JOB_REBOOT || job_ == JOB_BAUD)) online_ = false;
  result_.kind = job_;
  result_.ok = ok;
  result_.offline = !online_;
  result_.failed_id = id;
  TextBuf msg(result_.message, sizeof result_.message);
  msg.add(job_name(job_)).add(": ").add(text);
  result_ready_ = true;
  job_ = JOB_NONE;
  in_flight_ = false;
  waiting_ = false;
}

// Starts the current step's next transaction; returns true if the step
// finished without one (so the caller moves straight on).
bool Chain::job_step_start(uint32_t now_us) {
  const Step& s = plan_of(plan_)[step_];
  // Steps that act on every actuator, or on one if the job names it.
  bool one = job_id_ != 0;
  uint8_t count = PERSEUS_CHANNELS;
  switch (s.op) {
    case OP_END:
      job_finish(true, 0, "done");
      return false;
    case OP_WAIT:
      wait_until_us_ = now_us + static_cast<uint32_t>(s.value) * 1000u;
      waiting_ = true;
      ++step_;
      return false;
    case OP_CHECK_BAUD: {
      uint32_t old_baud = port_.baud();
      char text[64];
      if (dxl::baud_register(job_arg_) < 0) {
        TextBuf(text, sizeof text).add_u32(job_arg_).add(" is not a Dynamixel baud rate");
        job_finish(false, 0, text);
        return false;
      }
      if (!port_.set_baud(job_arg_)) {
        port_.set_baud(old_baud);
        TextBuf(text, sizeof text).add("this board cannot run the bus at ").add_u32(job_arg_).add(" baud");
        job_finish(false, 0, text);
        return false;
      }
      port_.set_baud(old_baud);
      ++step_;
      return true;
    }
    case OP_SET_PORT_BAUD:
      if (!port_.set_baud(job_arg_)) {
        char text[48];
        TextBuf(text, sizeof text).add("the port cannot run at ").add_u32(job_arg_).add(" baud");
        job_finish(false, 0, text);
        return false;
      }
      cfg_.baud = job_arg_;
      port_.discard_input();
      ++step_;
      return true;
    case OP_MARK_TORQUE_ON:
      torque_ = true;
      ++step_;
      return true;
    case OP_MARK_TORQUE_OFF:
      torque_ = false;
      ++step_;
      return true;
    case OP_MARK_ONLINE:
      online_ = true;
      // every actuator has just answered: silence from before counts no more
      memset(silent_, 0, sizeof silent_);
      ++step_;
      return true;
    case OP_BRINGUP:
      plan_ = JOB_BRINGUP;
      step_ = 0;
      sub_ = 0;
      item_ = 0;
      retries_ = 0;
      return true;
    case OP_READ_PRESENT:
      touched_ = true;
      if (!master_.start_sync_read(PRESENT_POSITION, cfg_.ids, PERSEUS_CHANNELS)) {
        job_finish(false, 0, "bus busy");
        return false;
      }
      in_flight_ = true;
      return false;
    case OP_SCAN: {
      uint8_t baud_index = sub_ / PERSEUS_SCAN_MAX_ID;
      uint8_t id = static_cast<uint8_t>(sub_ % PERSEUS_SCAN_MAX_ID + 1);
      if (baud_index >= kScanBaudCount) {
        port_.set_baud(cfg_.baud);
        port_.discard_input();
        // still online only if every configured actuator answered where it should
        online_ = was_online_ && scan_found_all();
        if (online_) memset(silent_, 0, sizeof silent_);  // every one of them answered the scan
        ++step_;
        sub_ = 0;
        return true;
      }
      if (id == 1) {
        if (!port_.set_baud(kScanBauds[baud_index])) {
          // a rate this board cannot make: skip it rather than ping at the old one
          sub_ = static_cast<uint8_t>((baud_index + 1) * PERSEUS_SCAN_MAX_ID);
          return true;
        }
        port_.discard_input();
      }
      touched_ = true;
      if (!master_.start_ping(id)) {
        job_finish(false, 0, "bus busy");
        return false;
      }
      in_flight_ = true;
      return false;
    }
    default:
      break;
  }
  // per-actuator transaction
  if (sub_ >= count) {
    sub_ = 0;
    // the settings one entry at a time, each to every actuator
    if (s.op == OP_WRITE_SETTINGS && ++item_ < kSettingCount) return true;
    // the read-back one block at a time, each from every actuator
    if (s.op == OP_VERIFY && ++item_ < kVerifyBlockCount) return true;
    item_ = 0;
    ++step_;
    return true;
  }
  uint8_t ch = sub_;
  if (one && cfg_.ids[ch] != job_id_) {
    ++sub_;
    return true;
  }
  uint8_t id = cfg_.ids[ch];
  bool started = false;
  switch (s.op) {
    case OP_PING_CHECK:
      started = master_.start_ping(id);
      break;
    case OP_REBOOT:
      started = master_.start_reboot(id);
      break;
    case OP_GOAL_FROM_PRESENT:
      started = master_.start_write(id, GOAL_POSITION, to_bus(ch, present_[ch]));
      break;
    case OP_VERIFY:
      started = master_.start_read(id, kVerifyBlocks[item_].first, kVerifyBlocks[item_].len);
      break;
    case OP_WRITE:
    case OP_WRITE_LENIENT:
    case OP_WRITE_SETTINGS:
      started = master_.start_write(id, *entry_of(s, item_), value_for(ch, plan_value_of(s, item_)));
      break;
    default:
      job_finish(false, 0, "bad plan");
      return false;
  }
  touched_ = true;
  if (!started) {
    char text[80];
    TextBuf t(text, sizeof text);
    t.add("could not send to ID ").add_u32(id);
    // a value the entry cannot hold (a configuration out of range) says which
    if (master_.last_error() == dxl::ERR_VALUE_RANGE && entry_of(s, item_))
      t.add(": ").add(entry_of(s, item_)->name).add(" := ").add_i32(value_for(ch, plan_value_of(s, item_)))
          .add(" does not fit");
    job_finish(false, id, text);
    return false;
  }
  in_flight_ = true;
  return false;
}

// Index of the bring-up plan's first ping (also after a reboot's wait).
uint16_t Chain::first_ping_step() const {
  const Step* plan = plan_of(plan_);
  if (plan_ != JOB_BRINGUP) return 0xFFFF;
  for (uint16_t i = 0; plan[i].op != OP_END; ++i)
    if (plan[i].op == OP_PING_CHECK) return i;
  return 0xFFFF;
}

// Reads the result of the transaction the current step started.
void Chain::job_step_done(uint32_t now_us) {
  const Step& s = plan_of(plan_)[step_];
  if (s.op == OP_READ_PRESENT) {
    if (!master_.all_ok() && retries_ < PERSEUS_JOB_RETRIES) {
      ++retries_;
      return;
    }
    retries_ = 0;
    for (uint8_t i = 0; i < master_.reply_count() && i < PERSEUS_CHANNELS; ++i) {
      const dxl::Reply& r = master_.reply(i);
      if (r.status != dxl::REPLY_OK) {
        char text[64];
        TextBuf(text, sizeof text).add("ID ").add_u32(cfg_.ids[i]).add(" (").add(channel_name(i)).add("): ")
            .add(reply_problem(r)).add(" reading its position");
        job_finish(false, cfg_.ids[i], text);
        return;
      }
      present_[i] = to_file(i, r.value(PRESENT_POSITION));
      seen_[i] = true;
      read_ok_[i] = true;
      misses_[i] = 0;
      corrupt_[i] = 0;
      miss_units_[i] = 0;
      corrupt_units_[i] = 0;
      error_[i] = r.error;
    }
    fresh_ = true;
    ++step_;
    return;
  }
  if (s.op == OP_SCAN) {
    const dxl::Reply& r = master_.reply(0);
    if (r.status == dxl::REPLY_OK && hit_count_ < PERSEUS_SCAN_SLOTS && r.len >= 3) {
      ChainScanHit& h = hits_[hit_count_++];
      h.id = r.id;
      h.baud = kScanBauds[sub_ / PERSEUS_SCAN_MAX_ID];
      h.model = static_cast<uint16_t>(r.data[0] | (r.data[1] << 8));
      h.firmware = r.data[2];
    }
    ++sub_;
    return;
  }
  uint8_t ch = sub_;
  const dxl::Reply& r = master_.reply(0);
  uint8_t id = cfg_.ids[ch];
  bool ok = r.status == dxl::REPLY_OK;
  if (s.op == OP_REBOOT) ok = true;  // it restarts; the ping after the wait proves it
  if (s.op == OP_WRITE_LENIENT && r.status == dxl::REPLY_TIMEOUT) ok = true;
  // a lost or garbled reply is retried: one bad packet must not fail a job
  if (!ok && r.status != dxl::REPLY_SERVO_ERROR && retries_ < PERSEUS_JOB_RETRIES) {
    ++retries_;
    return;
  }
  // The first ping of a bring-up waits for actuators that are still booting
  // (powered with the board, or just rebooted): a few tries over a second.
  if (!ok && s.op == OP_PING_CHECK && step_ == first_ping_step() && retries_ < PERSEUS_BOOT_PING_TRIES) {
    ++retries_;
    wait_until_us_ = now_us + PERSEUS_BOOT_PING_WAIT_MS * 1000u;
    waiting_ = true;
    return;
  }
  retries_ = 0;
  if (!ok) {
    char text[80];
    TextBuf t(text, sizeof text);
    t.add("ID ").add_u32(id).add(" (").add(channel_name(ch)).add("): ");
    if (s.op == OP_PING_CHECK) {
      t.add(reply_problem(r)).add(" at ").add_u32(port_.baud()).add(" baud");
    } else if (r.status == dxl::REPLY_SERVO_ERROR) {
      const dxl::Entry* e = entry_of(s, item_);
      t.add("refused ").add(e ? e->name : "the instruction");
      if (e) t.add(" := ").add_i32(value_for(ch, plan_value_of(s, item_)));
      t.add(" (result ").add_u32(r.error & 0x7F).add(")");
    } else {
      const dxl::Entry* e = entry_of(s, item_);
      t.add(reply_problem(r)).add(" to ").add(e ? e->name : "the instruction");
    }
    job_finish(false, id, text);
    return;
  }
  // the ping's third byte is the Firmware Version: it decides the periodic read
  if (s.op == OP_PING_CHECK) {
    firmware_[ch] = r.len >= 3 ? r.data[2] : 0;
    slow_ = find_slow_channel();
  }
  if (s.op == OP_PING_CHECK && r.len >= 2) {
    uint16_t model = static_cast<uint16_t>(r.data[0] | (r.data[1] << 8));
    if (model != dxl::xh430::MODEL_XH430_W210) {
      char text[64];
      TextBuf(text, sizeof text).add("ID ").add_u32(id).add(" is model ").add_u32(model)
          .add(", expected XH430-W210 (").add_u32(dxl::xh430::MODEL_XH430_W210).add(")");
      job_finish(false, id, text);
      return;
    }
  }
  if (s.op == OP_VERIFY && !verify(ch, s.value, r)) return;
  if (s.op == OP_WRITE_LENIENT && s.entry == &STATUS_RETURN_LEVEL) master_.set_status_return_level(2);
  ++sub_;
}

// The value a plan step stands for, for the actuator on channel ch.
int32_t Chain::value_for(uint8_t ch, int32_t v) const {
  switch (v) {
    case V_RDT: return cfg_.return_delay_us / 2;
    case V_HOMING: return ch == PERSEUS_GRIPPER_CHANNEL ? cfg_.gripper_offset : 0;
    case V_MIN_LIMIT: return to_bus(ch, cfg_.min_count[ch]);
    case V_MAX_LIMIT: return to_bus(ch, cfg_.max_count[ch]);
    case V_WATCHDOG: return cfg_.bus_watchdog_20ms;
    case V_BAUD_REG: return dxl::baud_register(job_arg_);
    case V_PWM_LIMIT: return cfg_.pwm_limit;
    case V_CURRENT_LIMIT: return cfg_.current_limit;
    case V_VELOCITY_LIMIT: return static_cast<int32_t>(cfg_.velocity_limit);
    case V_P_GAIN: return cfg_.position_p_gain;
    case V_I_GAIN: return cfg_.position_i_gain;
    case V_D_GAIN: return cfg_.position_d_gain;
    default: return v;
  }
}

// Compares read-back block item_ with what the plan wrote; ends the job
// naming the first entry that differs (false) or returns true.
bool Chain::verify(uint8_t ch, int32_t set, const dxl::Reply& r) {
  const Check* checks = nullptr;
  uint8_t n = 0;
  checks_of(set, &checks, &n);
  uint8_t id = cfg_.ids[ch];
  const uint8_t block = item_ < kVerifyBlockCount ? item_ : 0;
  if (r.len < kVerifyBlocks[block].len) {
    char text[64];
    TextBuf(text, sizeof text).add("ID ").add_u32(id).add(" (").add(channel_name(ch)).add("): short reply reading back its configuration");
    job_finish(false, id, text);
    return false;
  }
  // an entry is in one block wholly (ReadBack.EveryCheckedEntryInOneBlock): its address says which
  const uint16_t first = kVerifyBlocks[block].first, end = first + kVerifyBlocks[block].len;
  for (uint8_t k = 0; k < kSettingCount; ++k) {
    const dxl::Entry& e = *kSettings[k].entry;
    if (e.address >= first && e.address < end && !verify_one(ch, e, value_for(ch, kSettings[k].value), r, first))
      return false;
  }
  for (uint8_t k = 0; k < n; ++k) {
    const dxl::Entry& e = *checks[k].entry;
    if (e.address >= first && e.address < end && !verify_one(ch, e, value_for(ch, checks[k].value), r, first))
      return false;
  }
  return true;
}

// One entry of a read-back block against what it must hold; ends the job
// naming the actuator, the entry, its address and both values if it differs.
bool Chain::verify_one(uint8_t ch, const dxl::Entry& e, int32_t want, const dxl::Reply& r, uint16_t first) {
  int32_t got = r.value_in_block(e, first);
  if (got == want) return true;
  uint8_t id = cfg_.ids[ch];
  char text[96];
  TextBuf(text, sizeof text).add("ID ").add_u32(id).add(" (").add(channel_name(ch)).add("): ").add(e.name)
      .add(" (address ").add_u32(e.address).add(") reads ").add_i32(got).add(", expected ").add_i32(want);
  online_ = false;  // not the configuration bring-up wrote: swapped, reset, or changed by hand
  job_finish(false, id, text);
  return false;
}

// Every configured actuator among the scan's hits, at the chain's rate and model.
bool Chain::scan_found_all() const {
  for (uint8_t ch = 0; ch < PERSEUS_CHANNELS; ++ch) {
    bool found = false;
    for (uint8_t k = 0; k < hit_count_ && !found; ++k)
      found = hits_[k].id == cfg_.ids[ch] && hits_[k].baud == cfg_.baud && hits_[k].model == dxl::xh430::MODEL_XH430_W210;
    if (!found) return false;
  }
  return true;
}

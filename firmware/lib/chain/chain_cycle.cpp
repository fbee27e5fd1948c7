// The servo chain's periodic exchange: the configuration, the rates a bus
// can carry, and each control cycle's collect (the replies, feedback,
// missed and corrupt replies, an actuator gone offline) and send (goals
// and the periodic read). Set-up jobs are chain_job.cpp, which the cycle
// drives (job_step_start, job_step_done).
// Context: the control cycle (the Due's control interrupt), except
// configure() and the constructor (set-up, before it starts) and the
// static rate figures (anywhere). Never blocks: the dxl::Master's deadlines
// bound every exchange.
#include "chain.h"

#include <string.h>

#include "le_bytes.h"

using namespace dxl::xh430;

namespace {

// The periodic read: one block from Present Current (126) over Present
// Velocity to Present Position (132..135), 10 bytes per actuator: the stall
// check needs the current, and a block is cheaper than a second read (6 more
// bytes per reply than the position alone: +24 bytes, +240 us a cycle at 1 Mbps).
const uint16_t kFeedbackFirst = 126;
const uint16_t kFeedbackLen = 10;
// Where Present Current (126, 2 bytes) and Present Position (132, 4) sit in
// the block: as constants, so the cycle reads them without a look-up
// (Exchange.PresentCurrentAndPositionComeOutOfTheBlock holds them to the table).
const uint8_t kCurrentAt = 0;
const uint8_t kPositionAt = 6;

}  // namespace

void chain_default_config(ChainConfig* c) {
  static const uint8_t ids[PERSEUS_CHANNELS] = PERSEUS_DEFAULT_IDS;
  memset(c, 0, sizeof *c);
  memcpy(c->ids, ids, sizeof ids);
  c->baud = PERSEUS_DEFAULT_BAUD;
  c->gripper_offset = PERSEUS_GRIPPER_ZERO_OFFSET;
  c->return_delay_us = 0;
  c->bus_watchdog_20ms = PERSEUS_BUS_WATCHDOG_20MS;
  for (uint8_t ch = 0; ch < PERSEUS_JOINTS; ++ch) {
    c->min_count[ch] = PERSEUS_JOINT_MIN_COUNT;
    c->max_count[ch] = PERSEUS_JOINT_MAX_COUNT;
  }
  c->min_count[PERSEUS_GRIPPER_CHANNEL] = PERSEUS_GRIPPER_MIN_COUNT;
  c->max_count[PERSEUS_GRIPPER_CHANNEL] = PERSEUS_GRIPPER_MAX_COUNT;
  c->pwm_limit = PERSEUS_PWM_LIMIT;
  c->current_limit = PERSEUS_CURRENT_LIMIT;
  c->velocity_limit = PERSEUS_VELOCITY_LIMIT;
  c->position_p_gain = PERSEUS_POSITION_P_GAIN;
  c->position_i_gain = 0;   // factory: position mode with P only
  c->position_d_gain = 0;
}

Chain::Chain(dxl::Master& master, dxl::Port& port)
    : master_(master),
      port_(port),
      reading_(false),
      read_due_(false),
      exchanges_(0),
      busy_cycles_(0),
      fresh_(false),
      job_(JOB_NONE),
      plan_(JOB_NONE),
      touched_(false),
      was_online_(false),
      job_arg_(0),
      job_id_(0),
      step_(0),
      item_(0),
      sub_(0),
      in_flight_(false),
      retries_(0),
      wait_until_us_(0),
      waiting_(false),
      result_ready_(false),
      torque_(false),
      online_(false),
      hit_count_(0) {
  chain_default_config(&cfg_);
  memset(present_, 0, sizeof present_);
  memset(current_, 0, sizeof current_);
  memset(silent_since_us_, 0, sizeof silent_since_us_);
  memset(silent_, 0, sizeof silent_);
  memset(seen_, 0, sizeof seen_);
  memset(misses_, 0, sizeof misses_);
  memset(corrupt_, 0, sizeof corrupt_);
  memset(miss_units_, 0, sizeof miss_units_);
  memset(corrupt_units_, 0, sizeof corrupt_units_);
  memset(error_, 0, sizeof error_);
  memset(read_ok_, 0, sizeof read_ok_);
  memset(firmware_, 0, sizeof firmware_);
  slow_ = find_slow_channel();
  memset(&result_, 0, sizeof result_);
}

void Chain::configure(const ChainConfig& c) {
  cfg_ = c;
  master_.set_return_delay_us(c.return_delay_us);
  memset(seen_, 0, sizeof seen_);
  memset(firmware_, 0, sizeof firmware_);  // known again after the next bring-up ping
  slow_ = find_slow_channel();
  online_ = false;
}

// Sync Write of 4 x 4 bytes and Sync Read of 4 x 10 bytes (dynamixel-xh430.md)
uint32_t Chain::exchange_bytes_out(bool with_goals) {
  const uint32_t sync_write = 10 + 4 + PERSEUS_CHANNELS * (1 + 4);  // framing 10, addr+len 4, id+data each
  const uint32_t sync_read = 10 + 4 + PERSEUS_CHANNELS;
  return (with_goals ? sync_write : 0) + sync_read;
}

// Sync Read: four status packets of 11 bytes + the feedback block. Fast Sync
// Read: one packet, header 8 + per actuator ERR ID CRC(2) and the block.
uint32_t Chain::exchange_bytes_in(bool fast) {
  return fast ? 8 + PERSEUS_CHANNELS * (4 + kFeedbackLen) : PERSEUS_CHANNELS * (11 + kFeedbackLen);
}

// Each actuator is given its own Return Delay Time in both (the master's
// deadlines do the same for a Fast Sync Read: the e-manual does not say the
// later sections follow without one).
uint32_t Chain::exchange_time_us(uint32_t baud, uint16_t return_delay_us, bool fast) {
  if (baud == 0) return 0xFFFFFFFFu;
  uint64_t bits = 10ull * (exchange_bytes_out(true) + exchange_bytes_in(fast));
  return static_cast<uint32_t>(bits * 1000000ull / baud) + PERSEUS_CHANNELS * return_delay_us;
}

uint32_t Chain::max_rate_hz(uint32_t baud, uint16_t return_delay_us, bool fast) {
  // The period holds the exchange and what surrounds it on the Due: the
  // cycle's CPU time before its first byte, the driver turnaround, every
  // reply's own latency, and a little slack for a late one; and it holds the
  // whole cycle's CPU time, which overlaps the exchange (perseus_config.h).
  // A fixed tenth of the period was too little at 1 Mbps (1 512 us for
  // 1 541 us of work: every other cycle found the bus busy, half the rate)
  // and more than needed at low rates.
  uint32_t t = exchange_time_us(baud, return_delay_us, fast);
  if (t == 0xFFFFFFFFu) return 0;
  uint64_t need = static_cast<uint64_t>(t) + static_cast<uint64_t>(t) * PERSEUS_RATE_SLACK_PERCENT / 100 +
                  (fast ? PERSEUS_CYCLE_PRE_US : PERSEUS_CYCLE_PRE_SYNC_US) + PERSEUS_BUS_TURNAROUND_US +
                  PERSEUS_CHANNELS * PERSEUS_SERVO_LATENCY_US;
  if (need < PERSEUS_CYCLE_CPU_US) need = PERSEUS_CYCLE_CPU_US;
  uint64_t hz = 1000000ull / need;
  return hz > PERSEUS_MAX_CONTROL_HZ ? PERSEUS_MAX_CONTROL_HZ : static_cast<uint32_t>(hz);
}

// The periodic read of the feedback block (current, velocity, position), in
// the fastest form every actuator has.
bool Chain::start_periodic_read() {
  if (fast_read()) return master_.start_fast_sync_read(kFeedbackFirst, kFeedbackLen, cfg_.ids, PERSEUS_CHANNELS);
  return master_.start_sync_read(kFeedbackFirst, kFeedbackLen, cfg_.ids, PERSEUS_CHANNELS);
}

bool Chain::cycle_collect(uint32_t now_us, ChainFeedback* fb) {
  // the periodic read first: a job may only take the bus once it is done
  if (reading_) {
    if (!master_.poll()) {
      ++busy_cycles_;
      fill_feedback(fb);
      return false;
    }
    reading_ = false;
    take_positions(now_us);
  }
  bool bus_free = false;
  if (job_ != JOB_NONE) {
    if (in_flight_) {
      if (master_.poll()) {
        in_flight_ = false;
        job_step_done(now_us);
      }
    }
    if (job_ != JOB_NONE && !in_flight_) {
      if (waiting_ && static_cast<int32_t>(now_us - wait_until_us_) >= 0) waiting_ = false;
      while (job_ != JOB_NONE && !in_flight_ && !waiting_) {
        if (!job_step_start(now_us)) break;
      }
    }
  } else {
    // a goal write the port took in pieces: finish it, then its read follows
    if (master_.busy()) master_.poll();
    if (!master_.busy() && read_due_) {
      read_due_ = false;
      if (start_periodic_read()) reading_ = true;
    }
    bus_free = !master_.busy();
  }
  fill_feedback(fb);
  return bus_free && job_ == JOB_NONE;
}

// The replies of the periodic sync read into the per-channel state.
void Chain::take_positions(uint32_t now_us) {
  ++exchanges_;
  fresh_ = true;
  uint8_t n = master_.reply_count();
  for (uint8_t i = 0; i < n && i < PERSEUS_CHANNELS; ++i) {
    const dxl::Reply& r = master_.reply(i);
    if (r.status == dxl::REPLY_OK && r.len >= kFeedbackLen) {
      // Present Position and Present Current, read in place: every cycle, every actuator
      present_[i] = to_file(i, static_cast<int32_t>(le_get_u32(r.data + kPositionAt)));
      current_[i] = static_cast<int16_t>(le_get_u16(r.data + kCurrentAt));
      seen_[i] = true;
      read_ok_[i] = true;
      error_[i] = r.error;
      if ((miss_units_[i] | corrupt_units_[i]) == 0) {  // healthy before and now: nothing to count
        misses_[i] = 0;
        corrupt_[i] = 0;
        silent_[i] = false;
        continue;
      }
      leak(&miss_units_[i]);
      leak(&corrupt_units_[i]);
    } else {
      read_ok_[i] = false;
      switch (r.status) {
        case dxl::REPLY_TIMEOUT:
          if (miss_units_[i] < 500) miss_units_[i] = static_cast<uint16_t>(miss_units_[i] + 2);
          break;
        case dxl::REPLY_SERVO_ERROR:
          error_[i] = r.error;
          leak(&miss_units_[i]);
          break;
        default:  // corrupt, malformed, or (cannot happen) an OK reply shorter than asked
          if (corrupt_units_[i] < 500) corrupt_units_[i] = static_cast<uint16_t>(corrupt_units_[i] + 2);
          break;
      }
    }
    // Reported as counts of bad replies: consecutive ones count fully; a good
    // reply takes back only half of one, so an actuator that fails every
    // other exchange (late replies, a marginal cable) still adds up to a fault.
    misses_[i] = static_cast<uint8_t>(miss_units_[i] / 2 > 255 ? 255 : miss_units_[i] / 2);
    corrupt_[i] = static_cast<uint8_t>(corrupt_units_[i] / 2 > 255 ? 255 : corrupt_units_[i] / 2);
    // gone for good (unplugged, maybe swapped): offline
    if (r.status == dxl::REPLY_TIMEOUT) {
      if (!silent_[i]) silent_since_us_[i] = now_us;
      silent_[i] = true;
      if (now_us - silent_since_us_[i] >= PERSEUS_OFFLINE_SILENCE_MS * 1000UL) online_ = false;
    } else {
      silent_[i] = false;
    }
  }
}

// One good reply: a bad-reply count decays by half a reply.
void Chain::leak(uint16_t* units) {
  if (*units > 0) --*units;
}

void Chain::fill_feedback(ChainFeedback* fb) {
  last_feedback(fb);
  fresh_ = false;
}

// Whole arrays at a time (fixed sizes: the compiler copies them in words).
void Chain::last_feedback(ChainFeedback* fb) const {
  static_assert(sizeof fb->present == sizeof present_ && sizeof fb->current == sizeof current_ &&
                    sizeof fb->read_ok == sizeof read_ok_ && sizeof fb->misses == sizeof misses_ &&
                    sizeof fb->corrupt == sizeof corrupt_ && sizeof fb->error == sizeof error_,
                "ChainFeedback's arrays are the chain's own");
  fb->fresh = fresh_;
  memcpy(fb->read_ok, read_ok_, sizeof fb->read_ok);
  memcpy(fb->present, present_, sizeof fb->present);
  memcpy(fb->current, current_, sizeof fb->current);
  memcpy(fb->misses, misses_, sizeof fb->misses);
  memcpy(fb->corrupt, corrupt_, sizeof fb->corrupt);
  memcpy(fb->error, error_, sizeof fb->error);
  bool valid = true;
  PERSEUS_UNROLL_CHANNELS
  for (uint8_t i = 0; i < PERSEUS_CHANNELS; ++i) valid = valid && seen_[i];
  fb->valid = valid;
}

bool Chain::cycle_send(uint32_t now_us, const MotionOutput& out) {
  (void)now_us;
  if (job_ != JOB_NONE || reading_ || master_.busy()) return false;
  bool wrote = false;
  if (out.write_goals) {
    int32_t goals[PERSEUS_CHANNELS];
    for (uint8_t i = 0; i < PERSEUS_CHANNELS; ++i) goals[i] = to_bus(i, out.goal[i]);
    // the goals and the periodic read as one transaction (one port write)
    const uint8_t inst = fast_read() ? dxl::FAST_SYNC_READ : dxl::SYNC_READ;
    if (master_.start_sync_write_then_read(GOAL_POSITION, cfg_.ids, goals, PERSEUS_CHANNELS, inst, kFeedbackFirst,
                                           kFeedbackLen, cfg_.ids, PERSEUS_CHANNELS)) {
      reading_ = true;
      return true;
    }
    // refused (the last error says why): the write alone, as before, then the read
    if (master_.start_sync_write(GOAL_POSITION, cfg_.ids, goals, PERSEUS_CHANNELS)) {
      wrote = true;
      if (!master_.poll()) {
        read_due_ = true;  // the port took part of it: collect finishes it and reads
        return wrote;
      }
    }
  }
  if (start_periodic_read()) reading_ = true;
  return wrote;
}

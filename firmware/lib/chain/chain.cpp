// Servo chain: periodic exchange and set-up jobs over dxl::Master.
#include "chain.h"

#include <string.h>

#include "le_bytes.h"
#include "link_text.h"

using hostlink::TextBuf;

namespace {

// What a job step does.
enum Op : uint8_t {
  OP_PING_CHECK,        // every actuator: ping, model must be an XH430-W210
  OP_WRITE,             // every actuator: write entry := value
  OP_WRITE_LENIENT,     // same, a missing reply is not an error (Status Return Level may be < 2)
  OP_WRITE_SETTINGS,    // every actuator: write every entry of kSettings, in its order
  OP_READ_PRESENT,      // sync read of Present Position into the feedback
  OP_GOAL_FROM_PRESENT, // every actuator: Goal Position := what was just read
  OP_REBOOT,            // every actuator: Reboot, then give it time to start
  OP_CHECK_BAUD,        // the new rate is a Dynamixel rate and this board can make it
  OP_SET_PORT_BAUD,     // our side of a baud move
  OP_WAIT,              // value = milliseconds
  OP_SCAN,              // ping IDs 1..PERSEUS_SCAN_MAX_ID at every Dynamixel baud
  OP_MARK_TORQUE_ON,
  OP_MARK_TORQUE_OFF,
  OP_MARK_ONLINE,
  OP_VERIFY,            // every actuator: read the configured block back, compare (value = check set)
  OP_BRINGUP,           // go on with the whole bring-up plan (after a reboot)
  OP_END,
};

// Values that come from the configuration, not the plan.
enum : int32_t {
  V_RDT = -1000,
  V_HOMING = -1001,
  V_MIN_LIMIT = -1002,
  V_MAX_LIMIT = -1003,
  V_WATCHDOG = -1004,
  V_BAUD_REG = -1005,
  V_PWM_LIMIT = -1006,
  V_CURRENT_LIMIT = -1007,
  V_VELOCITY_LIMIT = -1008,
  V_P_GAIN = -1009,
  V_I_GAIN = -1010,
  V_D_GAIN = -1011,
};

struct Step {
  uint8_t op;
  const dxl::Entry* entry;
  int32_t value;
};

using namespace dxl::xh430;

// Every control-table entry the firmware relies on, as bring-up writes it
// (in this order: EEPROM with torque off, then RAM) and every read-back
// compares it. A servo left with other values by another program (PWM Limit
// 450, P gain 150, a Secondary ID that answers for another) is rewritten,
// and one that does not keep them never reaches a run.
struct Setting {
  const dxl::Entry* entry;
  int32_t value;
};
const Setting kSettings[] = {
    {&RETURN_DELAY_TIME, V_RDT},
    {&DRIVE_MODE, 0},                 // normal direction, velocity-based profile
    {&OPERATING_MODE, 3},             // position control
    {&SECONDARY_ID, 255},             // off: no alias that a second servo could answer to
    {&HOMING_OFFSET, V_HOMING},
    {&TEMPERATURE_LIMIT, 80},         // factory: the overheating shutdown protects the servo
    {&PWM_LIMIT, V_PWM_LIMIT},        // the drive the stall check's threshold follows
    {&CURRENT_LIMIT, V_CURRENT_LIMIT},
    {&VELOCITY_LIMIT, V_VELOCITY_LIMIT},
    {&MIN_POSITION_LIMIT, V_MIN_LIMIT},
    {&MAX_POSITION_LIMIT, V_MAX_LIMIT},
    {&SHUTDOWN, 52},                  // factory: overheating, electrical shock, overload switch torque off
    {&POSITION_D_GAIN, V_D_GAIN},
    {&POSITION_I_GAIN, V_I_GAIN},
    {&POSITION_P_GAIN, V_P_GAIN},
    {&FEEDFORWARD_2ND_GAIN, 0},
    {&FEEDFORWARD_1ST_GAIN, 0},
    {&GOAL_PWM, V_PWM_LIMIT},         // limits the PWM in position mode too (RAM: another program may have lowered it)
    {&PROFILE_ACCELERATION, 0},       // no profile: the firmware's own trajectory
    {&PROFILE_VELOCITY, 0},
};
const uint8_t kSettingCount = sizeof kSettings / sizeof kSettings[0];

// Read back besides kSettings: a register that took the write but does not
// hold the value (a refused EEPROM write answered ok, a servo swapped
// meanwhile, a factory-new one) must never reach a run.
struct Check {
  const dxl::Entry* entry;
  int32_t value;
};
enum : int32_t { CHECKS_BRINGUP = 0, CHECKS_TORQUE_ON = 1 };
// after bring-up: torque off, Bus Watchdog armed
const Check kBringupChecks[] = {
    {&TORQUE_ENABLE, 0}, {&STATUS_RETURN_LEVEL, 2}, {&BUS_WATCHDOG, V_WATCHDOG},
};
// before torque on (every run): the same, the Bus Watchdog just disarmed;
// Torque Enable is not checked (a run may start with torque on)
const Check kTorqueOnChecks[] = {
    {&STATUS_RETURN_LEVEL, 2}, {&BUS_WATCHDOG, 0},
};
// one Read per actuator covers every checked entry: Return Delay Time (9)
// to Profile Velocity (112..115), 107 bytes
const uint16_t kVerifyFirst = 9;
const uint16_t kVerifyLen = 115 - 9 + 1;

void checks_of(int32_t set, const Check** checks, uint8_t* n) {
  if (set == CHECKS_TORQUE_ON) {
    *checks = kTorqueOnChecks;
    *n = sizeof kTorqueOnChecks / sizeof kTorqueOnChecks[0];
  } else {
    *checks = kBringupChecks;
    *n = sizeof kBringupChecks / sizeof kBringupChecks[0];
  }
}

// The entry and (plan) value a step writes; item: within OP_WRITE_SETTINGS.
const dxl::Entry* entry_of(const Step& s, uint8_t item) {
  return s.op == OP_WRITE_SETTINGS ? kSettings[item < kSettingCount ? item : 0].entry : s.entry;
}
int32_t plan_value_of(const Step& s, uint8_t item) {
  return s.op == OP_WRITE_SETTINGS ? kSettings[item < kSettingCount ? item : 0].value : s.value;
}

// Bring-up: everything a safe run needs, torque left off, all of it read back.
const Step kBringup[] = {
    {OP_PING_CHECK, nullptr, 0},
    {OP_WRITE_LENIENT, &STATUS_RETURN_LEVEL, 2},
    {OP_WRITE, &TORQUE_ENABLE, 0},
    {OP_MARK_TORQUE_OFF, nullptr, 0},
    {OP_WRITE, &BUS_WATCHDOG, 0},
    {OP_WRITE_SETTINGS, nullptr, 0},
    {OP_WRITE, &BUS_WATCHDOG, V_WATCHDOG},
    {OP_VERIFY, nullptr, CHECKS_BRINGUP},
    {OP_READ_PRESENT, nullptr, 0},
    {OP_MARK_ONLINE, nullptr, 0},
    {OP_END, nullptr, 0},
};

// Torque on without a jump: hold the pose the arm is in. Every run starts
// with it, so the configuration is read back before anything moves.
const Step kTorqueOn[] = {
    {OP_WRITE, &BUS_WATCHDOG, 0},
    {OP_VERIFY, nullptr, CHECKS_TORQUE_ON},
    {OP_READ_PRESENT, nullptr, 0},
    {OP_GOAL_FROM_PRESENT, nullptr, 0},
    {OP_WRITE, &TORQUE_ENABLE, 1},
    {OP_WRITE, &BUS_WATCHDOG, V_WATCHDOG},
    {OP_MARK_TORQUE_ON, nullptr, 0},
    {OP_END, nullptr, 0},
};

const Step kTorqueOff[] = {
    {OP_WRITE, &TORQUE_ENABLE, 0},
    {OP_MARK_TORQUE_OFF, nullptr, 0},
    {OP_END, nullptr, 0},
};

// Reboot clears latched hardware errors and the RAM area, then the whole
// bring-up runs (and reads back): the way back online after any failure,
// a servo swapped or one that was missing at start.
const Step kReboot[] = {
    {OP_REBOOT, nullptr, 0},
    {OP_WAIT, nullptr, 500},
    {OP_BRINGUP, nullptr, 0},
};

// Baud move: the actuators first (each answers at the old rate, then
// switches), then the port, then prove every actuator answers.
const Step kBaud[] = {
    {OP_CHECK_BAUD, nullptr, 0},
    {OP_WRITE, &TORQUE_ENABLE, 0},
    {OP_MARK_TORQUE_OFF, nullptr, 0},
    {OP_WRITE, &BUS_WATCHDOG, 0},
    // the actuator switches after its reply: a lost reply is not retried at
    // the old rate (it could never be answered); the ping at the new rate decides
    {OP_WRITE_LENIENT, &BAUD_RATE, V_BAUD_REG},
    {OP_WAIT, nullptr, 20},
    {OP_SET_PORT_BAUD, nullptr, 0},
    {OP_PING_CHECK, nullptr, 0},
    {OP_WRITE, &BUS_WATCHDOG, V_WATCHDOG},
    {OP_READ_PRESENT, nullptr, 0},
    {OP_END, nullptr, 0},
};

// Away from the configured rate the Bus Watchdog would trip with torque on
// and the arm would ignore its goals afterwards: torque off first; missing
// actuators (why one scans) may not answer.
const Step kScan[] = {
    {OP_WRITE_LENIENT, &TORQUE_ENABLE, 0},
    {OP_MARK_TORQUE_OFF, nullptr, 0},
    {OP_WRITE_LENIENT, &BUS_WATCHDOG, 0},
    {OP_SCAN, nullptr, 0},
    {OP_END, nullptr, 0},
};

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


const uint32_t kScanBauds[] = {9600, 57600, 115200, 1000000, 2000000, 3000000, 4000000, 4500000};
const uint8_t kScanBaudCount = sizeof kScanBauds / sizeof kScanBauds[0];

const Step* plan_of(uint8_t job) {
  switch (job) {
    case JOB_BRINGUP: return kBringup;
    case JOB_TORQUE_ON: return kTorqueOn;
    case JOB_TORQUE_OFF: return kTorqueOff;
    case JOB_REBOOT: return kReboot;
    case JOB_BAUD: return kBaud;
    case JOB_SCAN: return kScan;
    default: return nullptr;
  }
}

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

uint16_t Chain::to_bus(uint8_t ch, int32_t file_count) const {
  int32_t v = file_count + (ch == PERSEUS_GRIPPER_CHANNEL ? cfg_.gripper_offset : 0);
  if (v < 0) v = 0;
  if (v > 4095) v = 4095;
  return static_cast<uint16_t>(v);
}

int32_t Chain::to_file(uint8_t ch, int32_t bus_count) const {
  return bus_count - (ch == PERSEUS_GRIPPER_CHANNEL ? cfg_.gripper_offset : 0);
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
                  PERSEUS_CYCLE_PRE_US + PERSEUS_BUS_TURNAROUND_US + PERSEUS_CHANNELS * PERSEUS_SERVO_LATENCY_US;
  if (need < PERSEUS_CYCLE_CPU_US) need = PERSEUS_CYCLE_CPU_US;
  uint64_t hz = 1000000ull / need;
  return hz > PERSEUS_MAX_CONTROL_HZ ? PERSEUS_MAX_CONTROL_HZ : static_cast<uint32_t>(hz);
}

// Worked out when a Firmware Version changes, not every cycle.
uint8_t Chain::find_slow_channel() const {
  uint8_t slow = PERSEUS_CHANNELS;
  for (uint8_t i = 0; i < PERSEUS_CHANNELS; ++i)
    if (firmware_[i] < dxl::xh430::FAST_SYNC_READ_MIN_FIRMWARE &&
        (slow == PERSEUS_CHANNELS || firmware_[i] < firmware_[slow]))
      slow = i;
  return slow;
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
      started = master_.start_read(id, kVerifyFirst, kVerifyLen);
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

// Compares a read-back block with what the plan wrote; ends the job naming
// the first entry that differs (false) or returns true.
bool Chain::verify(uint8_t ch, int32_t set, const dxl::Reply& r) {
  const Check* checks = nullptr;
  uint8_t n = 0;
  checks_of(set, &checks, &n);
  uint8_t id = cfg_.ids[ch];
  if (r.len < kVerifyLen) {
    char text[64];
    TextBuf(text, sizeof text).add("ID ").add_u32(id).add(" (").add(channel_name(ch)).add("): short reply reading back its configuration");
    job_finish(false, id, text);
    return false;
  }
  for (uint8_t k = 0; k < kSettingCount; ++k)
    if (!verify_one(ch, *kSettings[k].entry, value_for(ch, kSettings[k].value), r)) return false;
  for (uint8_t k = 0; k < n; ++k)
    if (!verify_one(ch, *checks[k].entry, value_for(ch, checks[k].value), r)) return false;
  return true;
}

// One entry of a read-back block against what it must hold; ends the job
// naming the actuator, the entry, its address and both values if it differs.
bool Chain::verify_one(uint8_t ch, const dxl::Entry& e, int32_t want, const dxl::Reply& r) {
  int32_t got = r.value_in_block(e, kVerifyFirst);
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

// The servo chain: the four actuators on the bus as the control cycle sees
// them. Each control cycle collects the last exchange (Present Position of
// every actuator) and starts the next (goals, then the read); set-up work
// (bring-up, torque, baud moves, scans) runs as a job of one transaction per
// step between cycles' exchanges. Nothing here waits: the dxl::Master's
// deadlines bound every step.
#ifndef CHAIN_H
#define CHAIN_H

#include <stdint.h>

#include "dxl_master.h"
#include "motion_types.h"
#include "perseus_config.h"

struct ChainConfig {
  uint8_t ids[PERSEUS_CHANNELS];
  uint32_t baud;
  uint16_t gripper_offset;      // bus count = file count + offset (gripper only)
  uint16_t return_delay_us;     // written to every actuator (2 us units on the wire)
  uint8_t bus_watchdog_20ms;    // 0 = off
  uint16_t min_count[PERSEUS_CHANNELS];  // file counts: the EEPROM position limits
  uint16_t max_count[PERSEUS_CHANNELS];
  // The drive, written to every actuator and read back (the stall check's
  // threshold follows the same numbers: MotionSettings::drive_*)
  uint16_t pwm_limit;           // PWM Limit and Goal PWM (885 = 100 %)
  uint16_t current_limit;       // Current Limit, 2.69 mA units
  uint32_t velocity_limit;      // Velocity Limit, 0.229 rev/min
  uint16_t position_p_gain;
  uint16_t position_i_gain;
  uint16_t position_d_gain;
};
void chain_default_config(ChainConfig* c);

enum ChainJobKind : uint8_t {
  JOB_NONE,
  JOB_BRINGUP,     // ping, check model, configure, read it all back; torque stays off
  JOB_TORQUE_ON,   // configuration read back, goal := present, then torque on: no jump (online only)
  JOB_TORQUE_OFF,
  JOB_REBOOT,      // clears latched hardware errors, then the whole bring-up
  JOB_BAUD,        // move every actuator, then the port, then verify
  JOB_SCAN,        // ping IDs 1..PERSEUS_SCAN_MAX_ID at every Dynamixel baud
};

// Outcome of a job, for the loop to report.
struct ChainJobResult {
  uint8_t kind;
  bool ok;
  uint8_t failed_id;            // 0 when not tied to an actuator
  bool offline;                 // the chain is offline after it (`reboot` brings it up)
  char message[96];
};

#ifndef PERSEUS_SCAN_MAX_ID
#define PERSEUS_SCAN_MAX_ID 8
#endif
#define PERSEUS_SCAN_SLOTS 16
// Velocity Limit written at bring-up (XH430-W210 factory, 82 rev/min): above
// the fastest trajectory (PERSEUS_MAX_VELOCITY_CPS, 35 rev/min)
#ifndef PERSEUS_VELOCITY_LIMIT
#define PERSEUS_VELOCITY_LIMIT 360
#endif
#define PERSEUS_JOB_RETRIES 2   // a job transaction is sent at most 3 times
#define PERSEUS_BOOT_PING_TRIES 12   // bring-up: first ping retried ...
#define PERSEUS_BOOT_PING_WAIT_MS 100  // ... this far apart (actuators still booting)
// An actuator that answers no periodic read for this long is taken for gone
// (unplugged, maybe swapped): the chain goes offline until a bring-up has
// configured and read back every actuator. Swapping a servo takes longer; a
// loaded host may starve the bus for a few hundred ms without that meaning
// anything (a run already fails after PERSEUS_MAX_MISSED_REPLIES). A short
// power dip is harmless: the torque-on of every run reads the whole
// configuration back anyway.
#ifndef PERSEUS_OFFLINE_SILENCE_MS
#define PERSEUS_OFFLINE_SILENCE_MS 1000
#endif

struct ChainScanHit {
  uint8_t id;
  uint32_t baud;
  uint16_t model;
  uint8_t firmware;
};

class Chain {
 public:
  explicit Chain(dxl::Master& master, dxl::Port& port);

  // Loop side, while no job runs: take a new configuration.
  void configure(const ChainConfig& c);
  const ChainConfig& config() const { return cfg_; }

  // Control side: one call a cycle. Collects the last exchange into fb, and
  // returns true if the bus is free for cycle_send().
  bool cycle_collect(uint32_t now_us, ChainFeedback* fb);
  // Control side: start this cycle's exchange (goals if asked, then the read).
  // A running job takes the bus instead. True if the goals went on the wire.
  bool cycle_send(uint32_t now_us, const MotionOutput& out);

  // Control side: queue a job; false if one is running.
  bool start_job(ChainJobKind kind, uint32_t arg, uint8_t id);
  bool job_running() const { return job_ != JOB_NONE; }
  // Control side: the last finished job's result (once); false if none.
  bool take_result(ChainJobResult* r);

  // The feedback as it stands, without taking its freshness (for status).
  void last_feedback(ChainFeedback* fb) const;

  bool torque_on() const { return torque_; }
  // Bring-up configured and read back every actuator, and since then no
  // configuration job failed, no read-back differed, no actuator went silent
  // and no scan missed one.
  bool online() const { return online_; }
  uint32_t baud() const { return port_.baud(); }
  uint8_t scan_hits(const ChainScanHit** hits) const;

  // Bytes the periodic exchange puts on the wire each way, and its wire
  // time at a given baud including the return delays: what a control
  // period must leave room for.
  // fast: the read is a Fast Sync Read (one combined reply) instead of a
  // Sync Read; the defaults are Sync Read's, the slower of the two.
  static uint32_t exchange_bytes_out(bool with_goals);
  static uint32_t exchange_bytes_in(bool fast = false);
  static uint32_t exchange_time_us(uint32_t baud, uint16_t return_delay_us, bool fast = false);
  // Highest control rate (Hz) that a baud can carry with margin.
  static uint32_t max_rate_hz(uint32_t baud, uint16_t return_delay_us, bool fast = false);

  // The periodic read is a Fast Sync Read: every actuator's Firmware Version
  // (from its bring-up ping) is known and has it. Otherwise Sync Read.
  bool fast_read() const { return slow_ == PERSEUS_CHANNELS; }
  // The channel whose firmware keeps the chain on Sync Read (the oldest),
  // or PERSEUS_CHANNELS if none does; its firmware version (0: unknown).
  uint8_t slow_channel() const { return slow_; }
  uint8_t firmware(uint8_t ch) const { return ch < PERSEUS_CHANNELS ? firmware_[ch] : 0; }

  // Statistics for status and benchmarks.
  uint32_t exchanges() const { return exchanges_; }
  uint32_t busy_cycles() const { return busy_cycles_; }

 private:
  // one transaction of a job
  bool job_step_start(uint32_t now_us);
  void job_step_done(uint32_t now_us);
  uint16_t first_ping_step() const;
  int32_t value_for(uint8_t ch, int32_t plan_value) const;
  bool verify(uint8_t ch, int32_t check_set, const dxl::Reply& r);
  bool verify_one(uint8_t ch, const dxl::Entry& e, int32_t want, const dxl::Reply& r, uint16_t first);
  bool scan_found_all() const;
  void job_finish(bool ok, uint8_t id, const char* text);
  void fill_feedback(ChainFeedback* fb);
  void take_positions(uint32_t now_us);
  uint8_t find_slow_channel() const;
  static void leak(uint16_t* units);
  // File counts (the trajectory's) to the bus's and back: the gripper's are offset.
  uint16_t to_bus(uint8_t ch, int32_t file_count) const {
    int32_t v = file_count + (ch == PERSEUS_GRIPPER_CHANNEL ? cfg_.gripper_offset : 0);
    if (v < 0) v = 0;
    if (v > 4095) v = 4095;
    return static_cast<uint16_t>(v);
  }
  bool start_periodic_read();
  int32_t to_file(uint8_t ch, int32_t bus_count) const {
    return bus_count - (ch == PERSEUS_GRIPPER_CHANNEL ? cfg_.gripper_offset : 0);
  }

  dxl::Master& master_;
  dxl::Port& port_;
  ChainConfig cfg_;

  // periodic exchange
  bool reading_;               // a sync read of the positions is under way
  bool read_due_;              // a goal write went out in pieces: its read is still to start
  uint32_t exchanges_;
  uint32_t busy_cycles_;
  int32_t present_[PERSEUS_CHANNELS];
  int16_t current_[PERSEUS_CHANNELS];
  bool seen_[PERSEUS_CHANNELS];
  uint8_t misses_[PERSEUS_CHANNELS];
  uint8_t corrupt_[PERSEUS_CHANNELS];
  uint16_t miss_units_[PERSEUS_CHANNELS];     // half-replies: +2 a bad one, -1 a good one
  uint16_t corrupt_units_[PERSEUS_CHANNELS];
  uint8_t error_[PERSEUS_CHANNELS];
  bool read_ok_[PERSEUS_CHANNELS];
  bool fresh_;
  uint8_t firmware_[PERSEUS_CHANNELS];  // Firmware Version from the bring-up ping; 0 unknown
  uint8_t slow_;                        // slow_channel() of firmware_

  // jobs
  uint8_t job_;
  uint8_t plan_;               // whose plan runs (a reboot goes on with the bring-up's)
  bool touched_;               // the job has sent something
  uint32_t silent_since_us_[PERSEUS_CHANNELS];  // first missed read of a silence
  bool silent_[PERSEUS_CHANNELS];
  bool was_online_;            // online when the scan began
  uint32_t job_arg_;
  uint8_t job_id_;
  uint16_t step_;              // index into the job's plan
  uint8_t item_;               // setting within an OP_WRITE_SETTINGS step
  uint8_t sub_;                // actuator (or ID / baud index) within the step
  bool in_flight_;
  uint8_t retries_;            // of the current transaction
  uint32_t wait_until_us_;
  bool waiting_;
  ChainJobResult result_;
  bool result_ready_;
  bool torque_;
  bool online_;
  ChainScanHit hits_[PERSEUS_SCAN_SLOTS];
  uint8_t hit_count_;
};

#endif

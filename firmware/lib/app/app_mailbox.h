// What crosses between loop() and the control cycle: requests one way,
// notices and telemetry the other, and a status snapshot. Single producer,
// single consumer each, so the control interrupt never waits for loop().
#ifndef APP_MAILBOX_H
#define APP_MAILBOX_H

#include <stdint.h>
#include <string.h>
#include <atomic>

#include "chain.h"
#include "motion_types.h"
#include "spsc_queue.h"
#include "telemetry.h"

enum ControlRequestKind : uint8_t {
  REQ_RUN,   // run the trajectory loop() has loaded into the run buffer
  REQ_JOB,   // a chain job (bring-up, torque, baud, scan, reboot)
};

struct ControlRequest {
  uint8_t kind;
  uint8_t mode;    // MotionMode for REQ_RUN
  uint8_t job;     // ChainJobKind for REQ_JOB
  uint8_t id;      // job: one actuator, 0 = all
  uint16_t tag;    // REQ_RUN: the tag loop() prepares its segments under (motion_shelf.h)
  uint32_t arg;    // job: baud
  uint32_t stops;  // App's stop count when posted: a stop that came later cancels it, an earlier one never
};

enum ControlNoticeKind : uint8_t {
  NOTE_MOTION,     // an executor event
  NOTE_REFUSED,    // a run request was refused before it started
};

// A chain job's result (100 B, with its text) travels in a queue of its own:
// chain jobs run one at a time, so a few slots are enough, and the notices
// of the executor, which come in bursts, stay small.
struct ControlNotice {
  uint8_t kind;
  MotionEvent event;    // NOTE_MOTION
  const char* reason;   // NOTE_REFUSED: static text
};

// The control side's state as loop() may show it.
struct ControlStatus {
  uint8_t phase;
  bool online;
  bool torque;
  bool job_running;
  uint32_t baud;
  uint32_t cycles;
  uint32_t exchanges;
  uint32_t busy_cycles;
  uint32_t max_cycle_us;     // longest control_cycle() call so far
  bool fast_read;            // the periodic read is a Fast Sync Read
  uint8_t slow_channel;      // else: the channel whose firmware keeps it on Sync Read
  uint8_t slow_firmware;     // ... and that firmware (0: not known yet)
  ChainFeedback feedback;
  uint16_t goal[PERSEUS_CHANNELS];
  bool goal_written;         // goal[] holds something the chain was told
  RunSummary summary;
};

// One writer (the control cycle), one reader (loop); the reader retries
// while a write is under way. Bounded: after a few tries it takes the copy
// as it is and says so.
class StatusBoard {
 public:
  StatusBoard() : seq_(0) { memset(&data_, 0, sizeof data_); }
  // The writer fills the snapshot in place between these two (no copy of
  // its 150 bytes every control cycle); a reader meanwhile retries.
  ControlStatus* begin_write() {
    uint32_t seq = seq_.load(std::memory_order_relaxed);
    seq_.store(seq + 1, std::memory_order_release);
    std::atomic_thread_fence(std::memory_order_release);
    return &data_;
  }
  void end_write() {
    std::atomic_thread_fence(std::memory_order_release);
    seq_.store(seq_.load(std::memory_order_relaxed) + 1, std::memory_order_release);
  }
  bool read(ControlStatus* out) const {
    for (int attempt = 0; attempt < 8; ++attempt) {
      uint32_t before = seq_.load(std::memory_order_acquire);
      if (before & 1u) continue;
      std::atomic_thread_fence(std::memory_order_acquire);
      *out = data_;
      std::atomic_thread_fence(std::memory_order_acquire);
      if (seq_.load(std::memory_order_acquire) == before) return true;
    }
    *out = data_;  // still being written: a possibly torn copy, flagged
    return false;
  }

 private:
  std::atomic<uint32_t> seq_;
  ControlStatus data_;
};

#define APP_TELEMETRY_QUEUE PERSEUS_TELEMETRY_QUEUE   // perseus_config.h says why
#define APP_NOTICE_QUEUE 16       // executor events: a burst of waypoints while loop() is held up
#define APP_NOTICE_RESERVE 4      // slots a waypoint notice never takes: the run's end must always get through
#define APP_JOB_RESULT_QUEUE 4    // one job at a time; a refusal and the run's torque-on may follow it
#define APP_REQUEST_QUEUE 8

#endif

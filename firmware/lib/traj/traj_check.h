// The safety checks of docs/trajectory-format.md ("Values" and "Checks"),
// applied to the interpolated motion: actuator IDs, ranges, wrap steps,
// peak speed and acceleration, body collision and link clearance. Every
// violation is counted; the first 16 are kept for the report.
// traj_check() does it all in one call; TrajChecker does it one waypoint
// per step() so a large file does not hold up the main loop.
#ifndef TRAJ_CHECK_H
#define TRAJ_CHECK_H

#include <stddef.h>
#include <stdint.h>
#include "perseus_config.h"
#include "traj_geometry.h"
#include "traj_types.h"

struct TrajLimits {
  uint8_t ids[PERSEUS_CHANNELS];         // the device's actuator IDs
  uint16_t min_count[PERSEUS_CHANNELS], max_count[PERSEUS_CHANNELS];
  uint32_t max_velocity_cps, max_accel_cps2;
  float link_clearance_m;                // L0 and L2 keep at least this apart
  TrajGeometry geometry;                 // link lengths and the body box for the two rules above
  uint8_t collision_samples;             // instants per segment incl. the waypoint (8: s = 0, 1/8 .. 7/8)
};

// The defaults of perseus_config.h.
void traj_default_limits(TrajLimits* l);

enum TrajViolationKind : uint8_t { TV_IDS, TV_RANGE, TV_WRAP, TV_SPEED, TV_ACCEL, TV_COLLISION, TV_CLEARANCE };

struct TrajViolation {
  uint8_t kind;        // TrajViolationKind
  uint8_t channel;     // channel, or link (0..2) for TV_COLLISION, 0 for TV_CLEARANCE (L0-L2)
  uint16_t waypoint;   // waypoint index, or the segment's first waypoint
  int32_t value;       // count, ID, step, peak, or distance in um; 0 for TV_COLLISION
  int32_t limit;       // the limit broken (same unit)
  uint8_t sample;      // TV_COLLISION / TV_CLEARANCE: instant sample/samples inside the segment
  uint8_t samples;
};

struct TrajReport {
  uint16_t total;      // every violation found (saturates at 65535)
  uint16_t stored;     // how many are in v
  TrajViolation v[16];
};

// Runs every check; true = safe (no violation).
bool traj_check(const Trajectory& t, const TrajLimits& l, TrajReport* r);

// One human line for a violation, e.g. "waypoint 3: R1 at 3100 beyond +90 deg (max 3072), CCW"; returns its length.
size_t traj_describe(const TrajViolation& v, char* buf, size_t cap);

// Short name of a kind: "ids", "range", "wrap", "speed", "accel", "collision", "clearance".
const char* traj_violation_name(uint8_t kind);

// The same checks, one waypoint (and the segment after it) per step(); or,
// for a file streaming past, one waypoint per push() with a window of four
// waypoints instead of the whole trajectory (the PCHIP cubic of segment k
// depends on waypoints k-1 .. k+2 only), so a file is checked without a
// second Trajectory in RAM. Both give the same report, in the same order.
#include "traj_interp.h"

class TrajChecker {
 public:
  // Starts checking t against l into r (all three must outlive the run).
  void begin(const Trajectory* t, const TrajLimits* l, TrajReport* r);
  // Checks the next waypoint; true once every waypoint is done.
  bool step();
  // True once done and nothing was found.
  bool safe() const { return done_ && report_->total == 0; }

  // Streaming: starts checking waypoints handed over one by one (l, r outlive the run).
  void begin_stream(const TrajLimits* l, TrajReport* r);
  // Waypoint number pushed() of the file; ids: the file's actuator IDs (known
  // before its first waypoint). Checks the waypoint two before it: bounded work.
  void push(const Waypoint& w, const uint8_t ids[PERSEUS_CHANNELS]);
  // No more waypoints: checks the last two; the report is then complete.
  void end_stream();
  // Waypoints pushed so far.
  uint16_t pushed() const { return pushed_; }

 private:
  void reset(const Trajectory* t, const TrajLimits* l, TrajReport* r);
  void add(uint8_t kind, uint8_t channel, uint16_t waypoint, int32_t value, int32_t limit, uint8_t sample = 0);
  void check_at(uint16_t k, const TrajWindow& w, const uint8_t ids[PERSEUS_CHANNELS]);
  void check_waypoint(uint16_t k, const Waypoint& w);
  void check_segment(uint16_t k, const TrajWindow& w);
  void check_pose(const float counts[PERSEUS_JOINTS], uint16_t k, uint8_t sample, bool* hit, int32_t* min_gap_um,
                  uint8_t* gap_sample);
  void stream_check(uint16_t k);
  void whole_file(uint16_t count);

  const Trajectory* traj_;
  const TrajLimits* limits_;
  TrajReport* report_;
  uint16_t next_;
  bool done_;
  // streaming: the last four waypoints, waypoint i in ring_[i % 4]
  Waypoint ring_[4];
  uint8_t ids_[PERSEUS_CHANNELS];
  uint16_t pushed_;
};

#endif

// The shelf of trajectory segments worked out ahead in loop(), so that the
// control cycle entering a segment copies its cubic instead of computing it
// (traj_interp.h TrajSegment): with segments shorter than the look-ahead's
// cycles, or samples that jump segments, that work (several thousand cycles
// of soft float) would otherwise land in one control interrupt.
// Context: service() runs in loop() only; the control cycle reads the slots
// through view() (each slot's key is cleared before and set after its write,
// so a cycle never takes a half-written one). A miss costs time, never goals.
#ifndef MOTION_SHELF_H
#define MOTION_SHELF_H

#include <stdint.h>

#include "traj_interp.h"

// Segments kept: those the samples of the next MOTION_SHELF_HORIZON_US fall
// in, each sample on either side of MOTION_SHELF_JITTER_US (a cycle a
// little early or late), nearest first, as many as there are slots. The
// horizon outlasts loop()'s longest call (10.7 ms measured on the virtual
// Due during an upload), so a loop() stuck in a card write still finds the
// segments ready.
#define MOTION_SHELF_SLOTS 4
#define MOTION_SHELF_HORIZON_US 20000
#define MOTION_SHELF_JITTER_US 200

// What the control cycle last did, for the loop to work ahead of it.
struct ShelfRequest {
  uint32_t tag;      // the run's (0: no run to work for)
  uint16_t seg;      // the segment the cursor is in (TRAJ_NO_SEGMENT: none yet)
  uint32_t t_us;     // trajectory time of the last sample (0 before the first)
};

// The tag after t for the next run: 1..0xFFFE, never 0 (no shelf) nor 0xFFFF.
inline uint16_t shelf_next_tag(uint16_t t) { return static_cast<uint16_t>(t % 0xFFFEu + 1); }

class SegmentShelf {
 public:
  SegmentShelf();
  void clear();   // every slot empty (loop(); never while a run may read it)
  // loop(): prepares, nearest first, every segment the next samples may
  // enter that is not on the shelf; returns how many it prepared (at most
  // MOTION_SHELF_SLOTS). t must be the trajectory of the run tagged req.tag.
  uint8_t service(const Trajectory& t, const ShelfRequest& req, uint32_t period_us);
  // The control cycle's view of the slots of run tag.
  TrajShelf view(uint32_t tag) const;
  uint32_t prepared() const { return prepared_; }   // segments worked out since start-up

 private:
  bool has(uint32_t key) const;
  TrajSegment slots_[MOTION_SHELF_SLOTS];
  uint32_t prepared_;
};

#endif

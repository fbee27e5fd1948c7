// Segments worked out ahead of the control cycle, in loop() (motion_shelf.h).
#include "motion_shelf.h"

SegmentShelf::SegmentShelf() : prepared_(0) { clear(); }

void SegmentShelf::clear() {
  for (uint8_t i = 0; i < MOTION_SHELF_SLOTS; ++i) slots_[i].key.store(TRAJ_NO_KEY, std::memory_order_relaxed);
  prepared_ = 0;
}

bool SegmentShelf::has(uint32_t key) const {
  for (uint8_t i = 0; i < MOTION_SHELF_SLOTS; ++i)
    if (slots_[i].key.load(std::memory_order_relaxed) == key) return true;
  return false;
}

uint8_t SegmentShelf::service(const Trajectory& t, const ShelfRequest& req, uint32_t period_us) {
  if (req.tag == 0 || req.tag > 0xFFFFu) return 0;
  if (period_us == 0) return 0;
  // the segments wanted, nearest first; the one the cursor is in is taken already
  uint32_t want[MOTION_SHELF_SLOTS];
  uint8_t n = 0;
  // before the first sample (seg none) the first is at t_us itself
  const uint32_t first = req.seg == TRAJ_NO_SEGMENT ? 0 : period_us;
  for (uint32_t ahead = first; ahead <= first + MOTION_SHELF_HORIZON_US && n < MOTION_SHELF_SLOTS;
       ahead += period_us) {
    const uint32_t at = req.t_us + ahead;
    const uint32_t around[2] = {at > MOTION_SHELF_JITTER_US ? at - MOTION_SHELF_JITTER_US : 0,
                                at + MOTION_SHELF_JITTER_US};
    for (uint8_t k = 0; k < 2 && n < MOTION_SHELF_SLOTS; ++k) {
      const uint16_t seg = traj_segment_at(t, around[k]);
      if (seg == TRAJ_NO_SEGMENT || seg == req.seg) continue;
      const uint32_t key = (req.tag << 16) | seg;
      bool dup = false;
      for (uint8_t j = 0; j < n; ++j) dup = dup || want[j] == key;
      if (!dup) want[n++] = key;
    }
  }
  uint8_t made = 0;
  for (uint8_t j = 0; j < n; ++j) {
    if (has(want[j])) continue;
    // a slot no wanted segment is in (there is one: MOTION_SHELF_SLOTS >= wanted)
    uint8_t victim = MOTION_SHELF_SLOTS;
    for (uint8_t i = 0; i < MOTION_SHELF_SLOTS && victim == MOTION_SHELF_SLOTS; ++i) {
      const uint32_t k = slots_[i].key.load(std::memory_order_relaxed);
      bool wanted = false;
      for (uint8_t w = 0; w < n; ++w) wanted = wanted || want[w] == k;
      if (!wanted) victim = i;
    }
    if (victim == MOTION_SHELF_SLOTS) break;
    if (traj_prepare_segment(t, static_cast<uint16_t>(want[j] & 0xFFFFu), req.tag, &slots_[victim])) {
      ++made;
      ++prepared_;
    }
  }
  return made;
}

TrajShelf SegmentShelf::view(uint32_t tag) const {
  TrajShelf s;
  s.slots = slots_;
  s.count = MOTION_SHELF_SLOTS;
  s.tag = tag;
  return s;
}

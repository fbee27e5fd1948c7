// The segment shelf (motion_shelf.h): segments worked out in loop() ahead of
// the control cycle give the very goals the cycle would have computed, are
// taken at every entry the loop could foresee, and never under another tag.
#include <gtest/gtest.h>

#include <string.h>

#include <algorithm>
#include <array>
#include <vector>

#include "motion_rig.h"
#include "motion_shelf.h"
#include "traj_interp.h"
#include "../test_traj/traj_test_util.h"

namespace {

Trajectory g_t;

// Segments of 1..28 ms and some of 100 ms, goals wandering with reversals and holds.
void short_segments(Trajectory* t, uint16_t n) {
  traj_clear(t);
  uint32_t t_ms = 0;
  for (uint16_t k = 0; k < n; ++k) {
    traj_add(t, t_ms, (uint16_t)(2048 + (k * 37) % 301), (uint16_t)(1024 + (k % 7) * 45),
             (uint16_t)(k % 5 == 0 ? 3000 : 3000 - k), (uint16_t)(1 + (k / 3) * 2));
    t_ms += k % 29 == 28 ? 100u : (uint32_t)(k % 29 + 1);
  }
}

// Samples every period_us (each a little early or late, as a timer interrupt
// is) through the whole trajectory with and without a shelf the "loop"
// services between samples; the goals must be equal; returns the entries
// of segments and how many of them took the shelf.
struct Walk {
  uint32_t entries;
  uint32_t shelved;
  uint32_t worked;       // entries that worked their segment out in the cycle, with the shelf
  uint32_t worked_alone; // the same without it
};
Walk walk(const Trajectory& t, uint32_t period_us, uint16_t tag, uint16_t view_tag, bool service) {
  static SegmentShelf shelf;  // ~300 B: not on the test's stack
  shelf.clear();
  TrajCursor with, without;
  traj_cursor_reset(&with);
  traj_cursor_reset(&without);
  Walk w = {0, 0, 0, 0};
  ShelfRequest req = {tag, TRAJ_NO_SEGMENT, 0};
  const uint32_t end_us = t.wp[t.count - 1].t_ms * 1000u;
  uint16_t last_seg = TRAJ_NO_SEGMENT;
  for (uint32_t k = 0;; ++k) {
    const uint32_t jitter = (k * 7919u) % 61u;  // 0..60 us late
    const uint32_t us = k * period_us + jitter;
    if (us > end_us) break;
    if (service) shelf.service(t, req, period_us);
    uint16_t a[PERSEUS_CHANNELS], b[PERSEUS_CHANNELS];
    const TrajShelf view = shelf.view(view_tag);
    traj_sample(t, &with, us, a, &view);
    traj_sample(t, &without, us, b);
    for (uint8_t ch = 0; ch < PERSEUS_CHANNELS; ++ch) {
      EXPECT_EQ(a[ch], b[ch]) << "at " << us << " us, channel " << int(ch);
      if (a[ch] != b[ch]) return w;
    }
    if (with.seg != last_seg) ++w.entries;
    last_seg = with.seg;
    req.seg = with.seg;
    req.t_us = us;
  }
  w.shelved = with.shelved;
  w.worked = with.worked;
  w.worked_alone = without.worked;
  return w;
}

}  // namespace

TEST(SegmentShelf, GoalsAreTheCyclesOwnAndEveryForeseenEntryTakesTheShelf) {
  short_segments(&g_t, 300);
  for (uint32_t period_us : {1000u, 2000u, 5000u, 10000u, 50000u}) {
    SCOPED_TRACE(period_us);
    Walk w = walk(g_t, period_us, 7, 7, true);
    ASSERT_GT(w.entries, 20u);
    // without the shelf, entries work their segment out in the cycle (short segments, jumps) ...
    EXPECT_GT(w.worked_alone, w.entries / 2);
    // ... with it none does, the first included (prepared from t = 0): each took the shelf or
    // a look-ahead the cycles before finished
    EXPECT_EQ(w.worked, 0u);
    EXPECT_GT(w.shelved, w.entries / 2);
  }
}

TEST(SegmentShelf, AShelfOfAnotherRunIsNeverTaken) {
  short_segments(&g_t, 120);
  Walk w = walk(g_t, 10000, 7, 8, true);
  ASSERT_GT(w.entries, 20u);
  EXPECT_EQ(w.shelved, 0u);
  EXPECT_EQ(w.worked, w.worked_alone);
}

TEST(SegmentShelf, AnEmptyShelfLeavesTheCycleToWorkItOut) {
  short_segments(&g_t, 120);
  Walk w = walk(g_t, 10000, 7, 7, false);
  ASSERT_GT(w.entries, 20u);
  EXPECT_EQ(w.shelved, 0u);
}

TEST(SegmentShelf, ASlotBeingWrittenIsNotTaken) {
  short_segments(&g_t, 40);
  TrajSegment slot;
  ASSERT_TRUE(traj_prepare_segment(g_t, 3, 5, &slot));
  EXPECT_EQ(slot.key.load(), (5u << 16) | 3u);
  // the writer clears the key first: a cycle in between finds no segment 3
  slot.key.store(TRAJ_NO_KEY);
  TrajShelf view = {&slot, 1, 5};
  TrajCursor c;
  traj_cursor_reset(&c);
  uint16_t out[PERSEUS_CHANNELS];
  traj_sample(g_t, &c, g_t.wp[3].t_ms * 1000u + 1, out, &view);
  EXPECT_EQ(c.seg, 3);
  EXPECT_EQ(c.shelved, 0u);
  slot.key.store((5u << 16) | 3u);
  traj_cursor_reset(&c);
  traj_sample(g_t, &c, g_t.wp[3].t_ms * 1000u + 1, out, &view);
  EXPECT_EQ(c.shelved, 1u);
}

TEST(SegmentShelf, NoSegmentPastTheLastWaypoint) {
  short_segments(&g_t, 10);
  TrajSegment slot;
  EXPECT_FALSE(traj_prepare_segment(g_t, (uint16_t)(g_t.count - 1), 1, &slot));
  EXPECT_EQ(slot.key.load(), TRAJ_NO_KEY);
  EXPECT_EQ(traj_segment_at(g_t, g_t.wp[g_t.count - 1].t_ms * 1000u), TRAJ_NO_SEGMENT);
  EXPECT_EQ(traj_segment_at(g_t, 0), 0);
  EXPECT_EQ(traj_segment_at(g_t, g_t.wp[4].t_ms * 1000u), 4);
  EXPECT_EQ(traj_segment_at(g_t, g_t.wp[4].t_ms * 1000u - 1), 3);
}

TEST(SegmentShelf, ServiceKeepsOnlyWhatTheNextSamplesNeed) {
  short_segments(&g_t, 200);
  static SegmentShelf shelf;
  shelf.clear();
  // before the first sample: the segments at t = 0 and one period on
  ShelfRequest req = {3, TRAJ_NO_SEGMENT, 0};
  EXPECT_GT(shelf.service(g_t, req, 10000), 0u);
  EXPECT_EQ(shelf.service(g_t, req, 10000), 0u);  // all there: nothing to do again
  TrajShelf v = shelf.view(3);
  bool seg0 = false;
  for (uint8_t i = 0; i < v.count; ++i) seg0 = seg0 || v.slots[i].key.load() == (3u << 16);
  EXPECT_TRUE(seg0);
  EXPECT_EQ(shelf.service(g_t, ShelfRequest{0, TRAJ_NO_SEGMENT, 0}, 10000), 0u);  // no run: no work
}

// 10 ms segments: the samples of the next 20 ms (every 10 ms, each +-200 us)
// fall in exactly the next three segments; the shelf holds those, prepares
// each once, and replaces only the one no sample needs any more.
TEST(SegmentShelf, ServicePreparesExactlyTheSegmentsOfTheNextSamples) {
  traj_clear(&g_t);
  for (uint16_t k = 0; k < 40; ++k) traj_add(&g_t, k * 10u, (uint16_t)(2048 + k), 2048, 2048, 1);
  static SegmentShelf shelf;
  shelf.clear();
  auto keys = [&]() {
    std::vector<uint32_t> out;
    const TrajShelf v = shelf.view(9);
    for (uint8_t i = 0; i < v.count; ++i)
      if (v.slots[i].key.load() != TRAJ_NO_KEY) out.push_back(v.slots[i].key.load() & 0xFFFFu);
    std::sort(out.begin(), out.end());
    return out;
  };
  // the cursor in segment 3 at t = 35 ms: samples at 45, 55, 65 ms
  ShelfRequest req = {9, 3, 35000};
  EXPECT_EQ(3u, shelf.service(g_t, req, 10000));
  EXPECT_EQ((std::vector<uint32_t>{4, 5, 6}), keys());
  EXPECT_EQ(3u, shelf.prepared());
  EXPECT_EQ(0u, shelf.service(g_t, req, 10000));  // all there: none again
  EXPECT_EQ(3u, shelf.prepared());
  // samples 100 us before a waypoint: each on both sides of it, four segments
  req = {9, 2, 29900};
  shelf.clear();
  EXPECT_EQ(4u, shelf.service(g_t, req, 10000));
  EXPECT_EQ((std::vector<uint32_t>{3, 4, 5, 6}), keys());
  // the cursor moves on to segment 4 at 45 ms: 7 comes in, 4 (entered) may go
  shelf.clear();
  req = {9, 3, 35000};
  shelf.service(g_t, req, 10000);
  req = {9, 4, 45000};
  EXPECT_EQ(1u, shelf.service(g_t, req, 10000));
  std::vector<uint32_t> k = keys();
  EXPECT_TRUE(std::find(k.begin(), k.end(), 7u) != k.end());
  for (uint32_t s : {5u, 6u}) EXPECT_TRUE(std::find(k.begin(), k.end(), s) != k.end()) << s;
  // the keys carry the tag: another run's view sees none of them
  const TrajShelf other = shelf.view(8);
  for (uint8_t i = 0; i < other.count; ++i) EXPECT_NE(8u, other.slots[i].key.load() >> 16);
  // clear empties every slot, the first included
  shelf.clear();
  EXPECT_TRUE(keys().empty());
  EXPECT_EQ(0u, shelf.prepared());
  // no period: nothing to foresee
  EXPECT_EQ(0u, shelf.service(g_t, req, 0));
}

TEST(SegmentShelf, TheRunTagIsNeverZeroNorAllOnes) {
  EXPECT_EQ(1, shelf_next_tag(0));
  EXPECT_EQ(2, shelf_next_tag(1));
  EXPECT_EQ(0xFFFE, shelf_next_tag(0xFFFD));
  EXPECT_EQ(1, shelf_next_tag(0xFFFE));
  EXPECT_EQ(2, shelf_next_tag(0xFFFF));
}

// The executor with the shelf a loop() services between its cycles: every
// segment entry of a short-segment run takes a prepared segment, none works
// its segment out in the cycle; without a shelf (or with tag 0) all do, and
// the goals are the same. Before any run it asks the loop for nothing.
namespace {
struct ShelfRun {
  uint32_t shelved, worked;
  std::vector<std::array<uint16_t, PERSEUS_CHANNELS>> goals;
};
ShelfRun run_with(const Trajectory& t, bool attach, uint16_t tag) {
  static SegmentShelf shelf;
  shelf.clear();
  Rig rig;
  if (attach) rig.ex.attach_shelf(&shelf);
  EXPECT_EQ(0u, rig.ex.shelf_request().tag);
  EXPECT_EQ(TRAJ_NO_SEGMENT, rig.ex.shelf_request().seg);
  EXPECT_EQ(0u, rig.ex.shelf_request().t_us);
  rig.place_at(t.wp[0]);
  const char* why = nullptr;
  EXPECT_TRUE(rig.ex.start(t, MODE_SMOOTH, rig.fb, rig.now_us, &why, tag)) << (why ? why : "");
  ShelfRun out = {0, 0, {}};
  for (int n = 0; n < 400 && rig.ex.running(); ++n) {
    ShelfRequest req = rig.ex.shelf_request();
    if (req.tag == 0) req = ShelfRequest{tag, TRAJ_NO_SEGMENT, 0};  // as App::service_shelf
    shelf.service(t, req, rig.period_us);
    CycleRecord r = rig.tick();
    std::array<uint16_t, PERSEUS_CHANNELS> g;
    for (int i = 0; i < PERSEUS_CHANNELS; ++i) g[i] = r.out.goal[i];
    out.goals.push_back(g);
  }
  out.shelved = rig.ex.segments_shelved();
  out.worked = rig.ex.segments_worked();
  EXPECT_EQ(0u, rig.ex.shelf_request().tag) << "the run is over: nothing to work for";
  return out;
}
}  // namespace

TEST(SegmentShelf, TheExecutorTakesEverySegmentFromTheShelf) {
  traj_clear(&g_t);
  for (uint16_t k = 0; k < 60; ++k)
    traj_add(&g_t, k * 20u, (uint16_t)(2048 + 2 * k), (uint16_t)(2048 - k), 2048, 1);
  ShelfRun with = run_with(g_t, true, 5);
  ShelfRun alone = run_with(g_t, false, 5);
  ShelfRun untagged = run_with(g_t, true, 0);
  ASSERT_GT(alone.worked, 40u);
  EXPECT_EQ(0u, with.worked);
  EXPECT_GT(with.shelved, 40u);
  EXPECT_EQ(alone.worked, untagged.worked);
  EXPECT_EQ(0u, untagged.shelved);
  EXPECT_EQ(alone.goals, with.goals);
}

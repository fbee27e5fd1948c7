// The run summary's final error: |present - last goal| per channel, whatever
// the side the actuator stopped on, to the count. Native host tests with
// the simulated arm of motion_rig.h.
#include <gtest/gtest.h>

#include "motion_rig.h"

static Trajectory g_final_traj;

TEST(MotionFinal, FinalErrorIsTheDistanceOnEitherSide) {
  Rig rig;
  make_push(&g_final_traj);
  rig.place_at(g_final_traj.wp[0]);
  ASSERT_TRUE(rig.ex.start(g_final_traj, MODE_SMOOTH, rig.fb, rig.now_us, nullptr));
  const uint32_t t0 = rig.now_us;
  const Waypoint& last = g_final_traj.wp[g_final_traj.count - 1];
  const int off[4] = {-1, 2, 0, 1};  // counts from the last goal where each stops
  for (int k = 0; k < 600 && rig.ex.running(); k++) {
    if (rig.now_us - t0 >= 1990000u) {
      for (int i = 0; i < 4; i++) {
        rig.plant.ax[i].pos = last.goal[i] + off[i];
        rig.plant.ax[i].vel = 0;
        rig.plant.ax[i].blocked = true;
      }
    }
    rig.tick();
  }
  const RunSummary& s = rig.ex.summary();
  ASSERT_EQ(RESULT_FINISHED, s.result) << Executor::cause_name(s.fail_cause);
  EXPECT_EQ(1, s.final_error[0]);
  EXPECT_EQ(2, s.final_error[1]);
  EXPECT_EQ(0, s.final_error[2]);
  EXPECT_EQ(1, s.final_error[3]);
}

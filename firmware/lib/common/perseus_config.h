// Every compile-time tunable of the PERSEUS firmware, in one place (grbl's
// config.h). Run-time settings read from the configuration file start from
// the defaults here (see settings.h); sizes here fix the RAM budget.
#ifndef PERSEUS_CONFIG_H
#define PERSEUS_CONFIG_H

// --- the arm: four channels in a fixed order, R0 R1 R2 then the gripper
#define PERSEUS_CHANNELS 4
#define PERSEUS_JOINTS 3
#define PERSEUS_GRIPPER_CHANNEL 3
// Before a per-channel loop of the control cycle: unrolled, no loop branch
// per channel (each taken branch costs up to 7 cycles from the Due's flash).
// GCC has the pragma from version 8; older ones (PlatformIO's 7.2.1, the
// Arduino IDE's 4.8.3) would warn about it, so it is left out there.
#define PERSEUS_PRAGMA_(x) _Pragma(#x)
#if defined(__clang__) || (defined(__GNUC__) && __GNUC__ >= 8)
#define PERSEUS_UNROLL_(n) PERSEUS_PRAGMA_(GCC unroll n)
#else
#define PERSEUS_UNROLL_(n)
#endif
#define PERSEUS_UNROLL_CHANNELS PERSEUS_UNROLL_(PERSEUS_CHANNELS)
#define PERSEUS_UNROLL_JOINTS PERSEUS_UNROLL_(PERSEUS_JOINTS)
#define PERSEUS_DEFAULT_IDS {1, 2, 3, 4}

// --- angle <-> count (perseus-system.md): 4096 counts a turn, joints 2048 = 0 deg
#define PERSEUS_COUNTS_PER_REV 4096
#define PERSEUS_JOINT_ZERO_COUNT 2048
#define PERSEUS_JOINT_MIN_COUNT 1024   // -90 deg: cables tear out beyond
#define PERSEUS_JOINT_MAX_COUNT 3072   // +90 deg
#define PERSEUS_GRIPPER_MIN_COUNT 1    // open, 0 deg (file counts)
#define PERSEUS_GRIPPER_MAX_COUNT 1025 // closed, 90 deg (file counts)
// The gripper's file counts sit next to the 0/4095 wrap; the servo is given
// file count + this offset (its Homing Offset moves the zero to match), so no
// goal ever lies near the boundary.
#define PERSEUS_GRIPPER_ZERO_OFFSET 1024

// --- geometry (metres), compass convention: angle 0 along +y, positive toward +x
#define PERSEUS_ROOT_OFFSET_M 0.04f
#define PERSEUS_L0_M 0.10f
#define PERSEUS_L1_M 0.10f
#define PERSEUS_L2_M 0.20f
#define PERSEUS_BODY_XMIN_M (-0.15f)
#define PERSEUS_BODY_XMAX_M 0.15f
#define PERSEUS_BODY_YMIN_M (-0.30f)
#define PERSEUS_BODY_YMAX_M 0.0f
#define PERSEUS_LINK_CLEARANCE_M 0.03f  // non-adjacent links (L0, L2) keep apart
#define PERSEUS_COLLISION_SAMPLES 8     // instants checked per segment on the device

// --- motion limits an XH430-W210 at 12 V can meet with margin
// no-load 50 rev/min = 3413 counts/s; 70 % of it:
#define PERSEUS_MAX_VELOCITY_CPS 2389
#define PERSEUS_MAX_ACCEL_CPS2 20000
#define PERSEUS_APPROACH_VELOCITY_CPS 400  // move to the first waypoint slowly

// --- trajectories
#define PERSEUS_MAX_WAYPOINTS 1024
#define PERSEUS_TRAJ_MAX_LINE 96          // bytes, without the line end
#define PERSEUS_NAME_MAX 8                // 8.3 file names: the 8
#define PERSEUS_MAX_DURATION_MS 3600000UL
#define PERSEUS_LEGACY_INTERVAL_MS 200    // legacy files carry no time

// --- checking a file from loop() in slices (no loop() call may hold up the
// link, `stop` and the run log for long: target <= 20 ms of M3 time each).
// One waypoint's checks (peaks of 4 cubics, 8 poses of forward kinematics
// with sinf/cosf, body and clearance tests) cost ~1-2 ms on the 84 MHz M3.
#define PERSEUS_CHECK_SLICE_WAYPOINTS 4   // waypoints checked per loop() call: <= ~8 ms
// Bytes of a file fed to the parser per loop() call. An upload is checked
// as it is parsed; a data line is at least 10 bytes ("0 1 1 1 1\n"), so
// 40 bytes hold at most 4 waypoints: the same bound as above.
#define PERSEUS_CHECK_SLICE_BYTES 40

// --- RAM the run log and the live stream use (static: the Due has 96 KB and
// the budget is 48 KB, scripts/m3_image.sh)
// Samples (28 B each) from the control cycle to loop(). They wait here while
// loop() is stuck (a WiFi call: up to seconds on the Due; an SD write: ~100
// ms) and while the log's text ring is full: 256 = 2.56 s at 100 Hz, 0.26 s
// at 1 kHz. A sample that finds it full is counted into the log's "dropped".
#define PERSEUS_TELEMETRY_QUEUE 256
// The run log's CSV text ring (a line is ~60 B, at most 96): it only has to
// gather a 512 B sector per card write and hold the lines of one drain
// meanwhile; longer stalls wait in the binary queue above, which costs half
// the bytes per sample (loop() takes no sample the ring has no room for).
#define PERSEUS_LOG_BUFFER 2048

// --- execution
#define PERSEUS_DEFAULT_CONTROL_HZ 100
#define PERSEUS_MIN_CONTROL_HZ 10
#define PERSEUS_MAX_CONTROL_HZ 1000
#define PERSEUS_DEFAULT_BAUD 1000000UL
// What a control period must hold beside the exchange's wire time and Return
// Delay Times (Chain::max_rate_hz), on the Due. The cycle sends first and
// computes after (App::control_cycle), so only its first part precedes the
// first byte: collecting the replies and encoding the two packets (~1 300
// cycles, a stated figure, docs/performance.md); the rest of its CPU time
// (the budget of one cycle: 8 400 cycles at 84 MHz) overlaps the exchange,
// and the period must still hold all of it. Each status packet's (and Fast
// Sync Read section's) reply latency beyond RDT, ~20 us measured on AX-12 at
// RDT 0 (Xevelabs' USB2AX protocol notes; none published for the X series);
// the RS-485 driver enable before our packet (the transceiver's, ~1 us); and
// a share of the wire time for replies that come a little later than that.
// Measured on the simulated-clock rig (tests_hil_sim/simclock_rig.py).
#define PERSEUS_CYCLE_CPU_US 100
#define PERSEUS_CYCLE_PRE_US 15
#define PERSEUS_SERVO_LATENCY_US 20
#define PERSEUS_BUS_TURNAROUND_US 1
#define PERSEUS_RATE_SLACK_PERCENT 1
#define PERSEUS_STEP_TOLERANCE 10          // counts, as the original
#define PERSEUS_STEP_TIMEOUT_MS 3000       // per waypoint in step mode
#define PERSEUS_TRACKING_LIMIT 200         // counts of following error before a fault
#define PERSEUS_MAX_MISSED_REPLIES 3       // consecutive, per actuator
#define PERSEUS_BUS_WATCHDOG_20MS 10       // servos stop 200 ms after the controller dies

// --- stall: a joint pushing against an obstacle. Position mode with the
// factory P gain (900) saturates the drive at ~126 counts of error; at a
// standstill the current then reaches the stall current, 1.3 A at 12 V =
// 483 units of 2.69 mA (Present Current, XH430-W210 e-manual). Caught when
// all three hold together for PERSEUS_STALL_MS; joints only (the gripper
// squeezes what it holds, its overload shutdown protects it).
#define PERSEUS_STALL_CURRENT 290   // 60 % of stall: above R0's bench gravity load (37 %, perseus-system.md) plus acceleration
#define PERSEUS_STALL_ERROR 30      // counts behind the goal: a servo holding or following its goal shows less at that current
#define PERSEUS_STALL_MOTION 10     // counts the horn may move in the window and still be "not following"
#define PERSEUS_STALL_MS 150        // longer than a load's start-up surge; well under the 3.8 s the tracking limit took

#endif

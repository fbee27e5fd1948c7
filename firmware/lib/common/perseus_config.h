// Every compile-time tunable of the PERSEUS firmware, in one place (grbl's
// config.h): the arm's and the system's here, with unit, range and reason;
// those that size or time one library's own work beside its code, each
// named in the index at the end of this file with where it lives (its unit,
// range and reason stand there). Run-time settings read from the
// configuration file start from the defaults here (see settings.h); sizes
// here fix the RAM budget. Context: none (constants only).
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
// An upload is checked as it arrives, from what is already on the card: over
// TCP it is taken at most this far ahead of its check, so after its last
// byte the check has at most this much left (~0.1 s of M3 time for the
// densest 1024-waypoint file, issue 23 section 5). The console is never
// held back (its bytes would be lost): there the check may lag further.
#define PERSEUS_CHECK_LAG_BYTES 1024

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
// first byte: collecting the replies and encoding the two packets. Measured
// on the Due image in the virtual Due (tools/virtual_due/budget.py, the
// steady cycle's first start bit after the interrupt's entry, worst over its
// workloads): 43.8 us with Fast Sync Read (the console's line full), 41.1 us
// with Sync Read (four replies taken in turn) at the cost model's low bound,
// 70.2 / 63.8 us at its high bound. The period assumes 50 us for both (the
// Fast Sync Read figure + 14 %: the flash accelerator keeps most fetches
// near the low bound; Sync Read's replies, stuffed ones too, are taken in
// turn and come in under it). The rest of its CPU time
// (the budget of one cycle: 8 400 cycles at 84 MHz) overlaps the exchange,
// and the period must still hold all of it. Each status packet's (and Fast
// Sync Read section's) reply latency beyond RDT, ~20 us measured on AX-12 at
// RDT 0 (Xevelabs' USB2AX protocol notes; none published for the X series);
// the RS-485 driver enable before our packet (the transceiver's, ~1 us); and
// a share of the wire time for replies that come a little later than that.
// Measured on the simulated-clock rig (tests_hil_sim/simclock_rig.py).
#define PERSEUS_CYCLE_CPU_US 100
#define PERSEUS_CYCLE_PRE_US 50
#define PERSEUS_CYCLE_PRE_SYNC_US 50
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

// --- the index: tunables kept beside the code they size or time, by file
// (each with its unit, range and reason there). Common.ConfigIndexNamesEveryTunable
// (tests_native/test_common) fails on a define a firmware header adds and
// this list does not name.
//
// firmware/lib/link/link_config.h: the host link's buffers, sessions, time-outs and authentication
//   LINK_MAX_LINE LINK_MAX_OUT_LINE LINK_OUT_CAPACITY LINK_REPLY_ROOM LINK_IN_CHUNK LINK_UPLOAD_BURST
//   LINK_MAX_TCP_SESSIONS LINK_MAX_UPLOAD_BYTES LINK_UPLOAD_STALL_MS LINK_REPLY_TIMEOUT_MS
//   LINK_READER_STALL_MS LINK_PAGE_LINES LINK_KEY_BYTES LINK_NONCE_BYTES LINK_CHALLENGE_MS
//   LINK_BACKOFF_BASE_MS LINK_BACKOFF_MAX_MS LINK_BACKOFF_FORGET_MS LINK_AUTH_SOURCES
//   LINK_AUTH_GLOBAL_FAILS LINK_AUTH_GLOBAL_WINDOW_MS LINK_UNAUTH_LIFETIME_MS LINK_IDLE_AUTH_MS
//   LINK_GATE_OUT_CAPACITY LINK_GATE_MS LINK_PREEMPT_MIN_AGE_MS LINK_DATAGRAM_BURST
//   LINK_GATE_DEFER_MS LINK_CLOSE_LINGER_MS LINK_UPLOAD_BASE_MS LINK_UPLOAD_MIN_BPS
// firmware/lib/dxl/dxl_config.h: the Dynamixel master's packet sizes and bus time-outs
//   DXL_MAX_TX_PACKET DXL_MAX_REPLY_DATA DXL_MAX_REPLIES DXL_TX_STALL_US DXL_BROADCAST_PING_SLOT_US
//   DXL_RX_CHUNK
// firmware/lib/dxl/dxl_fast.h: DXL_MAX_FAST_DATA (bytes per actuator of a Fast Sync Read)
// firmware/lib/chain/chain.h: the chain's scan, retries, boot pings, offline detection, drive limit
//   PERSEUS_SCAN_MAX_ID PERSEUS_SCAN_SLOTS PERSEUS_VELOCITY_LIMIT PERSEUS_JOB_RETRIES
//   PERSEUS_BOOT_PING_TRIES PERSEUS_BOOT_PING_WAIT_MS PERSEUS_OFFLINE_SILENCE_MS
// firmware/lib/motion/motion_types.h: the drive limits bring-up writes and the stall check scales by
//   PERSEUS_PWM_LIMIT PERSEUS_CURRENT_LIMIT PERSEUS_POSITION_P_GAIN MOTION_PWM_FULL_SCALE
//   MOTION_STALL_DRAW_FULL MOTION_CHANNEL_NONE
// firmware/lib/motion/motion_executor.h: the executor's queues and its own run-time defaults
//   MOTION_EVENT_QUEUE MOTION_WAYPOINTS_PER_CYCLE MOTION_APPROACH_ACCEL_CPS2 MOTION_TRACKING_LAG_CYCLES
//   MOTION_FEEDBACK_TIMEOUT_MS MOTION_LATE_LIMIT_MS MOTION_MAX_TIMEOUT_MS
// firmware/lib/motion/motion_health.h: MOTION_GOAL_HISTORY (cycles of goals the tracking check keeps)
// firmware/lib/motion/motion_shelf.h: the segments loop() works out ahead of the control cycle
//   MOTION_SHELF_SLOTS MOTION_SHELF_HORIZON_US MOTION_SHELF_JITTER_US
// firmware/lib/store/store_traj.h: the trajectory store's capacity, folder and card I/O chunks
//   PERSEUS_STORE_MAX_TRAJ PERSEUS_STORE_MAX_BYTES STORE_TRAJ_DIR STORE_RECORD_BYTES
//   STORE_WRITE_CHUNK STORE_READ_CHUNK STORE_REREAD_BYTES
// firmware/lib/store/store_log.h: the run logs kept, their folder, names and flushing
//   PERSEUS_LOG_MAX_KEEP STORE_LOG_DIR STORE_LOG_NAME_MAX STORE_LOG_MAX_NUMBER STORE_LOG_FLUSH_MIN
//   STORE_LOG_LINE_MAX
// firmware/lib/store/store_fs.h: STORE_PATH_MAX (longest path the store builds)
// firmware/lib/settings/settings.h: the configuration file's name, line and error limits, defaults
//   SETTINGS_FILE_NAME SETTINGS_LINE_MAX SETTINGS_MAX_ERRORS SETTINGS_SSID_MAX SETTINGS_PASSWORD_MAX
//   SETTINGS_KEY_BYTES PERSEUS_DEFAULT_TCP_PORT PERSEUS_DEFAULT_LOG_KEEP SETTINGS_LOG_KEEP_MAX
// firmware/lib/app/app.h: APP_LOG_WRITE_BUDGET APP_SETTINGS_ERRORS_KEPT (the loop's log writes, status)
// firmware/lib/app/app_mailbox.h: the queues between the control cycle and the loop
//   APP_NOTICE_QUEUE APP_NOTICE_RESERVE APP_JOB_RESULT_QUEUE APP_REQUEST_QUEUE APP_TELEMETRY_QUEUE
// firmware/lib/common/perseus_version.h: PERSEUS_FW_VERSION_MAX; perseus_version.cpp:
//   PERSEUS_FW_VERSION (set by the build from git, scripts/fw_version.py)
// firmware/src/due/due_config.h: the Due board's pins, UART and bus buffers, interrupt priorities,
//   control period bounds, watchdog, card and WiFi/TCP timing
//   DUE_SD_SELECT_PIN DUE_WIFI_SELECT_PIN DUE_WIFI_READY_PIN DUE_CYCLE_PIN DUE_CONSOLE_BAUD
//   DUE_CONSOLE_QUEUE DUE_BUS_RX_BYTES DUE_BUS_TX_SLOT DUE_BAUD_MAX_ERROR_PPM DUE_BUS_MARGIN_US
//   DUE_PRIO_CONSOLE_UART DUE_PRIO_SYSTICK DUE_PRIO_CONTROL DUE_PRIO_CONSOLE_PUMP DUE_PRIO_USB DUE_CONTROL_MIN_PERIOD_US
//   DUE_CONTROL_MAX_PERIOD_US DUE_WATCHDOG_MS DUE_FS_HANDLES DUE_FS_READ_CHUNK DUE_WIFI_POLL_MS
//   DUE_WIFI_JOIN_TIMEOUT_MS DUE_WIFI_LINK_CHECK_MS DUE_WIFI_RETRY_MIN_MS DUE_WIFI_RETRY_MAX_MS
//   DUE_WIFI_SHIELD_WAIT_MS DUE_TCP_POLL_MS DUE_TCP_READ_BURST DUE_TCP_READ_PER_LOOP DUE_TCP_WRITE_CHUNK
//   DUE_TRNG_SPINS
// firmware/src/due/due_net.h: DUE_TCP_SLOTS (the link's sessions and its stop gate)
// firmware/src/native/native_fs.h: NATIVE_FS_HANDLES NATIVE_FS_ROOT_MAX (open files, root path length)
// firmware/src/native/native_net.h: the Linux board's TCP keep-alive, accept and listen limits
//   NATIVE_KEEPIDLE_S NATIVE_KEEPINTVL_S NATIVE_KEEPCNT NATIVE_USER_TIMEOUT_MS NATIVE_ACCEPT_PAUSE_MS
//   NATIVE_LISTEN_QUEUE NATIVE_TCP_CLIENTS
// firmware/src/native/native_sim.h: NATIVE_SIM_RX_BYTES NATIVE_SIM_MAX_PACKET NATIVE_SIM_LINK_TIMEOUT_MS
//   (the lock-step link to the emulator)
// firmware/src/native/native_board.h: NATIVE_SIM_BUS_MARGIN_US (the simulated bus's reply margin)

#endif

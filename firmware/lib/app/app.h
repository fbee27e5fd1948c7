// The PERSEUS firmware, the same on every board: setup() and loop() do the
// slow work (host link, card, logs), control_cycle() drives the arm at the
// control rate and touches only the servo port and memory, so the Due can
// call it from a timer interrupt while loop() is stuck in a WiFi call.
// A file per context: app_setup.cpp (set-up), app_loop.cpp (the loop's
// round), app_control.cpp (the control interrupt), app_commands.cpp (the
// command table's APP commands) with their handlers by concern in
// app_run.cpp, app_jobs.cpp, app_store.cpp and app_reply.cpp.
#ifndef APP_H
#define APP_H

#include <stdint.h>
#include <atomic>

#include "app_board.h"
#include "app_mailbox.h"
#include "app_traj_sink.h"
#include "chain.h"
#include "dxl_master.h"
#include "link_hub.h"
#include "link_stop.h"
#include "motion_executor.h"
#include "settings.h"
#include "store_log.h"
#include "store_traj.h"
#include "traj_types.h"

#define APP_LOG_WRITE_BUDGET 512      // bytes of run log written per loop() call
#define APP_SETTINGS_ERRORS_KEPT 8    // configuration errors shown by `status`

class App : public hostlink::CommandHandler, public hostlink::UploadSink {
 public:
  // The board must outlive the app (both are static objects on the Due).
  explicit App(Board& board);

  // Read the configuration, bring up the chain, open the link. Call once.
  void setup();
  // The slow work; call as often as possible. Bounded time per call on its own
  // (a board's WiFi calls may block, which is why the control cycle is apart).
  void loop();
  // One control cycle: bounded, non-blocking, touches only the bus and RAM.
  void control_cycle();
  // Safe from any context (an interrupt included): stop the arm at the next cycle.
  // A stop applies to what was running or queued when it came, never to a
  // later command: each stop is counted, each request carries the count.
  void request_stop() { stop_count_.fetch_add(1, std::memory_order_acq_rel); }
  // Raw console bytes seen by the control interrupt (Due): honours `stop`
  // even while loop() is blocked.
  void scan_console_byte(uint8_t b) {
    // bytes of an upload over the console are data, not commands
    if (hub_.upload_session() == hostlink::LinkHub::CONSOLE) {
      stop_scanner_.reset();
      return;
    }
    if (stop_scanner_.feed(b)) request_stop();
  }

  // Board option (perseus-native --baud): wins over bus_baud of the card's file.
  void override_bus_baud(uint32_t baud) { baud_override_ = baud; }

  uint32_t control_period_us() const { return period_us_; }
  // The last run's segment entries that took a segment loop() prepared / that
  // worked theirs out in the control cycle (motion_shelf.h); read between runs.
  uint32_t segments_shelved() const { return executor_.segments_shelved(); }
  uint32_t segments_worked() const { return executor_.segments_worked(); }
  const Settings& settings() const { return settings_; }
  // For the native board's exit status and the tests.
  bool chain_online() const;
  // loop() has a sliced check going (an upload's commit, a run's load, or the
  // check alongside an upload with bytes on the card it has not taken): the
  // board then calls it again without waiting for the next cycle.
  bool checking() const { return run_check_ || store_.committing() || store_.upload_check_behind(); }

  // The long replies, each sent through the link's paging path.
  enum ReplyKind : uint8_t { REPLY_SHOW, REPLY_LOG_FILE, REPLY_LIST, REPLY_LOGS, REPLY_STATUS };
  // What one `status` reply shows, taken when it was asked for (one per session).
  struct StatusSnapshot {
    ControlStatus st;
    char run_name[PERSEUS_NAME_MAX + 1];
    uint16_t store_count;
    uint16_t log_count;
    char network[96];                     // board_.network_state(), as long as the Due's
    char diagnostics[LINK_MAX_OUT_LINE];  // board_.diagnostics(), longer than a line can show
  };
  // Line i of a long reply (list, log list, status from snap) for its pager:
  // 1 data, 0 skip, -1 t holds the closing ok text.
  int reply_line(uint8_t kind, uint16_t i, const StatusSnapshot* snap, hostlink::TextBuf& t);

  // hostlink::CommandHandler
  void on_command(hostlink::Session& s, const hostlink::Command& c) override;
  void on_stop(hostlink::Session& s, hostlink::TextBuf& note) override;
  void on_session_end(hostlink::Session& s) override;
  void on_control_lost(hostlink::Session& s, const char* why) override;
  // hostlink::UploadSink (the trajectory store, behind validation)
  bool upload_begin(const char* name, uint32_t size, uint32_t crc, char* err, size_t cap) override;
  bool upload_may_store(const char* name, uint32_t size, uint32_t crc, bool replace, char* err, size_t cap) override;
  bool upload_write(const uint8_t* d, size_t n, char* err, size_t cap) override;
  Commit upload_commit(char* msg, size_t cap) override;
  void upload_abort() override;
  size_t upload_room() override;

 private:
  // setup
  void read_settings();
  void apply_settings();
  // control side
  void control_request(const ControlRequest& r);
  void control_publish(uint32_t now_us);
  void notify(const ControlNotice& n);
  // loop side
  void drain_notices();
  void drain_telemetry(bool hold_back = true);
  void on_motion_event(const MotionEvent& e);
  void on_job_result(const ChainJobResult& r);
  // A request to the control side, stamped with the stops asked so far.
  bool post(const ControlRequest& r) {
    ControlRequest stamped = r;
    stamped.stops = stop_count_.load(std::memory_order_acquire);
    return requests_.push(stamped);
  }
  // the commands of link_command_table.h whose owner is APP
  void cmd_status(hostlink::Session& s, const hostlink::Command& c);
  int status_line(const StatusSnapshot& snap, uint16_t i, hostlink::TextBuf& t);
  void say_banner();
  void cmd_list(hostlink::Session& s, const hostlink::Command& c);
  void cmd_show(hostlink::Session& s, const hostlink::Command& c);
  void cmd_run(hostlink::Session& s, const hostlink::Command& c);
  bool run_preconditions(hostlink::Session& s);
  void run_refused(hostlink::Session& s, uint8_t mode, const char* err);
  bool torque_allows(hostlink::Session& s, uint8_t mode, const char* name);  // false: refused (replied)
  void service_run_check();
  void service_shelf();
  void service_upload_check();
  void start_run(hostlink::Session& s, uint8_t mode, const char* name);
  void cmd_delete(hostlink::Session& s, const hostlink::Command& c);
  void cmd_log(hostlink::Session& s, const hostlink::Command& c);
  void cmd_torque(hostlink::Session& s, const hostlink::Command& c);
  void cmd_scan(hostlink::Session& s, const hostlink::Command& c);
  void cmd_reboot(hostlink::Session& s, const hostlink::Command& c);
  void cmd_job(hostlink::Session& s, uint8_t job, uint32_t arg);
  void cmd_baud(hostlink::Session& s, const hostlink::Command& c);
  void run_ended();
  void watch_run_log();
  uint32_t fitted_period_us(bool fast, bool say);
  void fit_period_to_read();

  Board& board_;
  Settings settings_;
  uint16_t settings_errors_;   // entries refused
  uint16_t settings_notes_;    // reports kept (errors and notes)
  char settings_error_text_[APP_SETTINGS_ERRORS_KEPT][160];

  // control side (owned by control_cycle once started)
  dxl::Master master_;
  Chain chain_;
  hostlink::LinkHub hub_;

 public:
  // The board's loop sleeps on what the link can serve (native poll set).
  const hostlink::LinkHub& link() const { return hub_; }

 private:
  std::atomic<uint32_t> period_us_;   // the control period in use (loop side reads it for status)
  bool period_fast_;           // period_us_ was fitted to a Fast Sync Read
  Executor executor_;
  uint8_t pending_run_mode_;
  uint16_t pending_run_tag_;   // its shelf tag
  SegmentShelf shelf_;         // segments worked out in loop() ahead of the cycle (loop writes)
  uint16_t shelf_tag_;         // loop side: the tag of the last run posted
  bool pending_run_;
  bool goal_written_;          // any goal since start-up (status shows none before)
  uint32_t cycles_;
  uint32_t max_cycle_us_;
  uint32_t last_cycle_start_us_;
  uint16_t last_goal_[PERSEUS_CHANNELS];
  MotionOutput unsent_;        // goals the executor asked for that the bus has not taken yet
  hostlink::StopScanner stop_scanner_;
  std::atomic<uint32_t> stop_count_;  // stops requested (any context)
  uint32_t stops_seen_;               // control cycle: stops acted on
  std::atomic<bool> started_;

  // crossing
  SpscQueue<ControlRequest, APP_REQUEST_QUEUE> requests_;
  SpscQueue<ControlNotice, APP_NOTICE_QUEUE> notices_;
  std::atomic<uint32_t> waypoints_untold_;  // waypoint notices left out (queue near full); control side counts
  uint32_t waypoints_untold_told_;          // loop side: how many of them it has said
  SpscQueue<ChainJobResult, APP_JOB_RESULT_QUEUE> job_results_;
  SpscQueue<TelemetrySample, APP_TELEMETRY_QUEUE> telemetry_;
  uint32_t telemetry_lost_seen_;   // telemetry_.dropped() as far as loop() has told the run log
  StatusBoard status_;

  // loop side
  TrajStore store_;
  RunLog run_log_;
  TrajLimits limits_;
  TrajSink traj_sink_;
  Trajectory run_traj_;        // what the executor runs (not touched by loop() while a run is on);
                               // between runs also where an uploaded legacy file is checked
  char run_name_[PERSEUS_NAME_MAX + 1];
  char upload_name_[PERSEUS_NAME_MAX + 1];
  bool run_active_;
  uint8_t run_owner_;  // the session whose run command started the run in progress
  bool run_check_;             // a `run` is loading + checking its file in slices (reply at the end)
  bool upload_check_room_;     // the upload's check was given run_traj_ for a legacy file
  uint8_t run_check_mode_;
  uint8_t run_check_session_;
  char run_check_name_[PERSEUS_NAME_MAX + 1];
  uint32_t run_log_number_;    // the log of the current or last run; 0: it has none
  bool log_watch_;             // that log is not yet all on the card
  bool log_error_told_;        // its first write failure has been told
  uint8_t job_session_;        // who waits for the running job's reply
  uint8_t job_kind_;
  uint32_t baud_target_;
  char setup_note_[160];
  uint32_t baud_override_;
  bool banner_due_;
};

#endif

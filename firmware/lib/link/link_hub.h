// The host link: the console session and a few TCP sessions, and the rules
// that hold across them. The hub does authentication, control (one TCP
// client at a time may change things), uploads and stop itself; everything
// else goes to the app's CommandHandler. service(now_ms) does a bounded
// amount of work per call and never blocks.
#ifndef LINK_HUB_H
#define LINK_HUB_H

#include <stddef.h>
#include <stdint.h>

#include "link_command.h"
#include "link_config.h"
#include "link_guard.h"
#include "link_session.h"
#include "link_stream.h"
#include "link_text.h"
#include "link_upload.h"

namespace hostlink {

// What the app implements.
class CommandHandler {
 public:
  // Every checked command the hub does not handle itself: status, list,
  // show, run, delete, log, torque, scan, baud, reboot. Reply through s (data lines
  // then ok or error, at most LINK_REPLY_ROOM bytes here), or hand the reply
  // to a Pager with s.pager() (every longer reply), or close it later from loop().
  virtual void on_command(Session& s, const Command& c) = 0;
  // `stop` from s: stop the arm now. Put a short note for the reply in note.
  virtual void on_stop(Session& s, TextBuf& note) = 0;
  // s's peer went away (its pager, if any, was cancelled before).
  virtual void on_session_end(Session& s) { (void)s; }
  // s held control and lost it without giving it up: closed quiet, peer
  // gone, failed authentication (why says which). Not called for `release`.
  virtual void on_control_lost(Session& s, const char* why) {
    (void)s;
    (void)why;
  }

 protected:
  ~CommandHandler() {}
};

class LinkHub : public SlotChooser {
 public:
  static const uint8_t CONSOLE = 0;
  static const uint8_t NO_SESSION = 0xFF;
  static const uint8_t SESSIONS = 1 + LINK_MAX_TCP_SESSIONS;

  LinkHub(CommandHandler& handler, UploadSink& sink, Entropy& entropy);

  // --- set-up (before the first service)
  // The USB console: trusted, never asked for authentication.
  void attach_console(LinkStream* s);
  // TCP slot i (0-based). The board keeps one stream object per slot.
  void attach_tcp(uint8_t slot, LinkStream* s);
  // The stop gate: the connection the board hands over when every session
  // is taken (slot GATE_SLOT of free_tcp_slot()). It reads one line for at
  // most LINK_GATE_MS: `stop` is done and answered, anything else gets the
  // busy line; then the hub closes it.
  void attach_gate(LinkStream* s);
  // UDP `stop` (LinkHub::service_datagrams): the stop no client can starve.
  void attach_datagram(DatagramPort* p);
  static const uint8_t GATE_SLOT = LINK_MAX_TCP_SESSIONS;
  // free_tcp_slot(): leave a waiting connection where it is for now.
  static const int WAIT_SLOT = -2;
  // The pre-shared key. False (and TCP is read-only) unless it is 32 bytes
  // and not all zero, which is what an unset configuration gives.
  bool set_key(const uint8_t* key, size_t len);
  bool key_valid() const { return key_valid_; }
  // Time without an upload byte after which the upload is abandoned (at least 100 ms).
  void set_upload_stall_ms(uint32_t ms) { stall_ms_ = ms < 100 ? 100 : ms; }

  // --- running
  // Read, run commands, move upload bytes, write output: bounded work.
  void service(uint32_t now_ms);
  // A TCP slot whose last session has ended, for a new connection; else
  // GATE_SLOT when the stop gate is free; -1 if none (refuse it). Sessions
  // whose peer has just gone are ended first, so a quick reconnect is never
  // refused; and for LINK_GATE_DEFER_MS after the sessions are first found
  // full it says WAIT_SLOT (accept nothing yet): a close that is still on
  // its way frees a session slot meanwhile.
  // Ask only when a connection is waiting: a keyless session that has had
  // LINK_PREEMPT_MIN_AGE_MS is closed to make room for it.
  int free_tcp_slot() override;
  const char* refuse_line() override { return busy_line(); }
  // The line the board sends (then closes) when not even the gate is free.
  static const char* busy_line() { return "error busy: all TCP sessions are in use\n"; }

  // For a board that sleeps until its streams are ready: TCP slot i (the gate
  // is slot GATE_SLOT) will take input now / has output waiting for its peer.
  // A session whose next line waits for output room takes none: polling its
  // input would wake the loop at once, forever, while the peer reads nothing.
  bool takes_input(uint8_t slot) const;
  bool has_output(uint8_t slot) const;

  // "* text" to every connected session (dropped and counted where full).
  void event(const char* text);
  // "~ csv" to the sessions watching (dropped and counted, never waited for).
  void telemetry(const char* csv);
  // How many sessions are watching (skip formatting telemetry when none).
  uint8_t watchers() const;

  Session& session(uint8_t id) { return sessions_[id]; }
  // The session holding control, or NO_SESSION.
  uint8_t controller() const { return controller_; }
  // True while an upload is running (on any session).
  bool uploading() const { return upload_owner_ != NO_SESSION; }
  // The session uploading, or NO_SESSION. While it is CONSOLE the console's
  // bytes are data: the board's StopScanner should not act on them.
  uint8_t upload_session() const { return upload_owner_; }
  // Failed authentications still remembered (every source; a success clears its own).
  uint32_t auth_failures() const { return guard_.remembered(); }

 private:
  void service_session(Session& s);
  void service_gate();
  void service_datagrams();
  void preempt(Session& s);
  void gate_answer(LineAssembler::Result r);
  void check_quiet(Session& s);
  void begin_close(Session& s);
  void finish_close(Session& s);
  int find_free_slot();
  void end_session(Session& s);
  void abandon_upload(Session& s);
  void take_input(Session& s);
  bool fill_input(Session& s);
  void handle_result(Session& s, LineAssembler::Result r);
  void dispatch(Session& s, LineAssembler::Result r);
  // the commands (link_command_table.h): who may run each, and the hub's own
  void run_command(Session& s, const Command& c);
  bool may_run(Session& s, const CommandSpec& c);
  void cmd_help(Session& s, const Command& c);
  void cmd_stop(Session& s, const Command& c);
  void cmd_auth(Session& s, const Command& c);
  void cmd_put(Session& s, const Command& c);
  void cmd_watch(Session& s, const Command& c);
  void cmd_release(Session& s, const Command& c);
  void do_stop(Session& s, const Command& c);
  void flush_stop_reply(Session& s);
  void take_control(Session& s);
  void release_control(Session& s, const char* why);
  void upload_step(Session& s);
  void upload_finish(Session& s);
  void upload_fail_line(Session& s, const char* what);
  void check_reply_timeout(Session& s);

  // The help text, one line at a time.
  class HelpPager : public Pager {
   public:
    HelpPager() : line_(0) {}
    void start() { line_ = 0; }
    Step line(Session& s, TextBuf& t) override;
    void next() override { ++line_; }

   private:
    uint8_t line_;
  };

  CommandHandler& handler_;
  UploadSink& sink_;
  Entropy& entropy_;
  Session sessions_[SESSIONS];
  HelpPager help_[SESSIONS];
  DatagramPort* datagram_;
  Session gate_;  // the stop gate, outside sessions_: it never runs another command
  uint8_t out_store_[SESSIONS][LINK_OUT_CAPACITY];  // each session's output
  uint8_t gate_out_[LINK_GATE_OUT_CAPACITY];        // the gate's: its one reply line
  bool full_seen_;        // free_tcp_slot found every session taken ...
  uint32_t full_since_;   // ... since then
  uint32_t now_;

  // authentication: the back-off is per source (reconnecting does not reset it), capped globally
  uint8_t key_[LINK_KEY_BYTES];
  bool key_valid_;
  AuthGuard guard_;

  uint8_t controller_;

  // the one upload in progress
  uint8_t upload_owner_;
  char upload_name_[PERSEUS_NAME_MAX + 1];
  uint32_t upload_size_;
  uint32_t upload_crc_expected_;
  uint32_t upload_crc_;
  uint32_t upload_received_;
  uint32_t upload_last_byte_ms_;
  uint32_t upload_start_ms_;
  uint32_t upload_limit_ms_;  // the whole upload must arrive within this
  bool upload_failed_;
  char upload_err_[96];
  uint32_t stall_ms_;
};

}  // namespace hostlink

#endif

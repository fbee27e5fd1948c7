// Replies longer than a line: status, list, show and log, produced a line at
// a time through the link's paging path by one ReplyPager per session.
// Context: loop(); show and log NAME read the card a chunk at a time as their
// reader takes the lines. status shows a snapshot of the status board.
#include "app.h"

#include <string.h>

#include "app_internal.h"
#include "crypto_crc32.h"
#include "link_text.h"
#include "perseus_version.h"
#include "traj_torque.h"

using hostlink::Command;
using hostlink::LinkHub;
using hostlink::Session;
using hostlink::TextBuf;

using namespace app_detail;

// The firmware's long replies (show, log NAME, list, log, status), one line
// at a time through the link's paging path, which writes each line once and
// never drops one. A session has one reply at a time, so each session has one
// ReplyPager and the kinds share its storage.
class ReplyPager : public hostlink::Pager {
 public:
  ReplyPager() : app_(nullptr), kind_(App::REPLY_LIST), next_(0) {}

  // A stored trajectory, pinned to the version e: if another session
  // replaces it meanwhile, the reply ends in an error instead of mixing two.
  void start_show(App* app, TrajStore* store, const char* name, const StoreEntry& e) {
    start_file(app, App::REPLY_SHOW, name);
    file_.store = store;
    file_.seq = e.seq;
    file_.crc32 = e.crc32;
  }
  // A run log (append-only: a log still being written is shown as far as it is).
  void start_log(App* app, RunLog* log, const char* name) {
    start_file(app, App::REPLY_LOG_FILE, name);
    file_.log = log;
  }
  // list or log: lines from App::reply_line.
  void start_lines(App* app, App::ReplyKind kind) {
    app_ = app;
    kind_ = kind;
    next_ = 0;
  }
  // status: its snapshot, filled by the caller.
  App::StatusSnapshot& start_status(App* app) {
    start_lines(app, App::REPLY_STATUS);
    return status_;
  }

  Step line(Session& s, TextBuf& t) override {
    (void)s;
    if (kind_ == App::REPLY_SHOW || kind_ == App::REPLY_LOG_FILE) return file_line(t);
    for (;;) {  // entries that vanished are skipped; the count bounds this
      int more = app_->reply_line(kind_, next_, kind_ == App::REPLY_STATUS ? &status_ : nullptr, t);
      if (more < 0) return DONE;
      if (more > 0) return DATA;
      t.clear();
      ++next_;
    }
  }

  void next() override {
    if (kind_ == App::REPLY_SHOW || kind_ == App::REPLY_LOG_FILE) {
      if (kind_ == App::REPLY_SHOW) file_.torque.scan(file_.line, file_.line_len);  // once per line written
      file_.have_line = false;
      file_.line_len = 0;
      ++file_.lines;
    } else {
      ++next_;
    }
  }

 private:
  // Longest data line taken from a file; a longer file line goes on in the next.
  static const size_t kFileLine = LINK_MAX_OUT_LINE - 9;

  struct FileState {
    TrajStore* store;    // show
    RunLog* log;         // log NAME
    char name[PERSEUS_NAME_MAX + 1];
    uint32_t seq;        // show: the version the reply began with
    uint32_t crc32;      // and its content's CRC, checked at the end
    uint32_t crc_read;   // CRC of what was read so far
    uint32_t offset;     // next byte of the file to read
    uint8_t buf[128];
    uint16_t len;
    uint16_t pos;
    char line[kFileLine + 1];
    uint16_t line_len;
    bool have_line;      // line[] is complete and not yet written
    bool at_end;         // the file has no more bytes
    uint32_t lines;      // data lines written
    TorqueStamp torque;  // show: the file's torque-check line and its rows' CRC
  };

  void start_file(App* app, App::ReplyKind kind, const char* name) {
    app_ = app;
    kind_ = kind;
    memset(&file_, 0, sizeof file_);
    copy_name(file_.name, sizeof file_.name, name);
  }

  // The file's current line (read from the card as needed), or its end.
  Step file_line(TextBuf& t) {
    FileState& f = file_;
    while (!f.have_line) {
      if (f.pos >= f.len) {
        if (!f.at_end) {
          if (!refill(t)) return FAIL;
          continue;
        }
        if (f.line_len == 0) return file_end(t);
        f.have_line = true;  // the last line had no line end
        break;
      }
      char c = static_cast<char>(f.buf[f.pos]);
      if (c == '\n') {
        ++f.pos;
        f.have_line = true;
      } else if (c == '\r') {
        ++f.pos;
      } else if (f.line_len >= kFileLine) {
        f.have_line = true;  // cut: the rest of the file line is the next data line
      } else {
        f.line[f.line_len++] = c;
        ++f.pos;
      }
    }
    f.line[f.line_len] = '\0';
    t.add(f.line);
    return DATA;
  }

  // The next chunk of the file into buf; false with t the closing error.
  bool refill(TextBuf& t) {
    FileState& f = file_;
    char err[LINK_MAX_OUT_LINE - 16];
    err[0] = '\0';
    size_t got = 0;
    bool ok;
    if (kind_ == App::REPLY_SHOW) {
      if (!version_holds(t)) return false;
      ok = f.store->read_chunk(f.name, f.offset, f.buf, sizeof f.buf, &got, err, sizeof err);
    } else {
      ok = f.log->read_chunk(f.name, f.offset, f.buf, sizeof f.buf, &got, err, sizeof err);
    }
    if (!ok) {
      t.add("store: ").add(err);
      return false;
    }
    if (kind_ == App::REPLY_SHOW) f.crc_read = crypto::crc32_update(f.crc_read, f.buf, got);
    f.offset += static_cast<uint32_t>(got);
    f.len = static_cast<uint16_t>(got);
    f.pos = 0;
    if (got == 0) f.at_end = true;
    return true;
  }

  // show: the version being shown is still the stored one; else t says what happened.
  bool version_holds(TextBuf& t) {
    FileState& f = file_;
    StoreEntry e;
    if (!f.store->find(f.name, &e)) {
      t.add("changed: ").add(f.name).add(" was deleted after ").add_u32(f.lines).add(" lines of version ")
          .add_u32(f.seq);
      return false;
    }
    if (e.seq != f.seq || e.crc32 != f.crc32) {
      t.add("changed: ").add(f.name).add(" was replaced by version ").add_u32(e.seq).add(" after ")
          .add_u32(f.lines).add(" lines of version ").add_u32(f.seq).add("; show it again");
      return false;
    }
    return true;
  }

  // The closing line of a file: "NAME: N lines", or why the content is not one version, whole.
  Step file_end(TextBuf& t) {
    FileState& f = file_;
    if (kind_ == App::REPLY_SHOW && f.crc_read != f.crc32) {
      t.add("store: ").add(f.name).add(" read back with crc32 ").add_hex32(f.crc_read).add(", stored as ")
          .add_hex32(f.crc32).add(" (card fault?)");
      return FAIL;
    }
    t.add(f.name).add(": ").add_u32(f.lines).add(" lines");
    if (kind_ == App::REPLY_SHOW) {
      // the verdict needs every row's CRC: it closes the reply
      char v[48];
      t.add(" torque=").add(torque_verdict_text(f.torque.verdict(), v, sizeof v));
    }
    return DONE;
  }

  App* app_;
  App::ReplyKind kind_;
  uint16_t next_;  // list, log, status: the next line's index
  union {
    FileState file_;
    App::StatusSnapshot status_;
  };
};

const size_t ReplyPager::kFileLine;

namespace {
ReplyPager g_pagers[LinkHub::SESSIONS];
}

void App::cmd_status(Session& s, const Command& c) {
  (void)c;
  // one snapshot for the whole reply, however long it takes to send, and
  // one per session: another session's status never changes this one's
  StatusSnapshot& snap = g_pagers[s.id()].start_status(this);
  if (!status_.read(&snap.st)) {
    s.error("busy", "status is being updated; try again");
    return;
  }
  copy_name(snap.run_name, sizeof snap.run_name, run_name_);
  snap.store_count = store_.count();
  snap.log_count = run_log_.count();
  const char* net = board_.network_state();
  copy_name(snap.network, sizeof snap.network, net ? net : "");
  const char* diag = board_.diagnostics();
  copy_name(snap.diagnostics, sizeof snap.diagnostics, diag ? diag : "");
  s.pager(g_pagers[s.id()]);
}

void App::cmd_list(Session& s, const Command& c) {
  (void)c;
  g_pagers[s.id()].start_lines(this, REPLY_LIST);
  s.pager(g_pagers[s.id()]);
}

void App::cmd_show(Session& s, const Command& c) {
  StoreEntry e;  // the version this reply shows
  if (!store_.find(c.name, &e)) {
    hostlink::Text<64> t;
    t.add("no trajectory named ").add(c.name);
    s.error("name", t.c_str());
    return;
  }
  g_pagers[s.id()].start_show(this, &store_, c.name, e);
  s.pager(g_pagers[s.id()]);
}

void App::cmd_log(Session& s, const Command& c) {
  ReplyPager& p = g_pagers[s.id()];
  if (c.has_name) {
    p.start_log(this, &run_log_, c.name);
  } else {
    p.start_lines(this, REPLY_LOGS);
  }
  s.pager(p);
}

// Line i of a long reply into t: 1 = a data line, 0 = nothing for this
// index (skip it), -1 = t is the closing ok text.
int App::reply_line(uint8_t kind, uint16_t i, const StatusSnapshot* snap, hostlink::TextBuf& t) {
  if (kind == REPLY_LIST) {
    uint16_t n = store_.count();
    if (i >= n) {
      t.add_u32(n).add(n == 1 ? " trajectory" : " trajectories");
      return -1;
    }
    StoreEntry e;
    if (!store_.entry(i, &e)) return 0;
    t.add(e.name).add(" size=").add_u32(e.size).add(" version=").add_u32(e.seq).add(" crc32=").add_hex32(e.crc32);
    return 1;
  }
  if (kind == REPLY_LOGS) {
    uint16_t n = run_log_.count();
    if (i >= n) {
      t.add_u32(n).add(n == 1 ? " log" : " logs");
      return -1;
    }
    LogEntry e;
    if (!run_log_.entry(i, &e)) return 0;
    t.add(e.name).add(" size=").add_u32(e.size);
    return 1;
  }
  if (kind == REPLY_STATUS && snap != nullptr) return status_line(*snap, i, t);
  t.add("reply");
  return -1;
}

// Line i of `status`, from the snapshot taken when it was asked for.
int App::status_line(const StatusSnapshot& snap, uint16_t i, hostlink::TextBuf& t) {
  const ControlStatus& st = snap.st;
  if (i == 0) {
    t.add("board=").add(board_.name()).add(" chain=").add(st.online ? "online" : "offline").add(" baud=")
        .add_u32(st.baud).add(" torque=").add(st.torque ? "on" : "off").add(" job=").add(st.job_running ? "yes" : "no")
        .add(" version=").add(perseus_fw_version());
    // which read the exchange uses, and what keeps it from the faster one
    t.add(" bus_read=").add(st.fast_read ? "fast_sync" : "sync");
    if (!st.fast_read && st.slow_channel < PERSEUS_CHANNELS) {
      t.add(" (").add(kChannelNames[st.slow_channel]).add(" firmware ");
      if (st.slow_firmware) {
        t.add_u32(st.slow_firmware).add(" < ").add_u32(dxl::xh430::FAST_SYNC_READ_MIN_FIRMWARE);
      } else {
        t.add("unknown");
      }
      t.add_char(')');
    }
    return 1;
  }
  if (i == 1) {
    t.add("phase=").add(motion_phase_name(st.phase)).add(" rate_hz=").add_u32(1000000u / period_us_).add(" cycles=")
        .add_u32(st.cycles).add(" exchanges=").add_u32(st.exchanges).add(" busy_cycles=").add_u32(st.busy_cycles)
        .add(" max_cycle_us=").add_u32(st.max_cycle_us);
    return 1;
  }
  if (i < 2 + PERSEUS_CHANNELS) {
    uint8_t ch = static_cast<uint8_t>(i - 2);
    t.add(kChannelNames[ch]).add(" id=").add_u32(settings_.ids[ch]).add(" present=").add_i32(st.feedback.present[ch])
        .add(" goal=");
    if (st.goal_written) {
      t.add_u32(st.goal[ch]);
    } else {
      t.add("none");
    }
    t.add(" reply=").add(st.feedback.read_ok[ch] ? "ok" : "bad").add(" misses=").add_u32(st.feedback.misses[ch])
        .add(" error=").add_u32(st.feedback.error[ch]);
    return 1;
  }
  i = static_cast<uint16_t>(i - 2 - PERSEUS_CHANNELS);
  if (i == 0) {
    const RunSummary& sum = st.summary;
    if (sum.result == RESULT_NONE) return 0;
    t.add("last_run=").add(snap.run_name).add(" result=")
        .add(sum.result == RESULT_RUNNING    ? "running"
             : sum.result == RESULT_FINISHED ? "finished"
             : sum.result == RESULT_STOPPED  ? "stopped"
                                             : "failed")
        .add(" planned_ms=").add_u32(sum.planned_ms).add(" actual_ms=").add_u32(sum.actual_ms).add(" waypoints=")
        .add_u32(sum.waypoints_passed).add_char('/').add_u32(sum.waypoints).add(" max_error=")
        .add_u32(sum.max_tracking_error);
    if (sum.result == RESULT_FAILED) t.add(" cause=\"").add(Executor::cause_name(sum.fail_cause)).add("\"");
    return 1;
  }
  if (i == 1) {
    t.add("store=").add_u32(snap.store_count).add(" logs=").add_u32(snap.log_count).add(" config_errors=")
        .add_u32(settings_errors_).add(" network=").add(snap.network).add(" tcp_control=")
        .add(hub_.key_valid() ? "enabled" : "disabled (no link_key)");
    return 1;
  }
  i = static_cast<uint16_t>(i - 2);
  uint16_t kept = settings_notes_ < APP_SETTINGS_ERRORS_KEPT ? settings_notes_ : APP_SETTINGS_ERRORS_KEPT;
  if (i < kept) {
    t.add("config: ").add(settings_error_text_[i]);
    return 1;
  }
  i = static_cast<uint16_t>(i - kept);
  if (i == 0) {
    if (!setup_note_[0]) return 0;
    t.add("setup: ").add(setup_note_);
    return 1;
  }
  if (i == 1) {
    if (!snap.diagnostics[0]) return 0;
    t.add("board: ").add(snap.diagnostics);
    return 1;
  }
  t.add("status");
  return -1;
}

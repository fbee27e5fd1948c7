// The link hub's sessions: set-up, accepting and closing connections, the
// stop gate and UDP stop, reading lines and handing each to run_command
// (link_hub_commands.cpp), the reply time-out.
// Context: loop() (service() and the board's accept calls); bounded work
// per call, never blocks. Never called from the control interrupt.
#include "link_hub.h"

#include <string.h>

#include "wrap_time.h"

namespace hostlink {

// Out-of-class definitions: C++11 needs them when a constant is bound to a reference.
const uint8_t LinkHub::CONSOLE;
const uint8_t LinkHub::NO_SESSION;
const uint8_t LinkHub::SESSIONS;
const uint8_t LinkHub::GATE_SLOT;
const int LinkHub::WAIT_SLOT;

LinkHub::LinkHub(CommandHandler& handler, UploadSink& sink, Entropy& entropy)
    : handler_(handler),
      sink_(sink),
      entropy_(entropy),
      datagram_(nullptr),
      full_seen_(false),
      full_since_(0),
      now_(0),
      key_valid_(false),
      controller_(NO_SESSION),
      upload_owner_(NO_SESSION),
      upload_size_(0),
      upload_crc_expected_(0),
      upload_crc_(0),
      upload_received_(0),
      upload_last_byte_ms_(0),
      upload_start_ms_(0),
      upload_limit_ms_(0),
      upload_failed_(false),
      stall_ms_(LINK_UPLOAD_STALL_MS) {
  memset(key_, 0, sizeof key_);
  upload_name_[0] = '\0';
  upload_err_[0] = '\0';
  sessions_[CONSOLE].setup(CONSOLE, true, "console", out_store_[CONSOLE], sizeof out_store_[CONSOLE]);
  for (uint8_t i = 1; i < SESSIONS; ++i) {
    char label[9];
    TextBuf t(label, sizeof label);
    t.add("tcp").add_u32(i);
    sessions_[i].setup(i, false, label, out_store_[i], sizeof out_store_[i]);
  }
  gate_.setup(SESSIONS, false, "gate", gate_out_, sizeof gate_out_);
  gate_.gate_ = true;
}

void LinkHub::attach_console(LinkStream* s) { sessions_[CONSOLE].stream_ = s; }

void LinkHub::attach_tcp(uint8_t slot, LinkStream* s) {
  if (slot < LINK_MAX_TCP_SESSIONS) sessions_[1 + slot].stream_ = s;
}

void LinkHub::attach_gate(LinkStream* s) { gate_.stream_ = s; }

void LinkHub::attach_datagram(DatagramPort* p) { datagram_ = p; }

bool LinkHub::set_key(const uint8_t* key, size_t len) {
  memset(key_, 0, sizeof key_);
  key_valid_ = false;
  if (key == nullptr || len != LINK_KEY_BYTES) return false;
  uint8_t any = 0;
  for (size_t i = 0; i < len; ++i) any = (uint8_t)(any | key[i]);
  if (any == 0) return false;
  memcpy(key_, key, len);
  key_valid_ = true;
  return true;
}

// A slot whose stream has let go of its last peer (the next peer the board
// puts there is a new session, even if the hub closed the last one itself).
int LinkHub::find_free_slot() {
  for (uint8_t i = 1; i < SESSIONS; ++i) {
    Session& s = sessions_[i];
    if (s.stream_ != nullptr && !s.active_ && !s.stream_->connected()) {
      s.closed_ = false;
      return i - 1;
    }
  }
  return -1;
}

int LinkHub::free_tcp_slot() {
  int slot = find_free_slot();
  if (slot >= 0) return slot;
  // A peer that closed since this service() is not ended yet: end it now,
  // or a quick reconnect would find its slot taken.
  bool looked = false;
  for (uint8_t i = 1; i < SESSIONS; ++i) {
    Session& s = sessions_[i];
    if (s.stream_ == nullptr || !s.active_) continue;
    if (!s.stream_->connected() || s.stream_->input_ended()) {
      service_session(s);
      looked = true;
    }
  }
  if (looked) slot = find_free_slot();
  if (slot >= 0) {
    full_seen_ = false;
    return slot;
  }
  // Every slot taken. A keyless session that has had its chance makes room
  // (the oldest first); if the keyless ones are all new, the newcomer waits
  // its turn in the listener's queue; only when every session is
  // authenticated does it go to the stop gate.
  Session* oldest = nullptr;
  bool keyless = false;
  for (uint8_t i = 1; i < SESSIONS; ++i) {
    Session& s = sessions_[i];
    if (s.stream_ == nullptr || !s.active_ || s.authenticated_ || upload_owner_ == s.id_) continue;
    keyless = true;
    if (now_ - s.since_ms_ < LINK_PREEMPT_MIN_AGE_MS) continue;
    if (oldest == nullptr || (int32_t)(s.since_ms_ - oldest->since_ms_) < 0) oldest = &s;
  }
  if (oldest != nullptr) {
    preempt(*oldest);
    full_seen_ = false;
    slot = find_free_slot();
    if (slot >= 0) return slot;
  }
  if (keyless) return WAIT_SLOT;
  if (gate_.stream_ != nullptr && !gate_.active_ && !gate_.stream_->connected()) {
    // The kernel (or the shield) may still be delivering a peer's close:
    // wait a moment before sending the newcomer to the gate.
    if (!full_seen_) {
      full_seen_ = true;
      full_since_ = now_;
    }
    if (now_ - full_since_ < LINK_GATE_DEFER_MS) return WAIT_SLOT;
    full_seen_ = false;
    gate_.closed_ = false;
    return GATE_SLOT;
  }
  return -1;
}

bool LinkHub::takes_input(uint8_t slot) const {
  if (slot > GATE_SLOT) return false;
  const Session& s = slot == GATE_SLOT ? gate_ : sessions_[1 + slot];
  if (!s.active_) return true;  // a new peer: its first bytes begin the session
  if (s.closing_) return false;
  if (s.mode_ == Session::Mode::UPLOAD) return true;
  if (s.in_pos_ < s.in_len_) return false;  // bytes already read wait their turn
  if (s.pending_ == LineAssembler::NONE) return true;
  return !s.reply_open_ && !s.stop_reply_due_ && s.out_.free_space() >= LINK_REPLY_ROOM;
}

bool LinkHub::has_output(uint8_t slot) const {
  if (slot > GATE_SLOT) return false;
  const Session& s = slot == GATE_SLOT ? gate_ : sessions_[1 + slot];
  return s.active_ && s.out_.used() > 0;
}

uint8_t LinkHub::watchers() const {
  uint8_t n = 0;
  for (uint8_t i = 0; i < SESSIONS; ++i) {
    if (sessions_[i].active_ && sessions_[i].watching_) ++n;
  }
  return n;
}

void LinkHub::event(const char* text) {
  for (uint8_t i = 0; i < SESSIONS; ++i) {
    if (sessions_[i].active_) sessions_[i].event(text);
  }
}

void LinkHub::telemetry(const char* csv) {
  for (uint8_t i = 0; i < SESSIONS; ++i) sessions_[i].telemetry(csv);
}

void LinkHub::service(uint32_t now_ms) {
  now_ = now_ms;
  guard_.age(now_);  // often, so no back-off interval ever grows old enough to wrap
  service_datagrams();
  for (uint8_t i = 0; i < SESSIONS; ++i) service_session(sessions_[i]);
  service_gate();
}

// UDP `stop`: one line a datagram, answered to its sender; nothing else is
// taken there (everything else needs a session).
void LinkHub::service_datagrams() {
  if (datagram_ == nullptr) return;
  for (uint8_t k = 0; k < LINK_DATAGRAM_BURST; ++k) {
    uint8_t buf[LINK_MAX_LINE + 2];
    size_t n = datagram_->receive(buf, sizeof buf);
    if (n == 0) return;
    while (n > 0 && (buf[n - 1] == '\n' || buf[n - 1] == '\r')) --n;
    Text<LINK_MAX_OUT_LINE> t;
    Command c;
    char err[LINK_MAX_OUT_LINE];
    bool text = n <= LINK_MAX_LINE;
    for (size_t i = 0; i < n && text; ++i) text = buf[i] >= 0x20 && buf[i] < 0x7F;
    if (text) {
      char line[LINK_MAX_LINE + 1];
      memcpy(line, buf, n);
      line[n] = '\0';
      if (parse_command(line, c, err, sizeof err) && c.verb == Verb::STOP) {
        Text<sizeof gate_.stop_note_> note;
        handler_.on_stop(gate_, note);  // the gate stands for a sender that has no session
        t.add("ok stopped");
        if (note.length() > 0) t.add(": ").add(note.c_str());
        if (c.extra_words) t.add(" (words after stop ignored)");
      } else {
        t.add("error udp: only 'stop' is taken over UDP; everything else needs a TCP session");
      }
    } else {
      t.add("error udp: a datagram is one line of printable text (at most ").add_u32(LINK_MAX_LINE);
      t.add(" characters)");
    }
    t.add("\n");
    datagram_->reply(reinterpret_cast<const uint8_t*>(t.c_str()), t.length());
  }
}

void LinkHub::service_session(Session& s) {
  if (s.stream_ == nullptr) return;
  s.now_ = now_;
  bool up = s.stream_->connected();
  if (!s.active_) {
    if (!up) {
      s.closed_ = false;
      return;
    }
    if (s.closed_) return;  // closed here; the board has not let go of the stream yet
    s.begin(now_);
    Text<LINK_MAX_OUT_LINE> t;
    t.add("perseus link 1: ").add(s.label_);
    if (s.trusted_) {
      t.add(" (trusted)");
    } else if (key_valid_) {
      t.add(" (auth to change anything; stop always works)");
    } else {
      t.add(" (read-only: no link key configured; stop always works)");
    }
    s.event(t.c_str());
  } else if (!up) {
    end_session(s);
    return;
  }
  if (s.closing_) {
    finish_close(s);
    return;
  }
  if (s.out_.drain(*s.stream_) > 0 && (s.reply_open_ || s.pending_ != LineAssembler::NONE)) s.heard_ms_ = now_;
  if (s.mode_ == Session::Mode::UPLOAD) {
    upload_step(s);
  } else {
    if (s.reply_open_ && s.pager_ != nullptr) s.page();
    check_reply_timeout(s);
    flush_stop_reply(s);
    take_input(s);
    if (!s.trusted_) check_quiet(s);
  }
  if (s.closing_) {
    finish_close(s);
    return;
  }
  s.out_.drain(*s.stream_);
}

// A TCP session that is done or gone quiet: the peer half-closed and every
// line it sent is answered, or it sent no line for the idle limit (a dead
// peer, or a stranger holding a slot).
// While a reply is under way the quiet clock runs only when the peer stops
// taking it (the output does not drain): a peer that never reads holds no slot.
void LinkHub::check_quiet(Session& s) {
  bool answering = s.stop_reply_due_ || s.reply_open_ || s.pending_ != LineAssembler::NONE;
  if (!answering && s.in_pos_ == s.in_len_ && s.stream_->input_ended()) {
    if (!s.eof_fed_) {
      // An unfinished last line ("printf status | nc -N") is still a line.
      s.eof_fed_ = true;
      LineAssembler::Result r = s.lines_.feed('\n');
      if (r != LineAssembler::NONE) {
        handle_result(s, r);
        take_input(s);
        return;
      }
    }
    begin_close(s);
    return;
  }
  Text<LINK_MAX_OUT_LINE> t;
  if (!s.authenticated_) {
    // A hard lifetime, whatever the peer sends: keep-alives, garbage and
    // commands alike cannot let a keyless client hold a slot.
    if (now_ - s.since_ms_ < LINK_UNAUTH_LIFETIME_MS) return;  // an interval: wrap-safe
    t.add("closing ").add(s.label_).add(": not authenticated within ").add_ms(LINK_UNAUTH_LIFETIME_MS);
    t.add(" of connecting (auth keeps a session; stop always works)");
  } else {
    if (now_ - s.heard_ms_ < LINK_IDLE_AUTH_MS) return;  // an interval: wrap-safe
    t.add("closing ").add(s.label_).add(": no command for ").add_ms(LINK_IDLE_AUTH_MS);
    t.add(" (send a line at least that often; a blank line is the keep-alive)");
  }
  s.event(t.c_str());
  release_control(s, "quiet");
  begin_close(s);
}

// Close a keyless session now for a newcomer: its last line goes out if the
// stream takes it at once (no linger: the slot is needed now).
void LinkHub::preempt(Session& s) {
  Text<LINK_MAX_OUT_LINE> t;
  t.add("closing ").add(s.label_).add(": every session is in use and a newer connection is waiting");
  t.add(" (auth keeps a session; stop always works)");
  s.out_.clear();
  s.out_.put_line("* ", t.c_str(), 0);
  s.out_.drain(*s.stream_);
  s.stream_->close();
  s.closed_ = true;
  end_session(s);
}

void LinkHub::begin_close(Session& s) {
  s.closing_ = true;
  s.closing_since_ = now_;
}

// Let the last lines out (bounded), then close the connection and end the session.
void LinkHub::finish_close(Session& s) {
  s.out_.drain(*s.stream_);
  if (s.out_.used() > 0 && now_ - s.closing_since_ < LINK_CLOSE_LINGER_MS) return;
  s.stream_->close();
  s.closed_ = true;
  if (s.gate_) {
    s.active_ = false;
    s.out_.clear();
    return;
  }
  end_session(s);
}

// The stop gate: one line within LINK_GATE_MS; `stop` is done, anything else is told busy.
void LinkHub::service_gate() {
  Session& g = gate_;
  if (g.stream_ == nullptr) return;
  g.now_ = now_;
  bool up = g.stream_->connected();
  if (!g.active_) {
    if (!up) {
      g.closed_ = false;
      return;
    }
    if (g.closed_) return;
    g.begin(now_);
  } else if (!up) {
    g.active_ = false;
    g.out_.clear();
    return;
  }
  if (g.closing_) {
    finish_close(g);
    return;
  }
  size_t budget = 2 * LINK_IN_CHUNK;
  while (budget > 0) {
    if (g.in_pos_ == g.in_len_ && !fill_input(g)) break;
    --budget;
    LineAssembler::Result r = g.lines_.feed(g.in_[g.in_pos_++]);
    if (r != LineAssembler::NONE) {
      gate_answer(r);
      return;
    }
  }
  if (g.stream_->input_ended()) {
    gate_answer(g.lines_.feed('\n'));  // an unfinished last line is still a line
  } else if (now_ - g.heard_ms_ >= LINK_GATE_MS) {
    gate_answer(LineAssembler::NONE);
  }
}

void LinkHub::gate_answer(LineAssembler::Result r) {
  Session& g = gate_;
  Command c;
  char err[LINK_MAX_OUT_LINE];
  if (r == LineAssembler::LINE && parse_command(g.lines_.line(), c, err, sizeof err) && c.verb == Verb::STOP) {
    do_stop(g, c);  // written at once: the gate has no reply open
  } else {
    Text<LINK_MAX_OUT_LINE> t;
    t.add("all TCP sessions are in use; this connection takes only 'stop' (within ").add_ms(LINK_GATE_MS);
    t.add(") and closes");
    g.out_.put_line("error busy: ", t.c_str(), 0);
  }
  begin_close(g);
  finish_close(g);
}

void LinkHub::end_session(Session& s) {
  s.active_ = false;  // first, so the events below go only to the others
  if (s.pager_ != nullptr) s.pager_->cancel(s);
  s.pager_ = nullptr;
  s.reply_open_ = false;
  if (upload_owner_ == s.id_) abandon_upload(s);
  release_control(s, "disconnected");
  s.authenticated_ = false;
  s.challenge_valid_ = false;
  memset(s.nonce_, 0, sizeof s.nonce_);
  s.watching_ = false;
  s.mode_ = Session::Mode::LINE;
  s.out_.clear();
  handler_.on_session_end(s);
}

// Refill the session's input from its stream; false when nothing came.
bool LinkHub::fill_input(Session& s) {
  size_t n = s.stream_->read(s.in_, LINK_IN_CHUNK);
  if (n > LINK_IN_CHUNK) n = LINK_IN_CHUNK;
  s.in_pos_ = 0;
  s.in_len_ = (uint8_t)n;
  return n > 0;
}

// Feed input bytes to the line assembler; run at most one command a call.
void LinkHub::take_input(Session& s) {
  size_t budget = 2 * LINK_IN_CHUNK;
  while (true) {
    if (s.pending_ != LineAssembler::NONE) {
      bool room = !s.reply_open_ && !s.stop_reply_due_ && s.out_.free_space() >= LINK_REPLY_ROOM;
      if (!room) return;  // leave the rest in the stream: back-pressure on the sender
      LineAssembler::Result r = s.pending_;
      s.pending_ = LineAssembler::NONE;
      dispatch(s, r);
      return;
    }
    if (budget == 0) return;
    if (s.in_pos_ == s.in_len_ && !fill_input(s)) return;
    --budget;
    uint8_t b = s.in_[s.in_pos_++];
    if (b == '\n' || b == '\r') s.heard_ms_ = now_;  // a complete line, a blank one too: the peer is there
    LineAssembler::Result r = s.lines_.feed(b);
    if (r != LineAssembler::NONE) handle_result(s, r);
  }
}

// A line has ended: a stop acts at once, even behind a reply; the rest wait their turn.
void LinkHub::handle_result(Session& s, LineAssembler::Result r) {
  if (r == LineAssembler::LINE) {
    Command c;
    char err[LINK_MAX_OUT_LINE];
    if (parse_command(s.lines_.line(), c, err, sizeof err) && c.verb == Verb::STOP) {
      do_stop(s, c);
      return;
    }
  }
  s.pending_ = r;
}

void LinkHub::dispatch(Session& s, LineAssembler::Result r) {
  s.reply_open_ = true;
  s.reply_truncated_ = false;
  s.pager_ = nullptr;
  s.reply_progress_ms_ = now_;
  Text<LINK_MAX_OUT_LINE> t;
  if (r == LineAssembler::TOO_LONG) {
    t.add("longer than ").add_u32(LINK_MAX_LINE).add(" characters; ignored");
    s.error("line", t.c_str());
    return;
  }
  if (r == LineAssembler::BAD_BYTE) {
    uint8_t b[1] = {s.lines_.bad_byte()};
    t.add("byte 0x").add_hex(b, 1).add(" at column ").add_u32((uint32_t)s.lines_.bad_column());
    t.add(" is not printable text; line ignored");
    s.error("line", t.c_str());
    return;
  }
  Command c;
  char err[LINK_MAX_OUT_LINE];
  if (!parse_command(s.lines_.line(), c, err, sizeof err)) {
    s.final_line("error ", nullptr, err);
    return;
  }
  if (c.verb == Verb::NONE) {  // blank line: no reply
    s.reply_open_ = false;
    return;
  }
  run_command(s, c);
}

void LinkHub::check_reply_timeout(Session& s) {
  if (!s.reply_open_ || !time_reached(now_, s.reply_progress_ms_ + LINK_REPLY_TIMEOUT_MS)) return;
  if (s.pager_ != nullptr) s.pager_->cancel(s);
  Text<64> t;
  t.add("no reply within ").add_ms(LINK_REPLY_TIMEOUT_MS);
  s.error("timeout", t.c_str());
}

}  // namespace hostlink

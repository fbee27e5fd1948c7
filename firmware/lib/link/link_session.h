// One conversation on one stream (the USB console or a TCP connection):
// its line input, its bounded output, its reply in progress, its
// authentication and watch state. The hub creates and drives sessions; the
// command handler writes replies through them.
#ifndef LINK_SESSION_H
#define LINK_SESSION_H

#include <stddef.h>
#include <stdint.h>

#include "link_config.h"
#include "link_line.h"
#include "link_outbuf.h"
#include "link_stream.h"
#include "link_text.h"

namespace hostlink {

class Session;

// Produces a long reply one line at a time (a 100 KB log needs no 100 KB of
// RAM). Every long reply goes through the same path, Session::page(): it asks
// for the reply's current line with line(), writes it when it fits the output
// and only then calls next(). A line that does not fit waits for the reader;
// it is never dropped. line() gives the same line again until next().
class Pager {
 public:
  enum Step : uint8_t {
    DATA,  // t is the next data line ("| " is added)
    DONE,  // t is the text of the closing "ok" line
    FAIL,  // t is the closing error, "kind: text"
    WAIT,  // nothing now (waiting for the chain); the hub closes a reply that
           // waits longer than LINK_REPLY_TIMEOUT_MS
  };
  // The reply's current line into t (empty on entry).
  virtual Step line(Session& s, TextBuf& t) = 0;
  // The current data line has been written: move to the next one.
  virtual void next() = 0;
  // The session ended (or timed out) before the reply was complete: close files.
  virtual void cancel(Session& s) { (void)s; }

 protected:
  ~Pager() {}
};

class Session {
 public:
  Session();

  // --- who this is
  uint8_t id() const { return id_; }            // 0 = console, 1.. = TCP
  const char* label() const { return label_; }  // "console", "tcp1", ...
  bool trusted() const { return trusted_; }     // the USB console: no auth needed
  bool active() const { return active_; }       // a peer is connected
  bool gate() const { return gate_; }           // the stop gate: takes only `stop`, then closes
  bool authenticated() const { return authenticated_; }
  bool watching() const { return watching_; }
  uint32_t now_ms() const { return now_; }      // time of the hub's current service()

  // --- writing a reply (between on_command and the closing line)
  // "| text": false when it did not fit; the line is lost and the reply ends
  // in "error overflow". A reply longer than LINK_REPLY_ROOM uses a Pager,
  // which never loses a line.
  bool data(const char* text);
  // "ok text": ends the reply.
  void ok(const char* text);
  // "error kind: text": ends the reply.
  void error(const char* kind, const char* text);
  // The rest of this reply comes from p (kept until the reply ends).
  void pager(Pager& p);
  bool reply_open() const { return reply_open_; }
  // The work behind the open reply is moving (a file checked in slices): the
  // reply time-out counts from now.
  void reply_progress() { reply_progress_ms_ = now_; }
  // Data lines written in the reply in progress.
  uint32_t reply_lines() const { return reply_lines_; }

  // --- asynchronous lines
  // "* text" to this session; false when dropped for lack of room (counted).
  bool event(const char* text);
  uint32_t events_dropped() const { return events_dropped_; }
  uint32_t telemetry_dropped() const { return telemetry_dropped_; }
  size_t output_free() const { return out_.free_space(); }

 private:
  friend class LinkHub;

  enum class Mode : uint8_t { LINE, UPLOAD };

  void setup(uint8_t id, bool trusted, const char* label, uint8_t* out, size_t out_cap);
  void begin(uint32_t now);  // a peer connected: fresh state
  bool final_line(const char* prefix, const char* kind, const char* text);
  void page();
  bool reader_stalled();
  bool telemetry(const char* csv);
  void report_drops(size_t keep);

  // configuration
  uint8_t id_;
  bool trusted_;
  char label_[9];
  LinkStream* stream_;

  // connection
  bool active_;
  Mode mode_;
  uint32_t now_;
  bool gate_;               // the stop gate (set up once)
  bool closing_;            // the hub is closing it: last lines going out
  bool closed_;             // closed by the hub; the board has not let go of the stream yet
  bool eof_fed_;            // the peer's input ended and its unfinished last line was ended
  uint32_t closing_since_;
  uint32_t heard_ms_;       // last complete line, upload byte or reply progress (the quiet clock)
  uint32_t since_ms_;       // when the peer connected (an unauthenticated session's lifetime)
  uint32_t peer_;           // the peer's address, for the authentication back-off

  // input: bytes read but not yet used, and the line being assembled
  uint8_t in_[LINK_IN_CHUNK];
  uint8_t in_pos_;
  uint8_t in_len_;
  LineAssembler lines_;
  LineAssembler::Result pending_;  // a complete line waiting for room to run
  bool skip_lf_;                   // the put line ended in CR: a leading LF is not data

  // output and the reply in progress
  OutBuffer out_;
  bool reply_open_;
  bool reply_truncated_;
  Pager* pager_;
  uint32_t reply_progress_ms_;
  uint32_t reply_lines_;
  uint32_t reader_taken_;   // out_.taken() when the reader last moved
  uint32_t reader_ms_;      // and when
  bool stop_reply_due_;
  char stop_note_[48];

  // authentication
  bool authenticated_;
  bool challenge_valid_;
  uint8_t nonce_[LINK_NONCE_BYTES];
  uint32_t challenge_ms_;

  // asynchronous lines
  bool watching_;
  uint32_t events_dropped_;
  uint32_t telemetry_dropped_;
  uint32_t drops_unreported_;
};

}  // namespace hostlink

#endif

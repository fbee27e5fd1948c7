#include "link_session.h"

#include <string.h>

#include "link_text.h"
#include "wrap_time.h"

namespace hostlink {

Session::Session() : id_(0), trusted_(false), stream_(nullptr), active_(false), gate_(false), closed_(false) {
  label_[0] = '\0';
  begin(0);
  active_ = false;
}

void Session::setup(uint8_t id, bool trusted, const char* label, uint8_t* out, size_t out_cap) {
  out_.attach(out, out_cap);
  id_ = id;
  trusted_ = trusted;
  TextBuf t(label_, sizeof label_);
  t.add(label);
}

// Everything about the previous peer is forgotten: a new connection starts unauthenticated.
void Session::begin(uint32_t now) {
  active_ = true;
  mode_ = Mode::LINE;
  now_ = now;
  closing_ = false;
  eof_fed_ = false;
  closing_since_ = now;
  heard_ms_ = now;
  since_ms_ = now;
  peer_ = stream_ != nullptr ? stream_->peer() : 0;
  in_pos_ = 0;
  in_len_ = 0;
  lines_.reset();
  pending_ = LineAssembler::NONE;
  skip_lf_ = false;
  out_.clear();
  reply_open_ = false;
  reply_truncated_ = false;
  pager_ = nullptr;
  reply_progress_ms_ = now;
  reply_lines_ = 0;
  reader_taken_ = out_.taken();
  reader_ms_ = now;
  stop_reply_due_ = false;
  stop_note_[0] = '\0';
  authenticated_ = false;
  challenge_valid_ = false;
  memset(nonce_, 0, sizeof nonce_);
  challenge_ms_ = 0;
  watching_ = false;
  events_dropped_ = 0;
  telemetry_dropped_ = 0;
  drops_unreported_ = 0;
}

bool Session::data(const char* text) {
  if (!reply_open_ || reply_truncated_) return false;
  // Keep room for the closing line: a reply always ends.
  if (!out_.put_line("| ", text, LINK_MAX_OUT_LINE)) {
    // A pager simply writes the line again on its next page(); a direct
    // writer has lost it, and the closing line will say so.
    if (pager_ == nullptr) reply_truncated_ = true;
    return false;
  }
  ++reply_lines_;
  reply_progress_ms_ = now_;
  return true;
}

bool Session::final_line(const char* prefix, const char* kind, const char* text) {
  if (!reply_open_) return false;  // a late second ending: dropped, the reply has ended
  Text<LINK_MAX_OUT_LINE> t;
  if (reply_truncated_) {
    prefix = "error ";
    t.add("overflow: the reply did not fit the output buffer; lines were lost");
  } else {
    if (kind != nullptr) t.add(kind).add(": ");
    t.add(text);
  }
  bool written = out_.put_line(prefix, t.c_str(), 0);
  reply_open_ = false;
  reply_truncated_ = false;
  pager_ = nullptr;
  reply_lines_ = 0;
  return written;
}

void Session::ok(const char* text) { final_line("ok ", nullptr, text); }

void Session::error(const char* kind, const char* text) { final_line("error ", kind, text); }

void Session::pager(Pager& p) {
  if (!reply_open_) return;
  pager_ = &p;
  reader_taken_ = out_.taken();
  reader_ms_ = now_;
}

// The one paging path of every long reply: the pager's lines while they fit,
// each written exactly once; a line that does not fit waits for the reader.
void Session::page() {
  for (uint8_t n = 0; n < LINK_PAGE_LINES && reply_open_ && pager_ != nullptr; ++n) {
    Text<LINK_MAX_OUT_LINE> t;
    Pager::Step step = pager_->line(*this, t);
    if (step == Pager::WAIT) return;
    if (step != Pager::DATA) {
      final_line(step == Pager::DONE ? "ok " : "error ", nullptr, t.c_str());
      return;
    }
    // Keep room for the closing line: a reply always ends.
    if (!out_.put_line("| ", t.c_str(), LINK_MAX_OUT_LINE)) {
      if (!reader_stalled()) return;  // the same line again on the next call
      pager_->cancel(*this);
      Text<LINK_MAX_OUT_LINE> e;
      e.add("timeout: the reader took no output for ").add_ms(LINK_READER_STALL_MS).add("; the reply was cut after ");
      e.add_u32(reply_lines_).add(reply_lines_ == 1 ? " line" : " lines");
      final_line("error ", nullptr, e.c_str());
      return;
    }
    ++reply_lines_;
    reply_progress_ms_ = now_;
    pager_->next();
  }
}

// A line waits for room: true once the reader has taken no byte for LINK_READER_STALL_MS.
bool Session::reader_stalled() {
  reply_progress_ms_ = now_;  // waiting for the reader is not the handler's delay
  if (out_.taken() != reader_taken_) {
    reader_taken_ = out_.taken();
    reader_ms_ = now_;
    return false;
  }
  return time_reached(now_, reader_ms_ + LINK_READER_STALL_MS);
}

// Tell the peer, once there is room, how much it missed.
// keep: the room the line about to be written must leave, so the notice
// never takes space that line could not.
void Session::report_drops(size_t keep) {
  if (drops_unreported_ == 0) return;
  Text<64> t;
  t.add("dropped ").add_u32(drops_unreported_).add(" lines (output full)");
  if (out_.put_line("* ", t.c_str(), keep)) drops_unreported_ = 0;
}

bool Session::event(const char* text) {
  if (!active_) return false;
  report_drops(LINK_MAX_OUT_LINE);
  if (out_.put_line("* ", text, LINK_MAX_OUT_LINE)) return true;
  ++events_dropped_;
  ++drops_unreported_;
  return false;
}

bool Session::telemetry(const char* csv) {
  if (!active_ || !watching_) return false;
  report_drops(LINK_REPLY_ROOM);
  // Telemetry never takes the room a reply needs.
  if (out_.put_line("~ ", csv, LINK_REPLY_ROOM)) return true;
  ++telemetry_dropped_;
  ++drops_unreported_;
  return false;
}

}  // namespace hostlink

// The one upload at a time: `put` checked and begun, its bytes moved from
// the session to the UploadSink (the app's store) in bounded steps with the
// stall and whole-upload time limits, its CRC checked, the commit's reply.
// Context: loop(), inside LinkHub::service; the sink may write the card.
#include "link_hub.h"

#include <string.h>

#include "crypto_crc32.h"
#include "wrap_time.h"

namespace hostlink {

void LinkHub::cmd_put(Session& s, const Command& c) {
  Text<LINK_MAX_OUT_LINE> t;
  if (upload_owner_ != NO_SESSION) {
    t.add("an upload from ").add(sessions_[upload_owner_].label_).add(" is in progress");
    s.error("busy", t.c_str());
    return;
  }
  char err[sizeof upload_err_];
  err[0] = '\0';
  {
    char why[LINK_MAX_OUT_LINE];
    why[0] = '\0';
    if (!sink_.upload_may_store(c.name, c.number, c.crc, c.replace, why, sizeof why)) {
      s.error("exists", why);
      return;
    }
  }
  if (!sink_.upload_begin(c.name, c.number, c.crc, err, sizeof err)) {
    s.error("upload", err[0] != '\0' ? err : "the store refused the upload");
    return;
  }
  upload_owner_ = s.id_;
  memcpy(upload_name_, c.name, sizeof upload_name_);
  upload_size_ = c.number;
  upload_crc_expected_ = c.crc;
  upload_crc_ = 0;
  upload_received_ = 0;
  upload_last_byte_ms_ = now_;
  upload_start_ms_ = now_;
  upload_limit_ms_ = LINK_UPLOAD_BASE_MS + (uint32_t)((uint64_t)c.number * 1000u / LINK_UPLOAD_MIN_BPS);
  upload_failed_ = false;
  upload_err_[0] = '\0';
  s.mode_ = Session::Mode::UPLOAD;
  s.skip_lf_ = s.lines_.ended_with_cr();
  t.add("ready ").add(c.name).add(" ").add_u32(c.number).add(" bytes");
  s.ok(t.c_str());
  s.reply_open_ = true;  // the upload's result is the second half of this reply
  s.reply_progress_ms_ = now_;
}

// Move upload bytes from the stream to the sink, and watch for the end or a stall.
void LinkHub::upload_step(Session& s) {
  size_t budget = LINK_UPLOAD_BURST;
  bool got = false;
  if (s.stream_->holds_unread()) {
    size_t room = sink_.upload_room();
    if (room < budget) budget = room;
    if (budget == 0) {
      upload_last_byte_ms_ = now_;  // held back by the check, not stalled by the sender
      s.reply_progress_ms_ = now_;
      s.heard_ms_ = now_;
    }
  }
  while (budget > 0 && upload_received_ < upload_size_) {
    if (s.in_pos_ == s.in_len_) {
      // Never read past the upload: what follows it is the next command.
      uint32_t want = upload_size_ - upload_received_ + (s.skip_lf_ ? 1 : 0);
      if (want > LINK_IN_CHUNK) want = LINK_IN_CHUNK;
      size_t n = s.stream_->read(s.in_, want);
      if (n > want) n = want;
      s.in_pos_ = 0;
      s.in_len_ = (uint8_t)n;
      if (n == 0) break;
    }
    got = true;
    if (s.skip_lf_) {
      s.skip_lf_ = false;
      if (s.in_[s.in_pos_] == '\n') {  // the LF of the put line's CRLF
        ++s.in_pos_;
        continue;
      }
    }
    size_t n = (size_t)(s.in_len_ - s.in_pos_);
    if (n > upload_size_ - upload_received_) n = upload_size_ - upload_received_;
    if (n > budget) n = budget;
    const uint8_t* p = s.in_ + s.in_pos_;
    upload_crc_ = crypto::crc32_update(upload_crc_, p, n);
    if (!upload_failed_ && !sink_.upload_write(p, n, upload_err_, sizeof upload_err_)) {
      // Swallow the rest so the sender stays in step, then report.
      upload_failed_ = true;
      if (upload_err_[0] == '\0') {
        TextBuf e(upload_err_, sizeof upload_err_);
        e.add("the store refused the data");
      }
      sink_.upload_abort();
    }
    s.in_pos_ = (uint8_t)(s.in_pos_ + n);
    upload_received_ += (uint32_t)n;
    budget -= n;
  }
  if (got) {
    upload_last_byte_ms_ = now_;
    s.reply_progress_ms_ = now_;
    s.heard_ms_ = now_;  // an upload in progress is activity: no quiet close after a slow one
  }
  if (upload_received_ == upload_size_) {
    upload_finish(s);
    return;
  }
  if (s.in_pos_ == s.in_len_ && s.stream_->input_ended()) {
    // The peer closed (or half-closed) mid-upload: the rest can never come.
    abandon_upload(s);
    begin_close(s);
    return;
  }
  if (now_ - upload_start_ms_ >= upload_limit_ms_) {  // an interval: wrap-safe
    // A byte now and then is no stall, but the whole upload is bounded too.
    if (!upload_failed_) sink_.upload_abort();
    Text<LINK_MAX_OUT_LINE> t;
    t.add("too slow: ").add_u32(upload_received_).add(" of ").add_u32(upload_size_).add(" bytes in ");
    t.add_ms(now_ - upload_start_ms_).add(" (the whole upload must arrive within ").add_ms(upload_limit_ms_).add(")");
    upload_fail_line(s, t.c_str());
    return;
  }
  if (time_reached(now_, upload_last_byte_ms_ + stall_ms_)) {
    if (!upload_failed_) sink_.upload_abort();
    Text<LINK_MAX_OUT_LINE> t;
    t.add("stalled: no data for ").add_ms(stall_ms_).add("; ").add_u32(upload_received_).add(" of ");
    t.add_u32(upload_size_).add(" bytes arrived");
    upload_fail_line(s, t.c_str());
  }
}

void LinkHub::upload_finish(Session& s) {
  Text<LINK_MAX_OUT_LINE> t;
  if (upload_failed_) {
    upload_fail_line(s, upload_err_);
    return;
  }
  if (upload_crc_ != upload_crc_expected_) {
    sink_.upload_abort();
    t.add("crc mismatch: the data has ").add_hex32(upload_crc_).add(", put said ").add_hex32(upload_crc_expected_);
    upload_fail_line(s, t.c_str());
    return;
  }
  char msg[LINK_MAX_OUT_LINE];
  msg[0] = '\0';
  UploadSink::Commit c = sink_.upload_commit(msg, sizeof msg);
  if (c == UploadSink::COMMIT_AGAIN) {
    s.reply_progress_ms_ = now_;  // the check is moving: the reply is on its way
    return;                       // upload_step comes back here at the next service
  }
  if (c != UploadSink::COMMIT_STORED) {
    upload_fail_line(s, msg[0] != '\0' ? msg : "the store refused the file");
    return;
  }
  t.add("stored ").add(upload_name_).add(" ").add_u32(upload_size_).add(" bytes crc ").add_hex32(upload_crc_);
  if (msg[0] != '\0') t.add(": ").add(msg);
  upload_owner_ = NO_SESSION;
  s.mode_ = Session::Mode::LINE;
  s.lines_.reset();
  s.skip_lf_ = false;
  s.ok(t.c_str());
}

// End the upload with "error upload: <what>; 'NAME' unchanged".
void LinkHub::upload_fail_line(Session& s, const char* what) {
  Text<LINK_MAX_OUT_LINE> t;
  t.add(what).add("; ").add_quoted(upload_name_, PERSEUS_NAME_MAX).add(" unchanged");
  upload_owner_ = NO_SESSION;
  s.mode_ = Session::Mode::LINE;
  s.lines_.reset();
  s.skip_lf_ = false;
  s.error("upload", t.c_str());
}

// The uploading peer is gone (or will send nothing more): tell everyone, keep the old file.
void LinkHub::abandon_upload(Session& s) {
  if (!upload_failed_) sink_.upload_abort();
  Text<LINK_MAX_OUT_LINE> t;
  t.add("upload ").add_quoted(upload_name_, PERSEUS_NAME_MAX).add(" from ").add(s.label_);
  t.add(" abandoned: connection lost after ").add_u32(upload_received_).add(" of ").add_u32(upload_size_);
  t.add(" bytes; ").add_quoted(upload_name_, PERSEUS_NAME_MAX).add(" unchanged");
  upload_owner_ = NO_SESSION;
  s.mode_ = Session::Mode::LINE;
  s.reply_open_ = false;
  event(t.c_str());
}

}  // namespace hostlink

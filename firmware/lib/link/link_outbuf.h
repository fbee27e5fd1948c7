// A session's bounded output: whole lines go in or none of it does, and the
// bytes are drained into the stream as fast as it accepts them.
#ifndef LINK_OUTBUF_H
#define LINK_OUTBUF_H

#include <stddef.h>
#include <stdint.h>

#include "link_config.h"
#include "link_stream.h"

namespace hostlink {

class OutBuffer {
 public:
  // No room until attach(): the hub gives each session storage sized to
  // its use (a session LINK_OUT_CAPACITY, the stop gate its one reply).
  OutBuffer() : buf_(nullptr), cap_(0), taken_(0) { clear(); }
  OutBuffer(uint8_t* buf, size_t cap) : buf_(nullptr), cap_(0), taken_(0) { attach(buf, cap); }
  void attach(uint8_t* buf, size_t cap) {
    buf_ = buf;
    cap_ = buf ? cap : 0;
    clear();
  }

  // Append prefix + text + LF if it all fits in the room left after keeping
  // `keep` bytes free; bytes that are not printable text become '?', so no
  // text can break the line framing, and text past LINK_MAX_OUT_LINE is cut
  // with "...". False (nothing written) when it does not fit.
  bool put_line(const char* prefix, const char* text, size_t keep);

  // Bytes put_line would need for this line.
  static size_t line_size(const char* prefix, const char* text);

  // Write as much as the stream accepts; returns the bytes written.
  size_t drain(LinkStream& s);

  // Bytes the stream has taken since the buffer was made (wraps; for "has the reader moved").
  uint32_t taken() const { return taken_; }
  size_t used() const { return count_; }
  size_t free_space() const { return cap_ - count_; }
  size_t capacity() const { return cap_; }
  void clear() {
    head_ = 0;
    count_ = 0;
  }

 private:
  void push(uint8_t b);

  uint8_t* buf_;
  size_t cap_;
  size_t head_;   // index of the oldest byte
  size_t count_;  // bytes waiting
  uint32_t taken_;
};

}  // namespace hostlink

#endif

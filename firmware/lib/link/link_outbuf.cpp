#include "link_outbuf.h"

#include <string.h>

namespace hostlink {

static const char CUT[] = "...";

size_t OutBuffer::line_size(const char* prefix, const char* text) {
  size_t n = strlen(prefix) + strlen(text) + 1;
  return n > LINK_MAX_OUT_LINE ? LINK_MAX_OUT_LINE : n;
}

void OutBuffer::push(uint8_t b) {
  buf_[(head_ + count_) % cap_] = b;
  ++count_;
}

bool OutBuffer::put_line(const char* prefix, const char* text, size_t keep) {
  size_t np = strlen(prefix), nt = strlen(text);
  size_t need = line_size(prefix, text);
  if (need + keep > free_space()) return false;
  bool cut = np + nt + 1 > LINK_MAX_OUT_LINE;
  size_t body = need - 1;                 // bytes before the LF
  size_t keep_text = cut ? body - (sizeof CUT - 1) : body;
  size_t written = 0;
  for (size_t i = 0; i < np && written < keep_text; ++i, ++written) push((uint8_t)prefix[i]);
  for (size_t i = 0; i < nt && written < keep_text; ++i, ++written) {
    uint8_t c = (uint8_t)text[i];
    push((c >= 0x20 && c <= 0x7E) ? c : (uint8_t)'?');
  }
  if (cut) {
    for (size_t i = 0; i < sizeof CUT - 1; ++i) push((uint8_t)CUT[i]);
  }
  push('\n');
  return true;
}

size_t OutBuffer::drain(LinkStream& s) {
  size_t total = 0;
  // At most two pieces: up to the end of the array, then from its start.
  for (int piece = 0; piece < 2 && count_ > 0; ++piece) {
    size_t run = cap_ - head_;
    if (run > count_) run = count_;
    size_t n = s.write(buf_ + head_, run);
    if (n > run) n = run;  // a misbehaving stream cannot make us skip bytes
    head_ = (head_ + n) % cap_;
    count_ -= n;
    total += n;
    if (n < run) break;  // the stream is full for now
  }
  if (count_ == 0) head_ = 0;
  taken_ += (uint32_t)total;
  return total;
}

}  // namespace hostlink

#include "dxl_fast.h"

#include "dxl_crc.h"

namespace dxl {

FastReplyDecoder::FastReplyDecoder()
    : state_(S_HUNT), len_(0), count_(0), declared_(0), done_(0), len_field_(0), pos_(0),
      crc_(0), crc_at_end_(0), expected_diff_(0), head_field_(0), head_crc_(0), header_seen_(false), intact_(false),
      whole_(0), whole_bad_(0), whole_done_(0), cur_(section_), garbage_(0), bad_sections_(0), malformed_(0) {
  for (uint8_t i = 0; i < 4; ++i) window_[i] = 0;
  for (size_t i = 0; i < sizeof section_; ++i) section_[i] = 0;
}

void FastReplyDecoder::arm(uint16_t len, uint8_t count) {
  len_ = len > MAX_FAST_DATA ? MAX_FAST_DATA : len;
  count_ = count;
  reset();
}

void FastReplyDecoder::reset() {
  state_ = S_HUNT;
  whole_ = 0;
  cur_ = section_;
  for (uint8_t i = 0; i < 4; ++i) window_[i] = 0;
  header_seen_ = false;
  done_ = 0;
  pos_ = 0;
}

// A header whose fields cannot be a reply to what we asked: hunt again.
FastReplyDecoder::Event FastReplyDecoder::fail() {
  ++malformed_;
  state_ = S_HUNT;
  for (uint8_t i = 0; i < 4; ++i) window_[i] = 0;
  return MALFORMED;
}

size_t FastReplyDecoder::take_whole(const uint8_t* buf, size_t n) {
  // Hunting (a header starting at buf[0] is found at buf[3] whatever the
  // window holds: none of its suffixes continues into FF FF FD 00 from an FF).
  if (state_ != S_HUNT || n < 8 || buf[0] != 0xFF || buf[1] != 0xFF || buf[2] != 0xFD || buf[3] != 0x00 ||
      buf[4] != BROADCAST_ID || buf[7] != STATUS)
    return 0;
  const uint16_t field = (uint16_t)(buf[5] | (buf[6] << 8));
  const uint16_t per = (uint16_t)(len_ + 4);
  if (field < 1 + per || (field - 1) % per != 0 || (field - 1) / per > count_) return 0;
  const uint8_t declared = (uint8_t)((field - 1) / per);
  // The sections whole in buf: all of them, or those before a section still
  // on its way or lost (feed() takes the rest as it comes).
  const size_t whole = (n - 8) / per < declared ? (n - 8) / per : declared;
  if (whole == 0 || whole > 32) return 0;
  // Every section's CRC covers all bytes before it: a clean reply has no
  // difference anywhere. Otherwise each section is judged as feed() judges
  // it (its difference zero, or the one before carried over zero bytes),
  // a run of CRC a section instead of a call a byte: a corrupt reply costs
  // about what a clean one does. The header's CRC is kept: every cycle's
  // reply declares the same length.
  if (field != head_field_) {
    head_crc_ = crc16(0, buf, 8);
    head_field_ = field;
  }
  const uint16_t body = (uint16_t)(len_ + 2u);
  uint16_t crc = head_crc_;
  uint16_t diff = 0;
  uint16_t carried = 0;   // the difference a clean section shows (feed()'s expected_diff_)
  uint32_t bad = 0;
  const uint8_t* sec = buf + 8;
  for (uint8_t i = 0; i < whole; ++i, sec += per) {
    crc = crc16_inline(crc, sec, body);
    diff = (uint16_t)(crc ^ (uint16_t)(sec[body] | (sec[body + 1] << 8)));
    if (diff != 0) {
      if (diff != carried) bad |= 1u << i;
      carried = crc16_zeros(diff, per);
    } else {
      carried = 0;
    }
    crc = crc16_inline(crc, sec + body, 2u);
  }
  whole_bad_ = bad;
  for (; bad; bad &= bad - 1) ++bad_sections_;
  // The state feed() leaves after the last section taken.
  garbage_ += 3;  // feed() counts FF FF FD as hunted bytes before the 00 completes the header
  crc_ = crc;
  len_field_ = field;
  declared_ = declared;
  done_ = (uint8_t)whole;
  whole_done_ = (uint8_t)whole;
  header_seen_ = true;
  pos_ = 0;
  whole_ = buf + 8;
  select((uint8_t)(whole - 1));
  for (uint8_t i = 0; i < 4; ++i) window_[i] = 0;
  if (whole == declared) {
    state_ = S_HUNT;
  } else {
    state_ = S_SECTION;
    expected_diff_ = crc16_zeros(diff, 2);
  }
  return 8 + whole * per;
}

void FastReplyDecoder::select(uint8_t i) {
  if (!whole_ || i >= whole_done_) return;
  cur_ = whole_ + (size_t)i * (len_ + 4u);
  intact_ = !((whole_bad_ >> i) & 1u);  // i < whole_done_ <= 32
}

FastReplyDecoder::Event FastReplyDecoder::feed(uint8_t b) {
  if (state_ == S_HUNT) {
    window_[0] = window_[1];
    window_[1] = window_[2];
    window_[2] = window_[3];
    window_[3] = b;
    if (window_[0] == 0xFF && window_[1] == 0xFF && window_[2] == 0xFD && window_[3] == 0x00) {
      state_ = S_ID;
      crc_ = crc16(0, window_, 4);
    } else {
      ++garbage_;
    }
    return NONE;
  }
  crc_ = crc16_byte(crc_, b);
  switch (state_) {
    case S_ID:
      if (b != BROADCAST_ID) return fail();  // an ordinary status packet, not ours
      state_ = S_LEN_L;
      return NONE;
    case S_LEN_L:
      len_field_ = b;
      state_ = S_LEN_H;
      return NONE;
    case S_LEN_H: {
      len_field_ = (uint16_t)(len_field_ | (b << 8));
      uint16_t per = (uint16_t)(len_ + 4);
      if (len_field_ < 1 + per || (len_field_ - 1) % per != 0 || (len_field_ - 1) / per > count_)
        return fail();
      declared_ = (uint8_t)((len_field_ - 1) / per);
      state_ = S_INST;
      return NONE;
    }
    case S_INST:
      if (b != STATUS) return fail();
      whole_ = 0;
      cur_ = section_;
      state_ = S_SECTION;
      header_seen_ = true;
      done_ = 0;
      pos_ = 0;
      expected_diff_ = 0;  // nothing is corrupt before the first section
      return NONE;
    case S_SECTION: {
      uint16_t body = (uint16_t)(2 + len_);
      if (pos_ == 0) {  // after take_whole() took the sections before this one
        cur_ = section_;
        whole_ = 0;
      }
      if (pos_ < body) {
        section_[pos_++] = b;
        if (pos_ == body) crc_at_end_ = crc_;
        expected_diff_ = crc16_byte(expected_diff_, 0);
        return NONE;
      }
      section_[pos_++] = b;
      if (pos_ < body + 2) return NONE;
      // The second CRC byte: it belongs to the next section's span.
      uint16_t rx = (uint16_t)(section_[body] | (section_[body + 1] << 8));
      uint16_t diff = (uint16_t)(crc_at_end_ ^ rx);
      // Clean if the later actuators heard the corruption too (they then
      // cover it in their own CRCs: no difference) or did not (it carries).
      intact_ = diff == 0 || diff == expected_diff_;
      if (!intact_) ++bad_sections_;
      // Carried over this CRC field (assumed clean) and, byte by byte, over
      // the next section's body: what the next difference must be.
      expected_diff_ = crc16_byte(crc16_byte(diff, 0), 0);
      pos_ = 0;
      ++done_;
      if (done_ >= declared_) {
        state_ = S_HUNT;
        for (uint8_t i = 0; i < 4; ++i) window_[i] = 0;
      }
      return SECTION;
    }
    case S_HUNT:
      break;
  }
  return NONE;
}

}  // namespace dxl

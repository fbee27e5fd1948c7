// Streaming PTRJ v1 / legacy parser. Byte layer (line ends, CR, printable
// bytes, line length) -> line layer (comments, fields) -> grammar.
#include "traj_parse.h"

#include <string.h>
#include "text_buf.h"

namespace {

const char* const kChannel[PERSEUS_CHANNELS] = {"R0", "R1", "R2", "gripper"};
const uint16_t kMaxGoal = PERSEUS_COUNTS_PER_REV - 1;
const uint8_t kIdMax = 252;
const uint8_t kEchoMax = 12;             // characters of a bad field quoted in a message

enum Seen : uint8_t { SEEN_NAME = 1, SEEN_ACTUATORS = 2, SEEN_UNITS = 4, SEEN_WAYPOINTS = 8 };

enum IntResult : uint8_t { INT_OK, INT_NOT_NUMBER, INT_TOO_LONG };

// Decimal digits only, at most 7 of them (the doc's integer).
IntResult parse_int(const char* p, uint8_t n, uint32_t* v) {
  if (n == 0) return INT_NOT_NUMBER;
  for (uint8_t i = 0; i < n; ++i) {
    if (p[i] < '0' || p[i] > '9') return INT_NOT_NUMBER;
  }
  if (n > 7) return INT_TOO_LONG;
  uint32_t x = 0;
  for (uint8_t i = 0; i < n; ++i) x = x * 10u + (uint32_t)(p[i] - '0');
  *v = x;
  return INT_OK;
}

// True if the field is exactly the word w.
bool is_word(const char* p, uint8_t n, const char* w) {
  const size_t wl = strlen(w);
  return wl == n && memcmp(p, w, n) == 0;
}

bool is_blank(char c) { return c == ' ' || c == '\t'; }
bool is_digit(char c) { return c >= '0' && c <= '9'; }
bool is_name_char(char c) {
  return (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || is_digit(c) || c == '_' || c == '-';
}

// True if the field reads as a number in some notation other than the
// format's (sign, decimal point, nan, inf): a data line whose time is wrong,
// not an unknown keyword.
bool looks_numeric(const char* p, uint8_t n) {
  if (n == 0) return false;
  const char c = p[0];
  if (is_digit(c) || c == '+' || c == '-' || c == '.') return true;
  if (n != 3 && n != 8) return false;
  char low[8];
  for (uint8_t i = 0; i < n; ++i) low[i] = (char)(p[i] | 0x20);
  return n == 3 ? (memcmp(low, "nan", 3) == 0 || memcmp(low, "inf", 3) == 0) : memcmp(low, "infinity", 8) == 0;
}

// Appends the field quoted and shortened so messages stay within their buffer.
void quote(TextBuf* t, const char* p, uint8_t n) {
  t->add_char('\'');
  t->add_clean(p, n > kEchoMax ? kEchoMax : n);
  if (n > kEchoMax) t->add("...");
  t->add_char('\'');
}

}  // namespace

void TrajParser::begin_stream(WaypointListener* l, Trajectory* legacy_room, uint32_t legacy_interval_ms) {
  begin(nullptr, legacy_interval_ms);
  listener_ = l;
  legacy_room_ = legacy_room;
  started_ = l != nullptr;
}

void TrajParser::sync() {
  if (out_ == nullptr) return;
  out_->count = head_.count;
  out_->legacy = head_.legacy;
  memcpy(out_->ids, head_.ids, sizeof out_->ids);
  memcpy(out_->name, head_.name, sizeof out_->name);
  out_->torque = head_.torque;
}

void TrajParser::begin(Trajectory* out, uint32_t legacy_interval_ms) {
  out_ = out;
  listener_ = nullptr;
  legacy_room_ = nullptr;
  started_ = out != nullptr;
  prev_t_ms_ = 0;
  legacy_interval_ms_ = legacy_interval_ms;
  line_no_ = 1;
  col_ = 0;
  len_ = 0;
  cr_pending_ = false;
  failed_ = false;
  done_ = false;
  ended_input_ = false;
  mode_ = MODE_DETECT;
  stage_ = STAGE_MAGIC;
  seen_ = 0;
  declared_ = 0;
  rows_ = 0;
  tok_len_ = 0;
  tok_line_ = 0;
  legacy_n_ = 0;
  legacy_line_ = 0;
  err_.line = 0;
  err_.message[0] = '\0';
  memset(&head_, 0, sizeof head_);
  stamp_.begin();
  sync();
}

bool TrajParser::fail(uint32_t line, const char* a, const char* b, const char* c) {
  if (failed_) return false;
  failed_ = true;
  err_.line = line;
  TextBuf t(err_.message, sizeof(err_.message));
  if (line != 0) {
    t.add("line ");
    t.add_u32(line);
    t.add(": ");
  }
  t.add(a);
  if (b) t.add(b);
  if (c) t.add(c);
  return false;
}

// "<what> 'field' is not a number (expected ...)" or "... has more than 7 digits".
bool TrajParser::fail_field(const char* what, const Field& f, const char* expected) {
  char msg[sizeof(err_.message)];
  TextBuf t(msg, sizeof(msg));
  t.add(what);
  t.add_char(' ');
  quote(&t, f.p, f.n);
  uint32_t v;
  t.add(parse_int(f.p, f.n, &v) == INT_TOO_LONG ? " has more than 7 digits" : " is not a number");
  t.add(" (expected ");
  t.add(expected);
  t.add_char(')');
  return fail(line_no_, msg);
}

bool TrajParser::feed(const char* data, size_t len) {
  if (failed_ || done_ || ended_input_ || !started_) return false;
  for (size_t i = 0; i < len; ++i) {
    if (!take(data[i])) return false;
  }
  return true;
}

bool TrajParser::take(char b) {
  if (cr_pending_) {
    cr_pending_ = false;
    if (b != '\n') return fail(line_no_, "CR not followed by LF (a line ends with LF or CR LF)");
  }
  if (b == '\n') {
    if (!end_of_line()) return false;
    ++line_no_;
    col_ = 0;
    len_ = 0;
    return true;
  }
  if (b == '\r') {
    cr_pending_ = true;
    return true;
  }
  const unsigned char u = (unsigned char)b;
  if ((u < 0x20 || u > 0x7E) && b != '\t') {
    static const char hex[] = "0123456789ABCDEF";
    char what[40];
    TextBuf t(what, sizeof(what));
    t.add("byte 0x");
    t.add_char(hex[u >> 4]);
    t.add_char(hex[u & 15]);
    t.add(" at column ");
    t.add_u32(col_ + 1);
    return fail(line_no_, what, " is not printable ASCII");
  }
  ++col_;
  if (mode_ == MODE_DETECT) {
    if (is_blank(b)) return true;
    mode_ = is_digit(b) ? MODE_LEGACY : MODE_PTRJ;
    if (mode_ == MODE_LEGACY && out_ == nullptr) {
      // streaming: a legacy file needs a whole Trajectory to be rearranged in
      out_ = legacy_room_;
      if (out_ == nullptr) return fail(line_no_, "legacy file: no room to rearrange it now (a run holds the buffer: upload it after the run)");
      sync();
    }
  }
  if (mode_ == MODE_LEGACY) return legacy_byte(b);
  if (col_ > PERSEUS_TRAJ_MAX_LINE) return fail(line_no_, "line longer than 96 bytes");
  line_[len_++] = b;   // len_ <= col_ <= 96: inside line_
  return true;
}

bool TrajParser::end_of_line() {
  if (mode_ == MODE_LEGACY) return legacy_token_end();
  if (mode_ != MODE_PTRJ) return true;   // still only blank lines
  stamp_.comment(line_, len_);           // the host's torque verdict, if this is its line
  // Cut the comment, then split into fields.
  uint8_t n = len_;
  for (uint8_t i = 0; i < len_; ++i) {
    if (line_[i] == '#') {
      n = i;
      break;
    }
  }
  Field f[kMaxFields];
  uint8_t nf = 0;
  uint8_t i = 0;
  while (i < n) {
    while (i < n && is_blank(line_[i])) ++i;
    if (i >= n) break;
    const uint8_t start = i;
    while (i < n && !is_blank(line_[i])) ++i;
    if (nf < kMaxFields) {
      f[nf].p = line_ + start;
      f[nf].n = (uint8_t)(i - start);
    }
    if (nf < 255) ++nf;
  }
  if (nf == 0) return true;              // blank or comment line: ignored anywhere
  return ptrj_line(f, nf);
}

bool TrajParser::ptrj_line(Field* f, uint8_t n) {
  switch (stage_) {
    case STAGE_MAGIC:
      return magic_line(f, n);
    case STAGE_END: {
      char msg[48];
      TextBuf t(msg, sizeof(msg));
      quote(&t, f[0].p, f[0].n);
      return fail(line_no_, msg, " after end (only comments may follow)");
    }
    default:
      break;
  }
  if (is_word(f[0].p, f[0].n, "end")) return end_line(n);
  if (looks_numeric(f[0].p, f[0].n)) return data_line(f, n);   // "nan ...", "-5 ...": the time field names it
  const bool keyword = is_word(f[0].p, f[0].n, "name") || is_word(f[0].p, f[0].n, "actuators") ||
                       is_word(f[0].p, f[0].n, "units") || is_word(f[0].p, f[0].n, "waypoints");
  if (keyword) {
    if (stage_ == STAGE_DATA) {
      char msg[40];
      TextBuf t(msg, sizeof(msg));
      t.add("header ");
      quote(&t, f[0].p, f[0].n);
      return fail(line_no_, msg, " after the data lines");
    }
    return header_line(f, n);
  }
  if (is_word(f[0].p, f[0].n, "PTRJ")) return fail(line_no_, "second magic line 'PTRJ'");
  const char c0 = f[0].p[0];
  const bool word = (c0 >= 'A' && c0 <= 'Z') || (c0 >= 'a' && c0 <= 'z');
  if (stage_ == STAGE_DATA && !word) return data_line(f, n);   // e.g. "*5 ...": the time field names it
  char msg[64];
  TextBuf t(msg, sizeof(msg));
  t.add("unknown keyword ");
  quote(&t, f[0].p, f[0].n);
  return fail(line_no_, msg, " (expected name, actuators, units, waypoints)");
}

bool TrajParser::magic_line(Field* f, uint8_t n) {
  if (!is_word(f[0].p, f[0].n, "PTRJ")) {
    char msg[64];
    TextBuf t(msg, sizeof(msg));
    t.add("expected magic line 'PTRJ 1', got ");
    quote(&t, f[0].p, f[0].n);
    return fail(line_no_, msg);
  }
  if (n != 2) return fail(line_no_, "magic line must be 'PTRJ 1' (format name and version)");
  uint32_t v = 0;
  if (parse_int(f[1].p, f[1].n, &v) != INT_OK) return fail_field("PTRJ version", f[1], "1");
  if (v != 1) {
    char num[12];
    TextBuf t(num, sizeof(num));
    t.add_u32(v);
    return fail(line_no_, "PTRJ version ", num, " is not supported (expected 1)");
  }
  stage_ = STAGE_HEADER;
  return true;
}

bool TrajParser::header_line(Field* f, uint8_t n) {
  uint8_t bit;
  if (is_word(f[0].p, f[0].n, "name")) bit = SEEN_NAME;
  else if (is_word(f[0].p, f[0].n, "actuators")) bit = SEEN_ACTUATORS;
  else if (is_word(f[0].p, f[0].n, "units")) bit = SEEN_UNITS;
  else bit = SEEN_WAYPOINTS;
  if (seen_ & bit) {
    char msg[40];
    TextBuf t(msg, sizeof(msg));
    t.add("duplicate ");
    quote(&t, f[0].p, f[0].n);
    return fail(line_no_, msg, " header (each at most once)");
  }
  seen_ |= bit;
  if (bit == SEEN_NAME) {
    if (n != 2) return fail(line_no_, "name takes one word of 1-8 characters A-Z a-z 0-9 _ -");
    if (f[1].n > PERSEUS_NAME_MAX) return fail(line_no_, "name longer than 8 characters");
    for (uint8_t i = 0; i < f[1].n; ++i) {
      if (!is_name_char(f[1].p[i])) return fail(line_no_, "name may hold only A-Z a-z 0-9 _ -");
    }
    memcpy(head_.name, f[1].p, f[1].n);
    head_.name[f[1].n] = '\0';
    sync();
    return true;
  }
  if (bit == SEEN_ACTUATORS) {
    if (n != 1 + PERSEUS_CHANNELS) return fail(line_no_, "actuators needs 4 IDs: R0 R1 R2 gripper");
    for (uint8_t ch = 0; ch < PERSEUS_CHANNELS; ++ch) {
      uint32_t id = 0;
      if (parse_int(f[1 + ch].p, f[1 + ch].n, &id) != INT_OK || id > kIdMax) {
        char what[24];
        TextBuf t(what, sizeof(what));
        t.add("actuators: ");
        t.add(kChannel[ch]);
        t.add(" ID");
        if (parse_int(f[1 + ch].p, f[1 + ch].n, &id) != INT_OK) return fail_field(what, f[1 + ch], "0..252");
        char msg[64];
        t = TextBuf(msg, sizeof(msg));
        t.add(what);
        t.add_char(' ');
        t.add_u32(id);
        t.add(" is out of range (expected 0..252)");
        return fail(line_no_, msg);
      }
      for (uint8_t j = 0; j < ch; ++j) {
        if (head_.ids[j] == id) {
          char msg[64];
          TextBuf t(msg, sizeof(msg));
          t.add("actuators: ID ");
          t.add_u32(id);
          t.add(" given to both ");
          t.add(kChannel[j]);
          t.add(" and ");
          t.add(kChannel[ch]);
          return fail(line_no_, msg);
        }
      }
      head_.ids[ch] = (uint8_t)id;
      sync();
    }
    return true;
  }
  if (bit == SEEN_UNITS) {
    if (n != 3 || !is_word(f[1].p, f[1].n, "ms") || !is_word(f[2].p, f[2].n, "count")) {
      return fail(line_no_, "units must be 'ms count' (the only units of version 1)");
    }
    return true;
  }
  // waypoints N
  if (n != 2) return fail(line_no_, "waypoints takes one number N (2..1024)");
  uint32_t v = 0;
  if (parse_int(f[1].p, f[1].n, &v) != INT_OK) return fail_field("waypoints", f[1], "2..1024");
  if (v < 2 || v > PERSEUS_MAX_WAYPOINTS) {
    char msg[64];
    TextBuf t(msg, sizeof(msg));
    t.add("waypoints ");
    t.add_u32(v);
    t.add(" is out of range (expected 2..1024)");
    return fail(line_no_, msg);
  }
  declared_ = (uint16_t)v;
  return true;
}

bool TrajParser::data_line(Field* f, uint8_t n) {
  if (stage_ == STAGE_HEADER) {
    // The header is complete at the first data line.
    if (!(seen_ & SEEN_ACTUATORS)) return fail(line_no_, "missing 'actuators' header before the first data line");
    if (!(seen_ & SEEN_UNITS)) return fail(line_no_, "missing 'units' header before the first data line");
    if (!(seen_ & SEEN_WAYPOINTS)) return fail(line_no_, "missing 'waypoints' header before the first data line");
    stage_ = STAGE_DATA;
  }
  if (rows_ >= declared_) {
    char num[12];
    TextBuf t(num, sizeof(num));
    t.add_u32(declared_);
    return fail(line_no_, "more data lines than 'waypoints ", num, "' (expected end)");
  }
  if (n != 1 + PERSEUS_CHANNELS) {
    char num[12];
    TextBuf t(num, sizeof(num));
    t.add_u32(n);
    return fail(line_no_, "data line has ", num, " fields (expected T C0 C1 C2 C3)");
  }
  Waypoint& w = out_ != nullptr ? out_->wp[rows_] : cur_;   // rows_ < declared_ <= 1024
  uint32_t t_ms = 0;
  if (parse_int(f[0].p, f[0].n, &t_ms) != INT_OK) return fail_field("time", f[0], "ms 0..3600000");
  if (rows_ == 0 && t_ms != 0) return fail(line_no_, "first waypoint time must be 0");
  if (rows_ > 0 && t_ms <= prev_t_ms_) {
    char msg[80];
    TextBuf t(msg, sizeof(msg));
    t.add("time ");
    t.add_u32(t_ms);
    t.add(" is not after the previous waypoint's ");
    t.add_u32(prev_t_ms_);
    return fail(line_no_, msg);
  }
  if (t_ms > PERSEUS_MAX_DURATION_MS) {
    char num[12];
    TextBuf t(num, sizeof(num));
    t.add_u32(t_ms);
    return fail(line_no_, "time ", num, " is beyond 3600000 ms");
  }
  w.t_ms = t_ms;
  for (uint8_t ch = 0; ch < PERSEUS_CHANNELS; ++ch) {
    char what[16];
    TextBuf t(what, sizeof(what));
    t.add(kChannel[ch]);
    t.add(" goal");
    uint32_t v = 0;
    if (parse_int(f[1 + ch].p, f[1 + ch].n, &v) != INT_OK) return fail_field(what, f[1 + ch], "0..4095");
    if (v > kMaxGoal) {
      char msg[48];
      t = TextBuf(msg, sizeof(msg));
      t.add(what);
      t.add_char(' ');
      t.add_u32(v);
      t.add(" is out of range (expected 0..4095)");
      return fail(line_no_, msg);
    }
    w.goal[ch] = (uint16_t)v;
  }
  ++rows_;
  prev_t_ms_ = t_ms;
  head_.count = rows_;
  stamp_.row(w);
  sync();
  if (listener_ != nullptr) listener_->on_waypoint(w, head_);
  return true;
}

bool TrajParser::end_line(uint8_t n) {
  if (n != 1) return fail(line_no_, "'end' takes no fields");
  if (!(seen_ & SEEN_WAYPOINTS)) return fail(line_no_, "end before a 'waypoints' header and data lines");
  if (rows_ != declared_) {
    char msg[64];
    TextBuf t(msg, sizeof(msg));
    t.add("end after ");
    t.add_u32(rows_);
    t.add(" data lines, but 'waypoints ");
    t.add_u32(declared_);
    t.add_char('\'');
    return fail(line_no_, msg);
  }
  stage_ = STAGE_END;
  return true;
}

bool TrajParser::legacy_byte(char b) {
  if (is_blank(b)) return legacy_token_end();
  if (!is_digit(b)) {
    char msg[64];
    TextBuf t(msg, sizeof(msg));
    t.add("legacy file: '");
    t.add_char(b);
    t.add("' is not a digit (only numbers and spaces)");
    return fail(line_no_, msg);
  }
  if (tok_len_ == 0) {
    // The original wrote one line; numbers on a second line mean a different file.
    if (legacy_line_ != 0 && legacy_line_ != line_no_) {
      return fail(line_no_, "legacy file is one line of numbers; found a second line");
    }
    legacy_line_ = line_no_;
    tok_line_ = line_no_;
  }
  if (tok_len_ >= kTokenMax) return fail(line_no_, "legacy file: a number has more than 7 digits");
  tok_[tok_len_++] = b;
  return true;
}

bool TrajParser::legacy_token_end() {
  if (tok_len_ == 0) return true;
  uint32_t v = 0;
  parse_int(tok_, tok_len_, &v);   // digits only and at most 7 of them, by construction
  tok_len_ = 0;
  const uint32_t max_numbers = (uint32_t)PERSEUS_CHANNELS * PERSEUS_MAX_WAYPOINTS;
  if (legacy_n_ >= max_numbers) return fail(tok_line_, "legacy file has more than 4096 numbers (1024 waypoints)");
  if (v > kMaxGoal) {
    char msg[64];
    TextBuf t(msg, sizeof(msg));
    t.add("legacy file: number ");
    t.add_u32((uint32_t)legacy_n_ + 1);
    t.add(" (");
    t.add_u32(v);
    t.add(") is out of range (expected 0..4095)");
    return fail(tok_line_, msg);
  }
  // Stored in reading order for now; finish() rearranges motor-major into waypoints.
  out_->wp[legacy_n_ / PERSEUS_CHANNELS].goal[legacy_n_ % PERSEUS_CHANNELS] = (uint16_t)v;
  ++legacy_n_;
  return true;
}

bool TrajParser::legacy_finish() {
  if (legacy_n_ % PERSEUS_CHANNELS != 0) {
    char num[12];
    TextBuf t(num, sizeof(num));
    t.add_u32(legacy_n_);
    return fail(0, "legacy file has ", num, " numbers, not a multiple of 4");
  }
  const uint16_t n = (uint16_t)(legacy_n_ / PERSEUS_CHANNELS);
  if (n < 2) return fail(0, "legacy file has fewer than 2 waypoints (8 numbers)");
  if (legacy_interval_ms_ == 0) return fail(0, "legacy interval is 0 ms: waypoint times would not increase");
  if ((uint64_t)legacy_interval_ms_ * (n - 1) > PERSEUS_MAX_DURATION_MS) {
    return fail(0, "legacy file at this interval lasts beyond 3600000 ms");
  }
  // Number i (motor-major: channel i / n, waypoint i % n) belongs in slot
  // (i % n) * 4 + i / n. Follow each permutation cycle once; the t_ms
  // fields, overwritten just after, serve as the "already moved" bitmap.
  const uint16_t total = legacy_n_;
  for (uint16_t w = 0; w < (total + 31) / 32; ++w) out_->wp[w].t_ms = 0;
  for (uint16_t start = 0; start < total; ++start) {
    if (out_->wp[start / 32].t_ms & (1u << (start % 32))) continue;
    uint16_t i = start;
    uint16_t carry = out_->wp[i / PERSEUS_CHANNELS].goal[i % PERSEUS_CHANNELS];
    do {
      const uint16_t dest = (uint16_t)((i % n) * PERSEUS_CHANNELS + i / n);
      uint16_t& slot = out_->wp[dest / PERSEUS_CHANNELS].goal[dest % PERSEUS_CHANNELS];
      const uint16_t next = slot;
      slot = carry;
      carry = next;
      out_->wp[dest / 32].t_ms |= 1u << (dest % 32);
      i = dest;
    } while (i != start);
  }
  for (uint16_t k = 0; k < n; ++k) out_->wp[k].t_ms = legacy_interval_ms_ * k;
  const uint8_t ids[PERSEUS_CHANNELS] = PERSEUS_DEFAULT_IDS;
  memcpy(head_.ids, ids, sizeof(ids));
  head_.legacy = true;
  head_.count = n;
  sync();
  return true;
}

bool TrajParser::finish() {
  if (failed_ || !started_) return false;
  if (done_) return true;
  ended_input_ = true;
  // The last line may lack its LF (a lone CR at the very end counts as its line end).
  cr_pending_ = false;
  if (!end_of_line()) return false;
  if (mode_ == MODE_DETECT) return fail(0, "empty file (expected 'PTRJ 1' or legacy numbers)");
  if (mode_ == MODE_LEGACY) {
    if (!legacy_finish()) return false;
    done_ = true;
    return true;
  }
  if (stage_ != STAGE_END) {
    char msg[80];
    TextBuf t(msg, sizeof(msg));
    t.add("file is truncated: no 'end' line");
    if (stage_ == STAGE_DATA) {
      t.add(" (");
      t.add_u32(rows_);
      t.add(" of ");
      t.add_u32(declared_);
      t.add(" data lines)");
    }
    return fail(0, msg);
  }
  head_.torque = stamp_.verdict();
  sync();
  done_ = true;
  return true;
}

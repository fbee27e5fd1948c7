#include "link_command.h"

#include <string.h>

#include "link_text.h"

namespace hostlink {

namespace {

const size_t MAX_WORDS = 6;  // one more than any command takes (put's 5), to detect extras
const size_t QUOTE_MAX = 24; // characters of a bad word quoted back

struct Word {
  const char* p;
  size_t n;
};

// "run takes " + this: the usage line of an argument pattern, by ArgPattern.
const char* const ARG_USAGE[] = {
    "takes no arguments",                                                             // NO_ARGS
    "takes no arguments",                                                             // ANY_WORDS (never shown)
    "takes NAME",                                                                     // NAME
    "takes [NAME]",                                                                   // OPTIONAL_NAME
    "takes NAME [smooth|step]",                                                       // NAME_MODE
    "takes on|off",                                                                   // ON_OFF
    "takes N (9600 57600 115200 1000000 2000000 3000000 4000000 4500000)",          // BAUD_RATE
    "takes NAME SIZE CRC32 [replace]",                                                // UPLOAD
    "takes [RESPONSE]",                                                               // OPTIONAL_RESPONSE
};
static_assert(sizeof ARG_USAGE / sizeof ARG_USAGE[0] == (size_t)ArgPattern::OPTIONAL_RESPONSE + 1,
              "a usage line for every argument pattern");

const uint32_t DXL_BAUDS[] = {9600, 57600, 115200, 1000000, 2000000, 3000000, 4000000, 4500000};

// Case-insensitive match of a word against a lower-case keyword.
bool word_is(const Word& w, const char* kw) {
  size_t n = strlen(kw);
  if (w.n != n) return false;
  for (size_t i = 0; i < n; ++i) {
    char c = w.p[i];
    if (c >= 'A' && c <= 'Z') c = (char)(c - 'A' + 'a');
    if (c != kw[i]) return false;
  }
  return true;
}

// Split at runs of spaces and tabs; returns the number of words (at most max).
size_t split(const char* line, Word* words, size_t max) {
  size_t count = 0;
  const char* p = line;
  while (*p) {
    while (*p == ' ' || *p == '\t') ++p;
    if (!*p) break;
    const char* start = p;
    while (*p && *p != ' ' && *p != '\t') ++p;
    if (count < max) {
      words[count].p = start;
      words[count].n = (size_t)(p - start);
    }
    ++count;
  }
  return count < max ? count : max;
}

// The word as a NUL-terminated copy for quoting (cut to what the copy holds).
void word_copy(const Word& w, char* out, size_t cap) {
  size_t n = w.n < cap - 1 ? w.n : cap - 1;
  memcpy(out, w.p, n);
  out[n] = '\0';
}

// Start err with "<kind>: ".
TextBuf& begin_err(TextBuf& t, const char* kind) { return t.add(kind).add(": "); }

// Decimal digits only, no sign, fits 32 bits.
bool parse_u32(const Word& w, uint32_t& out) {
  if (w.n == 0 || w.n > 10) return false;
  uint64_t v = 0;
  for (size_t i = 0; i < w.n; ++i) {
    if (w.p[i] < '0' || w.p[i] > '9') return false;
    v = v * 10 + (uint64_t)(w.p[i] - '0');
  }
  if (v > 0xFFFFFFFFull) return false;
  out = (uint32_t)v;
  return true;
}

// NAME arguments: checked and copied into the command.
bool take_name(const Word& w, Command& out, char* err, size_t cap) {
  if (!check_name(w.p, w.n, err, cap)) return false;
  memcpy(out.name, w.p, w.n);
  out.name[w.n] = '\0';
  out.has_name = true;
  return true;
}

// on|off arguments.
bool take_on_off(const Word& w, const char* verb, bool& on, char* err, size_t cap) {
  if (word_is(w, "on")) {
    on = true;
    return true;
  }
  if (word_is(w, "off")) {
    on = false;
    return true;
  }
  char q[QUOTE_MAX + 4];
  word_copy(w, q, sizeof q);
  TextBuf t(err, cap);
  begin_err(t, "args").add(verb).add(" takes on|off, not ").add_quoted(q, QUOTE_MAX);
  return false;
}

}  // namespace

bool check_name(const char* s, size_t len, char* err, size_t cap) {
  TextBuf t(err, cap);
  char q[QUOTE_MAX + 4];
  Word w = {s, len};
  word_copy(w, q, sizeof q);
  if (len == 0) {
    begin_err(t, "name").add("empty name");
    return false;
  }
  for (size_t i = 0; i < len; ++i) {
    char c = s[i];
    bool ok = (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '_' ||
              c == '-';
    if (!ok) {
      begin_err(t, "name").add_quoted(q, QUOTE_MAX).add(" has '").add_char(c).add(
          "' (names use A-Z a-z 0-9 _ -)");
      return false;
    }
  }
  if (len > PERSEUS_NAME_MAX) {
    begin_err(t, "name").add_quoted(q, QUOTE_MAX).add(" is longer than ").add_u32(PERSEUS_NAME_MAX).add(
        " characters");
    return false;
  }
  return true;
}

bool dxl_baud_supported(uint32_t baud) {
  for (size_t i = 0; i < sizeof DXL_BAUDS / sizeof DXL_BAUDS[0]; ++i) {
    if (DXL_BAUDS[i] == baud) return true;
  }
  return false;
}

#define LINK_COMMAND_SPEC(verb, word, args, access, run, owner, handler, help, help2) \
  {word, Verb::verb, ArgPattern::args, Access::access, run, Owner::owner, help, help2},
#define RUN_OK true
#define RUN_BUSY false
const CommandSpec COMMAND_SPECS[] = {LINK_COMMANDS(LINK_COMMAND_SPEC)};
#undef RUN_OK
#undef RUN_BUSY
#undef LINK_COMMAND_SPEC
const size_t COMMAND_COUNT = sizeof COMMAND_SPECS / sizeof COMMAND_SPECS[0];

const CommandSpec* command_spec(Verb v) {
  size_t i = (size_t)v;
  return i >= 1 && i <= COMMAND_COUNT ? &COMMAND_SPECS[i - 1] : nullptr;
}

bool verb_changes_state(Verb v) {
  const CommandSpec* c = command_spec(v);
  return c != nullptr && c->access == Access::CONTROLLER;
}

const char* verb_word(Verb v) {
  const CommandSpec* c = command_spec(v);
  return c != nullptr ? c->word : "";
}

bool parse_command(const char* line, Command& out, char* err, size_t cap) {
  memset(&out, 0, sizeof out);
  out.verb = Verb::NONE;
  if (cap > 0) err[0] = '\0';
  Word w[MAX_WORDS];
  size_t n = split(line, w, MAX_WORDS);
  if (n == 0) return true;  // blank line

  const CommandSpec* info = nullptr;
  for (size_t i = 0; i < COMMAND_COUNT; ++i) {
    if (word_is(w[0], COMMAND_SPECS[i].word)) {
      info = &COMMAND_SPECS[i];
      break;
    }
  }
  if (info == nullptr) {
    char q[QUOTE_MAX + 4];
    word_copy(w[0], q, sizeof q);
    TextBuf t(err, cap);
    begin_err(t, "command").add("unknown command ").add_quoted(q, QUOTE_MAX).add(" (try help)");
    return false;
  }
  size_t args = n - 1;
  TextBuf t(err, cap);
  switch (info->args) {
    case ArgPattern::ANY_WORDS:
      // Never refuse a stop over its wording: the arm stops, the extras are noted.
      out.extra_words = args > 0;
      break;
    case ArgPattern::NO_ARGS:
      if (args != 0) goto usage;
      break;
    case ArgPattern::NAME:
      if (args != 1) goto usage;
      if (!take_name(w[1], out, err, cap)) return false;
      break;
    case ArgPattern::OPTIONAL_NAME:
      if (args > 1) goto usage;
      if (args == 1 && !take_name(w[1], out, err, cap)) return false;
      break;
    case ArgPattern::NAME_MODE:
      if (args < 1 || args > 2) goto usage;
      if (!take_name(w[1], out, err, cap)) return false;
      out.mode = RunMode::SMOOTH;
      if (args == 2) {
        if (word_is(w[2], "step")) {
          out.mode = RunMode::STEP;
        } else if (!word_is(w[2], "smooth")) {
          char q[QUOTE_MAX + 4];
          word_copy(w[2], q, sizeof q);
          begin_err(t, "args").add("run mode must be smooth or step, not ").add_quoted(q, QUOTE_MAX);
          return false;
        }
      }
      break;
    case ArgPattern::ON_OFF:
      if (args != 1) goto usage;
      if (!take_on_off(w[1], info->word, out.on, err, cap)) return false;
      break;
    case ArgPattern::BAUD_RATE: {
      if (args != 1) goto usage;
      char q[QUOTE_MAX + 4];
      word_copy(w[1], q, sizeof q);
      if (!parse_u32(w[1], out.number)) {
        begin_err(t, "args").add("baud ").add_quoted(q, QUOTE_MAX).add(" is not a decimal number");
        return false;
      }
      if (!dxl_baud_supported(out.number)) {
        begin_err(t, "args")
            .add("baud ")
            .add_u32(out.number)
            .add(" is not an XH430 rate (9600 57600 115200 1000000 2000000 3000000 4000000 4500000)");
        return false;
      }
      break;
    }
    case ArgPattern::UPLOAD: {
      if (args != 3 && args != 4) goto usage;
      if (args == 4) {
        if (!word_is(w[4], "replace")) {
          char r[QUOTE_MAX + 4];
          word_copy(w[4], r, sizeof r);
          begin_err(t, "args").add("put's last word may only be replace, not ").add_quoted(r, QUOTE_MAX);
          return false;
        }
        out.replace = true;
      }
      if (!take_name(w[1], out, err, cap)) return false;
      char q[QUOTE_MAX + 4];
      word_copy(w[2], q, sizeof q);
      if (!parse_u32(w[2], out.number)) {
        begin_err(t, "args").add("put SIZE ").add_quoted(q, QUOTE_MAX).add(" is not a decimal number");
        return false;
      }
      if (out.number == 0 || out.number > LINK_MAX_UPLOAD_BYTES) {
        begin_err(t, "args")
            .add("put SIZE ")
            .add_u32(out.number)
            .add(" is outside 1..")
            .add_u32((uint32_t)LINK_MAX_UPLOAD_BYTES);
        return false;
      }
      uint8_t c[4];
      word_copy(w[3], q, sizeof q);
      if (!hex_decode(w[3].p, w[3].n, c, 4)) {
        begin_err(t, "args").add("put CRC32 ").add_quoted(q, QUOTE_MAX).add(
            " must be 8 hex digits (zlib crc32 of the data)");
        return false;
      }
      out.crc = ((uint32_t)c[0] << 24) | ((uint32_t)c[1] << 16) | ((uint32_t)c[2] << 8) | c[3];
      break;
    }
    case ArgPattern::OPTIONAL_RESPONSE:
      if (args > 1) goto usage;
      if (args == 1) {
        if (!hex_decode(w[1].p, w[1].n, out.response, LINK_KEY_BYTES)) {
          begin_err(t, "args").add("auth RESPONSE must be 64 hex digits (HMAC-SHA256 of the challenge), ");
          if (w[1].n == 2 * LINK_KEY_BYTES) {
            t.add("it holds a character that is not hex");
          } else {
            t.add("got ").add_u32((uint32_t)w[1].n).add(" characters");
          }
          return false;
        }
        out.has_response = true;
      }
      break;
  }
  out.verb = info->verb;
  return true;

usage:
  begin_err(t, "args").add(info->word).add(" ").add(ARG_USAGE[(size_t)info->args]);
  return false;
}

}  // namespace hostlink

// The command language of the host link: one line -> one Command with its
// arguments checked, or an error that names what was wrong. The grammar is
// docs/host-link.md.
#ifndef LINK_COMMAND_H
#define LINK_COMMAND_H

#include <stddef.h>
#include <stdint.h>

#include "link_config.h"

namespace hostlink {

enum class Verb : uint8_t {
  NONE,
  HELP,
  STATUS,
  LIST,
  SHOW,     // show NAME
  RUN,      // run NAME [smooth|step]
  STOP,
  DELETE,   // delete NAME
  LOG,      // log [NAME]
  TORQUE,   // torque on|off
  SCAN,
  BAUD,     // baud N
  PUT,      // put NAME SIZE CRC32
  AUTH,     // auth [RESPONSE]
  WATCH,    // watch on|off
  RELEASE,  // give up control without disconnecting
  REBOOT,   // reboot the actuators: clears latched hardware errors
};

enum class RunMode : uint8_t { SMOOTH, STEP };

struct Command {
  Verb verb;
  bool has_name;                     // show, run, delete, put; log with a NAME
  char name[PERSEUS_NAME_MAX + 1];
  RunMode mode;                      // run
  bool on;                           // torque, watch
  uint32_t number;                   // baud: the rate; put: SIZE
  uint32_t crc;                      // put: CRC32
  bool has_response;                 // auth RESPONSE
  uint8_t response[LINK_KEY_BYTES];
  bool extra_words;                  // stop: words after it (ignored, the arm stops anyway)
  bool replace;                      // put ... replace: a different stored trajectory of that name may go
};

// Parse one line (NUL-terminated, no line end). True with out filled, or
// false with err = "<kind>: <what was wrong>" (kinds: command, args, name).
// A blank line gives true with verb NONE.
bool parse_command(const char* line, Command& out, char* err, size_t err_cap);

// Commands that change or move something: over TCP they need authentication and control.
bool verb_changes_state(Verb v);

// The command word of a verb, as typed ("run").
const char* verb_word(Verb v);

// Check a trajectory or log name: 1-8 of A-Z a-z 0-9 _ -. False with err = "name: ...".
bool check_name(const char* s, size_t len, char* err, size_t err_cap);

// True for a baud rate the XH430 has a Baud Rate register value for.
bool dxl_baud_supported(uint32_t baud);

}  // namespace hostlink

#endif

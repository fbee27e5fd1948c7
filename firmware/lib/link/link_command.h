// The command language of the host link: one line -> one Command with its
// arguments checked, or an error that names what was wrong. The commands
// are link_command_table.h's, the grammar docs/host-link.md. Context: the
// link's (loop()); pure functions of their arguments.
#ifndef LINK_COMMAND_H
#define LINK_COMMAND_H

#include <stddef.h>
#include <stdint.h>

#include "link_command_table.h"
#include "link_config.h"

namespace hostlink {

// One value per command of link_command_table.h, in its order.
enum class Verb : uint8_t {
  NONE,
#define LINK_VERB_ENUM(verb, word, args, access, run, owner, handler, help, help2) verb,
  LINK_COMMANDS(LINK_VERB_ENUM)
#undef LINK_VERB_ENUM
};

// How the parser checks the words after a command.
enum class ArgPattern : uint8_t {
  NO_ARGS,            // nothing
  ANY_WORDS,          // anything, ignored and noted (stop is never refused over its wording)
  NAME,               // NAME
  OPTIONAL_NAME,      // [NAME]
  NAME_MODE,          // NAME [smooth|step]
  ON_OFF,             // on|off
  BAUD_RATE,          // N, one of the XH430's rates
  UPLOAD,             // NAME SIZE CRC32 [replace]
  OPTIONAL_RESPONSE,  // [RESPONSE]
};

// Who may run a command over TCP (the USB console is trusted).
enum class Access : uint8_t {
  ANYONE,
  AUTHENTICATED,  // the session has authenticated
  CONTROLLER,     // authenticated and holding control (taken when nobody holds it)
};

// Which side runs a command: the link hub itself, or the app's CommandHandler.
enum class Owner : uint8_t { HUB, APP };

// One line of link_command_table.h.
struct CommandSpec {
  const char* word;   // as typed, lower case ("run")
  Verb verb;
  ArgPattern args;
  Access access;
  bool during_run;    // allowed while a trajectory runs
  Owner owner;
  const char* help;   // `help`'s line for it
  const char* help2;  // a second line, or nullptr
};

// The table, in its order (verb v is entry (size_t)v - 1).
extern const CommandSpec COMMAND_SPECS[];
extern const size_t COMMAND_COUNT;
// The spec of a verb; nullptr for Verb::NONE.
const CommandSpec* command_spec(Verb v);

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

// Commands that change or move something (access CONTROLLER): over TCP they
// need authentication and control.
bool verb_changes_state(Verb v);

// The command word of a verb, as typed ("run").
const char* verb_word(Verb v);

// Check a trajectory or log name: 1-8 of A-Z a-z 0-9 _ -. False with err = "name: ...".
bool check_name(const char* s, size_t len, char* err, size_t err_cap);

// True for a baud rate the XH430 has a Baud Rate register value for.
bool dxl_baud_supported(uint32_t baud);

}  // namespace hostlink

#endif

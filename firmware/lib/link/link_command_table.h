// The host link's commands, each declared once: this list is the only place
// a command is named. The parser (link_command.cpp: word and arguments),
// `help` and the authorisation rule (link_hub.cpp) and both dispatchers
// (LinkHub::run_command for the hub's own commands, App::on_command for the
// rest) are all built from it; docs/host-link.md's command table is checked
// against it (tests_native/test_link/test_command_table.cpp).
//
// Adding a command: one X(...) line here, one handler function of the owner
// (LinkHub or App) with the signature void (Session&, const Command&).
// Header only, no code: the includer defines X and expands LINK_COMMANDS(X).
//
// X(VERB, "word", ARGS, ACCESS, DURING_RUN, OWNER, handler, "help line", "second help line" or nullptr)
//   ARGS        the argument pattern (ArgPattern): how the parser checks the words after the command
//   ACCESS      who may run it over TCP (Access): ANYONE, AUTHENTICATED, CONTROLLER (authenticated
//               and holding control; taken if free). The USB console is trusted: always allowed.
//   DURING_RUN  RUN_OK: allowed while a trajectory runs; RUN_BUSY: refused then with
//               "error busy: a run is in progress (NAME); stop it first" (checked by the
//               app, which knows the run: a HUB command is always RUN_OK)
//   OWNER       HUB: LinkHub::handler runs it; APP: the firmware's CommandHandler (App::handler)
//   help lines  what `help` prints, in this order, padded by hand to the 25th column
//
// The order is `help`'s order and the Verb enum's.
#ifndef LINK_COMMAND_TABLE_H
#define LINK_COMMAND_TABLE_H

#define LINK_COMMANDS(X)                                                                                         \
  X(HELP, "help", NO_ARGS, ANYONE, RUN_OK, HUB, cmd_help, "help                     this list", nullptr)       \
  X(STATUS, "status", NO_ARGS, ANYONE, RUN_OK, APP, cmd_status,                                                  \
    "status                   arm, run and link state", nullptr)                                             \
  X(LIST, "list", NO_ARGS, ANYONE, RUN_OK, APP, cmd_list, "list                     stored trajectories",      \
    nullptr)                                                                                                     \
  X(SHOW, "show", NAME, ANYONE, RUN_OK, APP, cmd_show, "show NAME                a trajectory's header and checks", \
    nullptr)                                                                                                     \
  X(RUN, "run", NAME_MODE, CONTROLLER, RUN_BUSY, APP, cmd_run,                                                   \
    "run NAME [smooth|step]   run a stored trajectory (default smooth)", nullptr)                              \
  X(STOP, "stop", ANY_WORDS, ANYONE, RUN_OK, HUB, cmd_stop,                                                      \
    "stop                     stop the arm now (always accepted, no auth)", nullptr)                           \
  X(DELETE, "delete", NAME, CONTROLLER, RUN_OK, APP, cmd_delete,                                                 \
    "delete NAME              delete a stored trajectory", nullptr)                                            \
  X(LOG, "log", OPTIONAL_NAME, ANYONE, RUN_OK, APP, cmd_log, "log                      list run logs",         \
    "log NAME                 download a run log")                                                             \
  X(TORQUE, "torque", ON_OFF, CONTROLLER, RUN_BUSY, APP, cmd_torque,                                             \
    "torque on|off            actuator torque", nullptr)                                                       \
  X(SCAN, "scan", NO_ARGS, CONTROLLER, RUN_BUSY, APP, cmd_scan,                                                  \
    "scan                     look for the actuators on the chain", nullptr)                                   \
  X(BAUD, "baud", BAUD_RATE, CONTROLLER, RUN_BUSY, APP, cmd_baud,                                                \
    "baud N                   move the whole chain to baud N", nullptr)                                        \
  X(REBOOT, "reboot", NO_ARGS, CONTROLLER, RUN_BUSY, APP, cmd_reboot,                                            \
    "reboot                   reboot the actuators (clears hardware errors; torque off)", nullptr)             \
  X(PUT, "put", UPLOAD, CONTROLLER, RUN_OK, HUB, cmd_put,                                                        \
    "put NAME SIZE CRC32 [replace]  upload SIZE bytes after 'ok ready' (CRC32: zlib, 8 hex);",                 \
    "                         replace: NAME may hold a different trajectory now")                              \
  X(AUTH, "auth", OPTIONAL_RESPONSE, ANYONE, RUN_OK, HUB, cmd_auth,                                              \
    "auth                     get a challenge; auth RESPONSE answers it",                                      \
    "                         RESPONSE = hex HMAC-SHA256(key, challenge bytes)")                               \
  X(WATCH, "watch", ON_OFF, ANYONE, RUN_OK, HUB, cmd_watch,                                                      \
    "watch on|off             live telemetry as '~ csv' lines", nullptr)                                       \
  X(RELEASE, "release", NO_ARGS, ANYONE, RUN_OK, HUB, cmd_release,                                               \
    "release                  give up control without disconnecting", nullptr)

// The last lines of `help`: what holds for every command. The CONTROLLER
// commands are named in the order an operator meets them (the command table
// test checks that these are exactly the table's CONTROLLER commands).
#define LINK_HELP_FOOTER(LINE)                                                        \
  LINE("NAME: 1-8 of A-Z a-z 0-9 _ -. Over TCP, put run delete torque baud scan reboot") \
  LINE("need auth, and one client at a time has control.")

#endif

// The app's end of the host link: the dispatcher of the command table's APP
// commands (link_command_table.h) and the hub's callbacks (stop, control
// lost, session end). The handlers themselves live by concern: app_run.cpp,
// app_jobs.cpp, app_store.cpp, app_reply.cpp.
// Context: loop() (LinkHub::service calls these). They may touch the
// sessions and the loop side's state; the control side only through post()
// and request_stop().
#include "app.h"

#include <string.h>

#include "link_text.h"

using hostlink::Command;
using hostlink::LinkHub;
using hostlink::Session;
using hostlink::TextBuf;

// The app's commands of the table (link_command_table.h, owner APP); the
// hub has checked the words and who may run them.
void App::on_command(Session& s, const Command& c) {
  typedef void (App::*Handler)(Session&, const Command&);
#define APP_HANDLER_APP(handler) &App::handler
#define APP_HANDLER_HUB(handler) nullptr
#define APP_HANDLER(verb, word, args, access, run, owner, handler, help, help2) APP_HANDLER_##owner(handler),
  static const Handler handlers[] = {LINK_COMMANDS(APP_HANDLER)};
#undef APP_HANDLER
#undef APP_HANDLER_HUB
#undef APP_HANDLER_APP
  const hostlink::CommandSpec* spec = hostlink::command_spec(c.verb);
  Handler h = spec != nullptr ? handlers[static_cast<size_t>(c.verb) - 1] : nullptr;
  if (h == nullptr) {
    s.error("command", "not handled by the firmware");
    return;
  }
  if (run_active_ && !spec->during_run) {
    hostlink::Text<80> t;
    t.add("a run is in progress (").add(run_name_).add("); stop it first");
    s.error("busy", t.c_str());
    return;
  }
  (this->*h)(s, c);
}

void App::on_stop(Session& s, TextBuf& note) {
  (void)s;
  request_stop();
  if (run_check_) {
    // a run still being checked never starts after a stop
    store_.load_abort();
    run_check_ = false;
    Session& w = hub_.session(run_check_session_);
    if (w.active() && w.reply_open()) {
      hostlink::Text<80> t;
      t.add("stop came while ").add(run_check_name_).add(" was being checked; not started");
      w.error("stopped", t.c_str());
    }
  }
  // short: the hub may add " (words after stop ignored)" (27 characters) and
  // the session keeps 47 of the whole note
  note.add(run_active_ ? "the arm holds here" : "idle; the arm holds");
}

// The session that started the run lost control without giving it up: on
// the air table nobody could then stop the arm from that laptop, so the safe
// default holds it (on_controller_lost = hold | continue).
void App::on_control_lost(Session& s, const char* why) {
  if (!run_active_ || run_owner_ != s.id()) return;
  hostlink::Text<LINK_MAX_OUT_LINE> t;
  if (settings_.hold_on_controller_lost) {
    request_stop();
    t.add("run holding: ").add(s.label()).add(", which started it, lost control (").add(why);
    t.add("); on_controller_lost=hold");
  } else {
    t.add("run continues: ").add(s.label()).add(", which started it, lost control (").add(why);
    t.add("); on_controller_lost=continue");
  }
  hub_.event(t.c_str());
}

void App::on_session_end(Session& s) {
  if (job_session_ == s.id()) job_session_ = LinkHub::NO_SESSION;
  if (run_check_ && run_check_session_ == s.id()) {
    store_.load_abort();  // nobody waits for it: the run does not start
    run_check_ = false;
  }
}

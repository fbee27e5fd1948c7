// The hub's commands: run_command checks a command against the command
// table's access rule (link_command_table.h) and runs the hub's own (help,
// stop, auth, watch, release; put is link_hub_upload.cpp) or hands it to the
// app; control is taken and given up here.
// Context: loop(), inside LinkHub::service.
#include "link_hub.h"

#include <string.h>

#include "crypto_ct.h"
#include "crypto_hmac.h"
#include "crypto_wipe.h"

namespace hostlink {

namespace {

// `help`: the table's lines in its order, then its footer.
const char* help_line(size_t i) {
  for (size_t k = 0; k < COMMAND_COUNT; ++k) {
    const CommandSpec& c = COMMAND_SPECS[k];
    if (i == 0) return c.help;
    --i;
    if (c.help2 != nullptr) {
      if (i == 0) return c.help2;
      --i;
    }
  }
#define LINK_HELP_FOOTER_LINE(text) text,
  static const char* const footer[] = {LINK_HELP_FOOTER(LINK_HELP_FOOTER_LINE)};
#undef LINK_HELP_FOOTER_LINE
  return i < sizeof footer / sizeof footer[0] ? footer[i] : nullptr;
}

}  // namespace

// Every command goes through here: the table says who may run it and who runs it.
void LinkHub::run_command(Session& s, const Command& c) {
  typedef void (LinkHub::*Handler)(Session&, const Command&);
#define LINK_HUB_HANDLER_HUB(handler) &LinkHub::handler
#define LINK_HUB_HANDLER_APP(handler) nullptr
#define LINK_HUB_HANDLER(verb, word, args, access, run, owner, handler, help, help2) \
  LINK_HUB_HANDLER_##owner(handler),
  static const Handler handlers[] = {LINK_COMMANDS(LINK_HUB_HANDLER)};
#undef LINK_HUB_HANDLER
#undef LINK_HUB_HANDLER_APP
#undef LINK_HUB_HANDLER_HUB
  const CommandSpec* spec = command_spec(c.verb);
  if (spec == nullptr || !may_run(s, *spec)) return;
  Handler h = handlers[(size_t)c.verb - 1];
  if (h != nullptr) {
    (this->*h)(s, c);
  } else {
    handler_.on_command(s, c);
  }
}

// The table's access rule, over TCP; an error reply names what is missing.
bool LinkHub::may_run(Session& s, const CommandSpec& c) {
  if (s.trusted_ || c.access == Access::ANYONE) return true;
  Text<LINK_MAX_OUT_LINE> t;
  if (!key_valid_) {
    t.add("no valid link key is configured on the device, so '").add(c.word);
    t.add("' is refused over TCP (use the USB console)");
    s.error("auth", t.c_str());
    return false;
  }
  if (!s.authenticated_) {
    t.add("'").add(c.word).add("' needs authentication: send auth, then auth RESPONSE");
    s.error("auth", t.c_str());
    return false;
  }
  if (c.access == Access::AUTHENTICATED) return true;
  if (controller_ != NO_SESSION && controller_ != s.id_) {
    t.add(sessions_[controller_].label_).add(" has control until it disconnects or sends release");
    t.add(" ('stop' always works)");
    s.error("busy", t.c_str());
    return false;
  }
  if (controller_ != s.id_) take_control(s);
  return true;
}

void LinkHub::take_control(Session& s) {
  controller_ = s.id_;
  Text<48> t;
  t.add(s.label_).add(" has control");
  event(t.c_str());
}

void LinkHub::release_control(Session& s, const char* why) {
  if (controller_ != s.id_) return;
  controller_ = NO_SESSION;
  Text<64> t;
  t.add(s.label_).add(" released control (").add(why).add(")");
  event(t.c_str());
  if (strcmp(why, "release") != 0) handler_.on_control_lost(s, why);
}

Pager::Step LinkHub::HelpPager::line(Session& s, TextBuf& t) {
  (void)s;
  const char* text = help_line(line_);
  if (text == nullptr) {
    t.add("help");
    return DONE;
  }
  t.add(text);
  return DATA;
}

void LinkHub::cmd_help(Session& s, const Command& c) {
  (void)c;
  help_[s.id_].start();
  s.pager(help_[s.id_]);
  s.page();
}

void LinkHub::cmd_stop(Session& s, const Command& c) {
  s.reply_open_ = false;
  do_stop(s, c);
}

void LinkHub::do_stop(Session& s, const Command& c) {
  Text<sizeof s.stop_note_> note;
  handler_.on_stop(s, note);
  TextBuf t(s.stop_note_, sizeof s.stop_note_);
  t.add(note.c_str());
  if (c.extra_words) t.add(t.length() > 0 ? " " : "").add("(words after stop ignored)");
  s.stop_reply_due_ = true;
  flush_stop_reply(s);
}

// The stop's reply waits until any reply in progress has ended, so it never splits one.
void LinkHub::flush_stop_reply(Session& s) {
  if (!s.stop_reply_due_ || s.reply_open_) return;
  Text<LINK_MAX_OUT_LINE> t;
  t.add("stopped");
  if (s.stop_note_[0] != '\0') t.add(": ").add(s.stop_note_);
  if (s.out_.put_line("ok ", t.c_str(), 0)) s.stop_reply_due_ = false;
}

void LinkHub::cmd_watch(Session& s, const Command& c) {
  Text<LINK_MAX_OUT_LINE> t;
  s.watching_ = c.on;
  t.add("watch ").add(c.on ? "on" : "off");
  if (!c.on) t.add(" (").add_u32(s.telemetry_dropped_).add(" telemetry lines dropped)");
  s.ok(t.c_str());
}

void LinkHub::cmd_release(Session& s, const Command& c) {
  (void)c;
  if (s.trusted_) {
    s.ok("the console never holds control");
  } else if (controller_ == s.id_) {
    release_control(s, "release");
    s.ok("released control");
  } else {
    s.ok("you did not hold control");
  }
}

void LinkHub::cmd_auth(Session& s, const Command& c) {
  Text<LINK_MAX_OUT_LINE> t;
  if (s.trusted_) {
    s.ok("trusted: the USB console needs no authentication");
    return;
  }
  if (!key_valid_) {
    s.error("auth", "no valid link key is configured on the device; TCP is read-only");
    return;
  }
  AuthGuard::Source src = {s.peer_, s.id_};
  uint32_t left = guard_.wait_left(src, now_);
  if (left > 0) {
    s.challenge_valid_ = false;
    if (guard_.global_lock(now_)) {
      t.add("too many failed attempts from all clients (").add_u32(LINK_AUTH_GLOBAL_FAILS).add(" within ");
      t.add_ms(LINK_AUTH_GLOBAL_WINDOW_MS).add("); try again in ").add_ms(left);
    } else {
      t.add("locked after ").add_u32(guard_.failures(src)).add(" failed attempts; try again in ").add_ms(left);
    }
    s.error("auth", t.c_str());
    return;
  }
  if (!c.has_response) {
    entropy_.fill(s.nonce_, sizeof s.nonce_);
    if (!entropy_.good()) {
      // A predictable challenge would let a recorded answer replay: refuse.
      memset(s.nonce_, 0, sizeof s.nonce_);
      s.challenge_valid_ = false;
      s.error("auth", "the device has no working random source, so it cannot make a challenge; "
                      "authentication refused (use the USB console)");
      return;
    }
    s.challenge_valid_ = true;
    s.challenge_ms_ = now_;
    t.add("challenge ").add_hex(s.nonce_, sizeof s.nonce_);
    s.ok(t.c_str());
    return;
  }
  if (!s.challenge_valid_) {
    s.error("auth", "no challenge outstanding: send auth first (each challenge is good for one answer)");
    return;
  }
  s.challenge_valid_ = false;  // single use, right or wrong: a replayed answer finds no challenge
  if (now_ - s.challenge_ms_ >= LINK_CHALLENGE_MS) {  // an interval: wrap-safe
    t.add("the challenge expired after ").add_ms(LINK_CHALLENGE_MS).add(": send auth again");
    s.error("auth", t.c_str());
    return;
  }
  uint8_t expect[LINK_KEY_BYTES];
  crypto::hmac_sha256(key_, sizeof key_, s.nonce_, sizeof s.nonce_, expect);
  bool good = crypto::ct_equal(expect, c.response, sizeof expect);
  crypto::wipe(expect, sizeof expect);
  crypto::wipe(s.nonce_, sizeof s.nonce_);
  if (good) {
    s.authenticated_ = true;
    guard_.succeeded(src);
    s.ok("authenticated");
    return;
  }
  s.authenticated_ = false;
  release_control(s, "failed authentication");
  uint32_t wait = guard_.failed(src, now_);
  t.add("wrong response (failure ").add_u32(guard_.failures(src)).add("); auth refused for ").add_ms(wait);
  s.error("auth", t.c_str());
}

}  // namespace hostlink

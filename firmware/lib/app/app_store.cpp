// The trajectory store from the link: `delete`, and uploads (the hub's
// UploadSink), kept behind the device's own checks.
// Context: loop(); the card may block. Never the control cycle's.
#include "app.h"

#include <string.h>

#include "app_internal.h"
#include "link_text.h"

using hostlink::Command;
using hostlink::Session;
using hostlink::TextBuf;

using namespace app_detail;

void App::cmd_delete(Session& s, const Command& c) {
  if (run_active_ && same_name(c.name, run_name_)) {
    s.error("busy", "that trajectory is running; stop it first");
    return;
  }
  char err[160];
  // the kind says whose fault: a bad or unknown name, an upload, or the card
  const char* kind = !store_.ready() ? "store"
                     : store_.uploading() && same_name(c.name, upload_name_) ? "busy"
                     : store_.loading() && same_name(c.name, store_.loading_name()) ? "busy"
                     : !store_.exists(c.name) ? "name"
                                               : "store";
  if (!store_.remove(c.name, err, sizeof err)) {
    s.error(kind, err);
    return;
  }
  hostlink::Text<48> t;
  t.add("deleted ").add(c.name);
  s.ok(t.c_str());
}

// --- uploads: the store behind the device's own checks ----------------------

static_assert(LINK_MAX_UPLOAD_BYTES == PERSEUS_STORE_MAX_BYTES, "put takes exactly what the store keeps");

// Issue 21 §4: a shortened name once silently replaced another maneuver.
bool App::upload_may_store(const char* name, uint32_t size, uint32_t crc, bool replace, char* err, size_t cap) {
  StoreEntry e;
  if (replace || !store_.find(name, &e) || (e.size == size && e.crc32 == crc)) return true;
  TextBuf t(err, cap);
  t.add(e.name).add(" already holds a different trajectory (").add_u32(e.size).add(" bytes, crc ");
  t.add_hex32(e.crc32).add(", version ").add_u32(e.seq).add("); put ").add(e.name).add(" SIZE CRC32 replace replaces it");
  return false;
}

bool App::upload_begin(const char* name, uint32_t size, uint32_t crc, char* err, size_t cap) {
  copy_name(upload_name_, sizeof upload_name_, name);
  if (!store_.upload_begin(name, size, crc, err, cap)) return false;
  service_upload_check();
  return true;
}

// The check alongside the upload (issue 23 section 5): the bytes on the card
// go through the sink while the rest arrive, so what is left after the last
// byte is a few slices. It waits while a run's check holds the sink.
void App::service_upload_check() {
  if (!store_.uploading() || store_.committing()) return;
  if (!store_.upload_checking()) {
    if (run_check_ || store_.loading()) return;
    // Streamed: no second Trajectory. A legacy file needs one to be
    // rearranged in: the run buffer, while no run holds it.
    upload_check_room_ = !run_active_;
    traj_sink_.setup_stream(upload_check_room_ ? &run_traj_ : nullptr, &limits_, settings_.legacy_interval_ms);
    if (!store_.upload_check_begin(traj_sink_)) return;
  }
  store_.upload_check_step();
}

// From a connection that keeps what is not read (TCP), the upload comes no
// faster than its check: at most PERSEUS_CHECK_LAG_BYTES ahead of it.
size_t App::upload_room() {
  if (!store_.upload_checking()) return static_cast<size_t>(-1);
  uint32_t lag = store_.upload_received() - store_.upload_checked();
  return lag >= PERSEUS_CHECK_LAG_BYTES ? 0 : PERSEUS_CHECK_LAG_BYTES - lag;
}

bool App::upload_write(const uint8_t* d, size_t n, char* err, size_t cap) {
  return store_.upload_write(d, n, err, cap);
}

hostlink::UploadSink::Commit App::upload_commit(char* msg, size_t cap) {
  if (!store_.committing()) {
    // The sink and the card's reader may be a run's for a few more slices.
    if (run_check_) return COMMIT_AGAIN;
    // A legacy file the check met while a run held the run buffer: it has
    // the room now, so the check starts over with it.
    if (store_.upload_checking() && !upload_check_room_ && !run_active_ && traj_sink_.legacy())
      store_.upload_check_drop();
    if (!store_.upload_checking()) {
      // Streamed: no second Trajectory. A legacy file needs one to be
      // rearranged in: the run buffer, while no run holds it.
      upload_check_room_ = !run_active_;
      traj_sink_.setup_stream(upload_check_room_ ? &run_traj_ : nullptr, &limits_, settings_.legacy_interval_ms);
    }
  }
  char note[160];
  note[0] = '\0';
  TrajStore::Step r = store_.upload_commit_step(traj_sink_, note, sizeof note);
  if (r == TrajStore::STEP_MORE) return COMMIT_AGAIN;
  if (r != TrajStore::STEP_DONE) {
    TextBuf(msg, cap).add(note);
    return COMMIT_REFUSED;
  }
  StoreEntry e;
  memset(&e, 0, sizeof e);
  store_.find(upload_name_, &e);
  TextBuf t(msg, cap);
  t.add("version=").add_u32(e.seq).add(" waypoints=").add_u32(traj_sink_.waypoint_count()).add(" planned_ms=")
      .add_u32(traj_sink_.planned_ms()).add(traj_sink_.legacy() ? " format=legacy" : " format=ptrj");
  return COMMIT_STORED;
}

void App::upload_abort() { store_.upload_abort(); }

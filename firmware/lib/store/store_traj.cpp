#include "store_traj.h"

#include "store_read.h"

#include <string.h>
#include "crypto_crc32.h"
#include "le_bytes.h"
#include "store_name.h"
#include "text_buf.h"

static const uint8_t kHeaderMagic[4] = {'P', 'T', 'H', '2'};
static const uint8_t kCommitMagic[4] = {'P', 'T', 'C', '2'};
static const uint8_t kLegacyMagic[4] = {'P', 'T', 'S', '1'};  // footer-only slots of older firmware

// A header or commit record: magic, sequence, content length, content CRC, own CRC.
static void encode_record(uint8_t out[STORE_RECORD_BYTES], const uint8_t magic[4], uint32_t seq, uint32_t size,
                          uint32_t crc) {
  memcpy(out, magic, 4);
  le_put_u32(out + 4, seq);
  le_put_u32(out + 8, size);
  le_put_u32(out + 12, crc);
  le_put_u32(out + 16, crypto::crc32_update(0, out, 16));
}

// True if raw is a record with this magic whose own CRC checks.
static bool record_valid(const uint8_t raw[STORE_RECORD_BYTES], const uint8_t magic[4]) {
  return memcmp(raw, magic, 4) == 0 && le_get_u32(raw + 16) == crypto::crc32_update(0, raw, 16);
}

// "TRAJ/NAME.Tn"
static void slot_path(char* out, const char* upper, uint8_t slot) {
  char ext[3] = {'T', static_cast<char>('0' + (slot & 1)), '\0'};
  store_path_join(out, STORE_PATH_MAX, STORE_TRAJ_DIR, upper, ext);
}

// Splits a TRAJ/ directory entry "NAME.T0" into name and slot; false for other files.
static bool parse_slot_name(const char* file, char upper[PERSEUS_NAME_MAX + 1], uint8_t* slot) {
  size_t n = strlen(file);
  if (n < 4 || n > PERSEUS_NAME_MAX + 3) return false;
  if (file[n - 3] != '.' || file[n - 2] != 'T' || (file[n - 1] != '0' && file[n - 1] != '1')) return false;
  char base[PERSEUS_NAME_MAX + 1];
  memcpy(base, file, n - 3);
  base[n - 3] = '\0';
  if (!store_name_normalize(base, upper, 0, 0)) return false;
  if (strcmp(base, upper) != 0) return false;  // the card only holds upper case
  *slot = static_cast<uint8_t>(file[n - 1] - '0');
  return true;
}

TrajStore::TrajStore()
    : fs_(0), ready_(false), count_(0), recovered_(0), unlisted_(0), up_active_(false), up_seq_(0),
      up_size_(0), up_crc_(0), up_running_(0), up_received_(0), up_flushed_(0), up_buffered_(0), up_committing_(false),
      up_reread_(false), up_rereading_(false) {
  up_name_[0] = '\0';
  up_path_[0] = '\0';
  up_old_path_[0] = '\0';
  memset(&rd_, 0, sizeof rd_);
}

bool TrajStore::not_ready(char* err, size_t cap) const {
  if (ready_) return false;
  TextBuf(err, cap).add("store not ready (no card, or begin failed)");
  return true;
}

int TrajStore::find_index(const char* upper) const {
  for (uint16_t i = 0; i < count_; ++i) {
    if (strcmp(index_[i].name, upper) == 0) return i;
  }
  return -1;
}

// Inserts or updates a name, keeping the index in name order.
void TrajStore::index_put(const char* upper, uint8_t slot, const Footer& f) {
  int i = find_index(upper);
  if (i < 0) {
    if (count_ >= PERSEUS_STORE_MAX_TRAJ) {
      ++unlisted_;
      return;
    }
    uint16_t at = count_;
    while (at > 0 && strcmp(index_[at - 1].name, upper) > 0) {
      index_[at] = index_[at - 1];
      --at;
    }
    ++count_;
    i = at;
    memcpy(index_[i].name, upper, strlen(upper) + 1);
  }
  index_[i].slot = slot;
  index_[i].offset = f.offset;
  index_[i].size = f.size;
  index_[i].crc32 = f.crc32;
  index_[i].seq = f.seq;
}

void TrajStore::index_drop(int i) {
  for (uint16_t k = static_cast<uint16_t>(i); k + 1 < count_; ++k) index_[k] = index_[k + 1];
  --count_;
}

// Reads the whole exact record at pos of an open file.
static bool read_record(FileSystem& fs, int h, uint32_t pos, uint8_t raw[STORE_RECORD_BYTES]) {
  return fs.seek(h, pos) && fs.read(h, raw, STORE_RECORD_BYTES) == STORE_RECORD_BYTES;
}

// Reads and checks a slot file: committed (true, f filled) or not. A slot
// that starts with a header is judged by the header: committed only if the
// file is header + declared length + a commit record that agrees with it.
// A slot without a header is an older firmware's: content + "PTS1" footer.
bool TrajStore::read_slot(const char* path, Footer* f) {
  int h = fs_->open_read(path);
  if (h < 0) return false;
  bool ok = false;
  int32_t sz = fs_->size(h);
  uint8_t head[STORE_RECORD_BYTES];
  uint8_t tail[STORE_RECORD_BYTES];
  if (sz >= STORE_RECORD_BYTES && read_record(*fs_, h, 0, head)) {
    uint32_t end = static_cast<uint32_t>(sz) - STORE_RECORD_BYTES;
    if (memcmp(head, kHeaderMagic, 4) == 0) {
      uint32_t size = le_get_u32(head + 8);
      ok = record_valid(head, kHeaderMagic) && size <= PERSEUS_STORE_MAX_BYTES &&
           static_cast<uint32_t>(sz) == 2u * STORE_RECORD_BYTES + size && read_record(*fs_, h, end, tail) &&
           record_valid(tail, kCommitMagic) && memcmp(head + 4, tail + 4, 12) == 0;
      f->offset = STORE_RECORD_BYTES;
    } else {
      ok = read_record(*fs_, h, end, tail) && record_valid(tail, kLegacyMagic) && le_get_u32(tail + 8) == end;
      memcpy(head, tail, sizeof head);
      f->offset = 0;
    }
    f->seq = le_get_u32(head + 4);
    f->size = le_get_u32(head + 8);
    f->crc32 = le_get_u32(head + 12);
  }
  fs_->close(h);
  return ok;
}

// Which slot of a name is current on the card (-1: none valid), and its records.
int TrajStore::current_slot(const char* upper, Footer* f) {
  char path[STORE_PATH_MAX];
  Footer fs[2];
  bool valid[2];
  for (uint8_t s = 0; s < 2; ++s) {
    slot_path(path, upper, s);
    valid[s] = read_slot(path, &fs[s]);
  }
  int cur = -1;
  if (valid[0] && valid[1]) {
    cur = fs[1].seq > fs[0].seq ? 1 : 0;
  } else if (valid[0]) {
    cur = 0;
  } else if (valid[1]) {
    cur = 1;
  }
  if (cur >= 0 && f) *f = fs[cur];
  return cur;
}

bool TrajStore::begin(FileSystem* fs, char* err, size_t cap) {
  upload_abort();
  load_abort();
  fs_ = fs;
  ready_ = false;
  count_ = 0;
  recovered_ = 0;
  unlisted_ = 0;
  if (!fs_) {
    TextBuf(err, cap).add("store: no file system");
    return false;
  }
  if (!fs_->exists(STORE_TRAJ_DIR) && !fs_->make_dir(STORE_TRAJ_DIR)) {
    TextBuf(err, cap).add("cannot create directory " STORE_TRAJ_DIR " (no card, or write-protected?)");
    return false;
  }
  // One pass over TRAJ/: index each current slot, remove every other slot
  // file. After a removal the listing may shift, so the pass starts again
  // (indexing is idempotent); each restart follows a successful removal.
  char file[16];
  char upper[PERSEUS_NAME_MAX + 1];
  char path[STORE_PATH_MAX];
  uint32_t size = 0;
  uint16_t i = 0;
  while (fs_->list(STORE_TRAJ_DIR, i, file, sizeof(file), &size)) {
    uint8_t slot = 0;
    if (!parse_slot_name(file, upper, &slot)) {
      ++i;  // not ours: left alone
      continue;
    }
    Footer f;
    int cur = current_slot(upper, &f);
    if (cur == slot) {
      index_put(upper, slot, f);
      ++i;
      continue;
    }
    slot_path(path, upper, slot);
    if (fs_->remove(path)) {
      ++recovered_;
      unlisted_ = 0;
      i = 0;
    } else {
      ++i;  // cannot remove it now; it is never listed, and upload_begin truncates it
    }
  }
  ready_ = true;
  return true;
}

bool TrajStore::entry(uint16_t i, StoreEntry* out) const {
  if (i >= count_ || !out) return false;
  memcpy(out->name, index_[i].name, sizeof(out->name));
  out->size = index_[i].size;
  out->crc32 = index_[i].crc32;
  out->seq = index_[i].seq;
  return true;
}

bool TrajStore::find(const char* name, StoreEntry* out) const {
  char upper[PERSEUS_NAME_MAX + 1];
  if (!store_name_normalize(name, upper, 0, 0)) return false;
  int i = find_index(upper);
  if (i < 0) return false;
  return out ? entry(static_cast<uint16_t>(i), out) : true;
}

bool TrajStore::exists(const char* name) const {
  return find(name, 0);
}

// Opens a slot's content for reading in slices: STREAM_MORE, or why not.
int TrajStore::read_begin(const char* path, uint32_t offset, uint32_t size, uint32_t crc, ContentSink* sink,
                          bool whole) {
  rd_.active = false;
  rd_.pos = 0;
  rd_.running = 0;
  rd_.buf_len = rd_.buf_pos = 0;
  rd_.sink_ok = true;
  rd_.sink = sink;
  rd_.offset = offset;
  rd_.size = size;
  rd_.crc = crc;
  memcpy(rd_.path, path, sizeof rd_.path);
  if (whole) {
    int r = read_size_check();
    if (r != STREAM_MORE) return r;
  }
  if (sink) sink->begin();
  rd_.active = true;
  return STREAM_MORE;
}

// The file holds the whole content (STREAM_MORE), or why not.
int TrajStore::read_size_check() {
  int h = fs_->open_read(rd_.path);
  if (h < 0) return STREAM_OPEN;
  int32_t sz = fs_->size(h);
  fs_->close(h);
  if (sz < 0 || static_cast<uint32_t>(sz) < rd_.offset + rd_.size) {
    rd_.pos = sz < 0 || static_cast<uint32_t>(sz) < rd_.offset ? 0 : static_cast<uint32_t>(sz) - rd_.offset;
    return STREAM_SIZE;
  }
  return STREAM_MORE;
}

// One slice: a card read when the buffer is used up, then at most
// PERSEUS_CHECK_SLICE_BYTES to the sink; once all is read and the CRC
// checks, one settle() of the sink per call. No file stays open between calls.
// An upload's read-back reads no further than the bytes already on the card.
int TrajStore::read_step() {
  uint32_t readable = rd_.load || up_flushed_ > rd_.size ? rd_.size : up_flushed_;
  if (rd_.buf_pos == rd_.buf_len && rd_.pos < readable) {
    uint32_t want = readable - rd_.pos;
    if (want > sizeof(rd_buf_)) want = sizeof(rd_buf_);
    int h = fs_->open_read(rd_.path);
    if (h < 0) return STREAM_OPEN;
    int32_t got = fs_->seek(h, rd_.offset + rd_.pos) ? fs_->read(h, rd_buf_, want) : -1;
    fs_->close(h);
    if (got <= 0) return STREAM_READ;
    rd_.running = crypto::crc32_update(rd_.running, rd_buf_, static_cast<size_t>(got));
    rd_.pos += static_cast<uint32_t>(got);
    rd_.buf_len = static_cast<uint16_t>(got);
    // keep reading after a refusal: a CRC error explains the refusal better
    rd_.buf_pos = rd_.sink && rd_.sink_ok ? 0 : rd_.buf_len;
  }
  if (rd_.buf_pos < rd_.buf_len) {
    uint16_t n = static_cast<uint16_t>(rd_.buf_len - rd_.buf_pos);
    if (n > PERSEUS_CHECK_SLICE_BYTES) n = PERSEUS_CHECK_SLICE_BYTES;
    rd_.sink_ok = rd_.sink->feed(reinterpret_cast<const char*>(rd_buf_ + rd_.buf_pos), n);
    rd_.buf_pos = rd_.sink_ok ? static_cast<uint16_t>(rd_.buf_pos + n) : rd_.buf_len;
    return STREAM_MORE;
  }
  if (rd_.pos < rd_.size) return STREAM_MORE;
  if (rd_.running != rd_.crc) return STREAM_CRC;
  if (!rd_.sink_ok) return STREAM_SINK;
  if (rd_.sink && !rd_.sink->settle()) return STREAM_MORE;
  return STREAM_OK;
}

// The commit's second read of an upload checked alongside it: the CRC only,
// up to STORE_REREAD_BYTES a call, one open.
int TrajStore::reread_step() {
  int h = fs_->open_read(rd_.path);
  if (h < 0) return STREAM_OPEN;
  bool ok = fs_->seek(h, rd_.offset + rd_.pos);
  uint32_t budget = STORE_REREAD_BYTES;
  while (ok && budget > 0 && rd_.pos < rd_.size) {
    uint32_t want = rd_.size - rd_.pos;
    if (want > sizeof(rd_buf_)) want = sizeof(rd_buf_);
    if (want > budget) want = budget;
    int32_t got = fs_->read(h, rd_buf_, want);
    if (got <= 0) {
      ok = false;
      break;
    }
    rd_.running = crypto::crc32_update(rd_.running, rd_buf_, static_cast<size_t>(got));
    rd_.pos += static_cast<uint32_t>(got);
    budget -= static_cast<uint32_t>(got);
  }
  fs_->close(h);
  if (!ok) return STREAM_READ;
  if (rd_.pos < rd_.size) return STREAM_MORE;
  return rd_.running == rd_.crc ? STREAM_OK : STREAM_CRC;
}

bool TrajStore::load(const char* name, ContentSink& sink, char* err, size_t cap) {
  if (!load_begin(name, sink, err, cap)) return false;
  Step r;
  while ((r = load_step(err, cap)) == STEP_MORE) {
  }
  return r == STEP_DONE;
}

bool TrajStore::load_begin(const char* name, ContentSink& sink, char* err, size_t cap) {
  if (not_ready(err, cap)) return false;
  char upper[PERSEUS_NAME_MAX + 1];
  if (!store_name_normalize(name, upper, err, cap)) return false;
  if (rd_.active) {
    TextBuf(err, cap).add("card busy: ").add(rd_.load ? "loading " : "checking the upload of ")
        .add_quoted_clean(rd_.name, PERSEUS_NAME_MAX).add("; try again");
    return false;
  }
  int i = find_index(upper);
  if (i < 0) {
    TextBuf(err, cap).add("no trajectory named ").add_quoted_clean(upper, PERSEUS_NAME_MAX);
    return false;
  }
  const Slot& s = index_[i];
  char path[STORE_PATH_MAX];
  slot_path(path, upper, s.slot);
  int r = read_begin(path, s.offset, s.size, s.crc32, &sink);
  memcpy(rd_.name, upper, sizeof rd_.name);
  rd_.load = true;
  if (r == STREAM_MORE) return true;
  return load_end(r, err, cap) == STEP_DONE;
}

TrajStore::Step TrajStore::load_step(char* err, size_t cap) {
  if (!rd_.active || !rd_.load) {
    TextBuf(err, cap).add("no load in progress");
    return STEP_FAILED;
  }
  int r = read_step();
  if (r == STREAM_MORE) return STEP_MORE;
  return load_end(r, err, cap);
}

// The end of a load: the sink's verdict, or what went wrong on the card.
TrajStore::Step TrajStore::load_end(int r, char* err, size_t cap) {
  rd_.active = false;
  ContentSink& sink = *rd_.sink;
  const char* path = rd_.path;
  TextBuf t(err, cap);
  switch (r) {
    case STREAM_OK:
      return sink.finish(err, cap) ? STEP_DONE : STEP_FAILED;
    case STREAM_SINK:
      if (!sink.finish(err, cap) && err && cap && err[0]) return STEP_FAILED;
      t.add("content of ").add(path).add(" refused");
      return STEP_FAILED;
    case STREAM_OPEN:
      t.add("cannot open ").add(path).add(" (card removed?)");
      return STEP_FAILED;
    case STREAM_SIZE:
      t.add(path).add(" is truncated: ").add_u32(rd_.pos).add(" of ").add_u32(rd_.size).add(" content bytes");
      return STEP_FAILED;
    case STREAM_READ:
      t.add("read failed at byte ").add_u32(rd_.pos).add(" of ").add(path);
      return STEP_FAILED;
    case STREAM_CRC:
      t.add(path).add(" is corrupt: CRC-32 0x").add_hex32(rd_.running).add(", committed as 0x").add_hex32(rd_.crc);
      return STEP_FAILED;
  }
  return STEP_FAILED;
}

void TrajStore::load_abort() {
  if (rd_.active && rd_.load) rd_.active = false;
}

bool TrajStore::read_chunk(const char* name, uint32_t offset, uint8_t* buf, size_t len, size_t* got, char* err,
                           size_t cap) {
  if (got) *got = 0;
  if (not_ready(err, cap)) return false;
  char upper[PERSEUS_NAME_MAX + 1];
  if (!store_name_normalize(name, upper, err, cap)) return false;
  int i = find_index(upper);
  if (i < 0) {
    TextBuf(err, cap).add("no trajectory named ").add_quoted_clean(upper, PERSEUS_NAME_MAX);
    return false;
  }
  const Slot& s = index_[i];
  char path[STORE_PATH_MAX];
  slot_path(path, upper, s.slot);
  // the content only: the records around it are the store's own
  if (offset > s.size) offset = s.size;
  return store_read_at(*fs_, path, s.offset + offset, s.offset + s.size, buf, len, got, err, cap);
}

bool TrajStore::upload_begin(const char* name, uint32_t size, uint32_t crc32, char* err, size_t cap) {
  if (not_ready(err, cap)) return false;
  if (up_active_) {
    TextBuf(err, cap).add("an upload of ").add_quoted_clean(up_name_, PERSEUS_NAME_MAX).add(" is in progress");
    return false;
  }
  char upper[PERSEUS_NAME_MAX + 1];
  if (!store_name_normalize(name, upper, err, cap)) return false;
  if (size == 0 || size > PERSEUS_STORE_MAX_BYTES) {
    TextBuf(err, cap).add("size ").add_u32(size).add(" is out of range (1..").add_u32(PERSEUS_STORE_MAX_BYTES).add(" bytes)");
    return false;
  }
  int i = find_index(upper);
  if (i < 0 && count_ >= PERSEUS_STORE_MAX_TRAJ) {
    TextBuf(err, cap).add("store full: ").add_u32(PERSEUS_STORE_MAX_TRAJ).add(" trajectories (delete one first)");
    return false;
  }
  // The target is the slot that is not current; the card decides, so a slot
  // the index does not know of (index full at boot) is never overwritten.
  Footer f;
  int cur = i >= 0 ? index_[i].slot : current_slot(upper, &f);
  uint32_t seq = i >= 0 ? index_[i].seq + 1 : (cur >= 0 ? f.seq + 1 : 1);
  uint8_t target = cur == 0 ? 1 : 0;
  slot_path(up_path_, upper, target);
  slot_path(up_old_path_, upper, static_cast<uint8_t>(1 - target));
  // The header first: it fixes the length, so no later byte of the upload can
  // stand where the commit record goes.
  int h = fs_->open_new(up_path_);
  if (h < 0) {
    TextBuf(err, cap).add("cannot create ").add(up_path_).add(" (card missing, full or busy?)");
    return false;
  }
  uint8_t header[STORE_RECORD_BYTES];
  encode_record(header, kHeaderMagic, seq, size, crc32);
  int32_t w = fs_->write(h, header, sizeof(header));
  bool closed = fs_->close(h);
  if (w != STORE_RECORD_BYTES || !closed) {
    fs_->remove(up_path_);
    if (w >= 0 && w < STORE_RECORD_BYTES) {
      TextBuf(err, cap).add("card full: cannot write the header of ").add(up_path_);
    } else {
      TextBuf(err, cap).add("write failed at byte 0 of ").add(up_path_).add(" (header)");
    }
    return false;
  }
  memcpy(up_name_, upper, sizeof(up_name_));
  up_seq_ = seq;
  up_size_ = size;
  up_crc_ = crc32;
  up_running_ = 0;
  up_received_ = 0;
  up_flushed_ = 0;
  up_buffered_ = 0;
  up_committing_ = false;
  up_reread_ = up_rereading_ = false;
  up_active_ = true;
  return true;
}

// Appends the buffered bytes to the new slot (one open/write/close: no write
// handle is held between calls).
bool TrajStore::flush_upload(char* err, size_t cap) {
  if (up_buffered_ == 0) return true;
  int h = fs_->open_append(up_path_);
  if (h < 0) {
    TextBuf(err, cap).add("write failed at byte ").add_u32(up_flushed_).add(": cannot open ").add(up_path_);
    return false;
  }
  int32_t w = fs_->write(h, up_buf_, up_buffered_);
  bool closed = fs_->close(h);
  if (w < 0) {
    TextBuf(err, cap).add("write failed at byte ").add_u32(up_flushed_).add(" of ").add(up_path_);
    return false;
  }
  if (static_cast<uint32_t>(w) < up_buffered_) {
    TextBuf(err, cap).add("card full: write stopped at byte ").add_u32(up_flushed_ + static_cast<uint32_t>(w));
    return false;
  }
  if (!closed) {
    TextBuf(err, cap).add("write failed at byte ").add_u32(up_flushed_).add(" of ").add(up_path_).add(" (close)");
    return false;
  }
  up_flushed_ += up_buffered_;
  up_buffered_ = 0;
  return true;
}

// Ends a failed upload: the message is already in err; drops the new slot.
bool TrajStore::fail_upload(char* err, size_t cap) {
  (void)err;
  (void)cap;
  upload_abort();
  return false;
}

bool TrajStore::upload_write(const uint8_t* data, size_t len, char* err, size_t cap) {
  if (!up_active_) {
    TextBuf(err, cap).add("no upload in progress");
    return false;
  }
  if (len > up_size_ - up_received_) {
    TextBuf(err, cap).add("size mismatch: got more than the declared ").add_u32(up_size_).add(" bytes");
    return fail_upload(err, cap);
  }
  up_running_ = crypto::crc32_update(up_running_, data, len);
  up_received_ += static_cast<uint32_t>(len);
  while (len > 0) {
    size_t room = sizeof(up_buf_) - up_buffered_;
    size_t n = len < room ? len : room;
    memcpy(up_buf_ + up_buffered_, data, n);
    up_buffered_ = static_cast<uint16_t>(up_buffered_ + n);
    data += n;
    len -= n;
    if (up_buffered_ == sizeof(up_buf_) && !flush_upload(err, cap)) return fail_upload(err, cap);
  }
  return true;
}

bool TrajStore::upload_check_begin(ContentSink& sink) {
  if (!up_active_ || up_committing_ || rd_.active) return false;
  int r = read_begin(up_path_, STORE_RECORD_BYTES, up_size_, up_crc_, &sink, false);
  memcpy(rd_.name, up_name_, sizeof rd_.name);
  rd_.load = false;
  up_reread_ = true;  // it reads bytes before the last write: the commit reads them all once more
  return r == STREAM_MORE;
}

void TrajStore::upload_check_step() {
  if (!upload_checking() || up_committing_ || !upload_check_behind()) return;
  int r = read_step();
  // A card fault ends the check early: the commit starts it over from the
  // first byte and reports what the card does then. Any other end (a file
  // whose last write filled a sector: all read before the commit) waits
  // for the commit, which gets the same answer from read_step().
  if (r == STREAM_OPEN || r == STREAM_READ) rd_.active = false;
}

void TrajStore::upload_check_drop() {
  if (upload_checking()) rd_.active = false;
}

uint32_t TrajStore::upload_checked() const {
  if (!upload_checking()) return 0;
  return rd_.pos - (rd_.buf_len - rd_.buf_pos);
}

bool TrajStore::upload_check_behind() const {
  return upload_checking() && (rd_.buf_pos < rd_.buf_len || rd_.pos < up_flushed_);
}

bool TrajStore::upload_commit(ContentSink& sink, char* msg, size_t cap) {
  Step r;
  while ((r = upload_commit_step(sink, msg, cap)) == STEP_MORE) {
  }
  return r == STEP_DONE;
}

TrajStore::Step TrajStore::upload_commit_step(ContentSink& sink, char* msg, size_t cap) {
  if (!up_active_) {
    TextBuf(msg, cap).add("no upload in progress");
    return STEP_FAILED;
  }
  if (up_committing_ && upload_checking()) {
    int r = up_rereading_ ? reread_step() : read_step();
    if (r == STREAM_MORE) return STEP_MORE;
    if (r == STREAM_OK && up_reread_ && !up_rereading_) {
      // Checked as it came, each piece read right after its write: the CRC
      // of the whole file as the card holds it now, after the last write.
      up_rereading_ = true;
      rd_.pos = 0;
      rd_.running = 0;
      return STEP_MORE;
    }
    return commit_end(r, sink, msg, cap);
  }
  if (rd_.load && rd_.active) return STEP_MORE;  // a load holds the reader: its end comes within a few calls
  if (up_received_ != up_size_) {
    TextBuf(msg, cap).add("size mismatch: got ").add_u32(up_received_).add(" of ").add_u32(up_size_).add(" bytes");
    fail_upload(msg, cap);
    return STEP_FAILED;
  }
  if (up_running_ != up_crc_) {
    TextBuf(msg, cap).add("CRC-32 mismatch: declared 0x").add_hex32(up_crc_).add(", received 0x").add_hex32(up_running_);
    fail_upload(msg, cap);
    return STEP_FAILED;
  }
  if (!flush_upload(msg, cap)) {
    fail_upload(msg, cap);
    return STEP_FAILED;
  }
  up_committing_ = true;
  up_rereading_ = false;
  // Verify: what the card holds, not what we sent, is what gets committed.
  // The check alongside the upload goes on where it is (the same sink), now
  // that the file is whole; without one it starts here.
  int r;
  if (upload_checking()) {
    r = read_size_check();
  } else {
    r = read_begin(up_path_, STORE_RECORD_BYTES, up_size_, up_crc_, &sink);
    memcpy(rd_.name, up_name_, sizeof rd_.name);
    rd_.load = false;
    up_reread_ = false;  // all of it read after the last write
  }
  return r == STREAM_MORE ? STEP_MORE : commit_end(r, sink, msg, cap);
}

// The read-back is over: refuse, or write the commit record.
TrajStore::Step TrajStore::commit_end(int r, ContentSink& sink, char* msg, size_t cap) {
  rd_.active = false;
  if (r != STREAM_OK) {
    TextBuf t(msg, cap);
    switch (r) {
      case STREAM_SINK:
        if (!sink.finish(msg, cap) && msg && cap && msg[0]) {
          fail_upload(msg, cap);
          return STEP_FAILED;
        }
        t.add("content refused");
        break;
      case STREAM_OPEN:
        t.add("cannot read back ").add(up_path_);
        break;
      case STREAM_SIZE:
        t.add("read-back size mismatch: card has ").add_u32(rd_.pos).add(" of ").add_u32(up_size_).add(" bytes");
        break;
      case STREAM_READ:
        t.add("read failed at byte ").add_u32(rd_.pos).add(" of ").add(up_path_);
        break;
      default:
        t.add("read-back CRC-32 mismatch: card has 0x").add_hex32(rd_.running).add(", expected 0x").add_hex32(up_crc_)
            .add(" (card fault)");
        break;
    }
    fail_upload(msg, cap);
    return STEP_FAILED;
  }
  if (!sink.finish(msg, cap)) {
    if (!msg || !cap || !msg[0]) TextBuf(msg, cap).add("content refused");
    fail_upload(msg, cap);
    return STEP_FAILED;
  }

  // The commit point: the commit record, right after the declared length.
  // Until its last byte is on the card the new slot is invalid and the old
  // one current.
  uint8_t record[STORE_RECORD_BYTES];
  encode_record(record, kCommitMagic, up_seq_, up_size_, up_crc_);
  int h = fs_->open_append(up_path_);
  int32_t w = -1;
  if (h >= 0 && fs_->size(h) == static_cast<int32_t>(STORE_RECORD_BYTES + up_size_)) {
    w = fs_->write(h, record, sizeof(record));
  }
  bool closed = h >= 0 && fs_->close(h);
  Footer check;
  if (w != STORE_RECORD_BYTES || !closed) {
    TextBuf(msg, cap).add(w >= 0 && h >= 0 && w < STORE_RECORD_BYTES ? "card full" : "write failed")
        .add(" at byte ").add_u32(up_size_).add(" (commit record of ").add(up_path_).add(")");
    fail_upload(msg, cap);
    return STEP_FAILED;
  }
  if (!read_slot(up_path_, &check) || check.seq != up_seq_ || check.size != up_size_ ||
      check.crc32 != up_crc_) {
    TextBuf(msg, cap).add("commit record of ").add(up_path_).add(" did not read back");
    fail_upload(msg, cap);
    return STEP_FAILED;
  }
  // Committed. The old slot is now stale; if removing it fails (or power is
  // lost first) the higher sequence still wins and begin() removes it.
  if (fs_->exists(up_old_path_)) fs_->remove(up_old_path_);
  Footer f;
  f.seq = up_seq_;
  f.size = up_size_;
  f.crc32 = up_crc_;
  f.offset = STORE_RECORD_BYTES;
  index_put(up_name_, static_cast<uint8_t>(up_path_[strlen(up_path_) - 1] - '0'), f);
  up_active_ = false;
  up_committing_ = false;
  TextBuf(msg, cap).add("stored ").add(up_name_).add(": ").add_u32(up_size_).add(" bytes, CRC-32 0x").add_hex32(up_crc_)
      .add(", version ").add_u32(up_seq_);
  return STEP_DONE;
}

void TrajStore::upload_abort() {
  if (!up_active_) return;
  if (rd_.active && !rd_.load) rd_.active = false;
  up_active_ = false;
  up_committing_ = false;
  up_buffered_ = 0;
  // Best effort: a slot left behind has no commit record, is never listed,
  // and begin() removes it.
  fs_->remove(up_path_);
}

bool TrajStore::remove(const char* name, char* err, size_t cap) {
  if (not_ready(err, cap)) return false;
  char upper[PERSEUS_NAME_MAX + 1];
  if (!store_name_normalize(name, upper, err, cap)) return false;
  if (up_active_ && strcmp(up_name_, upper) == 0) {
    TextBuf(err, cap).add_quoted_clean(upper, PERSEUS_NAME_MAX).add(" is being uploaded");
    return false;
  }
  if (loading() && strcmp(rd_.name, upper) == 0) {
    TextBuf(err, cap).add_quoted_clean(upper, PERSEUS_NAME_MAX).add(" is being read for a run");
    return false;
  }
  int i = find_index(upper);
  if (i < 0) {
    TextBuf(err, cap).add("no trajectory named ").add_quoted_clean(upper, PERSEUS_NAME_MAX);
    return false;
  }
  // The other slot first: removing the current one first could bring an
  // older committed version back after a reset.
  char path[STORE_PATH_MAX];
  slot_path(path, upper, static_cast<uint8_t>(1 - index_[i].slot));
  if (fs_->exists(path) && !fs_->remove(path)) {
    TextBuf(err, cap).add("cannot remove ").add(path);
    return false;
  }
  slot_path(path, upper, index_[i].slot);
  if (!fs_->remove(path)) {
    TextBuf(err, cap).add("cannot remove ").add(path);
    return false;
  }
  index_drop(i);
  return true;
}

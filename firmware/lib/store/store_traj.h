// The trajectory store: named files under TRAJ/ on the card, replaced
// atomically although SD has no rename.
//
// Each name has two slot files, TRAJ/NAME.T0 and TRAJ/NAME.T1. A slot is a
// 20-byte header record, the content, and a 20-byte commit record. Both
// records are magic, sequence number, content length, content CRC-32 and the
// record's own CRC-32 (little-endian); the header's magic is "PTH2", the
// commit's "PTC2". A slot is committed when both records check, agree, and the
// file is exactly header + length + commit record long. The valid slot with
// the highest sequence is the current version.
//
// An upload writes the header (with the declared length) into the other slot
// first, then the content, reads it back from the card to check the CRC and
// to stream it through the caller's ContentSink (validation), and only then
// appends the commit record (the commit point), then removes the old slot.
// The read-back through the sink may run alongside the upload, a sector
// behind its writes (upload_check_begin); the commit then reads the whole
// file once more for its CRC, so the card's bytes after the last write are
// what gets committed either way.
// Upload bytes can never commit a slot: they fill at most the declared
// length after the header, so the file is never long enough to end in a
// commit record until the store writes one, whatever the bytes hold. A reset
// at any write leaves either the old or the new version, never a mix and never
// a partial file in the listing; begin() removes the stale slots such a reset
// leaves.
//
// Slots written before the header existed (content + "PTS1" footer, no
// header) are still read; every slot the store writes starts with a header,
// so upload bytes cannot pose as one of them either.
//
// The store knows nothing of the trajectory syntax: the sink does. It keeps
// no file open between calls, so it shares the card with the run log.
// RAM: sizeof(TrajStore), about 2.4 KB with the defaults below.
#ifndef STORE_TRAJ_H
#define STORE_TRAJ_H

#include <stddef.h>
#include <stdint.h>
#include "perseus_config.h"
#include "store_fs.h"

#ifndef PERSEUS_STORE_MAX_TRAJ
#define PERSEUS_STORE_MAX_TRAJ 64          // trajectories listed (RAM index)
#endif
#ifndef PERSEUS_STORE_MAX_BYTES
#define PERSEUS_STORE_MAX_BYTES 131072UL   // largest file: 1024 full 96-byte lines fit
#endif
#define STORE_TRAJ_DIR "TRAJ"
#define STORE_RECORD_BYTES 20             // header and commit record
#define STORE_WRITE_CHUNK 512              // one SD sector per card write
#define STORE_READ_CHUNK 256
#define STORE_REREAD_BYTES 2048           // per call of the commit's CRC-only read (4 sectors)

// One stored trajectory as the listing shows it.
struct StoreEntry {
  char name[PERSEUS_NAME_MAX + 1];  // upper case
  uint32_t size;                    // content bytes (without the footer)
  uint32_t crc32;                   // of the content, as zlib.crc32
  uint32_t seq;                     // version: 1 for the first upload, +1 per replace
};

// Receives a file's content in chunks; the app wraps the trajectory parser
// and checker in one. feed() returns false once the content is refused.
class ContentSink {
 public:
  // A new file starts.
  virtual void begin() = 0;
  // The next n bytes; false = refused (no more feed calls follow).
  virtual bool feed(const char* data, size_t n) = 0;
  // After the last byte: a bounded piece of the end-of-file work (checks
  // that need the whole file); true once finish() has only to answer.
  // The store calls it until true when it works in slices; finish() alone
  // does all of it at once.
  virtual bool settle() { return true; }
  // End of the file: true if accepted, else false and err names the problem.
  virtual bool finish(char* err, size_t cap) = 0;

 protected:
  ~ContentSink() {}
};

class TrajStore {
 public:
  TrajStore();

  // Mounts the store on fs: creates TRAJ/ if missing, indexes the committed
  // slots, removes stale ones. False (err says why) if the card is unusable.
  bool begin(FileSystem* fs, char* err = 0, size_t cap = 0);
  // begin() succeeded.
  bool ready() const { return ready_; }
  // Stale slot files begin() removed (left by an interrupted upload or delete).
  uint16_t recovered() const { return recovered_; }
  // Committed trajectories on the card that did not fit the index.
  uint16_t unlisted() const { return unlisted_; }

  // Number of stored trajectories.
  uint16_t count() const { return count_; }
  // The i-th trajectory in name order; false past the end.
  bool entry(uint16_t i, StoreEntry* out) const;
  // The entry of a name (any case); false if not stored or the name is bad.
  bool find(const char* name, StoreEntry* out) const;
  // True if name is stored.
  bool exists(const char* name) const;

  // Streams the current version of name through sink, checking its CRC (all at once).
  bool load(const char* name, ContentSink& sink, char* err, size_t cap);

  // What a sliced step says: call again, done and good, or done and failed (err says why).
  enum Step : uint8_t { STEP_MORE, STEP_DONE, STEP_FAILED };
  // load() in slices: begin (false: err says why, nothing started), then
  // load_step() once per loop() until it is not STEP_MORE. Each step reads
  // at most one STORE_READ_CHUNK from the card and feeds the sink at most
  // PERSEUS_CHECK_SLICE_BYTES, or lets it settle() once. The file cannot be
  // deleted meanwhile; one read (a load or an upload's check) at a time.
  bool load_begin(const char* name, ContentSink& sink, char* err, size_t cap);
  Step load_step(char* err, size_t cap);
  // Drops the load in progress (if any).
  void load_abort();
  // A sliced load is under way, of this name (upper case).
  bool loading() const { return rd_.active && rd_.load; }
  const char* loading_name() const { return rd_.name; }
  // Up to len content bytes from offset (for `show`); *got = 0 at the end.
  bool read_chunk(const char* name, uint32_t offset, uint8_t* buf, size_t len, size_t* got, char* err,
                  size_t cap);

  // Starts replacing (or creating) name with size bytes whose CRC-32 is crc32.
  bool upload_begin(const char* name, uint32_t size, uint32_t crc32, char* err, size_t cap);
  // The next bytes of the upload; at most a few card writes per call. On
  // failure the upload is aborted (the previous version stays).
  bool upload_write(const uint8_t* data, size_t len, char* err, size_t cap);
  // Checks size and CRC, reads the new slot back through sink, commits it.
  // True: msg says what was stored. False: msg names the problem, the upload
  // is aborted and the previous version stays current. All at once.
  bool upload_commit(ContentSink& sink, char* msg, size_t cap);
  // The same in slices, bounded as load_step(): STEP_MORE until done (it
  // waits while a load holds the reader). A reset before the commit record
  // leaves the old version; upload_abort() drops it at any step.
  Step upload_commit_step(ContentSink& sink, char* msg, size_t cap);
  // All bytes are in and upload_commit_step() is under way.
  bool committing() const { return up_active_ && up_committing_; }

  // The check alongside the upload (issue 23 section 5): the bytes already on
  // the card are read back through sink while the rest still arrive, in the
  // slices of load_step(), so that what is left after the last byte is the
  // last few slices. upload_check_begin: after upload_begin, when the reader
  // is free (false if it is not, or there is no upload); upload_check_step,
  // once per loop(): a slice when the check is behind the card, nothing when
  // it has caught up. upload_commit_step(), given the same sink, takes the
  // check over where it is (and starts it from the first byte when there
  // was none).
  bool upload_check_begin(ContentSink& sink);
  void upload_check_step();
  // Gives the reader up (a run's load wants it): the check starts over at
  // the commit, or at the next upload_check_begin.
  void upload_check_drop();
  // The upload's read-back check holds the reader.
  bool upload_checking() const { return rd_.active && !rd_.load; }
  // Upload bytes the check has taken (fed to the sink or, after a refusal, read).
  uint32_t upload_checked() const;
  // The check has bytes on the card it has not taken: a slice is waiting.
  bool upload_check_behind() const;
  // Drops the upload in progress (if any) and its partial slot.
  void upload_abort();
  // An upload is in progress.
  bool uploading() const { return up_active_; }
  // Bytes the upload in progress has received.
  uint32_t upload_received() const { return up_received_; }

  // Deletes name (both slots; the current one last, so a reset keeps it whole).
  bool remove(const char* name, char* err, size_t cap);

 private:
  struct Slot {
    char name[PERSEUS_NAME_MAX + 1];
    uint8_t slot;   // 0 or 1: which file is current
    uint8_t offset; // where the content starts in the file (0: a slot from before the header)
    uint32_t size;
    uint32_t crc32;
    uint32_t seq;
  };
  struct Footer {
    uint32_t seq;
    uint32_t size;
    uint32_t crc32;
    uint8_t offset;  // of the content in the slot file
  };
  enum StreamResult { STREAM_OK, STREAM_OPEN, STREAM_SIZE, STREAM_READ, STREAM_CRC, STREAM_SINK };

  bool not_ready(char* err, size_t cap) const;
  int find_index(const char* upper) const;
  void index_put(const char* upper, uint8_t slot, const Footer& f);
  void index_drop(int i);
  bool read_slot(const char* path, Footer* f);
  int current_slot(const char* upper, Footer* f);
  enum { STREAM_MORE = 100 };
  // The one slot being read in slices (a load or an upload's check).
  struct Reader {
    bool active;
    bool load;                        // a load (else the upload's read-back)
    char name[PERSEUS_NAME_MAX + 1];  // upper case
    char path[STORE_PATH_MAX];
    uint32_t offset, size, crc;       // of the content in the slot file
    uint32_t pos;                     // content bytes read from the card
    uint32_t running;                 // their CRC
    uint16_t buf_len, buf_pos;        // rd_buf_: bytes read, bytes fed
    bool sink_ok;
    ContentSink* sink;
  };
  // whole: the file must already hold all of size (a load, or the read-back
  // at the commit); otherwise it may still grow (the check alongside the upload).
  int read_begin(const char* path, uint32_t offset, uint32_t size, uint32_t crc, ContentSink* sink,
                 bool whole = true);
  int read_size_check();
  int reread_step();
  int read_step();
  Step load_end(int r, char* err, size_t cap);
  Step commit_end(int r, ContentSink& sink, char* msg, size_t cap);
  bool flush_upload(char* err, size_t cap);
  bool fail_upload(char* err, size_t cap);

  FileSystem* fs_;
  bool ready_;
  uint16_t count_;
  uint16_t recovered_;
  uint16_t unlisted_;
  Slot index_[PERSEUS_STORE_MAX_TRAJ];

  bool up_active_;
  char up_name_[PERSEUS_NAME_MAX + 1];
  char up_path_[STORE_PATH_MAX];
  char up_old_path_[STORE_PATH_MAX];  // the other slot, removed after the commit
  uint32_t up_seq_;
  uint32_t up_size_;
  uint32_t up_crc_;        // declared
  uint32_t up_running_;    // of the bytes received
  uint32_t up_received_;
  uint32_t up_flushed_;    // bytes on the card
  uint16_t up_buffered_;
  bool up_committing_;     // upload_commit_step() has begun
  bool up_reread_;         // the check read bytes before the last write (alongside the upload)
  bool up_rereading_;      // the commit's CRC-only read of the whole file
  uint8_t up_buf_[STORE_WRITE_CHUNK];
  Reader rd_;
  uint8_t rd_buf_[STORE_READ_CHUNK];
};

#endif

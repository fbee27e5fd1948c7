// Where `put` sends its bytes. The store implements it; the link drives it:
// begin, write (any number of times), then commit or abort. The link itself
// checks the byte count and the CRC-32 before it calls commit.
#ifndef LINK_UPLOAD_H
#define LINK_UPLOAD_H

#include <stddef.h>
#include <stdint.h>

namespace hostlink {

class UploadSink {
 public:
  // A new upload of size bytes under name; false with err filled refuses it
  // (nothing is sent then). crc is the sender's CRC-32, for the sink to keep.
  virtual bool upload_begin(const char* name, uint32_t size, uint32_t crc, char* err, size_t cap) = 0;
  // Before upload_begin: may NAME take this content? False (err says why,
  // the reply is `error exists: ...`) when a different trajectory is stored
  // under NAME and replace was not said: a replacement is always explicit.
  virtual bool upload_may_store(const char* name, uint32_t size, uint32_t crc, bool replace, char* err,
                                size_t cap) {
    (void)name, (void)size, (void)crc, (void)replace, (void)err, (void)cap;
    return true;
  }
  // The next n bytes; false with err filled fails the upload (the link then
  // swallows the rest of the data, calls upload_abort and reports err).
  virtual bool upload_write(const uint8_t* d, size_t n, char* err, size_t cap) = 0;
  // What upload_commit says.
  enum Commit { COMMIT_REFUSED = 0, COMMIT_STORED = 1, COMMIT_AGAIN = 2 };
  // All bytes are in and the CRC matched: verify and make the file live, in
  // bounded slices. COMMIT_AGAIN: not done yet, call again (the link does, at
  // its next service, and replies only when done); COMMIT_STORED with a short
  // note in msg; COMMIT_REFUSED with the reason in msg, and then the previous
  // file must still be there (upload_abort is not called). The link calls
  // upload_abort instead of again when the uploading session goes away.
  virtual Commit upload_commit(char* msg, size_t cap) = 0;
  // Throw the partial upload away; the previous file stays.
  virtual void upload_abort() = 0;
  // How many more bytes the sink takes now from a stream that holds what is
  // not read (LinkStream::holds_unread): the check alongside the upload
  // keeps its lag bounded this way. 0 holds the upload back for now; that
  // is no stall of the sender's.
  virtual size_t upload_room() { return static_cast<size_t>(-1); }

 protected:
  ~UploadSink() {}
};

}  // namespace hostlink

#endif

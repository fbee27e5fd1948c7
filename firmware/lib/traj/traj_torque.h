// The host's torque verdict a PTRJ file carries (docs/trajectory-format.md,
// "Torque check"): the device cannot do inverse dynamics, so the host writes
// its verdict and the CRC-32 of the waypoint rows it is for into a comment
//   # torque-check ok worst R2 40% crc 1a2b3c4d
// and the device recomputes that CRC over the rows it parses (streamed, a
// row at a time: no buffer) to tell a verdict still true from one the file
// was edited after. Context: wherever a file is parsed (loop(): uploads,
// `run`'s load, `show`); no heap, bounded work per line.
#ifndef TRAJ_TORQUE_H
#define TRAJ_TORQUE_H

#include <stddef.h>
#include <stdint.h>
#include "traj_types.h"

class TorqueStamp {
 public:
  // Starts a file (all-zero bytes are the same start: it may live in a union).
  void begin();
  // A whole line (without its line end); true if it is a '# torque-check'
  // line (blanks before '#' and after it allowed), then recorded.
  bool comment(const char* line, size_t n);
  // The next waypoint row, in file order.
  void row(const Waypoint& w);
  // A line of a file already checked (as `show` reads it): a torque-check
  // comment, a data row (PTRJ, first field a number) or anything else.
  // Lines beyond 96 bytes are not PTRJ rows and are ignored.
  void scan(const char* line, size_t n);
  // The verdict for the rows so far (call after the last one).
  TorqueVerdict verdict() const;

 private:
  uint32_t crc_;       // CRC-32 of the rows' text so far
  uint32_t claimed_;   // the line's crc
  TorqueVerdict v_;    // what the line said (kind NONE/OK/FAIL/MALFORMED)
  uint8_t flags_;      // kRow: a row was read; kPtrj / kLegacy: what scan() saw first
};

// "ok (worst R2 40%)", "none", "stale (...)", "malformed (...)" into out
// (at most cap-1 bytes and a NUL; 48 bytes hold every one); returns out.
const char* torque_verdict_text(const TorqueVerdict& v, char* out, size_t cap);

// Why a smooth run of file `name` with verdict v is refused, and what to do,
// into out ("PUSH has no torque check (...): generate it with perseus gen,
// ..."; 140 bytes hold every one); false (out empty) when v is ok.
bool torque_refusal(const TorqueVerdict& v, const char* name, char* out, size_t cap);

#endif

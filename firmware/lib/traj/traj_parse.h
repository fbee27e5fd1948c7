// Streaming parser of trajectory files (docs/trajectory-format.md): PTRJ
// version 1 and the legacy one-line format, told apart by the first
// non-blank character. Bytes come in chunks of any size (SD blocks, WiFi
// packets, USB lines); the parser keeps one line in a fixed buffer and
// writes waypoints straight into the caller's Trajectory. It never reads or
// writes out of bounds, whatever it is fed; the first error stops it.
#ifndef TRAJ_PARSE_H
#define TRAJ_PARSE_H

#include <stddef.h>
#include <stdint.h>
#include "perseus_config.h"
#include "traj_torque.h"
#include "traj_types.h"

struct TrajError {
  uint32_t line;        // 1-based line of the error, 0 = not tied to a line
  char message[96];     // "line 12: R1 goal 'x12' is not a number (expected 0..4095)"
};

// Takes the waypoints of a file as they are parsed (streaming mode).
class WaypointListener {
 public:
  // The next waypoint (the header h is complete by then); bounded work.
  virtual void on_waypoint(const Waypoint& w, const TrajHeader& h) = 0;

 protected:
  ~WaypointListener() {}
};

class TrajParser {
 public:
  // Starts a new file into out; legacy files get waypoints legacy_interval_ms apart.
  void begin(Trajectory* out, uint32_t legacy_interval_ms);
  // Starts a new file whose PTRJ waypoints go to l one by one, kept nowhere:
  // no Trajectory is needed. A legacy file (motor-major: no waypoint is known
  // before the last number) is read into legacy_room instead, as begin()
  // would; without one it is refused.
  void begin_stream(WaypointListener* l, Trajectory* legacy_room, uint32_t legacy_interval_ms);
  // What the file said so far (count: waypoints parsed).
  const TrajHeader& header() const { return head_; }
  // Where the waypoints are: begin()'s out, the legacy room, or null (streamed).
  Trajectory* waypoints() const { return out_; }
  // Takes the next len bytes; false once an error is found (error() names it).
  bool feed(const char* data, size_t len);
  // End of input: false if the file is incomplete or wrong; then out is not usable.
  bool finish();
  // The first error found (message empty while there is none).
  const TrajError& error() const { return err_; }
  // True once finish() returned true.
  bool done() const { return done_; }

 private:
  enum Mode : uint8_t { MODE_DETECT, MODE_PTRJ, MODE_LEGACY };
  enum Stage : uint8_t { STAGE_MAGIC, STAGE_HEADER, STAGE_DATA, STAGE_END };
  static const uint8_t kMaxFields = 8;   // more than any line may have, to report "too many"
  static const uint8_t kTokenMax = 7;    // digits of an integer

  struct Field {
    const char* p;
    uint8_t n;
  };

  bool take(char b);                     // one byte
  bool end_of_line();                    // a complete line (or the last one)
  bool ptrj_line(Field* f, uint8_t n);
  bool magic_line(Field* f, uint8_t n);
  bool header_line(Field* f, uint8_t n);
  bool data_line(Field* f, uint8_t n);
  bool end_line(uint8_t n);
  bool legacy_byte(char b);
  bool legacy_token_end();
  bool legacy_finish();
  bool fail(uint32_t line, const char* a, const char* b = 0, const char* c = 0);
  bool fail_field(const char* what, const Field& f, const char* expected);

  void sync();                           // head_ into out_

  Trajectory* out_;
  WaypointListener* listener_;
  Trajectory* legacy_room_;
  TrajHeader head_;
  Waypoint cur_;                         // streaming: the waypoint being read
  uint32_t prev_t_ms_;                   // the previous waypoint's time
  bool started_;                         // begin or begin_stream was called
  uint32_t legacy_interval_ms_;
  uint32_t line_no_;                     // line of the byte being read, 1-based
  uint32_t col_;                         // bytes of the current line so far
  char line_[PERSEUS_TRAJ_MAX_LINE + 1];
  uint8_t len_;                          // bytes in line_
  bool cr_pending_;
  bool failed_;
  bool done_;
  bool ended_input_;
  uint8_t mode_;
  uint8_t stage_;
  uint8_t seen_;                         // header keywords met, one bit each
  uint16_t declared_;                    // waypoints N
  uint16_t rows_;                        // data lines so far
  // legacy: the number being read and how many came before it
  char tok_[kTokenMax + 1];
  uint8_t tok_len_;
  uint32_t tok_line_;
  uint16_t legacy_n_;
  uint32_t legacy_line_;                 // the line holding the numbers (0: none yet)
  TorqueStamp stamp_;                    // the torque-check line and the rows' CRC
  TrajError err_;
};

#endif

// Time-parameterised motion between waypoints: one monotone cubic Hermite
// curve per channel (PCHIP, Fritsch-Butland tangents), exactly as
// docs/trajectory-format.md "How the firmware moves between waypoints".
// The executor samples it every control cycle, so the per-segment work
// (tangents, cubic coefficients) is done once when the cursor enters a
// segment and each sample costs one cubic per channel. So that no cycle
// pays for a whole segment entry, the next segment's tangents and
// coefficients are worked out ahead, one small step per sample, while the
// cursor is still in the current one (same arithmetic, same values).
#ifndef TRAJ_INTERP_H
#define TRAJ_INTERP_H

#include <stddef.h>
#include <stdint.h>
#include <atomic>
#include "traj_types.h"

// Where the executor is in a trajectory, with the current segment's cubic
// cached in fixed point: C(s) = start + s (q0 + s (q1 + s q2)), s in [0, 1].
// Look-ahead steps, per channel: a tangent (integers, then its division), a
// cubic (products, c3, c2) and its fixed-point form; then the fixed-point
// scale of s in two halves.
const uint8_t TRAJ_AHEAD_STEPS = 6 * PERSEUS_CHANNELS + 2;

struct TrajCursor {
  uint16_t seg;                       // current segment: waypoints seg .. seg+1
  bool ready;                         // coefficients below belong to seg
  uint32_t t0_us;                     // time of waypoint seg
  uint32_t t1_us;                     // time of waypoint seg+1
  uint32_t inv_q;                     // s in Q29 = (t - t0) * inv_q >> inv_shift (traj_interp.cpp s_scale)
  uint8_t inv_shift;
  uint16_t lo[PERSEUS_CHANNELS];      // the segment's end values, ordered:
  uint16_t hi[PERSEUS_CHANNELS];      // a goal never leaves [lo, hi]
  float m1[PERSEUS_CHANNELS];         // tangents at waypoint seg+1: the next segment's first
  uint8_t flat;                       // bit ch: the channel holds still on this segment
  // The same cubic in fixed point (Q12 counts), which gives the goals
  // (traj_interp.cpp fix_cubic says how close to C(t)).
  uint8_t float_only;                 // bit ch: coefficients too large for the fixed path
  int32_t q[PERSEUS_CHANNELS][3];     // c1, c2, c3 in Q12
  uint16_t start[PERSEUS_CHANNELS];   // base as a count (the goal at waypoint seg)
  // Look-ahead for segment seg+1, one step a cycle, valid when ahead_seg ==
  // seg+1; entering a segment finishes it (all of it after a jump, or what
  // a segment shorter than TRAJ_AHEAD_STEPS cycles left) and takes it over.
  uint16_t ahead_seg;                 // the segment the look-ahead is for
  uint8_t ahead_step;                 // steps done (tangents, cubics, fixed forms, scale of s)
  float ahead_m1[PERSEUS_CHANNELS];   // tangents at waypoint seg+2 (their numerators before the division)
  float ahead_den[PERSEUS_CHANNELS];  // their denominators; then the cubic's c3 until its c2 is done
  // the next segment's float cubic (its base C_k is its start), which the
  // fixed-point form is made from; the products parked here before the sums
  float ahead_c1[PERSEUS_CHANNELS];   // h m_k
  float ahead_c2[PERSEUS_CHANNELS];   // 3 dC - 2 h m_k - h m_k+1
  float ahead_c3[PERSEUS_CHANNELS];   // -2 dC + h m_k + h m_k+1
  uint32_t ahead_inv_q;               // the next segment's scale of s (half of it after its first step)
  uint32_t ahead_scale_r;             // ... the division's remainder between its two steps
  uint8_t ahead_inv_shift;
  int32_t ahead_q[PERSEUS_CHANNELS][3];       // and its fixed-point form,
  uint8_t ahead_float_only;                   // its float_only
  uint8_t ahead_flat;                         // and flat bits
  uint32_t shelved;                           // entries that took a prepared segment (TrajShelf)
  uint32_t worked;                            // entries that worked (some of) their segment out themselves
};

// A segment's cached cubic worked out whole outside the control cycle
// (loop(), motion_shelf.h), which the cursor takes over when it enters that
// segment instead of finishing the look-ahead there: a segment shorter than
// TRAJ_AHEAD_STEPS cycles, or a jump, then costs the cycle a copy, not the
// whole work. The same arithmetic as the look-ahead after a jump, so the
// same goals. key: (tag << 16) | segment once complete, TRAJ_NO_KEY while
// empty or being written (the writer clears it first and sets it last).
const uint32_t TRAJ_NO_KEY = 0xFFFFFFFFu;
struct TrajSegment {
  std::atomic<uint32_t> key;
  uint32_t inv_q;
  uint8_t inv_shift;
  uint8_t flat;
  uint8_t float_only;
  float m1[PERSEUS_CHANNELS];         // tangents at the segment's last waypoint
  int32_t q[PERSEUS_CHANNELS][3];
};
// The prepared segments a sample may take, those keyed with tag only.
struct TrajShelf {
  const TrajSegment* slots;
  uint8_t count;
  uint32_t tag;                       // under 2^16
};

// Works out segment seg of t (seg + 1 < t.count) into out, keyed with tag;
// false (out left empty) when t has no such segment.
bool traj_prepare_segment(const Trajectory& t, uint16_t seg, uint32_t tag, TrajSegment* out);

// The segment a sample at t_us falls in (what traj_sample enters there);
// TRAJ_NO_SEGMENT at or beyond the last waypoint.
const uint16_t TRAJ_NO_SEGMENT = 0xFFFF;
uint16_t traj_segment_at(const Trajectory& t, uint32_t t_us);

// The fixed-point scale of s on a segment h_us long: s in Q29 is
// dt * inv_q >> shift for dt < h_us, with inv_q = floor(2^(29 + shift) / h_us)
// and shift = floor(log2 h_us) + 2, so 2^30 <= inv_q <= 2^31 and that s is
// under 1.5 Q29 units below dt 2^29 / h_us.
void traj_s_scale(uint32_t h_us, uint32_t* inv_q, uint8_t* shift);

// Forgets the cached segment; the next sample may be at any time.
void traj_cursor_reset(TrajCursor* c);

// Goals (file counts, rounded to nearest) at t_us from the first waypoint;
// beyond the end: the last waypoint. Bounded time per call. shelf: segments
// prepared outside the cycle that entering one may take (null: none).
void traj_sample(const Trajectory& t, TrajCursor* c, uint32_t t_us, uint16_t out[PERSEUS_CHANNELS],
                 const TrajShelf* shelf = nullptr);

// Time of the last waypoint (the first is at 0), ms.
uint32_t traj_duration_ms(const Trajectory& t);

// The PCHIP tangent m_k of channel ch at waypoint k, counts per ms.
float traj_tangent(const Trajectory& t, uint16_t k, uint8_t ch);

// Peak |C'| (counts/s) and |C''| (counts/s^2) of channel ch on segment seg.
void traj_segment_peaks(const Trajectory& t, uint16_t seg, uint8_t ch, float* vel_cps, float* acc_cps2);

// The cubic of channel ch on segment seg: C(s) = k[0] + s (k[1] + s (k[2] + s k[3])), s in 0..1.
// Past the last segment: the last waypoint, held.
void traj_segment_cubic(const Trajectory& t, uint16_t seg, uint8_t ch, float k[4]);

// Up to four consecutive waypoints around segment k: w[0] = k-1, w[1] = k,
// w[2] = k+1, w[3] = k+2, null beyond an end. Everything the PCHIP cubic of
// segment k depends on, so a file can be checked as it streams past.
struct TrajWindow {
  const Waypoint* w[4];
};

// The window of segment seg of t.
TrajWindow traj_window(const Trajectory& t, uint16_t seg);

// traj_segment_peaks on a window (0 when w[2] is null: no segment).
void traj_window_peaks(const TrajWindow& w, uint8_t ch, float* vel_cps, float* acc_cps2);

// traj_segment_cubic on a window (w[2] null: w[1] held).
void traj_window_cubic(const TrajWindow& w, uint8_t ch, float k[4]);

// The unrounded curve of channel ch at fraction s (0..1) of segment seg, counts.
float traj_segment_value(const Trajectory& t, uint16_t seg, uint8_t ch, float s);

#endif

// Tunables of the host link. Each may be overridden with -D at build time;
// the sizes here fix the link's RAM (about 1.4 KB per session).
#ifndef LINK_CONFIG_H
#define LINK_CONFIG_H

#include "perseus_config.h"

// Longest command line, without the line end (the longest valid one, a put
// or an auth response, is under 80).
#ifndef LINK_MAX_LINE
#define LINK_MAX_LINE 120
#endif

// Longest line the device sends, prefix and LF included; longer text is cut
// and ends in "...".
#ifndef LINK_MAX_OUT_LINE
#define LINK_MAX_OUT_LINE 160
#endif

// Output buffer of each session, drained into its stream without blocking.
#ifndef LINK_OUT_CAPACITY
#define LINK_OUT_CAPACITY 1024
#endif

// A command is taken from the input only when this much output room is free,
// so its reply (or a page of a long one) always fits.
#ifndef LINK_REPLY_ROOM
#define LINK_REPLY_ROOM 320
#endif

// Bytes read from a stream in one read() call.
#ifndef LINK_IN_CHUNK
#define LINK_IN_CHUNK 64
#endif

// Upload bytes taken from one session in one service() call.
#ifndef LINK_UPLOAD_BURST
#define LINK_UPLOAD_BURST 1024
#endif

// TCP sessions beside the console.
#ifndef LINK_MAX_TCP_SESSIONS
#define LINK_MAX_TCP_SESSIONS 3
#endif

// Largest upload accepted by put: the store's largest file
// (PERSEUS_STORE_MAX_BYTES, checked equal in app_store.cpp); a 1024-waypoint PTRJ
// file is about 30 KB, 1024 full 96-byte lines fit.
#ifndef LINK_MAX_UPLOAD_BYTES
#define LINK_MAX_UPLOAD_BYTES 131072UL
#endif

// Default time without a byte after which an upload is abandoned (run-time settable).
#ifndef LINK_UPLOAD_STALL_MS
#define LINK_UPLOAD_STALL_MS 5000UL
#endif

// A reply the handler leaves open this long without output is closed with an error.
#ifndef LINK_REPLY_TIMEOUT_MS
#define LINK_REPLY_TIMEOUT_MS 30000UL
#endif

// A long reply waits for a slow reader (it never drops a line), but not for
// one that takes no byte at all for this long: the reply then ends in an
// error saying how many lines were written. Long enough for a busy WiFi link
// that stalls for seconds; short enough that a reader that has gone quiet
// does not keep its session in a reply.
#ifndef LINK_READER_STALL_MS
#define LINK_READER_STALL_MS 20000UL
#endif

// Data lines one Session::page() call writes at most: bounds the loop's work
// per call (the output room bounds it too). 4 keeps `show` and `log NAME` at
// the few card reads per loop() they always took (128 bytes a read).
#ifndef LINK_PAGE_LINES
#define LINK_PAGE_LINES 4
#endif

// Authentication: key and nonce sizes, challenge lifetime, back-off after failures.
#define LINK_KEY_BYTES 32
#define LINK_NONCE_BYTES 32
#ifndef LINK_CHALLENGE_MS
#define LINK_CHALLENGE_MS 30000UL
#endif
#ifndef LINK_BACKOFF_BASE_MS
#define LINK_BACKOFF_BASE_MS 1000UL      // after the first failure; doubles each time
#endif
#ifndef LINK_BACKOFF_MAX_MS
#define LINK_BACKOFF_MAX_MS 64000UL
#endif
#ifndef LINK_BACKOFF_FORGET_MS
#define LINK_BACKOFF_FORGET_MS 600000UL  // failures older than this are forgotten
#endif
// Sources (peer addresses) whose failures are remembered one by one; a new
// source beyond that takes the place of the one that failed longest ago.
#ifndef LINK_AUTH_SOURCES
#define LINK_AUTH_SOURCES 8
#endif
// Global cap: this many failures from all sources within the window hold back
// every source that has failed itself until the window ends. One source alone
// cannot reach it (its own back-off, 1+2+4+8+16+32 s, allows 6 failures a
// minute). A source with no failure remembered is always checked: a cap that
// refused everyone would be a lock-out any stranger controls.
#ifndef LINK_AUTH_GLOBAL_FAILS
#define LINK_AUTH_GLOBAL_FAILS 10
#endif
#ifndef LINK_AUTH_GLOBAL_WINDOW_MS
#define LINK_AUTH_GLOBAL_WINDOW_MS 60000UL
#endif

// Sessions that go quiet. "Quiet" is no complete line from the peer (a blank
// line counts and gets no reply: the keep-alive) while no reply is under
// way. Three silent strangers must not hold every slot for long, and a
// controller whose laptop dropped off the WiFi without closing must lose
// control: the Due's WiFi shield reports no dead peer by itself.
#ifndef LINK_UNAUTH_LIFETIME_MS
#define LINK_UNAUTH_LIFETIME_MS 30000UL  // unauthenticated: closed 30 s after connecting, whatever it sends
#endif
#ifndef LINK_IDLE_AUTH_MS
#define LINK_IDLE_AUTH_MS 120000UL    // authenticated (controller too): closed, control released, after 2 min
#endif

// The stop gate: one extra connection taken when every session is in use.
// It reads one line for at most this long: `stop` is acted on and answered,
// anything else (or nothing) gets the busy line; then it is closed.
// The gate's output: the one line it answers (`ok stopped...` or `error busy...`),
// twice over for margin; a session's is LINK_OUT_CAPACITY.
#ifndef LINK_GATE_OUT_CAPACITY
#define LINK_GATE_OUT_CAPACITY (2 * (LINK_MAX_OUT_LINE + 16))
#endif

#ifndef LINK_GATE_MS
#define LINK_GATE_MS 3000UL
#endif
// A newcomer finding every session taken closes the unauthenticated session
// that has been connected longest, once that one has had this long to
// authenticate: a keyless client can hold a slot for this long at most
// while others wait, and the operator's fresh session is never the first to
// go. Connections wait in the listener's queue meanwhile (first come, first
// served), so N reconnecting strangers delay a newcomer by about
// N x this / LINK_MAX_TCP_SESSIONS. Authenticated sessions are never pre-empted.
#ifndef LINK_PREEMPT_MIN_AGE_MS
#define LINK_PREEMPT_MIN_AGE_MS 1000UL
#endif

// Datagrams (UDP `stop`) taken in one service() call: a flood costs bounded
// work per loop, and a stop among them is acted on within a few loops.
#ifndef LINK_DATAGRAM_BURST
#define LINK_DATAGRAM_BURST 8
#endif

// A newcomer finding every session taken waits this long before it goes to
// the gate: a session whose peer has just closed is freed meanwhile (quick
// reconnects are then never refused). Short beside any stop reaction.
#ifndef LINK_GATE_DEFER_MS
#define LINK_GATE_DEFER_MS 20UL
#endif

// A session the device closes (quiet, gate done, peer half-closed) gets this
// long to take its last lines before the connection is closed anyway.
#ifndef LINK_CLOSE_LINGER_MS
#define LINK_CLOSE_LINGER_MS 2000UL
#endif

// The whole upload must arrive within LINK_UPLOAD_BASE_MS plus its size at
// LINK_UPLOAD_MIN_BPS bytes a second (256 KB: 10 s + 256 s), so a client
// dripping a byte every few seconds (never a stall) cannot hold the upload,
// the only one there is, open for hours.
#ifndef LINK_UPLOAD_BASE_MS
#define LINK_UPLOAD_BASE_MS 10000UL
#endif
#ifndef LINK_UPLOAD_MIN_BPS
#define LINK_UPLOAD_MIN_BPS 1024UL
#endif

#endif

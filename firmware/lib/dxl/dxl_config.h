// Compile-time sizes of the Dynamixel master. They fix its RAM use: the
// decoder holds one status packet, the master one instruction packet and
// DXL_MAX_REPLIES replies of DXL_MAX_REPLY_DATA bytes each.
#ifndef DXL_CONFIG_H
#define DXL_CONFIG_H

// Largest instruction packet the master builds (header, stuffing and CRC included).
#ifndef DXL_MAX_TX_PACKET
#define DXL_MAX_TX_PACKET 256
#endif

// Largest data block one reply may carry: the whole XH430 table (0..147) fits.
#ifndef DXL_MAX_REPLY_DATA
#define DXL_MAX_REPLY_DATA 148
#endif

// Most replies one transaction waits for (sync/bulk read items, broadcast ping).
#ifndef DXL_MAX_REPLIES
#define DXL_MAX_REPLIES 8
#endif

// A transmission the port has not taken in this long after its own wire time
// is abandoned (a stuck UART must not hang the master).
#ifndef DXL_TX_STALL_US
#define DXL_TX_STALL_US 20000UL
#endif

// Broadcast ping: every ID may answer in its own slot; the official SDK waits
// 3 ms per possible ID on top of the wire time.
#ifndef DXL_BROADCAST_PING_SLOT_US
#define DXL_BROADCAST_PING_SLOT_US 3000UL
#endif

// Bytes the master reads from the port per read() call while draining (on
// the stack of the control interrupt). 128 holds a whole periodic exchange's
// replies (Sync Read: 4 x 21 B, Fast Sync Read: 64 B) and the chain's
// configuration read-back (107 parameters: 118 B), so the decoders'
// whole-packet fast path (take_whole) sees every one of them in one piece;
// byte by byte, the read-back cost 14 k cycles of the control interrupt.
#ifndef DXL_RX_CHUNK
#define DXL_RX_CHUNK 128
#endif

#endif

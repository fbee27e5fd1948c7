/* The virtual Due's clock: a unicorn UC_HOOK_BLOCK callback, in C so that it
 * costs nanoseconds per translation block, not a Python call. Runs inside
 * unicorn's emulation loop (tools/virtual_due/clock.py loads it with ctypes).
 *
 * Each block adds its instructions' cycles (per-halfword table from the
 * image's disassembly) plus the pipeline refill when the block was reached
 * by a taken branch: the low bound, TRM minimum at zero wait states and a
 * refill of 1; or the high bound, TRM maximum with the flash wait states on
 * every literal load (in the table), a refill of 3 + FWS, and no block
 * faster than its 128-bit flash lines take to fetch.
 * When the clock has reached the deadline the Python side set (the next
 * peripheral event, or "now" after a register write that changes what comes
 * next), the hook stops the emulation at the start of the next block, before
 * it runs: peripheral time advances between emulation slices, never per
 * instruction, and no instruction is cut in two (unicorn's emu_stop from an
 * MMIO callback would re-run the accessing instruction). */
#include <stdint.h>

typedef struct {
  uint64_t cycles;    /* the simulated clock, MCK cycles since reset */
  uint64_t instr;     /* instructions executed */
  uint64_t blocks;    /* translation blocks executed */
  uint64_t deadline;  /* stop the emulation once cycles reach this */
  int32_t hit;        /* 1: the last stop was the deadline's */
  uint32_t end;       /* where the previous block ended (taken-branch detection) */
} vdue_clock;

typedef int (*vdue_stop_fn)(void* uc);

static vdue_clock g_clk;
static const uint8_t* g_len; /* bytes of the instruction at each flash halfword, 0: not listed */
static const uint8_t* g_cyc; /* its cycles */
static uint32_t g_base, g_size;
static uint32_t g_refill = 1;    /* cycles a taken branch adds */
static uint32_t g_line = 0;      /* cycles per 16 bytes of code at the least (0: no floor) */
static vdue_stop_fn g_stop;

vdue_clock* vdue_clock_ptr(void) { return &g_clk; }

void vdue_clock_setup(uint32_t base, uint32_t size, const uint8_t* len, const uint8_t* cyc, vdue_stop_fn stop,
                      uint32_t refill, uint32_t line) {
  g_refill = refill;
  g_line = line;
  g_base = base;
  g_size = size;
  g_len = len;
  g_cyc = cyc;
  g_stop = stop;
  g_clk.cycles = g_clk.instr = g_clk.blocks = 0;
  g_clk.deadline = ~(uint64_t)0;
  g_clk.hit = 0;
  g_clk.end = 0;
}

void vdue_on_block(void* uc, uint64_t address, uint32_t size, void* user) {
  (void)user;
  uint32_t addr = (uint32_t)address, end = addr + size;
  uint64_t n = 0, c = 0;
  if (addr >= g_base && end <= g_base + g_size) {
    uint32_t a = addr;
    while (a < end) {
      uint32_t i = (a - g_base) >> 1;
      uint32_t len = g_len[i];
      if (len == 0) { len = 2; c += 1; }
      else c += g_cyc[i];
      ++n;
      a += len;
    }
  } else { /* code outside flash (RAM): one cycle per halfword */
    n = size / 2;
    c = n;
  }
  if (g_line && c < (uint64_t)(size + 15) / 16 * g_line) c = (uint64_t)(size + 15) / 16 * g_line;
  if (addr != g_clk.end) c += g_refill; /* branch refill */
  if (g_clk.cycles >= g_clk.deadline && !g_clk.hit) {
    /* stopped before this block runs: it is counted when the next slice executes it */
    g_clk.hit = 1;
    g_stop(uc);
    return;
  }
  g_clk.end = end;
  g_clk.cycles += c;
  g_clk.instr += n;
  g_clk.blocks += 1;
}

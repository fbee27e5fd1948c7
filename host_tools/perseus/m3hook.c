/* Instruction and cycle counting hooks for host_tools/perseus/m3emu.py: the
 * per-block work in C, so the emulator runs at tens of millions of
 * instructions a second instead of one (a Python hook per block).
 *
 * Each block's instructions are walked through per-halfword tables that
 * m3emu.py fills from `objdump -d` of the image: instruction length, its
 * cycles at zero wait states (low: after a load/store, low: otherwise,
 * high) and whether it is a load/store. Built by m3emu.build_hook() with the
 * host's C compiler; loaded with ctypes. */
#include <stdint.h>
#include <string.h>

typedef struct {
  uint64_t instr;        /* instructions executed while on */
  uint64_t lo, hi, sim;  /* cycles: lower bound, upper bound, buffer model (branch refills not included) */
  uint64_t taken;        /* taken branches (a block not starting where the last one ended) */
  uint64_t code_miss;    /* taken branches whose target line is in neither code buffer */
  uint64_t flash_reads;  /* data reads from flash (literal pools, constant tables) */
  uint64_t data_miss;    /* ... not in the data buffer's line */
  uint32_t end;          /* where the previous block ended */
  uint32_t cur_line;     /* the 128-bit flash line being executed (its successor is prefetched) */
  uint32_t data_line;    /* the line in the data read buffer */
  int32_t on;
  int32_t profile_on;
  uint32_t flash_base, flash_size;
} m3_acc;

static m3_acc g_acc;
static const uint8_t* g_len;    /* bytes of the instruction at each halfword (0: none listed) */
static const uint8_t* g_lo_n;   /* low cycles, the previous instruction not a load/store */
static const uint8_t* g_lo_m;   /* low cycles after a load/store (loads pipeline) */
static const uint8_t* g_hi;
static const uint8_t* g_mem;    /* 1: load or store */
static uint64_t* g_prof;        /* instructions executed in blocks starting at each halfword */
static uint32_t g_line_cycles;  /* cycles one flash line read takes (FWS + 1) */

m3_acc* m3_acc_ptr(void) { return &g_acc; }

void m3_setup(uint32_t flash_base, uint32_t flash_size, const uint8_t* len, const uint8_t* lo_n, const uint8_t* lo_m,
              const uint8_t* hi, const uint8_t* mem, uint64_t* prof, uint32_t line_cycles) {
  memset(&g_acc, 0, sizeof g_acc);
  g_acc.flash_base = flash_base;
  g_acc.flash_size = flash_size;
  g_len = len;
  g_lo_n = lo_n;
  g_lo_m = lo_m;
  g_hi = hi;
  g_mem = mem;
  g_prof = prof;
  g_line_cycles = line_cycles;
}

/* uc_cb_hookcode_t for UC_HOOK_BLOCK */
void m3_on_block(void* uc, uint64_t address, uint32_t size, void* user) {
  (void)uc;
  (void)user;
  uint32_t addr = (uint32_t)address;
  uint32_t end = addr + size;
  if (!g_acc.on) {
    g_acc.end = end;
    g_acc.cur_line = (end - 1) >> 4;
    return;
  }
  uint32_t first_line = addr >> 4, last_line = (end - 1) >> 4;
  if (addr != g_acc.end) {
    ++g_acc.taken;
    /* the target's line: a hit if it is being executed or is the one prefetched after it */
    if (first_line != g_acc.cur_line && first_line != g_acc.cur_line + 1) ++g_acc.code_miss;
  }
  uint64_t n = 0, lo = 0, hi = 0;
  int prev_mem = 0;
  if (addr >= g_acc.flash_base && end <= g_acc.flash_base + g_acc.flash_size) {
    uint32_t a = addr;
    while (a < end) {
      uint32_t i = (a - g_acc.flash_base) >> 1;
      uint32_t len = g_len[i];
      if (len == 0) { /* not listed: count it as a plain 1-cycle instruction */
        len = 2;
        lo += 1;
        hi += 1;
        prev_mem = 0;
      } else {
        lo += prev_mem ? g_lo_m[i] : g_lo_n[i];
        hi += g_hi[i];
        prev_mem = g_mem[i];
      }
      ++n;
      a += len;
    }
  } else {
    n = size / 2;
    lo = hi = n;
  }
  /* no straight-line run is faster than its lines take to read from flash */
  uint64_t fetch = (uint64_t)(last_line - first_line + 1) * g_line_cycles;
  g_acc.instr += n;
  g_acc.lo += lo;
  g_acc.sim += lo;
  g_acc.hi += hi > fetch ? hi : fetch;
  g_acc.end = end;
  g_acc.cur_line = last_line;
  if (g_acc.profile_on && addr >= g_acc.flash_base && addr < g_acc.flash_base + g_acc.flash_size)
    g_prof[(addr - g_acc.flash_base) >> 1] += n;
}

/* Data reads from flash, counted in a UC_HOOK_CODE hook from each load's
 * registers (m3emu.load_address): unicorn 2.1's memory hooks corrupt the
 * Thumb IT state (unicorn issue #2309), which made -O2 code run wrongly. */
typedef int (*m3_reg_read_fn)(void* uc, int regid, void* value);
static m3_reg_read_fn g_reg_read;
static int g_reg_id[17];        /* unicorn's ids of r0..r15, then xPSR */
static const uint32_t* g_ld;    /* per halfword: load descriptor (0: no read to count) */
static const int32_t* g_ld_imm;

void m3_setup_loads(m3_reg_read_fn reg_read, const int32_t* reg_ids, const uint32_t* ld, const int32_t* ld_imm) {
  g_reg_read = reg_read;
  for (int i = 0; i < 17; ++i) g_reg_id[i] = reg_ids[i];
  g_ld = ld;
  g_ld_imm = ld_imm;
}

static uint32_t reg(void* uc, int r) {
  uint64_t v = 0;
  g_reg_read(uc, g_reg_id[r], &v);
  return (uint32_t)v;
}

/* ARM condition code against the APSR flags */
static int cond_holds(uint32_t cond, uint32_t psr) {
  int n = (psr >> 31) & 1, z = (psr >> 30) & 1, c = (psr >> 29) & 1, v = (psr >> 28) & 1;
  int r;
  switch (cond >> 1) {
    case 0: r = z; break;
    case 1: r = c; break;
    case 2: r = n; break;
    case 3: r = v; break;
    case 4: r = c && !z; break;
    case 5: r = n == v; break;
    case 6: r = !z && n == v; break;
    default: return 1;
  }
  return (cond & 1) ? !r : r;
}

static void count_read(uint32_t a) {
  if (a < g_acc.flash_base || a >= g_acc.flash_base + g_acc.flash_size) return;
  ++g_acc.flash_reads;
  uint32_t line = a >> 4;
  if (line != g_acc.data_line) {
    ++g_acc.data_miss;
    g_acc.data_line = line;
  }
}

/* uc_cb_hookcode_t for UC_HOOK_CODE over the flash: the flash reads of a load
 * whose condition holds (the hook also runs for IT-skipped instructions) */
void m3_on_code(void* uc, uint64_t address, uint32_t size, void* user) {
  (void)size;
  (void)user;
  if (!g_acc.on) return;
  uint32_t addr = (uint32_t)address;
  if (addr < g_acc.flash_base || addr >= g_acc.flash_base + g_acc.flash_size) return;
  uint32_t i = (addr - g_acc.flash_base) >> 1;
  uint32_t d = g_ld[i];
  if (!d) return;
  uint32_t kind = d & 3, base = (d >> 2) & 0xF, index = (d >> 6) & 0xF, shift = (d >> 10) & 3;
  uint32_t cond = (d >> 12) & 0xF, post = (d >> 16) & 1, words = (d >> 17) & 0x1F, dec = (d >> 22) & 1;
  if (cond != 14 && !cond_holds(cond, reg(uc, 16))) return;
  uint32_t a;
  if (kind == 1) {
    a = (uint32_t)g_ld_imm[i];
  } else {
    a = base == 15 ? addr + 4 : reg(uc, (int)base);
    if (!post) a += (uint32_t)g_ld_imm[i];
    if (index != 15) a += reg(uc, (int)index) << shift;
    if (dec) a -= 4 * words;
  }
  for (uint32_t w = 0; w < words; ++w) count_read(a + 4 * w);
}

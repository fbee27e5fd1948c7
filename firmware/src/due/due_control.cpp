// The control interrupt: TC5 (TC1 channel 2) counts MCK/2 = 42 MHz up to RC
// and interrupts on the RC compare; the handler runs the cycle function and
// times itself with the DWT cycle counter. Priorities (0 = most urgent):
// console UART > SysTick > control timer > console pump (PendSV) > USB; the
// bus has no interrupt.
#include "due_control.h"

#include "due_config.h"

#include <Arduino.h>

namespace {

// DWT cycle counter, by architectural address (ARMv7-M), not by CMSIS version.
volatile uint32_t* const kDemcr = reinterpret_cast<volatile uint32_t*>(0xE000EDFCu);
volatile uint32_t* const kDwtCtrl = reinterpret_cast<volatile uint32_t*>(0xE0001000u);
volatile uint32_t* const kDwtCyccnt = reinterpret_cast<volatile uint32_t*>(0xE0001004u);
const uint32_t kTrcena = 1u << 24;
const uint32_t kCyccntena = 1u << 0;

const uint32_t kTimerTicksPerUs = 42;  // TIMER_CLOCK1 = MCK / 2 at 84 MHz

// The microsecond clock (due_now_us): the cycle counter carried into a
// 32-bit count of microseconds, which wraps as micros() does. The core's
// micros() reads SysTick twice over with the tick count and took ~150
// cycles a call at the cost model's high bound, four times a control cycle;
// this takes ~30. SysTick's hook carries it every millisecond, so the
// counter (51 s a lap) never laps between two carries.
volatile bool g_clock_on = false;
volatile uint32_t g_clock_cyc = 0;  // CYCCNT at the last carry
volatile uint32_t g_clock_us = 0;   // the clock at g_clock_cyc
volatile uint32_t g_clock_rem = 0;  // cycles past the last whole microsecond
uint32_t g_cycles_per_us = 84;

// The caller holds interrupts off (or is SysTick, the clock's only pre-emptor).
inline uint32_t clock_carry() {
  uint32_t c = *kDwtCyccnt;
  uint32_t d = c - g_clock_cyc + g_clock_rem;
  uint32_t q = d / g_cycles_per_us;
  g_clock_rem = d - q * g_cycles_per_us;
  g_clock_cyc = c;
  uint32_t us = g_clock_us + q;
  g_clock_us = us;
  return us;
}

volatile DueCycleFn g_fn = 0;
void* volatile g_ctx = 0;
volatile bool g_running = false;
volatile uint32_t g_period_us = 0;
volatile uint32_t g_period_cycles = 0;
volatile uint32_t g_ticks = 0;
volatile uint32_t g_last_cycles = 0;
volatile uint32_t g_max_cycles = 0;
volatile uint32_t g_overruns = 0;

TcChannel& control_channel() { return TC1->TC_CHANNEL[2]; }

#if DUE_CYCLE_PIN >= 0
inline void cycle_pin(bool high) {
  const PinDescription& p = g_APinDescription[DUE_CYCLE_PIN];
  if (high) p.pPort->PIO_SODR = p.ulPin;
  else p.pPort->PIO_CODR = p.ulPin;
}
#else
inline void cycle_pin(bool) {}
#endif

}  // namespace

// The core calls this before init(); without it the watchdog is switched off.
void watchdogSetup(void) { watchdogEnable(DUE_WATCHDOG_MS); }

void due_control_prepare() {
  NVIC_SetPriority(UART_IRQn, DUE_PRIO_CONSOLE_UART);
  NVIC_SetPriority(SysTick_IRQn, DUE_PRIO_SYSTICK);
  NVIC_SetPriority(TC5_IRQn, DUE_PRIO_CONTROL);
  NVIC_SetPriority(PendSV_IRQn, DUE_PRIO_CONSOLE_PUMP);
  NVIC_SetPriority(UOTGHS_IRQn, DUE_PRIO_USB);
  *kDemcr |= kTrcena;
  *kDwtCyccnt = 0;
  *kDwtCtrl |= kCyccntena;
  // the clock goes on from micros()'s value: no jump for a caller before and after
  __disable_irq();
  g_cycles_per_us = SystemCoreClock / 1000000u;
  g_clock_us = micros();
  g_clock_cyc = *kDwtCyccnt;
  g_clock_rem = 0;
  g_clock_on = true;
  __enable_irq();
#if DUE_CYCLE_PIN >= 0
  pinMode(DUE_CYCLE_PIN, OUTPUT);
  digitalWrite(DUE_CYCLE_PIN, LOW);
#endif
}

// Also called from the cycle itself when the App fits the period to the read
// bring-up chose (App::fit_period_to_read): the counter restarts there, so
// that one period is longer by the part of the cycle already run.
void due_control_start(uint32_t period_us, DueCycleFn fn, void* ctx) {
  if (period_us < DUE_CONTROL_MIN_PERIOD_US) period_us = DUE_CONTROL_MIN_PERIOD_US;
  if (period_us > DUE_CONTROL_MAX_PERIOD_US) period_us = DUE_CONTROL_MAX_PERIOD_US;
  NVIC_DisableIRQ(TC5_IRQn);
  g_fn = fn;
  g_ctx = ctx;
  g_period_us = period_us;
  g_period_cycles = period_us * (SystemCoreClock / 1000000u);
  pmc_set_writeprotect(false);
  pmc_enable_periph_clk(ID_TC5);
  TcChannel& ch = control_channel();
  ch.TC_CCR = TC_CCR_CLKDIS;
  ch.TC_IDR = 0xFFFFFFFFu;
  ch.TC_CMR = TC_CMR_TCCLKS_TIMER_CLOCK1 | TC_CMR_WAVE | TC_CMR_WAVSEL_UP_RC;
  ch.TC_RC = period_us * kTimerTicksPerUs;  // the SAM3X counters have 32 bits
  (void)ch.TC_SR;                           // drop a stale compare flag
  ch.TC_IER = TC_IER_CPCS;
  NVIC_ClearPendingIRQ(TC5_IRQn);
  NVIC_SetPriority(TC5_IRQn, DUE_PRIO_CONTROL);
  g_running = true;
  NVIC_EnableIRQ(TC5_IRQn);
  ch.TC_CCR = TC_CCR_CLKEN | TC_CCR_SWTRG;
}

bool due_control_running() { return g_running; }
uint32_t due_control_period_us() { return g_period_us; }

void due_control_stats(DueControlStats* out) {
  uint32_t mhz = SystemCoreClock / 1000000u;
  out->ticks = g_ticks;
  out->last_us = g_last_cycles / mhz;
  out->max_us = g_max_cycles / mhz;
  out->overruns = g_overruns;
}

void due_watchdog_kick() { watchdogReset(); }

// CMSIS __WFI(), spelled out: the same instruction
void due_sleep() { __asm__ volatile("wfi" ::: "memory"); }

bool due_reset_by_watchdog() {
  uint32_t type = (RSTC->RSTC_SR & RSTC_SR_RSTTYP_Msk) >> RSTC_SR_RSTTYP_Pos;
  return type == 2u;  // 0 power-up, 1 backup, 2 watchdog, 3 software, 4 NRST pin
}

uint32_t due_now_us() {
  if (!g_clock_on) return micros();
  uint32_t primask = __get_PRIMASK();
  __disable_irq();
  uint32_t us = clock_carry();
  __set_PRIMASK(primask);
  return us;
}

// SysTick (the core's SysTick_Handler calls this hook first; 0: it goes on
// with its own tick).
extern "C" int sysTickHook(void) {
  if (g_clock_on) clock_carry();
  return 0;
}
uint32_t due_now_ms() { return millis(); }

// The control interrupt. Reading TC_SR acknowledges the compare; a late
// re-entry with nothing pending returns at once.
extern "C" void TC5_Handler(void) {
  uint32_t sr = control_channel().TC_SR;
  if (!(sr & TC_SR_CPCS)) return;
  uint32_t c0 = *kDwtCyccnt;
  cycle_pin(true);
  DueCycleFn fn = g_fn;
  if (fn) fn(g_ctx);
  uint32_t dc = *kDwtCyccnt - c0;
  g_last_cycles = dc;
  if (dc > g_max_cycles) g_max_cycles = dc;
  if (dc > g_period_cycles) ++g_overruns;
  ++g_ticks;
  cycle_pin(false);
}

// USART0 + PDC as a half-duplex RS-485 port. Receive: the PDC fills rx_
// from the start; peek() shows what lies between our tail and the PDC's
// pointer, consume() takes it, and the buffer rewinds whenever it has been
// drained (the bus is quiet between exchanges, and every transaction starts
// with discard_input()). Transmit: two slots, the PDC's current and next
// buffer, so a sync write and the sync read behind it can be queued back to back.
// Standard headers and our own first: the Arduino core defines min, max,
// abs and round as macros that break later C++ headers.
#include "due_bus.h"

#include <string.h>

#include "due_baud.h"
#include "due_control.h"

// tests_native/test_due_static provides a simulated USART0 and PDC instead.
#ifndef DUE_BUS_FAKE_SAM
#include <Arduino.h>
#endif

namespace {

Usart* const kUsart = USART0;

// Interrupts off for a handful of instructions, so the PDC counters read and
// programmed under it are consistent (a byte takes 10 us at 1 Mbps).
class IrqGuard {
 public:
  IrqGuard() : primask_(__get_PRIMASK()) { __disable_irq(); }
  ~IrqGuard() {
    if (!primask_) __enable_irq();
  }

 private:
  uint32_t primask_;
};

// The PDC writes memory behind the compiler's back: keep our plain loads and
// stores on the right side of the register accesses.
inline void dma_barrier() {
#if defined(__arm__)
  __asm__ __volatile__("dmb" ::: "memory");
#else
  __sync_synchronize();
#endif
}

// A buffer's bus address as the PDC registers take it (32 bits on the SAM3X).
inline uint32_t addr(const uint8_t* p) {
  return static_cast<uint32_t>(reinterpret_cast<uintptr_t>(p));
}

}  // namespace

DueBus::DueBus() : rx_tail_(0), rx_shown_(0), baud_(0), started_(false), rx_full_(0), line_errors_(0) {}

bool DueBus::begin(uint32_t baud) {
  DueBaudDivisor d;
  if (!due_baud_divisor(SystemCoreClock, baud, DUE_BAUD_MAX_ERROR_PPM, &d)) return false;
  pmc_enable_periph_clk(ID_USART0);
  // The core's USART0_Handler serves Serial1; it must never run, or it would
  // take bytes out of the holding register before the PDC does.
  NVIC_DisableIRQ(USART0_IRQn);
  kUsart->US_IDR = 0xFFFFFFFFu;
  kUsart->US_PTCR = US_PTCR_RXTDIS | US_PTCR_TXTDIS;
  kUsart->US_CR = US_CR_RSTRX | US_CR_RSTTX | US_CR_RXDIS | US_CR_TXDIS | US_CR_RSTSTA;
  kUsart->US_MR = US_MR_USART_MODE_RS485 | US_MR_USCLKS_MCK | US_MR_CHRL_8_BIT | US_MR_PAR_NO |
                  US_MR_NBSTOP_1_BIT | US_MR_CHMODE_NORMAL;
  // Set after the mode, as the core would after begin(): the fractional divisor.
  kUsart->US_BRGR = US_BRGR_CD(d.cd) | US_BRGR_FP(d.fp);
  kUsart->US_TTGR = 0;  // RTS drops right after the last stop bit
  // RXD0/TXD0 (PA10/PA11) are already peripheral A after the variant's init();
  // RTS0 on PB25 (pin 2) becomes the USART's, no pull-up: the board's 10k
  // pull-down keeps the transceiver listening until now.
  PIO_Configure(PIOA, PIO_PERIPH_A, PIO_PA10A_RXD0 | PIO_PA11A_TXD0, PIO_DEFAULT);
  PIO_Configure(PIOB, PIO_PERIPH_A, PIO_PB25A_RTS0, PIO_DEFAULT);

  rx_tail_ = rx_shown_ = 0;
  kUsart->US_RPR = addr(rx_);
  kUsart->US_RCR = DUE_BUS_RX_BYTES;
  kUsart->US_RNCR = 0;
  kUsart->US_TCR = 0;
  kUsart->US_TNCR = 0;
  kUsart->US_CR = US_CR_RXEN | US_CR_TXEN;
  kUsart->US_PTCR = US_PTCR_RXTEN | US_PTCR_TXTEN;
  baud_ = baud;
  started_ = true;
  return true;
}

size_t DueBus::write(const uint8_t* data, size_t len) {
  if (!started_ || !data || len == 0) return 0;
  size_t n = len > DUE_BUS_TX_SLOT ? DUE_BUS_TX_SLOT : len;
  // Which slot is free? Look with the PDC frozen, copy outside, program after.
  uint8_t* slot;
  {
    IrqGuard g;
    kUsart->US_PTCR = US_PTCR_TXTDIS;
    uint32_t tcr = kUsart->US_TCR;
    uint32_t tncr = kUsart->US_TNCR;
    uint32_t tpr = kUsart->US_TPR;
    kUsart->US_PTCR = US_PTCR_TXTEN;
    if (tcr != 0 && tncr != 0) return 0;  // both buffers in use: the master retries
    if (tcr == 0) {
      slot = tx_[0];  // idle (the PDC moves next into current itself)
    } else {
      bool on_one = tpr >= addr(tx_[1]) && tpr < addr(tx_[1]) + DUE_BUS_TX_SLOT;
      slot = on_one ? tx_[0] : tx_[1];
    }
  }
  memcpy(slot, data, n);
  dma_barrier();
  IrqGuard g;
  kUsart->US_PTCR = US_PTCR_TXTDIS;
  if (kUsart->US_TCR == 0) {
    // It went idle meanwhile: ours becomes the current buffer.
    kUsart->US_TPR = addr(slot);
    kUsart->US_TCR = n;
  } else {
    kUsart->US_TNPR = addr(slot);
    kUsart->US_TNCR = n;
  }
  kUsart->US_PTCR = US_PTCR_TXTEN;
  return n;
}

// In place: what lies between our tail and the PDC's pointer, which the PDC
// never writes again until the buffer is rewound (after all of it is taken).
const uint8_t* DueBus::peek(size_t* n) {
  *n = 0;
  if (!started_) return rx_;
  note_line_errors();
  uint32_t head = kUsart->US_RPR - addr(rx_);
  dma_barrier();
  if (head > DUE_BUS_RX_BYTES || head < rx_tail_) {
    // Cannot happen unless someone else programmed the PDC: start clean.
    discard_input();
    return rx_;
  }
  rx_shown_ = head;
  *n = head - rx_tail_;
  return rx_ + rx_tail_;
}

void DueBus::consume(size_t n) {
  if (n > rx_shown_ - rx_tail_) n = rx_shown_ - rx_tail_;  // never past what peek() showed
  rx_tail_ += n;
  if (rx_tail_ == rx_shown_) rewind_if_drained();
}

// Everything received has been handed out: start the buffer over, unless a
// byte slipped in since we looked.
void DueBus::rewind_if_drained() {
  if (rx_tail_ == 0) return;
  IrqGuard g;
  kUsart->US_PTCR = US_PTCR_RXTDIS;
  uint32_t head = kUsart->US_RPR - addr(rx_);
  if (head == rx_tail_) {
    if (kUsart->US_RCR == 0) ++rx_full_;  // it ran full: later bytes were lost
    kUsart->US_RPR = addr(rx_);
    kUsart->US_RCR = DUE_BUS_RX_BYTES;
    rx_tail_ = rx_shown_ = 0;
  }
  kUsart->US_PTCR = US_PTCR_RXTEN;
}

void DueBus::discard_input() {
  if (!started_) return;
  IrqGuard g;
  kUsart->US_PTCR = US_PTCR_RXTDIS;
  if (kUsart->US_CSR & US_CSR_RXRDY) (void)kUsart->US_RHR;  // a byte still in the holding register
  kUsart->US_RPR = addr(rx_);
  kUsart->US_RCR = DUE_BUS_RX_BYTES;
  kUsart->US_RNCR = 0;
  rx_tail_ = rx_shown_ = 0;
  kUsart->US_CR = US_CR_RSTSTA;
  kUsart->US_PTCR = US_PTCR_RXTEN;
}

// Count and clear overrun / framing / parity errors (they latch until RSTSTA).
void DueBus::note_line_errors() {
  uint32_t csr = kUsart->US_CSR;
  if (csr & (US_CSR_OVRE | US_CSR_FRAME | US_CSR_PARE)) {
    ++line_errors_;
    kUsart->US_CR = US_CR_RSTSTA;
  }
}

uint32_t DueBus::micros() { return due_now_us(); }

bool DueBus::set_baud(uint32_t baud) {
  DueBaudDivisor d;
  if (!due_baud_divisor(SystemCoreClock, baud, DUE_BAUD_MAX_ERROR_PPM, &d)) return false;
  if (!started_) return begin(baud);
  // The chain changes the rate only with the bus idle; anything still queued
  // would go out garbled, so it is dropped.
  IrqGuard g;
  kUsart->US_PTCR = US_PTCR_RXTDIS | US_PTCR_TXTDIS;
  kUsart->US_TCR = 0;
  kUsart->US_TNCR = 0;
  kUsart->US_CR = US_CR_RSTRX | US_CR_RSTTX | US_CR_RSTSTA;
  kUsart->US_BRGR = US_BRGR_CD(d.cd) | US_BRGR_FP(d.fp);
  kUsart->US_RPR = addr(rx_);
  kUsart->US_RCR = DUE_BUS_RX_BYTES;
  kUsart->US_RNCR = 0;
  rx_tail_ = rx_shown_ = 0;
  kUsart->US_CR = US_CR_RXEN | US_CR_TXEN;
  kUsart->US_PTCR = US_PTCR_RXTEN | US_PTCR_TXTEN;
  baud_ = baud;
  return true;
}

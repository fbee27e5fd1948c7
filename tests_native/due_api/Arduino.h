// Stand-in for type-checking the Due layer only (scripts/due_typecheck.sh): the
// subset of the Arduino SAM core 1.6.x API it uses, declared in the same shape.
#ifndef Arduino_h
#define Arduino_h
#include <stdint.h>
#include <stddef.h>
#include <string.h>
#include <stdlib.h>
#include <math.h>
#ifdef __cplusplus
extern "C"{
#endif
#define HIGH 0x1
#define LOW  0x0
#define INPUT 0x0
#define OUTPUT 0x1
#define INPUT_PULLUP 0x2
#define true 0x1
#define false 0x0
#define SERIAL  0x0
#define DISPLAY 0x1
#define DEFAULT 1
#define EXTERNAL 0
#define CHANGE 2
#ifndef min
#define min(a,b) ((a)<(b)?(a):(b))
#endif
#ifndef max
#define max(a,b) ((a)>(b)?(a):(b))
#endif
#define abs(x) ((x)>0?(x):-(x))
#define round(x)     ((x)>=0?(long)((x)+0.5):(long)((x)-0.5))
#define bit(b) (1UL << (b))
#define B1 1
typedef uint8_t boolean; typedef uint8_t byte;
#define __I volatile const
#define __O volatile
#define __IO volatile
typedef volatile const uint32_t RoReg; typedef volatile uint32_t WoReg; typedef volatile uint32_t RwReg;
typedef enum IRQn { PendSV_IRQn=-2, SysTick_IRQn=-1, UART_IRQn=8, USART0_IRQn=17, TC5_IRQn=32, UOTGHS_IRQn=40, TRNG_IRQn=41 } IRQn_Type;
#define ID_USART0 17
#define ID_TC5 32
#define ID_TRNG 41
void NVIC_SetPriority(IRQn_Type, uint32_t);
void NVIC_EnableIRQ(IRQn_Type);
void NVIC_DisableIRQ(IRQn_Type);
void NVIC_ClearPendingIRQ(IRQn_Type);
uint32_t __get_PRIMASK(void);
void __set_PRIMASK(uint32_t priMask);
void __disable_irq(void);
void __enable_irq(void);
extern uint32_t SystemCoreClock;
void __DSB(void);
void __ISB(void);
// The System Control Block's first registers (ARMv7-M, CMSIS core_cm3.h's SCB_Type).
typedef struct { RoReg CPUID; RwReg ICSR; RwReg VTOR; RwReg AIRCR; RwReg SCR; RwReg CCR; } SCB_Type;
#define SCB ((SCB_Type*)0xE000ED00UL)
#define SCB_ICSR_PENDSVSET_Pos 28
#define SCB_ICSR_PENDSVSET_Msk (1UL << SCB_ICSR_PENDSVSET_Pos)
// Register blocks laid out as the SAM3X datasheet (and the core's CMSIS
// headers) place them: every register the board layer may touch sits at its
// real offset, with the gaps reserved, and the offsets are asserted below, so
// a stand-in that drifts from the chip cannot compile.
typedef struct {
  WoReg US_CR; RwReg US_MR; WoReg US_IER; WoReg US_IDR; RoReg US_IMR; RoReg US_CSR; RoReg US_RHR; WoReg US_THR;
  RwReg US_BRGR; RwReg US_RTOR; RwReg US_TTGR; RoReg Reserved1[5];
  RwReg US_FIDI; RoReg US_NER; RoReg Reserved2[1]; RwReg US_IF; RwReg US_MAN; RwReg US_LINMR; RwReg US_LINIR;
  RoReg Reserved3[34]; RwReg US_WPMR; RoReg US_WPSR; RoReg Reserved4[5];
  RwReg US_RPR; RwReg US_RCR; RwReg US_TPR; RwReg US_TCR; RwReg US_RNPR; RwReg US_RNCR; RwReg US_TNPR; RwReg US_TNCR;
  WoReg US_PTCR; RoReg US_PTSR;
} Usart;
#define USART0 ((Usart*)0x40098000U)
#define US_CR_RSTRX (0x1u << 2)
#define US_CR_RSTTX (0x1u << 3)
#define US_CR_RXEN (0x1u << 4)
#define US_CR_RXDIS (0x1u << 5)
#define US_CR_TXEN (0x1u << 6)
#define US_CR_TXDIS (0x1u << 7)
#define US_CR_RSTSTA (0x1u << 8)
#define   US_MR_USART_MODE_RS485 (0x1u << 0)
#define   US_MR_USCLKS_MCK (0x0u << 4)
#define   US_MR_CHRL_8_BIT (0x3u << 6)
#define   US_MR_PAR_NO (0x4u << 9)
#define   US_MR_NBSTOP_1_BIT (0x0u << 12)
#define   US_MR_CHMODE_NORMAL (0x0u << 14)
#define US_CSR_RXRDY (0x1u << 0)
#define US_CSR_OVRE (0x1u << 5)
#define US_CSR_FRAME (0x1u << 6)
#define US_CSR_PARE (0x1u << 7)
#define US_BRGR_CD_Msk (0xffffu << 0)
#define US_BRGR_CD(value) ((US_BRGR_CD_Msk & ((value) << 0)))
#define US_BRGR_FP_Msk (0x7u << 16)
#define US_BRGR_FP(value) ((US_BRGR_FP_Msk & ((value) << 16)))
#define US_PTCR_RXTEN (0x1u << 0)
#define US_PTCR_RXTDIS (0x1u << 1)
#define US_PTCR_TXTEN (0x1u << 8)
#define US_PTCR_TXTDIS (0x1u << 9)
typedef struct {
  RwReg TC_CCR; RwReg TC_CMR; RwReg TC_SMMR; RoReg Reserved1[1]; RwReg TC_CV; RwReg TC_RA; RwReg TC_RB; RwReg TC_RC;
  RwReg TC_SR; RwReg TC_IER; RwReg TC_IDR; RwReg TC_IMR; RoReg Reserved2[4];
} TcChannel;
typedef struct {
  TcChannel TC_CHANNEL[3]; WoReg TC_BCR; RwReg TC_BMR; WoReg TC_QIER; WoReg TC_QIDR; RoReg TC_QIMR; RoReg TC_QISR;
  RwReg TC_FMR; RoReg Reserved1[2]; RwReg TC_WPMR;
} Tc;
#define TC1 ((Tc*)0x40084000U)
#define TC_CCR_CLKEN (0x1u << 0)
#define TC_CCR_CLKDIS (0x1u << 1)
#define TC_CCR_SWTRG (0x1u << 2)
#define   TC_CMR_TCCLKS_TIMER_CLOCK1 (0x0u << 0)
#define TC_CMR_WAVE (0x1u << 15)
#define   TC_CMR_WAVSEL_UP_RC (0x2u << 13)
#define TC_IER_CPCS (0x1u << 4)
#define TC_SR_CPCS (0x1u << 4)
typedef struct { WoReg TRNG_CR; RoReg Reserved1[3]; WoReg TRNG_IER; WoReg TRNG_IDR; RoReg TRNG_IMR; RoReg TRNG_ISR; RoReg Reserved2[12]; RoReg TRNG_ODATA; } Trng;
#define TRNG ((Trng*)0x400BC000U)
#define TRNG_CR_ENABLE (0x1u << 0)
#define TRNG_CR_KEY_Msk (0xffffffu << 8)
#define TRNG_CR_KEY(value) ((TRNG_CR_KEY_Msk & ((value) << 8)))
#define TRNG_ISR_DATRDY (0x1u << 0)
typedef struct { WoReg RSTC_CR; RoReg RSTC_SR; RwReg RSTC_MR; } Rstc;
#define RSTC ((Rstc*)0x400E1A00U)
#define RSTC_SR_RSTTYP_Pos 8
#define RSTC_SR_RSTTYP_Msk (0x7u << RSTC_SR_RSTTYP_Pos)
typedef struct {
  WoReg PIO_PER; WoReg PIO_PDR; RoReg PIO_PSR; RoReg Reserved1[1]; WoReg PIO_OER; WoReg PIO_ODR; RoReg PIO_OSR;
  RoReg Reserved2[1]; WoReg PIO_IFER; WoReg PIO_IFDR; RoReg PIO_IFSR; RoReg Reserved3[1]; WoReg PIO_SODR;
  WoReg PIO_CODR; RwReg PIO_ODSR; RoReg PIO_PDSR; WoReg PIO_IER; WoReg PIO_IDR; RoReg PIO_IMR; RoReg PIO_ISR;
  WoReg PIO_MDER; WoReg PIO_MDDR; RoReg PIO_MDSR; RoReg Reserved4[1]; WoReg PIO_PUDR; WoReg PIO_PUER;
  RoReg PIO_PUSR; RoReg Reserved5[1]; RwReg PIO_ABSR; RoReg Reserved6[3]; WoReg PIO_SCIFSR; WoReg PIO_DIFSR;
  RoReg PIO_IFDGSR; RwReg PIO_SCDR; RoReg Reserved7[4]; WoReg PIO_OWER; WoReg PIO_OWDR; RoReg PIO_OWSR;
  RoReg Reserved8[1]; WoReg PIO_AIMER; WoReg PIO_AIMDR; RoReg PIO_AIMMR; RoReg Reserved9[1]; WoReg PIO_ESR;
  WoReg PIO_LSR; RoReg PIO_ELSR; RoReg Reserved10[1]; WoReg PIO_FELLSR; WoReg PIO_REHLSR; RoReg PIO_FRLHSR;
  RoReg Reserved11[1]; RoReg PIO_LOCKSR; RwReg PIO_WPMR; RoReg PIO_WPSR;
} Pio;
#define PIOA ((Pio*)0x400E0E00U)
#define PIOB ((Pio*)0x400E1000U)
#define PIO_PA10A_RXD0 (1u << 10)
#define PIO_PA11A_TXD0 (1u << 11)
#define PIO_PB25A_RTS0 (1u << 25)
typedef enum _EPioType { PIO_NOT_A_PIN, PIO_PERIPH_A, PIO_PERIPH_B, PIO_INPUT, PIO_OUTPUT_0, PIO_OUTPUT_1 } EPioType;
#define PIO_DEFAULT (0u << 0)
uint32_t PIO_Configure(Pio* pPio, const EPioType dwType, const uint32_t dwMask, const uint32_t dwAttribute);
uint32_t pmc_enable_periph_clk(uint32_t ul_id);
void pmc_set_writeprotect(uint32_t ul_enable);
typedef enum _EAnalogChannel { NO_ADC = -1, ADC0 = 0 } EAnalogChannel;
typedef enum _EPWMChannel { NOT_ON_PWM = -1, PWM_CH0 = 0 } EPWMChannel;
typedef enum _ETCChannel { NOT_ON_TIMER = -1, TC0_CHA0 = 0 } ETCChannel;
typedef struct _PinDescription {
  Pio* pPort; uint32_t ulPin; uint32_t ulPeripheralId; EPioType ulPinType; uint32_t ulPinConfiguration;
  uint32_t ulPinAttribute; EAnalogChannel ulAnalogChannel; EAnalogChannel ulADCChannelNumber;
  EPWMChannel ulPWMChannel; ETCChannel ulTCChannel;
} PinDescription;
extern const PinDescription g_APinDescription[];
#ifdef __cplusplus
// The datasheet's offsets (SAM3X/A, sections USART, PDC, TC, TRNG, RSTC, PIO)
// and the core's PinDescription (Arduino.h of the SAM core 1.6.x).
#define DUE_API_AT(type, field, off) static_assert(offsetof(type, field) == (off), #type "." #field " is not at " #off)
DUE_API_AT(Usart, US_CR, 0x00); DUE_API_AT(Usart, US_MR, 0x04); DUE_API_AT(Usart, US_IER, 0x08);
DUE_API_AT(Usart, US_IDR, 0x0C); DUE_API_AT(Usart, US_IMR, 0x10); DUE_API_AT(Usart, US_CSR, 0x14);
DUE_API_AT(Usart, US_RHR, 0x18); DUE_API_AT(Usart, US_THR, 0x1C); DUE_API_AT(Usart, US_BRGR, 0x20);
DUE_API_AT(Usart, US_RTOR, 0x24); DUE_API_AT(Usart, US_TTGR, 0x28); DUE_API_AT(Usart, US_FIDI, 0x40);
DUE_API_AT(Usart, US_MAN, 0x50); DUE_API_AT(Usart, US_WPMR, 0xE4); DUE_API_AT(Usart, US_RPR, 0x100);
DUE_API_AT(Usart, US_RCR, 0x104); DUE_API_AT(Usart, US_TPR, 0x108); DUE_API_AT(Usart, US_TCR, 0x10C);
DUE_API_AT(Usart, US_RNPR, 0x110); DUE_API_AT(Usart, US_RNCR, 0x114); DUE_API_AT(Usart, US_TNPR, 0x118);
DUE_API_AT(Usart, US_TNCR, 0x11C); DUE_API_AT(Usart, US_PTCR, 0x120); DUE_API_AT(Usart, US_PTSR, 0x124);
DUE_API_AT(TcChannel, TC_CCR, 0x00); DUE_API_AT(TcChannel, TC_CMR, 0x04); DUE_API_AT(TcChannel, TC_CV, 0x10);
DUE_API_AT(TcChannel, TC_RA, 0x14); DUE_API_AT(TcChannel, TC_RC, 0x1C); DUE_API_AT(TcChannel, TC_SR, 0x20);
DUE_API_AT(TcChannel, TC_IER, 0x24); DUE_API_AT(TcChannel, TC_IDR, 0x28); DUE_API_AT(TcChannel, TC_IMR, 0x2C);
static_assert(sizeof(TcChannel) == 0x40, "a TC channel is 0x40 bytes");
DUE_API_AT(Tc, TC_CHANNEL[1], 0x40); DUE_API_AT(Tc, TC_CHANNEL[2], 0x80); DUE_API_AT(Tc, TC_BCR, 0xC0);
DUE_API_AT(Tc, TC_BMR, 0xC4); DUE_API_AT(Tc, TC_FMR, 0xD8); DUE_API_AT(Tc, TC_WPMR, 0xE4);
DUE_API_AT(Trng, TRNG_CR, 0x00); DUE_API_AT(Trng, TRNG_IER, 0x10); DUE_API_AT(Trng, TRNG_IDR, 0x14);
DUE_API_AT(Trng, TRNG_IMR, 0x18); DUE_API_AT(Trng, TRNG_ISR, 0x1C); DUE_API_AT(Trng, TRNG_ODATA, 0x50);
DUE_API_AT(Rstc, RSTC_CR, 0x00); DUE_API_AT(Rstc, RSTC_SR, 0x04); DUE_API_AT(Rstc, RSTC_MR, 0x08);
DUE_API_AT(Pio, PIO_PER, 0x00); DUE_API_AT(Pio, PIO_PSR, 0x08); DUE_API_AT(Pio, PIO_OER, 0x10);
DUE_API_AT(Pio, PIO_IFER, 0x20); DUE_API_AT(Pio, PIO_SODR, 0x30); DUE_API_AT(Pio, PIO_CODR, 0x34);
DUE_API_AT(Pio, PIO_ODSR, 0x38); DUE_API_AT(Pio, PIO_PDSR, 0x3C); DUE_API_AT(Pio, PIO_IER, 0x40);
DUE_API_AT(Pio, PIO_MDER, 0x50); DUE_API_AT(Pio, PIO_PUDR, 0x60); DUE_API_AT(Pio, PIO_ABSR, 0x70);
DUE_API_AT(Pio, PIO_SCIFSR, 0x80); DUE_API_AT(Pio, PIO_OWER, 0xA0); DUE_API_AT(Pio, PIO_AIMER, 0xB0);
DUE_API_AT(Pio, PIO_ESR, 0xC0); DUE_API_AT(Pio, PIO_FELLSR, 0xD0); DUE_API_AT(Pio, PIO_LOCKSR, 0xE0);
DUE_API_AT(Pio, PIO_WPMR, 0xE4); DUE_API_AT(Pio, PIO_WPSR, 0xE8);
DUE_API_AT(SCB_Type, ICSR, 0x04); DUE_API_AT(SCB_Type, CCR, 0x14);
static_assert(sizeof(Pio) == 0xEC, "Pio ends after PIO_WPSR");
static_assert(sizeof(Usart) == 0x128, "Usart ends after US_PTSR");
// arm-none-eabi enums are as small as their values allow (one byte here), as in the core
DUE_API_AT(PinDescription, pPort, 0); DUE_API_AT(PinDescription, ulPin, 4); DUE_API_AT(PinDescription, ulPinType, 12);
DUE_API_AT(PinDescription, ulPinConfiguration, 16); DUE_API_AT(PinDescription, ulPinAttribute, 20);
DUE_API_AT(PinDescription, ulAnalogChannel, 24); DUE_API_AT(PinDescription, ulTCChannel, 27);
static_assert(sizeof(PinDescription) == 28, "PinDescription has the core's ten fields");
#undef DUE_API_AT
#endif
extern void setup(void);
extern void loop(void);
extern uint32_t millis(void);
extern uint32_t micros(void);
extern void pinMode(uint32_t dwPin, uint32_t dwMode);
extern void digitalWrite(uint32_t dwPin, uint32_t dwVal);
extern int digitalRead(uint32_t ulPin);
void TC5_Handler(void);
#ifdef __cplusplus
}
class Print { public: virtual ~Print() {} virtual size_t write(uint8_t) = 0; virtual size_t write(const uint8_t *buffer, size_t size); int getWriteError(); };
class Stream : public Print { public: virtual int available() = 0; virtual int read() = 0; virtual int peek() = 0; virtual void flush() = 0; protected: unsigned long _timeout; };
class HardwareSerial : public Stream { };
class UARTClass : public HardwareSerial {
 public:
  void begin(const uint32_t dwBaudRate); int available(void); int availableForWrite(void); int peek(void); int read(void); void flush(void);
  size_t write(const uint8_t c); using Print::write; void setInterruptPriority(uint32_t priority);
};
extern UARTClass Serial;
void watchdogEnable (uint32_t timeout);
void watchdogDisable (void);
void watchdogReset (void);
void watchdogSetup (void);
class IPAddress { public: uint8_t& operator[](int index); uint8_t operator[](int index) const; };
class Client : public Stream {};
#endif
#endif

// Compile-time tunables of the Arduino Due board layer: pins, interrupt
// priorities, buffer sizes, time-outs. Each may be overridden with -D.
// Portable: no Arduino include, so the native tests can read it too.
#ifndef DUE_CONFIG_H
#define DUE_CONFIG_H

// --- pins (docs/hardware.md): the WiFi shield owns 4, 7 and 10
#define DUE_SD_SELECT_PIN 4     // SD card chip select on the WiFi shield
#define DUE_WIFI_SELECT_PIN 10  // HDG104 chip select: held high while the card is used
#define DUE_WIFI_READY_PIN 7    // shield handshake: low = ready for a command
// Optional scope pin, high while the control interrupt runs (-DDUE_CYCLE_PIN=22).
#ifndef DUE_CYCLE_PIN
#define DUE_CYCLE_PIN -1
#endif

// --- the console on the programming port (UART, `Serial`)
#ifndef DUE_CONSOLE_BAUD
#define DUE_CONSOLE_BAUD 115200
#endif
// Bytes the console pump can hold for loop(): 90 ms of a full-rate
// console at 115200 baud; beyond that bytes are dropped (and counted).
#ifndef DUE_CONSOLE_QUEUE
#define DUE_CONSOLE_QUEUE 1024
#endif
// --- the servo bus on USART0 (Serial1 pins), driven through its PDC channel
// Receive buffer: every reply of one exchange must fit between two polls
// (4 full control-table reads of 148 bytes are about 640 bytes).
#ifndef DUE_BUS_RX_BYTES
#define DUE_BUS_RX_BYTES 1024
#endif
// Two transmit slots (current + next PDC buffer), one packet each.
#ifndef DUE_BUS_TX_SLOT
#define DUE_BUS_TX_SLOT 256
#endif
// Largest baud error accepted from the fractional divisor, parts per million
// (a UART pair tolerates about 3 % in total; keep our side under 2 %).
#ifndef DUE_BAUD_MAX_ERROR_PPM
#define DUE_BAUD_MAX_ERROR_PPM 20000
#endif
// Extra reply time beyond the wire time: the PDC has no latency, this covers
// the servo's own turnaround beyond its Return Delay Time.
#ifndef DUE_BUS_MARGIN_US
#define DUE_BUS_MARGIN_US 300
#endif

// --- interrupt priorities (0 = most urgent; the SAM3X has 4 priority bits).
// The bus has no interrupt at all (PDC), the console UART must not lose a
// byte while the control cycle runs, SysTick must keep millis()/micros()
// right inside the control interrupt, the console's bytes are taken (and
// scanned for `stop`) below the control cycle but above loop(), which may be
// stuck in a WiFi or card call; USB (native port, unused) comes last.
#define DUE_PRIO_CONSOLE_UART 1
#define DUE_PRIO_SYSTICK 2
#define DUE_PRIO_CONTROL 4
#define DUE_PRIO_CONSOLE_PUMP 6  // PendSV
#define DUE_PRIO_USB 8

// --- the control timer: TC1 channel 2 (TC5), clocked at MCK/2 = 42 MHz
#define DUE_CONTROL_MIN_PERIOD_US 100
#define DUE_CONTROL_MAX_PERIOD_US 1000000

// --- the hardware watchdog: longer than the longest legitimate WiFi call
// (WiFiClient::write may poll the shield for 2.5 s), short enough that a hung
// SPI handshake resets the board soon.
#ifndef DUE_WATCHDOG_MS
#define DUE_WATCHDOG_MS 4000
#endif

// --- the card
#define DUE_FS_HANDLES 4        // open files at once (one of them may write)
#define DUE_FS_READ_CHUNK 16384 // the SD library counts bytes in 16 bits

// --- WiFi and TCP
#ifndef DUE_WIFI_POLL_MS
#define DUE_WIFI_POLL_MS 500          // join progress is asked this often
#endif
#ifndef DUE_WIFI_JOIN_TIMEOUT_MS
#define DUE_WIFI_JOIN_TIMEOUT_MS 30000  // a join not done by then is retried
#endif
#ifndef DUE_WIFI_LINK_CHECK_MS
#define DUE_WIFI_LINK_CHECK_MS 2000   // while up: is the network still there?
#endif
#ifndef DUE_WIFI_RETRY_MIN_MS
#define DUE_WIFI_RETRY_MIN_MS 2000    // first back-off after a failed join or a drop
#endif
#ifndef DUE_WIFI_RETRY_MAX_MS
#define DUE_WIFI_RETRY_MAX_MS 60000
#endif
#ifndef DUE_WIFI_SHIELD_WAIT_MS
#define DUE_WIFI_SHIELD_WAIT_MS 10000 // handshake never low this long: no shield
#endif
#define DUE_TCP_POLL_MS 100           // accept / connection state asked this often
#define DUE_TCP_READ_BURST 64         // bytes fetched from the shield per read()
// Bytes fetched from the shield in one loop() call, all sessions together: each costs a whole
// SPI command (GET_DATA, about 70 us on the virtual Due, more with the SPI clock), so an upload
// read without a bound kept one loop() call busy 68 ms; 128 keeps it near 10 ms.
#ifndef DUE_TCP_READ_PER_LOOP
#define DUE_TCP_READ_PER_LOOP 128
#endif
#define DUE_TCP_WRITE_CHUNK 256       // bytes per WiFiClient write (each may block)

// --- entropy: the TRNG has a word every 84 clocks; give up after this many polls
#define DUE_TRNG_SPINS 2000

#endif

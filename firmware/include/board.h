/*
 * board.h: the board's behaviour on the link, in plain C without hardware access: modes, faults,
 * the link watchdog, telemetry and every PC -> board message of docs/SERIAL.md (version 1). The
 * firmware's main loop feeds it the UART's bytes and its 1 kHz tick the sampled inputs; the host
 * build (hil/) drives the same code with frames encoded by delta-core.
 *
 * Two contexts share this state on the AVR: the tick (board_tick, in the timer interrupt) and the
 * main loop (board_rx, board_service). The main loop never runs while the tick does, so the tick
 * reads and writes freely; the main loop changes what the tick reads inside BOARD_ATOMIC sections.
 */
#ifndef DELTA_BOARD_H
#define DELTA_BOARD_H

#include <stdint.h>

#include "control.h"
#include "delta_link.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Firmware version reported in HelloReply (major·256 + minor). */
#define BOARD_FIRMWARE_VERSION 0x0100u
/* The loop rate; T = 1 ms. */
#define BOARD_LOOP_HZ 1000u
#define BOARD_JOINTS 3u

/* What the tick samples, with interrupts off, at its start. */
typedef struct {
    int32_t counts[3];      /* encoder counts */
    uint16_t adc[3];        /* latest 10-bit ADC reading per current sensor */
    uint8_t adc_valid;      /* nonzero once every channel has been converted */
    uint8_t encoder_errors; /* bit j: joint j's encoder made an impossible step since last tick */
    uint8_t rx_overrun;     /* nonzero: the UART lost a byte since last tick */
    uint8_t loop_overrun;   /* nonzero: the previous tick ran into this one */
} board_inputs;

/* Identity and abilities, fixed at boot. */
typedef struct {
    uint32_t board_id;
    uint16_t capabilities; /* DL_CAP_* */
    uint8_t reset_cause;   /* MCUSR at boot */
} board_identity;

/* Starts the board at power-on: Idle, nothing configured, fault RESET latched. */
void board_init(const board_identity *id);

/* The tick's inputs, written by the timer interrupt (interrupts off) just before board_tick(),
 * and the PWM board_tick() leaves for the H-bridges (signed; 0 = bridge off). Globals, not
 * arguments: the 8-bit AVR reaches them with direct loads and stores, and the tick is the one
 * place that writes them. */
extern board_inputs board_in;
extern int16_t board_pwm[3];

/* One 1 kHz tick: faults, the watchdog, the PWM for the mode in force, status, telemetry due.
 * Returns whether the status LED is lit this tick (steady while driving, 1 Hz blink idle, 8 Hz
 * blink with faults latched). */
uint8_t board_tick(void);

/* One received byte (main loop). A completed frame is handled at once; its answer is written. */
void board_rx(uint8_t byte);

/* One whole received frame, COBS-encoded, without its delimiter (main loop): what board_rx does
 * at a delimiter, for a firmware whose UART interrupt collects frames itself. Decodes in place. */
void board_rx_frame(uint8_t *encoded, uint8_t len);

/* Frames lost before they reached board_rx_frame (oversize), counted in Telemetry.rx_errors. */
void board_rx_dropped(uint8_t frames);

/* Main loop: sends what the tick left to send (Fault, Telemetry). */
void board_service(void);

/* Nonzero while board_service has something to send; board_due is the same as a variable, for
 * the main loop's check before it sleeps (a load instead of a call, at every wake-up). */
uint8_t board_pending(void);
extern volatile uint8_t board_due;

/* ---- What the platform provides (main.c on the AVR, hil/ on the host) ----------------------- */

/* Queues one encoded frame for the UART; returns nonzero if it was taken whole, 0 if there was no
 * room (`must` nonzero: wait for room, for answers that must not be lost). */
uint8_t board_port_write(const uint8_t *bytes, uint8_t len, uint8_t must);
/* Zeroes every PWM output now (EStop does not wait for the next tick). */
void board_port_pwm_off(void);
/* Sets the encoder counts of the joints in mask, atomically with respect to the encoder ISRs. */
void board_port_set_counts(const int32_t counts[3], uint8_t mask);
/* The board clock now, µs since boot (wraps). */
uint32_t board_port_time_us(void);
/* Critical sections of the main loop against the tick (cli/sei on the AVR). */
void board_port_lock(void);
void board_port_unlock(void);

/* ---- Read-only views, for the host tests ------------------------------------------------------ */

uint8_t board_mode(void);
uint16_t board_faults(void);
uint16_t board_status(void);

#ifdef __cplusplus
}
#endif

#endif /* DELTA_BOARD_H */

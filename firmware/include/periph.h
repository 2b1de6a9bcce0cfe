/*
 * periph.h: the ATmega2560's peripherals as the board uses them (docs/FIRMWARE.md has the pin map
 * and the timer, PWM and ADC setup). AVR only; everything the control and the protocol need goes
 * through board.h.
 */
#ifndef DELTA_PERIPH_H
#define DELTA_PERIPH_H

#include <stdint.h>

/* Pins, timers, ADC, UART and encoder interrupts; the tick starts with the first sei(). */
void periph_init(void);

/* Takes the oldest received frame out of the receive ring into buf (COBS-encoded, without its
 * delimiter) and returns its length; 0 if none waits or it was empty (0x00 0x00). *oversize:
 * frames dropped for length since the last call (this one, if longer than cap, and noise that
 * filled the ring without a delimiter). */
uint8_t periph_uart_frame(uint8_t *buf, uint8_t cap, uint8_t *oversize);
/* Nonzero if a received frame waits; periph_rx_due is the same as a variable (set by the receive
 * interrupt, cleared by periph_uart_frame when none is left), for the main loop's check before it
 * sleeps. */
uint8_t periph_uart_pending(void);
extern volatile uint8_t periph_rx_due;
/* Queues len bytes for sending, all or none; with `must`, waits for room. Nonzero if queued. */
uint8_t periph_uart_write(const uint8_t *bytes, uint8_t len, uint8_t must);

/* Zeroes every bridge now: PWM outputs disconnected, direction pins low. */
void periph_pwm_off(void);
/* Sets the counts of the encoders in mask. */
void periph_set_counts(const int32_t counts[3], uint8_t mask);
/* The board clock, µs since boot (wraps). */
uint32_t periph_time_us(void);
/* Holds the 1 kHz tick back (its interrupt masked; a compare that comes meanwhile runs at
 * periph_tick_release) while every other interrupt runs on: the main loop's critical sections
 * against the tick. Main loop only, not nested. */
void periph_tick_hold(void);
void periph_tick_release(void);

#endif /* DELTA_PERIPH_H */

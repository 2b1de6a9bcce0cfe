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

/* The next received byte, or -1 if none is waiting. */
int16_t periph_uart_getc(void);
/* Nonzero if a received byte is waiting. */
uint8_t periph_uart_available(void);
/* Queues len bytes for sending, all or none; with `must`, waits for room. Nonzero if queued. */
uint8_t periph_uart_write(const uint8_t *bytes, uint8_t len, uint8_t must);

/* Zeroes every bridge now: PWM outputs disconnected, direction pins low. */
void periph_pwm_off(void);
/* Sets the counts of the encoders in mask. */
void periph_set_counts(const int32_t counts[3], uint8_t mask);
/* The board clock, µs since boot (wraps). */
uint32_t periph_time_us(void);

#endif /* DELTA_PERIPH_H */

/*
 * host_port.c: the platform functions of firmware/include/board.h for a host build, so that
 * board.c, control.c and delta_link.c run unchanged in tests: frames the board writes collect in
 * a buffer the test takes, SetEncoders and the immediate PWM-off of EStop are recorded, and the
 * clock is whatever the test sets. One board per process (board.c keeps its state in a static):
 * the Rust side serialises access.
 */
#include <stddef.h>
#include <string.h>

#include "board.h"
#include "control.h"

#define HOST_OUT 4096u

static uint8_t out[HOST_OUT];
static size_t out_len;
static uint32_t now_us;
static int32_t set_counts[3];
static uint8_t set_mask;
static uint32_t pwm_off_calls;

uint8_t board_port_write(const uint8_t *bytes, uint8_t len, uint8_t must)
{
    (void)must;
    if (out_len + len > HOST_OUT) {
        return 0;
    }
    memcpy(out + out_len, bytes, len);
    out_len += len;
    return 1;
}

void board_port_pwm_off(void)
{
    pwm_off_calls++;
}

void board_port_set_counts(const int32_t counts[3], uint8_t mask)
{
    for (uint8_t j = 0; j < 3; j++) {
        if (mask & (1u << j)) {
            set_counts[j] = counts[j];
        }
    }
    set_mask |= mask;
}

uint32_t board_port_time_us(void)
{
    return now_us;
}

void board_port_lock(void) {}
void board_port_unlock(void) {}

/* ---- For the tests ------------------------------------------------------------------------- */

/* A tick with these inputs, as the timer interrupt runs it; returns the LED state. */
uint8_t host_tick(const board_inputs *in, int16_t pwm_out[3])
{
    board_in = *in;
    uint8_t led = board_tick();
    for (uint8_t j = 0; j < 3; j++) {
        pwm_out[j] = board_pwm[j];
    }
    return led;
}

size_t host_take_output(uint8_t *dst, size_t cap)
{
    size_t n = out_len < cap ? out_len : cap;
    memcpy(dst, out, n);
    memmove(out, out + n, out_len - n);
    out_len -= n;
    return n;
}

void host_set_time_us(uint32_t t)
{
    now_us = t;
}

uint8_t host_set_counts(int32_t counts[3])
{
    memcpy(counts, set_counts, sizeof set_counts);
    uint8_t m = set_mask;
    set_mask = 0;
    return m;
}

uint32_t host_pwm_off_calls(void)
{
    return pwm_off_calls;
}

/* Struct sizes, so the Rust mirrors can check their layout. */
size_t host_sizeof_dc_params(void) { return sizeof(dc_params); }
size_t host_sizeof_dc_joint(void) { return sizeof(dc_joint); }
size_t host_sizeof_dc_setpoint(void) { return sizeof(dc_setpoint); }
size_t host_sizeof_board_inputs(void) { return sizeof(board_inputs); }
size_t host_sizeof_board_identity(void) { return sizeof(board_identity); }

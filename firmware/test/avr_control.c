/*
 * avr_control.c: control.c as avr-gcc builds it, driven over UART0 by a host test
 * (hil/tests/control_avr.rs runs it in simavr and compares every answer with control.c built for
 * the host): the same integers from both compilers, inline MUL/MULSU multiply included.
 *
 * Records in (little-endian), polled UART, no interrupts:
 *   'P' dc_params fields in control.h order (pwm_max, dead_band, kp[3], ki[3], kd[3], d_alpha,
 *       c_alpha, limiter, margin, overcurrent, zero[3]: u16 each; compliance u8;
 *       as_printed u8) -> 'p'
 *   'R' j                        -> 'r'                      dc_reset
 *   'A' j pwm:i16                -> 'a'                      dc_adopt
 *   'C' j adc:u16                -> 'c' over:u8 state        dc_current
 *   'D' j scale:u32 n:i32 target:i32 ff:i16 ie:i16 limit:u8 -> 'd' pwm:i16 state   dc_pid
 *   'T' scale:u32 (adc:u16 n:i32 target:i32 ff:i16 ie:i16 limit:u8) x 3
 *                                -> 't' over:u8 (pwm:i16) x 3 state x 3   dc_current3, dc_pid3
 *                                   (the forms the firmware's tick calls)
 * state = acc:i32 n_prev:i32 e_prev:i16 v:i16 i_f:i16 e_sum:i16 flags:u8 (17 bytes).
 */
#include <avr/io.h>
#include <stdint.h>

#include "control.h"

static uint8_t rx(void)
{
    while (!(UCSR0A & _BV(RXC0))) {
    }
    return UDR0;
}

static void tx(uint8_t b)
{
    while (!(UCSR0A & _BV(UDRE0))) {
    }
    UDR0 = b;
}

static uint16_t rx16(void)
{
    uint16_t lo = rx();
    return (uint16_t)(lo | ((uint16_t)rx() << 8));
}

static uint32_t rx32(void)
{
    uint32_t lo = rx16();
    return lo | ((uint32_t)rx16() << 16);
}

static void tx16(uint16_t v)
{
    tx((uint8_t)v);
    tx((uint8_t)(v >> 8));
}

static void tx32(uint32_t v)
{
    tx16((uint16_t)v);
    tx16((uint16_t)(v >> 16));
}

static void tx_state(const dc_joint *s)
{
    tx32((uint32_t)s->acc);
    tx32((uint32_t)s->n_prev);
    tx16((uint16_t)s->e_prev);
    tx16((uint16_t)s->v);
    tx16((uint16_t)s->i_f);
    tx16((uint16_t)s->e_sum);
    tx(s->flags);
}

int main(void)
{
    UBRR0 = 0u; /* 2 Mbaud: the link's speed does not matter here, only how soon the test ends */
    UCSR0A = _BV(U2X0);
    UCSR0C = (uint8_t)(_BV(UCSZ01) | _BV(UCSZ00));
    UCSR0B = (uint8_t)(_BV(RXEN0) | _BV(TXEN0));

    static dc_params p;
    static dc_joint joint[3];
    for (uint8_t j = 0; j < 3; j++) {
        dc_reset(&joint[j]);
    }
    tx('!'); /* ready */
    for (;;) {
        uint8_t op = rx();
        if (op == 'P') {
            p.pwm_max = rx16();
            p.dead_band = rx16();
            for (uint8_t j = 0; j < 3; j++) {
                p.kp_q8[j] = rx16();
            }
            for (uint8_t j = 0; j < 3; j++) {
                p.ki_q16[j] = rx16();
            }
            for (uint8_t j = 0; j < 3; j++) {
                p.kd_q8[j] = rx16();
            }
            p.derivative_alpha_q16 = rx16();
            p.current_alpha_q16 = rx16();
            p.limiter_gain_q12 = rx16();
            p.margin_q4 = rx16();
            p.overcurrent_q4 = rx16();
            for (uint8_t j = 0; j < 3; j++) {
                p.adc_zero_q4[j] = rx16();
            }
            p.compliance = rx();
            p.as_printed = rx();
            tx('p');
            continue;
        }
        if (op == 'T') {
            uint32_t scale = rx32();
            uint16_t adc[3];
            int32_t n[3];
            dc_setpoint sp[3];
            for (uint8_t j = 0; j < 3; j++) {
                adc[j] = rx16();
                n[j] = (int32_t)rx32();
                sp[j].target = (int32_t)rx32();
                sp[j].ff = (int16_t)rx16();
                sp[j].ie = (int16_t)rx16();
                sp[j].limit = rx();
            }
            uint8_t over = dc_current3(joint, &p, adc);
            int16_t pwm[3];
            dc_pid3(joint, &p, n, sp, scale, pwm);
            tx('t');
            tx(over);
            for (uint8_t j = 0; j < 3; j++) {
                tx16((uint16_t)pwm[j]);
            }
            for (uint8_t j = 0; j < 3; j++) {
                tx_state(&joint[j]);
            }
            continue;
        }
        uint8_t j = (uint8_t)(rx() % 3u);
        dc_joint *s = &joint[j];
        if (op == 'R') {
            dc_reset(s);
            tx('r');
        } else if (op == 'A') {
            dc_adopt(s, (int16_t)rx16());
            tx('a');
        } else if (op == 'C') {
            uint16_t adc = rx16();
            uint8_t over = dc_current(s, &p, j, adc);
            tx('c');
            tx(over);
            tx_state(s);
        } else if (op == 'D') {
            uint32_t scale = rx32();
            int32_t n = (int32_t)rx32();
            dc_setpoint sp;
            sp.target = (int32_t)rx32();
            sp.ff = (int16_t)rx16();
            sp.ie = (int16_t)rx16();
            sp.limit = rx();
            int16_t pwm = dc_pid(s, &p, j, n, &sp, scale);
            tx('d');
            tx16((uint16_t)pwm);
            tx_state(s);
        } else {
            tx('?');
        }
    }
}

/*
 * control.c: the joint loop of docs/SERIAL.md section 9 (control.h says what each function does).
 *
 * Written for avr-gcc 5.4 -Os as much as for the host: every product is an unsigned 16-bit
 * coefficient times a signed 16-bit value, widened to 32 bits (`mul_us`), which avr-gcc turns into
 * one call of its __usmulhisi3 helper rather than a 32 x 32 multiply. Shifts of negative values are
 * written as multiplications (a left shift of a negative int is undefined in C); `>>` of a negative
 * value is an arithmetic shift (floor) on gcc and avr-gcc, as section 9 requires.
 */
#include "control.h"

#define SAT16 32767
/* Each PID term is saturated at +-1024 PWM in Q16: four times the output's range. */
#define TERM_MAX 67108864L
/* kp·de is Q8 before its shift to Q16: +-1024 PWM is 262144 in Q8. */
#define P_TERM_MAX_Q8 262143L
#define RATE_MAX 127

#ifdef __AVR__
/* k·x with the ATmega's MUL and MULSU (MULSU leaves bit 15 of its product in C: the SBC after it
 * sign-extends that partial product into the top byte, as in Atmel's AVR201 note). 21 cycles and
 * no call: a call into libgcc's helper would also make the compiler save registers around it, and
 * the loop forms five of these per joint per tick. MULSU takes r16..r23 only ("a"). */
static inline __attribute__((always_inline)) int32_t mul_us(uint16_t k, int16_t x)
{
    int32_t r;
    uint8_t zero;
    __asm__("clr   %[z]\n\t"
            "mulsu %B[x], %B[k]\n\t"
            "mov   %C[r], r0\n\t"
            "mov   %D[r], r1\n\t"
            "mul   %A[k], %A[x]\n\t"
            "mov   %A[r], r0\n\t"
            "mov   %B[r], r1\n\t"
            "mul   %B[k], %A[x]\n\t"
            "add   %B[r], r0\n\t"
            "adc   %C[r], r1\n\t"
            "adc   %D[r], %[z]\n\t"
            "mulsu %B[x], %A[k]\n\t"
            "sbc   %D[r], %[z]\n\t"
            "add   %B[r], r0\n\t"
            "adc   %C[r], r1\n\t"
            "adc   %D[r], %[z]\n\t"
            "clr   r1"
            : [r] "=&r"(r), [z] "=&r"(zero)
            : [k] "a"(k), [x] "a"(x)
            : "r0");
    return r;
}
#else
static inline __attribute__((always_inline)) int32_t mul_us(uint16_t k, int16_t x)
{
    return (int32_t)k * (int32_t)x;
}
#endif

static inline __attribute__((always_inline)) int16_t sat16(int32_t x)
{
    if (x > SAT16) {
        return SAT16;
    }
    if (x < -SAT16) {
        return -SAT16;
    }
    return (int16_t)x;
}

static inline __attribute__((always_inline)) int32_t sat32(int32_t x, int32_t m)
{
    if (x > m) {
        return m;
    }
    if (x < -m) {
        return -m;
    }
    return x;
}

/* a − b saturated to +-32767, exact also where the 32-bit difference would overflow. */
static inline __attribute__((always_inline)) int16_t diff_sat16(int32_t a, int32_t b)
{
    int32_t d;
    if (__builtin_sub_overflow(a, b, &d)) {
        return a < 0 ? -SAT16 : SAT16;
    }
    return sat16(d);
}

/* (alpha·x + 1/2) >> 16: a Q0.16 coefficient times a value, rounded to the value's own unit. */
static inline __attribute__((always_inline)) int16_t scale_q16(uint16_t alpha, int16_t x)
{
    return (int16_t)((mul_us(alpha, x) + 32768L) >> 16);
}

void dc_reset(dc_joint *s)
{
    s->acc = 0;
    s->n_prev = 0;
    s->e_prev = 0;
    s->v = 0;
    s->i_f = 0;
    s->e_sum = 0;
    s->flags = 0;
}

void dc_adopt(dc_joint *s, int16_t pwm)
{
    s->acc = (int32_t)pwm * 65536L;
    s->n_prev = 0;
    s->e_prev = 0;
    s->e_sum = 0;
    s->v = 0;
    s->flags &= (uint8_t)DC_CUR_STARTED;
}

static inline __attribute__((always_inline)) uint8_t current_body(dc_joint *s,
                                                                    const dc_params *p,
                                                                    uint8_t joint, uint16_t adc)
{
    if (adc > 1023u) {
        adc = 1023u;
    }
    /* Step 1: i = (adc << 4) − adc_zero_q4, both within 0..=16368. */
    int16_t i = (int16_t)((int16_t)(adc << 4) - (int16_t)p->adc_zero_q4[joint]);
    if (s->flags & DC_CUR_STARTED) {
        /* sat(i − i_f, 32767) of section 9 in 16 bits: i and i_f (which stays between the
         * samples it has seen) are both within ±16368, so the difference cannot saturate. */
        s->i_f = (int16_t)(s->i_f + scale_q16(p->current_alpha_q16, (int16_t)(i - s->i_f)));
    } else {
        s->i_f = i;
        s->flags |= DC_CUR_STARTED;
    }
    int16_t mag = s->i_f < 0 ? (int16_t)-s->i_f : s->i_f;
    return (uint16_t)mag > p->overcurrent_q4;
}

/* `printed` is a constant at every call: the velocity form's bodies (the three the tick inlines)
 * carry no trace of the as-printed form, which runs out of line (pid_printed) in its own copy. */
static inline __attribute__((always_inline)) int16_t pid_body(dc_joint *s, const dc_params *p,
                                                               uint8_t joint, int32_t n,
                                                               const dc_setpoint *sp,
                                                               uint32_t ff_scale,
                                                               uint8_t printed)
{
    /* Step 2: error, the measured rate through its filter, and their changes. */
    int16_t e = diff_sat16(sp->target, n);
    int16_t dn = 0, de = 0;
    if (s->flags & DC_PID_STARTED) {
        dn = diff_sat16(n, s->n_prev);
        if (dn > RATE_MAX) {
            dn = RATE_MAX;
        } else if (dn < -RATE_MAX) {
            dn = -RATE_MAX;
        }
        de = sat16((int32_t)e - s->e_prev);
    }
    int16_t v = s->v;
    int16_t v_new = (int16_t)(v + scale_q16(p->derivative_alpha_q16,
                                            sat16((int32_t)dn * 256L - v)));
    /* sat(v' − v, 32767) needs no clamp: |v' − v| <= |sat((dn << 8) − v)| <= 32767. */
    int16_t dv = (int16_t)(v_new - v);

    /* Step 3: eq. 11's increment. Eq. 12's dead band pauses the integral only: P and D are
     * differences and keep acting inside it (skipping them too ratchets the output by kp at
     * every crossing of the band). As printed, the increment is the terms themselves and the
     * band holds the whole PWM. */
    int32_t inc = 0;
    uint16_t mag_e = (uint16_t)(e < 0 ? -e : e);
    if (printed) {
        /* Eq. 11 as printed (dc_params.as_printed): kp·e + ki·sum(e) + kd·de; the band holds
         * the whole PWM. */
        int16_t e_sum = sat16((int32_t)s->e_sum + e);
        s->e_sum = e_sum;
        if (mag_e >= p->dead_band) {
            inc = sat32(mul_us(p->kp_q8[joint], e), P_TERM_MAX_Q8) * 256L
                + sat32(mul_us(p->ki_q16[joint], e_sum), TERM_MAX)
                + sat32(mul_us(p->kd_q8[joint], de), P_TERM_MAX_Q8) * 256L;
        }
    } else {
        inc = sat32(mul_us(p->kp_q8[joint], de), P_TERM_MAX_Q8) * 256L
            - sat32(mul_us(p->kd_q8[joint], dv), TERM_MAX);
        if (mag_e >= p->dead_band) {
            inc += sat32(mul_us(p->ki_q16[joint], e), TERM_MAX);
        }
    }

    /* Step 4: the current limit pauses the PID while the current is outside expected ± margin
     * and the PID would push it further out; it steps the PWM back towards the band instead. */
    int32_t dev = (int32_t)s->i_f - sp->ie;
    int32_t margin = (int32_t)p->margin_q4;
    uint8_t limiting = 0;
    if (p->compliance && sp->limit && inc != 0) {
        /* The step back is saturated like the PID's terms (±1024 PWM): unsaturated, a large
         * gain times a large excess would overflow int32 once added to acc. */
        if (dev > margin && inc > 0) {
            limiting = 1;
            s->acc -= sat32(mul_us(p->limiter_gain_q12, sat16(dev - margin)), TERM_MAX);
        } else if (dev < -margin && inc < 0) {
            limiting = 1;
            s->acc -= sat32(mul_us(p->limiter_gain_q12, sat16(dev + margin)), TERM_MAX);
        }
    }
    if (limiting) {
        s->flags |= DC_LIMITING;
    } else {
        s->flags &= (uint8_t)~DC_LIMITING;
        s->acc += inc;
    }

    /* Step 5: anti-windup: acc plus the feedforward applied stays within ±pwm_max (the PWM is
     * the integrator). The feedforward applied is ff times the soft start's share of it, in
     * Q16: all of it once the ramp after a reset is over. */
    int16_t ff = sp->ff;
    int32_t ffa = ff_scale >= DC_FF_FULL ? (int32_t)ff * 65536L : mul_us((uint16_t)ff_scale, ff);
    int16_t pwm_max = (int16_t)p->pwm_max;
    int32_t full = (int32_t)pwm_max * 65536L;
    int32_t hi = full - ffa;
    int32_t lo = -full - ffa;
    int32_t acc = s->acc;
    if (acc > hi) {
        acc = hi;
    } else if (acc < lo) {
        acc = lo;
    }
    s->acc = acc;

    /* Step 6: the output, rounded to whole PWM; the feedforward is added, not absorbed. With
     * |ff| <= pwm_max (the board refuses other setpoints) step 5 keeps it within ±pwm_max
     * already; the clamp holds it there even if a Config has since lowered pwm_max below |ff|. */
    int16_t pwm = (int16_t)((acc + ffa + 32768L) >> 16);
    if (pwm > pwm_max) {
        pwm = pwm_max;
    } else if (pwm < -pwm_max) {
        pwm = (int16_t)-pwm_max;
    }

    /* Step 7. */
    s->e_prev = e;
    s->n_prev = n;
    s->v = v_new;
    s->flags |= DC_PID_STARTED;
    return pwm;
}

/* The public functions, and the three-joint forms the firmware's tick calls: the same bodies
 * inlined with a constant joint, so the AVR saves its registers once a tick, not once a joint. */

uint8_t dc_current(dc_joint *s, const dc_params *p, uint8_t joint, uint16_t adc)
{
    return current_body(s, p, joint, adc);
}

/* The as-printed form, out of line: the rare path, one copy of flash for all three joints. */
static __attribute__((noinline)) int16_t pid_printed(dc_joint *s, const dc_params *p,
                                                     uint8_t joint, int32_t n,
                                                     const dc_setpoint *sp, uint32_t ff_scale)
{
    return pid_body(s, p, joint, n, sp, ff_scale, 1);
}

int16_t dc_pid(dc_joint *s, const dc_params *p, uint8_t joint, int32_t n, const dc_setpoint *sp,
               uint32_t ff_scale)
{
    if (p->as_printed) {
        return pid_printed(s, p, joint, n, sp, ff_scale);
    }
    return pid_body(s, p, joint, n, sp, ff_scale, 0);
}

uint32_t dc_ramp(uint32_t ff_scale, uint16_t step)
{
    uint32_t next = ff_scale + step;
    return next > DC_FF_FULL ? DC_FF_FULL : next;
}

uint8_t dc_current3(dc_joint s[3], const dc_params *p, const uint16_t adc[3])
{
    uint8_t over = current_body(&s[0], p, 0, adc[0]);
    over |= (uint8_t)(current_body(&s[1], p, 1, adc[1]) << 1);
    over |= (uint8_t)(current_body(&s[2], p, 2, adc[2]) << 2);
    return over;
}

void dc_pid3(dc_joint s[3], const dc_params *p, const int32_t n[3], const dc_setpoint sp[3],
             uint32_t ff_scale, int16_t pwm[3])
{
    if (p->as_printed) {
        for (uint8_t j = 0; j < 3; j++) {
            pwm[j] = pid_printed(&s[j], p, j, n[j], &sp[j], ff_scale);
        }
        return;
    }
    pwm[0] = pid_body(&s[0], p, 0, n[0], &sp[0], ff_scale, 0);
    pwm[1] = pid_body(&s[1], p, 1, n[1], &sp[1], ff_scale, 0);
    pwm[2] = pid_body(&s[2], p, 2, n[2], &sp[2], ff_scale, 0);
}

/*
 * control.h: the board's joint loop in integers, exactly as docs/SERIAL.md section 9 specifies it:
 * the VCA paper's incremental PID on encoder counts (eq. 11, in velocity form), eq. 12's dead band,
 * the first-order current filter, and the current limit that pauses a joint's PID while the
 * measured current leaves the static model's expected current by more than a margin.
 *
 * Plain C11 with no hardware access: the firmware calls it from its 1 kHz tick, the host build
 * (hil/ compiles it with cc) runs it against delta-core's joint loop. Integers only, every product
 * a 16 x 16 -> 32 bit multiply (what the ATmega2560's 8 x 8 multiplier does cheapest), and no
 * intermediate can overflow int32 with the ranges below.
 *
 * The feedforward is *added* to the PID's output (pwm = sat(acc + ff)); `acc` holds the PID's
 * integrated output only. (A first draft of section 9 subtracted every feedforward change from
 * `acc`, "bumpless", which kept a varying feedforward from ever reaching the coil; see there.)
 * After a reset the feedforward ramps in (a soft start): dc_pid applies ff times a share of it,
 * `ff_scale` in Q16 (0 .. DC_FF_FULL), which the caller steps with dc_ramp once a tick. Eq. 12's
 * dead band pauses the integral only; P and D act inside it.
 */
#ifndef DELTA_CONTROL_H
#define DELTA_CONTROL_H

#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/* The loop's configuration, in the units of the Config message (section 9 gives the formats). */
typedef struct {
    uint16_t pwm_max;              /* 1..=255: largest |PWM| */
    uint16_t dead_band;            /* eq. 12: |error| < dead_band holds the PWM, counts */
    uint16_t kp_q8[3];             /* kp·256, PWM/count */
    uint16_t ki_q16[3];            /* ki·T·65536, PWM/count per tick */
    uint16_t kd_q8[3];             /* kd/T·256, PWM per count/tick */
    uint16_t derivative_alpha_q16; /* T/(T+tau_d)·65536: the encoder-rate filter */
    uint16_t current_alpha_q16;    /* T/(T+tau_i)·65536: the current filter (>= 1) */
    uint16_t limiter_gain_q12;     /* PWM stepped back per ADC count of excess, Q4.12 */
    uint16_t margin_q4;            /* current band half-width, ADC/16 */
    uint16_t overcurrent_q4;       /* |filtered current| above this: overcurrent, ADC/16 */
    uint16_t adc_zero_q4[3];       /* zero-current reading, ADC/16 */
    uint8_t compliance;            /* nonzero: the current limit may act (Config COMPLIANCE) */
    uint8_t as_printed;            /* nonzero: eq. 11 as printed (Config AS_PRINTED), see dc_pid */
} dc_params;

/* One tick's setpoint for one joint (from the last Setpoint message). */
typedef struct {
    int32_t target;  /* r: target count */
    int16_t ff;      /* feedforward PWM, |ff| <= pwm_max */
    int16_t ie;      /* expected current, ADC/16 from the zero */
    uint8_t limit;   /* nonzero: the current limit may act on this setpoint (Setpoint LIMIT) */
} dc_setpoint;

/* The whole feedforward (1.0 in Q16), and the soft start's step per tick at 1 kHz: the ramp of
 * delta-core's FEEDFORWARD_RAMP (0.2 s) as round(65536 · T / 0.2) = 328, so it takes 200 ticks. */
#define DC_FF_FULL 65536uL
#define DC_FF_RAMP_STEP_1KHZ 328u

/* Flags of dc_joint.flags. */
#define DC_PID_STARTED 0x01u /* the PID has run a tick since its reset: e_prev, n_prev are valid */
#define DC_CUR_STARTED 0x02u /* the current filter has a sample since its reset */
#define DC_LIMITING 0x04u    /* the current limit paused this joint's PID on the last tick */

/* One joint's state. dc_reset() clears it all (after a reset or an e-stop the loop starts from
 * nothing: acc, history and filters). */
typedef struct {
    int32_t acc;    /* the PID's output, PWM in Q16 (without the feedforward) */
    int32_t n_prev; /* last tick's count */
    int16_t e_prev; /* last tick's error, counts */
    int16_t v;      /* filtered encoder rate, counts/tick in Q8 */
    int16_t i_f;    /* filtered current, ADC/16 from the zero */
    int16_t e_sum;  /* eq. 11's sum of errors, counts, saturated (the as-printed form's) */
    uint8_t flags;  /* DC_* */
} dc_joint;

/* Clears the joint's PID history and its current filter. */
void dc_reset(dc_joint *s);

/* Clears the PID history only (the current filter runs on), and starts the PID from `pwm`: the PWM
 * applied when control passes to the loop (with no feedforward in force at that moment). */
void dc_adopt(dc_joint *s, int16_t pwm);

/* Section 9 step 1: one ADC sample into the current filter (adc is clamped to 0..=1023). Returns
 * nonzero when |i_f| > overcurrent_q4 (the caller raises fault OVERCURRENT). The first sample
 * after dc_reset() sets the filter to it. */
uint8_t dc_current(dc_joint *s, const dc_params *p, uint8_t joint, uint16_t adc);

/* Section 9 steps 2-7: one PID tick towards `sp` at count `n`, with the filtered current of the
 * last dc_current() and the share `ff_scale` (Q16, at most DC_FF_FULL) of the feedforward.
 * Returns the PWM to apply, within +-pwm_max; sets or clears DC_LIMITING. With p->as_printed the
 * increment is eq. 11 read literally, kp·e + ki·sum(e) + kd·de, and |e| < dead_band holds the
 * whole PWM (eq. 12 as printed); otherwise the velocity form kp·de + ki·e − kd·dv. */
int16_t dc_pid(dc_joint *s, const dc_params *p, uint8_t joint, int32_t n, const dc_setpoint *sp,
               uint32_t ff_scale);

/* The soft start's next share: ff_scale + step, at most DC_FF_FULL (step: DC_FF_RAMP_STEP_1KHZ). */
uint32_t dc_ramp(uint32_t ff_scale, uint16_t step);

/* dc_current for the three joints at once; bit j of the result: joint j's overcurrent. */
uint8_t dc_current3(dc_joint s[3], const dc_params *p, const uint16_t adc[3]);

/* dc_pid for the three joints at once (what the firmware's tick calls: one call, not three). */
void dc_pid3(dc_joint s[3], const dc_params *p, const int32_t n[3], const dc_setpoint sp[3],
             uint32_t ff_scale, int16_t pwm[3]);

#ifdef __cplusplus
}
#endif

#endif /* DELTA_CONTROL_H */

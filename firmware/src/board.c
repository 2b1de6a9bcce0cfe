/*
 * board.c: the board's side of the link protocol (docs/SERIAL.md, version 1) and its 1 kHz tick.
 * No hardware access: the platform functions of board.h reach the UART, the encoders and the
 * clock. board.h says which context runs what.
 */
#include "board.h"

#include <string.h>

board_inputs board_in;
int16_t board_pwm[3];
volatile uint8_t board_due;

/* Everything the board knows. `tick` fields are written by the tick only (the main loop may read
 * them under lock); the others by the main loop (under lock where the tick reads them). */
static struct {
    board_identity id;

    /* The configuration in force (main loop writes under lock, the tick reads). */
    dc_params params;
    uint16_t watchdog_ms;
    uint16_t telemetry_divisor;
    int32_t count_min[3];
    int32_t count_max[3];
    uint8_t configured;
    uint8_t encoders_set;

    /* Shared state. */
    uint8_t mode;
    uint16_t faults;
    uint16_t wd_age;          /* ticks since the last valid frame */
    dc_setpoint sp[3];        /* JointPid: the last Setpoint */
    uint32_t ff_scale;        /* JointPid: the soft start's share of the feedforward, Q16 */
    int16_t pwm_cmd[3];       /* Pwm: the last Pwm */
    dc_joint joints[3];

    /* Tick state. */
    uint32_t time_us;
    uint16_t ticks;           /* wraps; for the LED's blinking */
    int16_t pwm_applied[3];
    uint16_t status;
    uint16_t telemetry_count;

    /* Left by the tick for the main loop to send. */
    uint8_t telemetry_due;
    uint16_t fault_raised;
    uint8_t fault_joint;
    uint32_t fault_time_us;

    /* Main loop only. */
    dl_rx rx;
    uint16_t tx_seq;
    uint16_t last_rx_seq;
    uint8_t rx_errors;
} B;

static void set_default_config(void)
{
    dc_params *p = &B.params;
    memset(p, 0, sizeof *p);
    p->pwm_max = 255u;
    p->dead_band = 1u;
    p->derivative_alpha_q16 = 0xFFFFu;
    p->current_alpha_q16 = 0xFFFFu;
    p->overcurrent_q4 = DL_ADC_FULL_SCALE_Q4;
    for (uint8_t j = 0; j < 3; j++) {
        p->adc_zero_q4[j] = DL_NOMINAL_ADC_ZERO_Q4;
        B.count_min[j] = INT32_MIN;
        B.count_max[j] = INT32_MAX;
    }
    B.watchdog_ms = DL_DEFAULT_WATCHDOG_MS;
    B.telemetry_divisor = 1u;
}

void board_init(const board_identity *id)
{
    memset(&B, 0, sizeof B);
    B.id = *id;
    set_default_config();
    B.mode = DL_MODE_IDLE;
    B.faults = DL_FLT_RESET;
    for (uint8_t j = 0; j < 3; j++) {
        dc_reset(&B.joints[j]);
    }
    dl_rx_init(&B.rx);
}

uint8_t board_mode(void)
{
    return B.mode;
}

uint16_t board_faults(void)
{
    return B.faults;
}

uint16_t board_status(void)
{
    return B.status;
}

uint8_t board_pending(void)
{
    return board_due;
}

/* ---- Faults ----------------------------------------------------------------------------------- */

/* Latches `bits` (those not latched yet are "raised": a Fault frame reports them), and puts the
 * board in Idle with its coils off. Tick context, or the main loop under lock. */
static void raise_fault(uint16_t bits, uint8_t joint)
{
    uint16_t fresh = (uint16_t)(bits & (uint16_t)~B.faults);
    B.mode = DL_MODE_IDLE;
    if (!fresh) {
        return;
    }
    B.faults |= fresh;
    B.fault_raised |= fresh;
    board_due = 1;
    B.fault_joint = joint;
    B.fault_time_us = B.time_us;
}

/* ---- The tick ------------------------------------------------------------------------------- */

uint8_t board_tick(void)
{
    const board_inputs *in = &board_in;
    int16_t *pwm_out = board_pwm;
    B.time_us += 1000u;
    B.ticks++;
    if (B.wd_age < 0xFFFFu) {
        B.wd_age++;
    }

    if (in->loop_overrun) {
        raise_fault(DL_FLT_LOOP_OVERRUN, DL_NO_JOINT);
    }
    if (in->rx_overrun) {
        raise_fault(DL_FLT_RX_OVERRUN, DL_NO_JOINT);
    }
    /* Section 12: in a driving mode, nothing valid heard for watchdog_ms: coils off. */
    if (B.mode != DL_MODE_IDLE && B.wd_age > B.watchdog_ms) {
        raise_fault(DL_FLT_WATCHDOG, DL_NO_JOINT);
    }
    if (in->encoder_errors) {
        for (uint8_t j = 0; j < 3; j++) {
            if (in->encoder_errors & (1u << j)) {
                raise_fault(DL_FLT_ENCODER, j);
            }
        }
    }
    if (in->adc_valid) {
        /* The current filter runs in every mode: the overcurrent fault guards Pwm too. */
        uint8_t over = dc_current3(B.joints, &B.params, in->adc);
        uint8_t rail = 0;
        for (uint8_t j = 0; j < 3; j++) {
            uint16_t adc = in->adc[j];
            rail = (uint8_t)((rail << 1) | (adc == 0u || adc >= 1023u));
        }
        /* rail holds joint 0 in bit 2: both masks are rare, their loops rarer. */
        if (over | rail) {
            for (uint8_t j = 0; j < 3; j++) {
                if (rail & (4u >> j)) {
                    raise_fault(DL_FLT_ADC, j);
                }
                if (over & (1u << j)) {
                    raise_fault(DL_FLT_OVERCURRENT, j);
                }
            }
        }
    }

    /* Faults raised above have put the board in Idle already. */
    uint8_t mode = B.mode;
    uint16_t status = 0;
    int16_t pwm_max = (int16_t)B.params.pwm_max;
    if (mode == DL_MODE_JOINT_PID) {
        dc_pid3(B.joints, &B.params, in->counts, B.sp, B.ff_scale, pwm_out);
        B.ff_scale = dc_ramp(B.ff_scale, DC_FF_RAMP_STEP_1KHZ);
        for (uint8_t j = 0; j < 3; j++) {
            if (B.joints[j].flags & DC_LIMITING) {
                status |= (uint16_t)(DL_ST_LIMIT_0 << j);
            }
        }
    } else {
        for (uint8_t j = 0; j < 3; j++) {
            int16_t pwm = 0;
            if (mode == DL_MODE_PWM) {
                /* Checked against the pwm_max of its day; a later Config may have lowered it. */
                pwm = B.pwm_cmd[j];
                if (pwm > pwm_max) {
                    pwm = pwm_max;
                } else if (pwm < -pwm_max) {
                    pwm = (int16_t)-pwm_max;
                }
            }
            pwm_out[j] = pwm;
        }
    }
    for (uint8_t j = 0; j < 3; j++) {
        int16_t pwm = pwm_out[j];
        if (pwm == pwm_max || pwm == -pwm_max) {
            status |= (uint16_t)(DL_ST_SATURATED_0 << j);
        }
        B.pwm_applied[j] = pwm;
    }
    if (mode != DL_MODE_IDLE) {
        status |= DL_ST_ENABLED;
    }
    if (B.configured) {
        status |= DL_ST_CONFIGURED;
    }
    if (B.encoders_set) {
        status |= DL_ST_ENCODERS_SET;
    }
    B.status = status;

    /* The main loop builds the frame from this tick's values (board_service). */
    if (B.configured && ++B.telemetry_count >= B.telemetry_divisor) {
        B.telemetry_count = 0;
        B.telemetry_due = 1;
        board_due = 1;
    }

    uint16_t ms = B.ticks;
    if (B.faults) {
        return (uint8_t)((ms & 0x7Fu) < 0x40u);
    }
    return mode != DL_MODE_IDLE ? 1u : (uint8_t)((ms & 0x3FFu) < 0x200u);
}

/* ---- Sending ------------------------------------------------------------------------------- */

static uint8_t send(uint8_t type, const uint8_t *payload, uint8_t len, uint8_t must)
{
    uint8_t wire[DL_MAX_WIRE];
    size_t n = dl_frame_encode(type, B.tx_seq, payload, len, wire, sizeof wire);
    if (n == 0 || !board_port_write(wire, (uint8_t)n, must)) {
        return 0;
    }
    B.tx_seq++;
    return 1;
}

static void ack(const dl_frame *f)
{
    uint8_t p[DL_SIZE_ACK];
    dl_put_u16(p + DL_OFF_ACK_SEQ, f->seq);
    p[DL_OFF_ACK_MSG_TYPE] = f->type;
    send(DL_T_ACK, p, sizeof p, 1);
}

static void nack(const dl_frame *f, uint8_t reason, uint16_t detail)
{
    uint8_t p[DL_SIZE_NACK];
    dl_put_u16(p + DL_OFF_NACK_SEQ, f->seq);
    p[DL_OFF_NACK_MSG_TYPE] = f->type;
    p[DL_OFF_NACK_REASON] = reason;
    dl_put_u16(p + DL_OFF_NACK_DETAIL, detail);
    send(DL_T_NACK, p, sizeof p, 1);
}

static __attribute__((noinline)) void service(void)
{
    board_due = 0; /* first: a tick that makes more due meanwhile sets it again */
    if (B.fault_raised) {
        uint8_t p[DL_SIZE_FAULT];
        board_port_lock();
        dl_put_u32(p + DL_OFF_FAULT_BOARD_TIME_US, B.fault_time_us);
        dl_put_u16(p + DL_OFF_FAULT_LATCHED, B.faults);
        dl_put_u16(p + DL_OFF_FAULT_RAISED, B.fault_raised);
        p[DL_OFF_FAULT_JOINT] = B.fault_joint;
        B.fault_raised = 0;
        board_port_unlock();
        send(DL_T_FAULT, p, sizeof p, 1);
    }
    if (B.telemetry_due) {
        /* The values of the last tick, copied between two ticks; if this loop was held up past
         * the tick that made the frame due, they are a later tick's, with its board time. */
        uint8_t p[DL_SIZE_TELEMETRY];
        board_port_lock();
        dl_put_u32(p + DL_OFF_TELEMETRY_BOARD_TIME_US, B.time_us);
        for (uint8_t j = 0; j < 3; j++) {
            dl_put_i32(p + DL_OFF_TELEMETRY_COUNTS + 4u * j, board_in.counts[j]);
            dl_put_u16(p + DL_OFF_TELEMETRY_ADC + 2u * j, board_in.adc[j]);
            dl_put_i16(p + DL_OFF_TELEMETRY_PWM + 2u * j, B.pwm_applied[j]);
        }
        dl_put_u16(p + DL_OFF_TELEMETRY_STATUS, B.status);
        dl_put_u16(p + DL_OFF_TELEMETRY_FAULTS, B.faults);
        p[DL_OFF_TELEMETRY_MODE] = B.mode;
        B.telemetry_due = 0;
        board_port_unlock();
        dl_put_u16(p + DL_OFF_TELEMETRY_LAST_RX_SEQ, B.last_rx_seq);
        p[DL_OFF_TELEMETRY_RX_ERRORS] = B.rx_errors;
        /* No room: this sample is dropped; the next one is due in telemetry_divisor ticks. */
        send(DL_T_TELEMETRY, p, sizeof p, 0);
    }
}

void board_service(void)
{
    /* Called at every wake-up of the main loop: most find nothing to send. */
    if (board_due) {
        service();
    }
}

/* ---- Commands ------------------------------------------------------------------------------ */

static uint8_t out_of(int32_t v, int32_t lo, int32_t hi)
{
    return (uint8_t)(v < lo || v > hi);
}

static void on_hello(const dl_frame *f)
{
    board_port_lock();
    B.mode = DL_MODE_IDLE;
    board_port_unlock();
    uint8_t p[DL_SIZE_HELLO_REPLY];
    dl_put_u32(p + DL_OFF_HELLO_REPLY_NONCE, dl_get_u32(f->payload + DL_OFF_HELLO_NONCE));
    dl_put_u32(p + DL_OFF_HELLO_REPLY_BOARD_ID, B.id.board_id);
    dl_put_u16(p + DL_OFF_HELLO_REPLY_FIRMWARE_VERSION, BOARD_FIRMWARE_VERSION);
    dl_put_u16(p + DL_OFF_HELLO_REPLY_CAPABILITIES, B.id.capabilities);
    dl_put_u16(p + DL_OFF_HELLO_REPLY_LOOP_HZ, BOARD_LOOP_HZ);
    p[DL_OFF_HELLO_REPLY_JOINTS] = BOARD_JOINTS;
    p[DL_OFF_HELLO_REPLY_RESET_CAUSE] = B.id.reset_cause;
    send(DL_T_HELLO_REPLY, p, sizeof p, 1);
}

/* The first field of a Config outside its range (section 6, in the order delta-core checks
 * them), as its byte offset; -1 if all are good. */
static int16_t config_bad_field(const uint8_t *c)
{
    if (c[DL_OFF_CONFIG_MODE] > DL_MODE_JOINT_PID) {
        return DL_OFF_CONFIG_MODE;
    }
    if (c[DL_OFF_CONFIG_FLAGS] & (uint8_t)~(DL_CFG_COMPLIANCE | DL_CFG_AS_PRINTED)) {
        return DL_OFF_CONFIG_FLAGS;
    }
    if (out_of(dl_get_u16(c + DL_OFF_CONFIG_WATCHDOG_MS), 10, 1000)) {
        return DL_OFF_CONFIG_WATCHDOG_MS;
    }
    if (out_of(dl_get_u16(c + DL_OFF_CONFIG_TELEMETRY_DIVISOR), 1, 1000)) {
        return DL_OFF_CONFIG_TELEMETRY_DIVISOR;
    }
    if (out_of(dl_get_u16(c + DL_OFF_CONFIG_PWM_MAX), 1, 255)) {
        return DL_OFF_CONFIG_PWM_MAX;
    }
    if (dl_get_u16(c + DL_OFF_CONFIG_CURRENT_ALPHA_Q16) == 0u) {
        return DL_OFF_CONFIG_CURRENT_ALPHA_Q16;
    }
    if (out_of(dl_get_u16(c + DL_OFF_CONFIG_OVERCURRENT_Q4), 1, DL_ADC_FULL_SCALE_Q4)) {
        return DL_OFF_CONFIG_OVERCURRENT_Q4;
    }
    for (uint8_t j = 0; j < 3; j++) {
        if (dl_get_u16(c + DL_OFF_CONFIG_ADC_ZERO_Q4 + 2u * j) > DL_ADC_FULL_SCALE_Q4) {
            return (int16_t)(DL_OFF_CONFIG_ADC_ZERO_Q4 + 2u * j);
        }
    }
    for (uint8_t j = 0; j < 3; j++) {
        if (dl_get_i32(c + DL_OFF_CONFIG_COUNT_MAX + 4u * j)
            < dl_get_i32(c + DL_OFF_CONFIG_COUNT_MIN + 4u * j)) {
            return (int16_t)(DL_OFF_CONFIG_COUNT_MAX + 4u * j);
        }
    }
    return -1;
}

static void on_config(const dl_frame *f)
{
    const uint8_t *c = f->payload;
    int16_t bad = config_bad_field(c);
    if (bad >= 0) {
        nack(f, DL_NACK_BAD_FIELD, (uint16_t)bad);
        return;
    }
    uint8_t mode = c[DL_OFF_CONFIG_MODE];
    board_port_lock();
    uint16_t faults = B.faults;
    board_port_unlock();
    if (mode != DL_MODE_IDLE && faults) {
        nack(f, DL_NACK_FAULTED, faults);
        return;
    }
    dc_params p;
    p.pwm_max = dl_get_u16(c + DL_OFF_CONFIG_PWM_MAX);
    p.dead_band = dl_get_u16(c + DL_OFF_CONFIG_DEAD_BAND);
    for (uint8_t j = 0; j < 3; j++) {
        p.kp_q8[j] = dl_get_u16(c + DL_OFF_CONFIG_KP_Q8 + 2u * j);
        p.ki_q16[j] = dl_get_u16(c + DL_OFF_CONFIG_KI_Q16 + 2u * j);
        p.kd_q8[j] = dl_get_u16(c + DL_OFF_CONFIG_KD_Q8 + 2u * j);
        p.adc_zero_q4[j] = dl_get_u16(c + DL_OFF_CONFIG_ADC_ZERO_Q4 + 2u * j);
    }
    p.derivative_alpha_q16 = dl_get_u16(c + DL_OFF_CONFIG_DERIVATIVE_ALPHA_Q16);
    p.current_alpha_q16 = dl_get_u16(c + DL_OFF_CONFIG_CURRENT_ALPHA_Q16);
    p.limiter_gain_q12 = dl_get_u16(c + DL_OFF_CONFIG_LIMITER_GAIN_Q12);
    p.margin_q4 = dl_get_u16(c + DL_OFF_CONFIG_MARGIN_Q4);
    p.overcurrent_q4 = dl_get_u16(c + DL_OFF_CONFIG_OVERCURRENT_Q4);
    p.compliance = (uint8_t)(c[DL_OFF_CONFIG_FLAGS] & DL_CFG_COMPLIANCE);
    p.as_printed = (uint8_t)(c[DL_OFF_CONFIG_FLAGS] & DL_CFG_AS_PRINTED);

    /* Applied as a whole, between two ticks. */
    board_port_lock();
    B.params = p;
    B.watchdog_ms = dl_get_u16(c + DL_OFF_CONFIG_WATCHDOG_MS);
    B.telemetry_divisor = dl_get_u16(c + DL_OFF_CONFIG_TELEMETRY_DIVISOR);
    for (uint8_t j = 0; j < 3; j++) {
        B.count_min[j] = dl_get_i32(c + DL_OFF_CONFIG_COUNT_MIN + 4u * j);
        B.count_max[j] = dl_get_i32(c + DL_OFF_CONFIG_COUNT_MAX + 4u * j);
    }
    if (mode == DL_MODE_JOINT_PID && B.mode != DL_MODE_JOINT_PID) {
        /* Entering the loop: it starts from the PWM applied now and holds the joints where they
         * are until the first Setpoint (no feedforward, no limit), and the feedforward ramps in
         * from zero (the soft start: whatever the board did before, this is a restart). In
         * JointPid already, new gains keep the loop's state. */
        B.ff_scale = 0;
        for (uint8_t j = 0; j < 3; j++) {
            dc_adopt(&B.joints[j], B.pwm_applied[j]);
            B.sp[j].target = board_in.counts[j];
            B.sp[j].ff = 0;
            B.sp[j].ie = 0;
            B.sp[j].limit = 0;
        }
    }
    if (mode == DL_MODE_PWM && B.mode != DL_MODE_PWM) {
        for (uint8_t j = 0; j < 3; j++) {
            B.pwm_cmd[j] = 0;
        }
    }
    B.mode = mode;
    B.wd_age = 0;
    B.configured = 1;
    board_port_unlock();
    ack(f);
}

static void on_setpoint(const dl_frame *f)
{
    const uint8_t *s = f->payload;
    if (s[DL_OFF_SETPOINT_FLAGS] & (uint8_t)~DL_SP_LIMIT) {
        nack(f, DL_NACK_BAD_FIELD, DL_OFF_SETPOINT_FLAGS);
        return;
    }
    dc_setpoint sp[3];
    for (uint8_t j = 0; j < 3; j++) {
        sp[j].target = dl_get_i32(s + DL_OFF_SETPOINT_TARGET + 4u * j);
        if (out_of(sp[j].target, B.count_min[j], B.count_max[j])) {
            nack(f, DL_NACK_BAD_FIELD, (uint16_t)(DL_OFF_SETPOINT_TARGET + 4u * j));
            return;
        }
    }
    int32_t pwm_max = (int32_t)B.params.pwm_max;
    for (uint8_t j = 0; j < 3; j++) {
        sp[j].ff = dl_get_i16(s + DL_OFF_SETPOINT_FEEDFORWARD_PWM + 2u * j);
        if (out_of(sp[j].ff, -pwm_max, pwm_max)) {
            nack(f, DL_NACK_BAD_FIELD, (uint16_t)(DL_OFF_SETPOINT_FEEDFORWARD_PWM + 2u * j));
            return;
        }
        sp[j].ie = dl_get_i16(s + DL_OFF_SETPOINT_EXPECTED_CURRENT_Q4 + 2u * j);
        sp[j].limit = (uint8_t)(s[DL_OFF_SETPOINT_FLAGS] & DL_SP_LIMIT);
    }
    if (B.mode != DL_MODE_JOINT_PID) {
        nack(f, DL_NACK_WRONG_MODE, B.mode);
        return;
    }
    board_port_lock();
    memcpy(B.sp, sp, sizeof sp);
    board_port_unlock();
}

static void on_pwm(const dl_frame *f)
{
    int16_t pwm[3];
    int32_t pwm_max = (int32_t)B.params.pwm_max;
    for (uint8_t j = 0; j < 3; j++) {
        pwm[j] = dl_get_i16(f->payload + DL_OFF_PWM_PWM + 2u * j);
        if (out_of(pwm[j], -pwm_max, pwm_max)) {
            nack(f, DL_NACK_BAD_FIELD, (uint16_t)(DL_OFF_PWM_PWM + 2u * j));
            return;
        }
    }
    if (B.mode != DL_MODE_PWM) {
        nack(f, DL_NACK_WRONG_MODE, B.mode);
        return;
    }
    board_port_lock();
    memcpy(B.pwm_cmd, pwm, sizeof pwm);
    board_port_unlock();
}

static void on_set_encoders(const dl_frame *f)
{
    uint8_t mask = f->payload[DL_OFF_SET_ENCODERS_MASK];
    if (mask & (uint8_t)~0x07u) {
        nack(f, DL_NACK_BAD_FIELD, DL_OFF_SET_ENCODERS_MASK);
        return;
    }
    if (B.mode == DL_MODE_JOINT_PID) {
        nack(f, DL_NACK_WRONG_MODE, B.mode);
        return;
    }
    int32_t counts[3];
    for (uint8_t j = 0; j < 3; j++) {
        counts[j] = dl_get_i32(f->payload + DL_OFF_SET_ENCODERS_COUNTS + 4u * j);
    }
    board_port_set_counts(counts, mask);
    board_port_lock();
    for (uint8_t j = 0; j < 3; j++) {
        if (mask & (1u << j)) {
            /* The jump must not look like motion to the rate filter when the loop starts. */
            board_in.counts[j] = counts[j];
            dc_adopt(&B.joints[j], B.pwm_applied[j]);
        }
    }
    B.encoders_set = 1;
    board_port_unlock();
    ack(f);
}

static void on_clear_faults(const dl_frame *f)
{
    uint16_t mask = dl_get_u16(f->payload + DL_OFF_CLEAR_FAULTS_MASK);
    board_port_lock();
    B.faults &= (uint16_t)~mask;
    board_port_unlock();
    ack(f);
}

static void on_estop(const dl_frame *f)
{
    board_port_lock();
    raise_fault(DL_FLT_ESTOP, DL_NO_JOINT);
    /* Off now, not at the next tick (which finds the board Idle and keeps it off). */
    board_port_pwm_off();
    for (uint8_t j = 0; j < 3; j++) {
        B.pwm_applied[j] = 0;
    }
    board_port_unlock();
    ack(f);
}

static void on_ping(const dl_frame *f)
{
    uint8_t p[DL_SIZE_PONG];
    dl_put_u32(p + DL_OFF_PONG_HOST_TIME_US, dl_get_u32(f->payload + DL_OFF_PING_HOST_TIME_US));
    dl_put_u32(p + DL_OFF_PONG_BOARD_TIME_US, board_port_time_us());
    send(DL_T_PONG, p, sizeof p, 1);
}

static void handle(const dl_frame *f)
{
    switch (f->type) {
    case DL_T_HELLO: on_hello(f); break;
    case DL_T_CONFIG: on_config(f); break;
    case DL_T_SETPOINT: on_setpoint(f); break;
    case DL_T_PWM: on_pwm(f); break;
    case DL_T_SET_ENCODERS: on_set_encoders(f); break;
    case DL_T_CLEAR_FAULTS: on_clear_faults(f); break;
    case DL_T_ESTOP: on_estop(f); break;
    case DL_T_HEARTBEAT: break;
    case DL_T_PING: on_ping(f); break;
    default:
        /* A board -> PC type: not a command this board takes. */
        nack(f, DL_NACK_UNKNOWN_TYPE, f->type);
        break;
    }
}

/* A completed frame (or an error at a delimiter): kept out of board_rx so that the bytes in
 * between, most of them, pay for a call into the receiver and no more. */
static __attribute__((noinline)) void on_frame(dl_result r, const dl_frame *f)
{
    switch (r) {
    case DL_FRAME:
    case DL_ERR_TYPE:
    case DL_ERR_LENGTH:
        break;
    case DL_ERR_VERSION:
        /* Intact but of another version: answered in ours, and it does not feed the watchdog. */
        nack(f, DL_NACK_VERSION, DL_LINK_VERSION);
        return;
    default:
        /* Corrupt (COBS, too short, CRC, oversize): dropped and counted, never answered. */
        B.rx_errors++;
        return;
    }
    /* CRC and version good: the PC is there. */
    board_port_lock();
    B.wd_age = 0;
    board_port_unlock();
    B.last_rx_seq = f->seq;
    if (r == DL_ERR_TYPE) {
        nack(f, DL_NACK_UNKNOWN_TYPE, f->type);
    } else if (r == DL_ERR_LENGTH) {
        nack(f, DL_NACK_BAD_LENGTH, f->payload_len);
    } else {
        handle(f);
    }
}

void board_rx(uint8_t byte)
{
    dl_frame f;
    dl_result r = dl_rx_push(&B.rx, byte, &f);
    if (r != DL_NONE) {
        on_frame(r, &f);
    }
}

void board_rx_frame(uint8_t *encoded, uint8_t len)
{
    /* What dl_rx_push does at a delimiter. */
    dl_frame f;
    int n = dl_cobs_decode(encoded, len, encoded, len);
    if (n < 0) {
        B.rx_errors++;
        return;
    }
    on_frame(dl_body_decode(encoded, (size_t)n, &f), &f);
}

void board_rx_dropped(uint8_t frames)
{
    B.rx_errors = (uint8_t)(B.rx_errors + frames);
}

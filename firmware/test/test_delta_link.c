/*
 * Host test of firmware/src/delta_link.c against delta-core's golden frames: the C encoder writes
 * each golden message, field by field at the header's offsets, to the same bytes; the C receiver
 * decodes each golden frame, fed byte by byte; every single-bit flip and every truncation of a
 * golden frame is refused. The golden section is rendered by delta-core (link::docs_sync) and a
 * Rust test runs this program.
 *
 *   cc -std=c11 -Wall -Wextra -Werror -Ifirmware/include firmware/src/delta_link.c \
 *      firmware/test/test_delta_link.c -o test_delta_link && ./test_delta_link
 */
#include <stdio.h>
#include <string.h>

#include "delta_link.h"

/* BEGIN GENERATED golden */
static const uint8_t golden_hello[] = {
    0x03, 0x01, 0x01, 0x01, 0x07, 0x78, 0x56, 0x34, 0x12, 0x76, 0x1e, 0x00,
};
static const uint16_t golden_hello_seq = 0u;
static const uint8_t golden_hello_reply[] = {
    0x03, 0x01, 0x81, 0x01, 0x07, 0x78, 0x56, 0x34, 0x12, 0x60, 0x25, 0x01,
    0x01, 0x03, 0x01, 0x07, 0x07, 0xe8, 0x03, 0x03, 0x01, 0xd6, 0x02, 0x00,
};
static const uint16_t golden_hello_reply_seq = 0u;
static const uint8_t golden_config[] = {
    0x04, 0x01, 0x02, 0x01, 0x04, 0x02, 0x01, 0x32, 0x02, 0x01, 0x02, 0xff,
    0x02, 0x01, 0x02, 0xb3, 0x02, 0xb3, 0x02, 0xb3, 0x07, 0xd7, 0x03, 0xd7,
    0x03, 0xd7, 0x03, 0x02, 0x05, 0x02, 0x05, 0x04, 0x05, 0x31, 0x0c, 0x05,
    0x40, 0xf3, 0x11, 0xb6, 0x05, 0x35, 0x0e, 0x27, 0x20, 0x04, 0x20, 0xf4,
    0x1f, 0x01, 0x01, 0x01, 0x01, 0x01, 0x01, 0x01, 0x01, 0x01, 0x01, 0x01,
    0x03, 0x4d, 0x01, 0x01, 0x03, 0x4d, 0x01, 0x01, 0x03, 0x4d, 0x01, 0x01,
    0x03, 0x5b, 0x3b, 0x00,
};
static const uint16_t golden_config_seq = 1u;
static const uint8_t golden_setpoint[] = {
    0x04, 0x01, 0x03, 0x2a, 0x02, 0xa7, 0x01, 0x01, 0x02, 0xa7, 0x01, 0x01,
    0x02, 0xa7, 0x01, 0x01, 0x02, 0x28, 0x02, 0x28, 0x02, 0x28, 0x02, 0xb6,
    0x03, 0xf0, 0xff, 0x01, 0x04, 0x01, 0xf4, 0x41, 0x00,
};
static const uint16_t golden_setpoint_seq = 42u;
static const uint8_t golden_pwm[] = {
    0x04, 0x01, 0x04, 0x09, 0x09, 0xd8, 0xff, 0xd8, 0xff, 0xd8, 0xff, 0x1e,
    0xd8, 0x00,
};
static const uint16_t golden_pwm_seq = 9u;
static const uint8_t golden_estop[] = {
    0x04, 0x01, 0x07, 0x03, 0x03, 0xb7, 0x22, 0x00,
};
static const uint16_t golden_estop_seq = 3u;
static const uint8_t golden_telemetry[] = {
    0x08, 0x01, 0x82, 0x02, 0x01, 0x40, 0x42, 0x0f, 0x02, 0x29, 0x01, 0x01,
    0x01, 0x01, 0x02, 0xa7, 0x01, 0x01, 0x05, 0xfb, 0xff, 0xff, 0xff, 0x06,
    0x02, 0x12, 0x02, 0xf2, 0x01, 0x01, 0x02, 0x3c, 0x04, 0xf4, 0xff, 0x17,
    0x01, 0x01, 0x02, 0x02, 0x03, 0x4f, 0x9f, 0x00,
};
static const uint16_t golden_telemetry_seq = 258u;
static const uint8_t golden_nack[] = {
    0x04, 0x01, 0x85, 0x07, 0x02, 0x2a, 0x04, 0x03, 0x04, 0x04, 0x03, 0xc8,
    0xb9, 0x00,
};
static const uint16_t golden_nack_seq = 7u;
/* END GENERATED golden */

static int failures;

#define CHECK(cond, ...)                                                                      \
    do {                                                                                      \
        if (!(cond)) {                                                                        \
            failures++;                                                                       \
            fprintf(stderr, "%s:%d: ", __FILE__, __LINE__);                                   \
            fprintf(stderr, __VA_ARGS__);                                                     \
            fputc('\n', stderr);                                                              \
        }                                                                                     \
    } while (0)

static void put3_u16(uint8_t *p, uint16_t a, uint16_t b, uint16_t c)
{
    dl_put_u16(p, a);
    dl_put_u16(p + 2, b);
    dl_put_u16(p + 4, c);
}

static void put3_i16(uint8_t *p, int16_t a, int16_t b, int16_t c)
{
    dl_put_i16(p, a);
    dl_put_i16(p + 2, b);
    dl_put_i16(p + 4, c);
}

static void put3_i32(uint8_t *p, int32_t a, int32_t b, int32_t c)
{
    dl_put_i32(p, a);
    dl_put_i32(p + 4, b);
    dl_put_i32(p + 8, c);
}

static void expect_frame(const char *name, uint8_t type, uint16_t seq, const uint8_t *payload,
                         size_t payload_len, const uint8_t *golden, size_t golden_len)
{
    uint8_t out[DL_MAX_WIRE];
    size_t n = dl_frame_encode(type, seq, payload, payload_len, out, sizeof out);
    CHECK(n == golden_len && memcmp(out, golden, n) == 0, "%s: encoded frame differs", name);
    int size = dl_payload_size(type);
    CHECK(size >= 0 && (size_t)size == payload_len, "%s: payload size %d", name, size);

    dl_rx rx;
    dl_frame f;
    dl_rx_init(&rx);
    dl_result r = DL_NONE;
    for (size_t i = 0; i < golden_len; i++) {
        r = dl_rx_push(&rx, golden[i], &f);
        CHECK(i + 1 == golden_len || r == DL_NONE, "%s: early result at byte %zu", name, i);
    }
    CHECK(r == DL_FRAME, "%s: decode result %d", name, (int)r);
    if (r == DL_FRAME) {
        CHECK(f.type == type && f.seq == seq && f.payload_len == payload_len &&
                  memcmp(f.payload, payload, payload_len) == 0,
              "%s: decoded frame differs", name);
    }

    /* Every single-bit flip, the delimiter's included, is refused. */
    for (size_t bit = 0; bit < golden_len * 8; bit++) {
        uint8_t bad[DL_MAX_WIRE + 1];
        memcpy(bad, golden, golden_len);
        bad[bit / 8] ^= (uint8_t)(1u << (bit % 8));
        bad[golden_len] = 0x00;
        dl_rx_init(&rx);
        for (size_t i = 0; i <= golden_len; i++) {
            CHECK(dl_rx_push(&rx, bad[i], &f) != DL_FRAME, "%s: bit %zu flipped, accepted", name, bit);
        }
    }
    /* Every truncation is refused. */
    for (size_t keep = 0; keep + 1 < golden_len; keep++) {
        dl_rx_init(&rx);
        for (size_t i = 0; i < keep; i++) {
            (void)dl_rx_push(&rx, golden[i], &f);
        }
        CHECK(dl_rx_push(&rx, 0x00, &f) != DL_FRAME, "%s: %zu bytes accepted", name, keep);
    }
}

static void test_crc_and_cobs(void)
{
    CHECK(dl_crc16((const uint8_t *)"123456789", 9) == DL_CRC_CHECK, "CRC check value");
    const uint8_t src[] = {0x11, 0x22, 0x00, 0x33};
    const uint8_t want[] = {0x03, 0x11, 0x22, 0x02, 0x33};
    uint8_t enc[8], dec[8];
    CHECK(dl_cobs_encode(src, 4, enc, sizeof enc) == 5 && memcmp(enc, want, 5) == 0, "COBS encode");
    CHECK(dl_cobs_decode(want, 5, dec, sizeof dec) == 4 && memcmp(dec, src, 4) == 0, "COBS decode");
    const uint8_t bad[] = {0x05, 0x11};
    CHECK(dl_cobs_decode(bad, 2, dec, sizeof dec) == -1, "COBS past the end");
    CHECK(dl_cobs_encode(src, 4, enc, 4) == 0, "COBS overflow");
}

static void test_oversize_and_resync(void)
{
    dl_rx rx;
    dl_frame f;
    dl_rx_init(&rx);
    for (int i = 0; i < 300; i++) {
        CHECK(dl_rx_push(&rx, 0x55, &f) == DL_NONE, "garbage byte %d", i);
    }
    CHECK(dl_rx_push(&rx, 0x00, &f) == DL_ERR_OVERSIZE, "oversize reported");
    dl_result r = DL_NONE;
    for (size_t i = 0; i < sizeof golden_estop; i++) {
        r = dl_rx_push(&rx, golden_estop[i], &f);
    }
    CHECK(r == DL_FRAME && f.type == DL_T_ESTOP, "frame after garbage");
}

static void test_golden(void)
{
    uint8_t p[DL_MAX_PAYLOAD];

    dl_put_u32(p + DL_OFF_HELLO_NONCE, 0x12345678u);
    expect_frame("hello", DL_T_HELLO, golden_hello_seq, p, DL_SIZE_HELLO, golden_hello,
                 sizeof golden_hello);

    dl_put_u32(p + DL_OFF_HELLO_REPLY_NONCE, 0x12345678u);
    dl_put_u32(p + DL_OFF_HELLO_REPLY_BOARD_ID, 0x2560u);
    dl_put_u16(p + DL_OFF_HELLO_REPLY_FIRMWARE_VERSION, 0x0100u);
    dl_put_u16(p + DL_OFF_HELLO_REPLY_CAPABILITIES, DL_CAP_PWM | DL_CAP_JOINT_PID | DL_CAP_CURRENT_LIMIT);
    dl_put_u16(p + DL_OFF_HELLO_REPLY_LOOP_HZ, 1000u);
    p[DL_OFF_HELLO_REPLY_JOINTS] = 3;
    p[DL_OFF_HELLO_REPLY_RESET_CAUSE] = 0x01;
    expect_frame("hello_reply", DL_T_HELLO_REPLY, golden_hello_reply_seq, p, DL_SIZE_HELLO_REPLY,
                 golden_hello_reply, sizeof golden_hello_reply);

    p[DL_OFF_CONFIG_MODE] = DL_MODE_JOINT_PID;
    p[DL_OFF_CONFIG_FLAGS] = DL_CFG_COMPLIANCE;
    dl_put_u16(p + DL_OFF_CONFIG_WATCHDOG_MS, DL_DEFAULT_WATCHDOG_MS);
    dl_put_u16(p + DL_OFF_CONFIG_TELEMETRY_DIVISOR, 1);
    dl_put_u16(p + DL_OFF_CONFIG_PWM_MAX, 255);
    dl_put_u16(p + DL_OFF_CONFIG_DEAD_BAND, 1);
    put3_u16(p + DL_OFF_CONFIG_KP_Q8, 179, 179, 179);
    put3_u16(p + DL_OFF_CONFIG_KI_Q16, 983, 983, 983);
    put3_u16(p + DL_OFF_CONFIG_KD_Q8, 1280, 1280, 1280);
    dl_put_u16(p + DL_OFF_CONFIG_DERIVATIVE_ALPHA_Q16, 3121);
    dl_put_u16(p + DL_OFF_CONFIG_CURRENT_ALPHA_Q16, 16384);
    dl_put_u16(p + DL_OFF_CONFIG_LIMITER_GAIN_Q12, 4595);
    dl_put_u16(p + DL_OFF_CONFIG_MARGIN_Q4, 182);
    dl_put_u16(p + DL_OFF_CONFIG_OVERCURRENT_Q4, 3637);
    put3_u16(p + DL_OFF_CONFIG_ADC_ZERO_Q4, 8231, DL_NOMINAL_ADC_ZERO_Q4, 8180);
    put3_i32(p + DL_OFF_CONFIG_COUNT_MIN, 0, 0, 0);
    put3_i32(p + DL_OFF_CONFIG_COUNT_MAX, 333, 333, 333);
    expect_frame("config", DL_T_CONFIG, golden_config_seq, p, DL_SIZE_CONFIG, golden_config,
                 sizeof golden_config);

    put3_i32(p + DL_OFF_SETPOINT_TARGET, 167, 167, 167);
    put3_i16(p + DL_OFF_SETPOINT_FEEDFORWARD_PWM, 40, 40, 40);
    put3_i16(p + DL_OFF_SETPOINT_EXPECTED_CURRENT_Q4, 182, -16, 0);
    p[DL_OFF_SETPOINT_FLAGS] = DL_SP_LIMIT;
    expect_frame("setpoint", DL_T_SETPOINT, golden_setpoint_seq, p, DL_SIZE_SETPOINT,
                 golden_setpoint, sizeof golden_setpoint);

    put3_i16(p + DL_OFF_PWM_PWM, -40, -40, -40);
    expect_frame("pwm", DL_T_PWM, golden_pwm_seq, p, DL_SIZE_PWM, golden_pwm, sizeof golden_pwm);

    expect_frame("estop", DL_T_ESTOP, golden_estop_seq, p, DL_SIZE_ESTOP, golden_estop,
                 sizeof golden_estop);

    dl_put_u32(p + DL_OFF_TELEMETRY_BOARD_TIME_US, 1000000u);
    dl_put_u16(p + DL_OFF_TELEMETRY_LAST_RX_SEQ, 41);
    put3_i32(p + DL_OFF_TELEMETRY_COUNTS, 0, 167, -5);
    put3_u16(p + DL_OFF_TELEMETRY_ADC, 512, 530, 498);
    put3_i16(p + DL_OFF_TELEMETRY_PWM, 0, 60, -12);
    dl_put_u16(p + DL_OFF_TELEMETRY_STATUS, DL_ST_ENABLED | DL_ST_CONFIGURED | DL_ST_ENCODERS_SET | DL_ST_LIMIT_1);
    dl_put_u16(p + DL_OFF_TELEMETRY_FAULTS, 0);
    p[DL_OFF_TELEMETRY_MODE] = DL_MODE_JOINT_PID;
    p[DL_OFF_TELEMETRY_RX_ERRORS] = 0;
    expect_frame("telemetry", DL_T_TELEMETRY, golden_telemetry_seq, p, DL_SIZE_TELEMETRY,
                 golden_telemetry, sizeof golden_telemetry);

    dl_put_u16(p + DL_OFF_NACK_SEQ, 42);
    p[DL_OFF_NACK_MSG_TYPE] = DL_T_SETPOINT;
    p[DL_OFF_NACK_REASON] = DL_NACK_BAD_FIELD;
    dl_put_u16(p + DL_OFF_NACK_DETAIL, DL_OFF_SETPOINT_TARGET + 4);
    expect_frame("nack", DL_T_NACK, golden_nack_seq, p, DL_SIZE_NACK, golden_nack, sizeof golden_nack);
}

int main(void)
{
    test_crc_and_cobs();
    test_oversize_and_resync();
    test_golden();
    if (failures) {
        fprintf(stderr, "%d failure(s)\n", failures);
        return 1;
    }
    printf("delta_link host test: all golden frames agree\n");
    return 0;
}

/*
 * delta_link.c: CRC, COBS and framing of the board link (firmware/include/delta_link.h). Plain C11:
 * the same file builds into the firmware and into the host test (firmware/test/test_delta_link.c),
 * which checks it against the golden frames of delta-core; on the AVR only the CRC step is avr-libc's.
 */
#include "delta_link.h"

#ifdef __AVR__
#include <util/crc16.h>
#endif

static inline uint16_t crc_step(uint16_t crc, uint8_t byte)
{
#ifdef __AVR__
    /* avr-libc's hand-written update for the same polynomial: about 32 cycles a byte in a loop
     * with avr-gcc 5.4 -Os (a 512-byte table in flash would take about 24). */
    return _crc_xmodem_update(crc, byte);
#else
    crc ^= (uint16_t)((uint16_t)byte << 8);
    for (uint8_t i = 0; i < 8; i++) {
        crc = (crc & 0x8000u) ? (uint16_t)((crc << 1) ^ DL_CRC_POLY) : (uint16_t)(crc << 1);
    }
    return crc;
#endif
}

uint16_t dl_crc16_update(uint16_t crc, uint8_t byte)
{
    return crc_step(crc, byte);
}

uint16_t dl_crc16(const uint8_t *data, size_t len)
{
    uint16_t crc = DL_CRC_INIT;
    while (len--) {
        crc = crc_step(crc, *data++);
    }
    return crc;
}

/* COBS works on one frame at a time, so 8-bit indices suffice (what an 8-bit AVR handles fastest):
 * at most 253 bytes in (one block without a 0xFF code), at most 255 encoded bytes out of a peer. */
#define DL_COBS_MAX_SRC 253u
#define DL_COBS_MAX 255u

size_t dl_cobs_encode(const uint8_t *src, size_t len, uint8_t *dst, size_t cap)
{
    /* One frame of at most DL_COBS_MAX_SRC bytes: no run reaches 254, so no 0xFF code is needed
     * and the output is exactly len + 1 bytes. */
    if (len > DL_COBS_MAX_SRC || cap < len + 1) {
        return 0;
    }
    uint8_t n = (uint8_t)len, code_at = 0, out = 1, code = 1;
    for (uint8_t i = 0; i < n; i++) {
        uint8_t b = src[i];
        if (b == 0) {
            dst[code_at] = code;
            code_at = out++;
            code = 1;
        } else {
            dst[out++] = b;
            code++;
        }
    }
    dst[code_at] = code;
    return out;
}

int dl_cobs_decode(const uint8_t *src, size_t len, uint8_t *dst, size_t cap)
{
    if (len > DL_COBS_MAX) {
        return -1;
    }
    uint8_t n = (uint8_t)len, room = cap > DL_COBS_MAX ? (uint8_t)DL_COBS_MAX : (uint8_t)cap;
    uint8_t i = 0, out = 0;
    while (i < n) {
        uint8_t code = src[i++];
        uint8_t run = (uint8_t)(code - 1);
        if (code == 0 || run > (uint8_t)(n - i) || run > (uint8_t)(room - out)) {
            return -1;
        }
        while (run--) {
            uint8_t b = src[i++];
            if (b == 0) {
                return -1;
            }
            dst[out++] = b;
        }
        if (code != 0xFF && i < n) {
            if (out >= room) {
                return -1;
            }
            dst[out++] = 0;
        }
    }
    return (int)out;
}

int dl_payload_size(uint8_t type)
{
    switch (type) {
    case DL_T_HELLO: return DL_SIZE_HELLO;
    case DL_T_CONFIG: return DL_SIZE_CONFIG;
    case DL_T_SETPOINT: return DL_SIZE_SETPOINT;
    case DL_T_PWM: return DL_SIZE_PWM;
    case DL_T_SET_ENCODERS: return DL_SIZE_SET_ENCODERS;
    case DL_T_CLEAR_FAULTS: return DL_SIZE_CLEAR_FAULTS;
    case DL_T_ESTOP: return DL_SIZE_ESTOP;
    case DL_T_HEARTBEAT: return DL_SIZE_HEARTBEAT;
    case DL_T_PING: return DL_SIZE_PING;
    case DL_T_HELLO_REPLY: return DL_SIZE_HELLO_REPLY;
    case DL_T_TELEMETRY: return DL_SIZE_TELEMETRY;
    case DL_T_PONG: return DL_SIZE_PONG;
    case DL_T_ACK: return DL_SIZE_ACK;
    case DL_T_NACK: return DL_SIZE_NACK;
    case DL_T_FAULT: return DL_SIZE_FAULT;
    default: return -1;
    }
}

size_t dl_frame_encode(uint8_t type, uint16_t seq, const uint8_t *payload, size_t payload_len,
                       uint8_t *out, size_t cap)
{
    uint8_t body[DL_MAX_BODY];
    size_t n = DL_HEADER_SIZE + payload_len;
    if (payload_len > DL_MAX_PAYLOAD) {
        return 0;
    }
    body[0] = DL_LINK_VERSION;
    body[1] = type;
    dl_put_u16(body + 2, seq);
    for (size_t i = 0; i < payload_len; i++) {
        body[DL_HEADER_SIZE + i] = payload[i];
    }
    dl_put_u16(body + n, dl_crc16(body, n));
    n += DL_CRC_SIZE;
    if (cap < 1) {
        return 0;
    }
    size_t len = dl_cobs_encode(body, n, out, cap - 1);
    if (len == 0) {
        return 0;
    }
    out[len] = 0x00;
    return len + 1;
}

dl_result dl_body_decode(const uint8_t *body, size_t len, dl_frame *frame)
{
    if (len < DL_HEADER_SIZE + DL_CRC_SIZE) {
        return DL_ERR_SHORT;
    }
    size_t covered = len - DL_CRC_SIZE;
    if (dl_crc16(body, covered) != dl_get_u16(body + covered)) {
        return DL_ERR_CRC;
    }
    frame->version = body[0];
    frame->type = body[1];
    frame->seq = dl_get_u16(body + 2);
    frame->payload = body + DL_HEADER_SIZE;
    frame->payload_len = (uint8_t)(covered - DL_HEADER_SIZE);
    if (frame->version != DL_LINK_VERSION) {
        return DL_ERR_VERSION;
    }
    int size = dl_payload_size(frame->type);
    if (size < 0) {
        return DL_ERR_TYPE;
    }
    if ((size_t)size != covered - DL_HEADER_SIZE) {
        return DL_ERR_LENGTH;
    }
    return DL_FRAME;
}

void dl_rx_init(dl_rx *rx)
{
    rx->len = 0;
    rx->overflow = 0;
}

dl_result dl_rx_push(dl_rx *rx, uint8_t byte, dl_frame *frame)
{
    if (byte != 0x00) {
        if (rx->overflow) {
            return DL_NONE;
        }
        if (rx->len >= DL_MAX_ENCODED) {
            rx->overflow = 1;
            rx->len = 0;
            return DL_NONE;
        }
        rx->buf[rx->len++] = byte;
        return DL_NONE;
    }
    uint8_t len = rx->len, overflow = rx->overflow;
    dl_rx_init(rx);
    if (overflow) {
        return DL_ERR_OVERSIZE;
    }
    if (len == 0) {
        return DL_NONE;
    }
    /* In place: the decoded body lives in rx->buf until the next byte arrives. */
    int n = dl_cobs_decode(rx->buf, len, rx->buf, sizeof rx->buf);
    if (n < 0) {
        return DL_ERR_COBS;
    }
    return dl_body_decode(rx->buf, (size_t)n, frame);
}

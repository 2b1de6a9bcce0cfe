/*
 * delta_link.h: the board link protocol between the PC and the ATmega2560 board, for C11 and
 * avr-gcc. docs/SERIAL.md describes it for a firmware author; delta-core's `link` module is the
 * reference implementation. The section between the GENERATED markers is rendered from the Rust
 * layout tables, and a delta-core test fails when it differs; edit the Rust tables, not that
 * section.
 *
 * The wire (all multi-byte fields little-endian, no padding):
 *
 *   body  = version u8 | type u8 | seq u16 | payload (DL_SIZE_<type> bytes) | crc u16
 *   frame = COBS(body) | 0x00
 *
 * crc is CRC-16/CCITT-FALSE over version..payload. COBS framing, the CRC at the end of the body and
 * the version in its first byte hold in every version of the protocol.
 *
 * Do not overlay C structs on the wire: struct layout and alignment are the compiler's, the wire's
 * are fixed. Read and write each field at its DL_OFF_<TYPE>_<FIELD> offset with the dl_get_* and
 * dl_put_* helpers below; per-joint arrays put joint j at offset + j * sizeof(element).
 */
#ifndef DELTA_LINK_H
#define DELTA_LINK_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/* BEGIN GENERATED defines */
#define DL_LINK_VERSION 1u
#define DL_HEADER_SIZE 4u
#define DL_CRC_SIZE 2u
#define DL_MAX_PAYLOAD 68u
#define DL_MAX_BODY 74u
#define DL_MAX_ENCODED 75u
#define DL_MAX_WIRE 76u
#define DL_PC_DECODER_CAPACITY 255u
#define DL_CRC_POLY 0x1021u
#define DL_CRC_INIT 0xFFFFu
#define DL_CRC_CHECK 0x29B1u

/* Message type codes (byte 1 of the body). */
#define DL_T_HELLO 0x01u
#define DL_T_CONFIG 0x02u
#define DL_T_SETPOINT 0x03u
#define DL_T_PWM 0x04u
#define DL_T_SET_ENCODERS 0x05u
#define DL_T_CLEAR_FAULTS 0x06u
#define DL_T_ESTOP 0x07u
#define DL_T_HEARTBEAT 0x08u
#define DL_T_PING 0x09u
#define DL_T_HELLO_REPLY 0x81u
#define DL_T_TELEMETRY 0x82u
#define DL_T_PONG 0x83u
#define DL_T_ACK 0x84u
#define DL_T_NACK 0x85u
#define DL_T_FAULT 0x86u

/* Payload sizes, bytes. */
#define DL_SIZE_HELLO 4u
#define DL_SIZE_CONFIG 68u
#define DL_SIZE_SETPOINT 25u
#define DL_SIZE_PWM 6u
#define DL_SIZE_SET_ENCODERS 13u
#define DL_SIZE_CLEAR_FAULTS 2u
#define DL_SIZE_ESTOP 0u
#define DL_SIZE_HEARTBEAT 0u
#define DL_SIZE_PING 4u
#define DL_SIZE_HELLO_REPLY 16u
#define DL_SIZE_TELEMETRY 36u
#define DL_SIZE_PONG 8u
#define DL_SIZE_ACK 3u
#define DL_SIZE_NACK 6u
#define DL_SIZE_FAULT 9u

/* Bytes on the wire (COBS-encoded body and delimiter). */
#define DL_WIRE_HELLO 12u
#define DL_WIRE_CONFIG 76u
#define DL_WIRE_SETPOINT 33u
#define DL_WIRE_PWM 14u
#define DL_WIRE_SET_ENCODERS 21u
#define DL_WIRE_CLEAR_FAULTS 10u
#define DL_WIRE_ESTOP 8u
#define DL_WIRE_HEARTBEAT 8u
#define DL_WIRE_PING 12u
#define DL_WIRE_HELLO_REPLY 24u
#define DL_WIRE_TELEMETRY 44u
#define DL_WIRE_PONG 16u
#define DL_WIRE_ACK 11u
#define DL_WIRE_NACK 14u
#define DL_WIRE_FAULT 17u

/* Field offsets within the payload, bytes; arrays are per joint, joint 0 first. */
#define DL_OFF_HELLO_NONCE 0u /* uint32_t */
#define DL_OFF_CONFIG_MODE 0u /* uint8_t */
#define DL_OFF_CONFIG_FLAGS 1u /* uint8_t */
#define DL_OFF_CONFIG_WATCHDOG_MS 2u /* uint16_t */
#define DL_OFF_CONFIG_TELEMETRY_DIVISOR 4u /* uint16_t */
#define DL_OFF_CONFIG_PWM_MAX 6u /* uint16_t */
#define DL_OFF_CONFIG_DEAD_BAND 8u /* uint16_t */
#define DL_OFF_CONFIG_KP_Q8 10u /* uint16_t[3] */
#define DL_OFF_CONFIG_KI_Q16 16u /* uint16_t[3] */
#define DL_OFF_CONFIG_KD_Q8 22u /* uint16_t[3] */
#define DL_OFF_CONFIG_DERIVATIVE_ALPHA_Q16 28u /* uint16_t */
#define DL_OFF_CONFIG_CURRENT_ALPHA_Q16 30u /* uint16_t */
#define DL_OFF_CONFIG_LIMITER_GAIN_Q12 32u /* uint16_t */
#define DL_OFF_CONFIG_MARGIN_Q4 34u /* uint16_t */
#define DL_OFF_CONFIG_OVERCURRENT_Q4 36u /* uint16_t */
#define DL_OFF_CONFIG_ADC_ZERO_Q4 38u /* uint16_t[3] */
#define DL_OFF_CONFIG_COUNT_MIN 44u /* int32_t[3] */
#define DL_OFF_CONFIG_COUNT_MAX 56u /* int32_t[3] */
#define DL_OFF_SETPOINT_TARGET 0u /* int32_t[3] */
#define DL_OFF_SETPOINT_FEEDFORWARD_PWM 12u /* int16_t[3] */
#define DL_OFF_SETPOINT_EXPECTED_CURRENT_Q4 18u /* int16_t[3] */
#define DL_OFF_SETPOINT_FLAGS 24u /* uint8_t */
#define DL_OFF_PWM_PWM 0u /* int16_t[3] */
#define DL_OFF_SET_ENCODERS_COUNTS 0u /* int32_t[3] */
#define DL_OFF_SET_ENCODERS_MASK 12u /* uint8_t */
#define DL_OFF_CLEAR_FAULTS_MASK 0u /* uint16_t */
#define DL_OFF_PING_HOST_TIME_US 0u /* uint32_t */
#define DL_OFF_HELLO_REPLY_NONCE 0u /* uint32_t */
#define DL_OFF_HELLO_REPLY_BOARD_ID 4u /* uint32_t */
#define DL_OFF_HELLO_REPLY_FIRMWARE_VERSION 8u /* uint16_t */
#define DL_OFF_HELLO_REPLY_CAPABILITIES 10u /* uint16_t */
#define DL_OFF_HELLO_REPLY_LOOP_HZ 12u /* uint16_t */
#define DL_OFF_HELLO_REPLY_JOINTS 14u /* uint8_t */
#define DL_OFF_HELLO_REPLY_RESET_CAUSE 15u /* uint8_t */
#define DL_OFF_TELEMETRY_BOARD_TIME_US 0u /* uint32_t */
#define DL_OFF_TELEMETRY_LAST_RX_SEQ 4u /* uint16_t */
#define DL_OFF_TELEMETRY_COUNTS 6u /* int32_t[3] */
#define DL_OFF_TELEMETRY_ADC 18u /* uint16_t[3] */
#define DL_OFF_TELEMETRY_PWM 24u /* int16_t[3] */
#define DL_OFF_TELEMETRY_STATUS 30u /* uint16_t */
#define DL_OFF_TELEMETRY_FAULTS 32u /* uint16_t */
#define DL_OFF_TELEMETRY_MODE 34u /* uint8_t */
#define DL_OFF_TELEMETRY_RX_ERRORS 35u /* uint8_t */
#define DL_OFF_PONG_HOST_TIME_US 0u /* uint32_t */
#define DL_OFF_PONG_BOARD_TIME_US 4u /* uint32_t */
#define DL_OFF_ACK_SEQ 0u /* uint16_t */
#define DL_OFF_ACK_MSG_TYPE 2u /* uint8_t */
#define DL_OFF_NACK_SEQ 0u /* uint16_t */
#define DL_OFF_NACK_MSG_TYPE 2u /* uint8_t */
#define DL_OFF_NACK_REASON 3u /* uint8_t */
#define DL_OFF_NACK_DETAIL 4u /* uint16_t */
#define DL_OFF_FAULT_BOARD_TIME_US 0u /* uint32_t */
#define DL_OFF_FAULT_LATCHED 4u /* uint16_t */
#define DL_OFF_FAULT_RAISED 6u /* uint16_t */
#define DL_OFF_FAULT_JOINT 8u /* uint8_t */

/* Modes (Config.mode, Telemetry.mode). */
#define DL_MODE_IDLE 0u
#define DL_MODE_PWM 1u
#define DL_MODE_JOINT_PID 2u

/* Nack reasons (Nack.reason). */
#define DL_NACK_VERSION 1u
#define DL_NACK_UNKNOWN_TYPE 2u
#define DL_NACK_BAD_LENGTH 3u
#define DL_NACK_BAD_FIELD 4u
#define DL_NACK_WRONG_MODE 5u
#define DL_NACK_FAULTED 6u
#define DL_NACK_UNSUPPORTED 7u

/* HelloReply.capabilities. */
#define DL_CAP_PWM (1u << 0)
#define DL_CAP_JOINT_PID (1u << 1)
#define DL_CAP_CURRENT_LIMIT (1u << 2)
#define DL_CAP_ESTOP_INPUT (1u << 3)
#define DL_CAP_EMULATED (1u << 4)

/* Telemetry.status (not latched). */
#define DL_ST_ENABLED (1u << 0)
#define DL_ST_CONFIGURED (1u << 1)
#define DL_ST_ENCODERS_SET (1u << 2)
#define DL_ST_LIMIT_0 (1u << 3)
#define DL_ST_LIMIT_1 (1u << 4)
#define DL_ST_LIMIT_2 (1u << 5)
#define DL_ST_SATURATED_0 (1u << 6)
#define DL_ST_SATURATED_1 (1u << 7)
#define DL_ST_SATURATED_2 (1u << 8)

/* Telemetry.faults, Fault.latched/raised, ClearFaults.mask (latched). */
#define DL_FLT_WATCHDOG (1u << 0)
#define DL_FLT_ESTOP (1u << 1)
#define DL_FLT_OVERCURRENT (1u << 2)
#define DL_FLT_LOOP_OVERRUN (1u << 3)
#define DL_FLT_RX_OVERRUN (1u << 4)
#define DL_FLT_ENCODER (1u << 5)
#define DL_FLT_ADC (1u << 6)
#define DL_FLT_RESET (1u << 7)

/* Config.flags and Setpoint.flags; other bits must be zero. */
#define DL_CFG_COMPLIANCE (1u << 0)
#define DL_CFG_AS_PRINTED (1u << 1)
#define DL_SP_LIMIT (1u << 0)

/* Fixed-point fraction bits (value = raw / 2^bits). */
#define DL_KP_FRAC_BITS 8u
#define DL_KI_FRAC_BITS 16u
#define DL_KD_FRAC_BITS 8u
#define DL_ALPHA_FRAC_BITS 16u
#define DL_LIMITER_FRAC_BITS 12u
#define DL_CURRENT_FRAC_BITS 4u

/* Other constants. */
#define DL_DEFAULT_WATCHDOG_MS 50u
#define DL_NOMINAL_ADC_ZERO_Q4 8192u
#define DL_ADC_FULL_SCALE_Q4 16368u
#define DL_NO_JOINT 0xFFu
/* END GENERATED defines */

/* ---- Little-endian field access ----------------------------------------------------------- */

static inline uint16_t dl_get_u16(const uint8_t *p)
{
    return (uint16_t)((uint16_t)p[0] | ((uint16_t)p[1] << 8));
}

static inline int16_t dl_get_i16(const uint8_t *p)
{
    return (int16_t)dl_get_u16(p);
}

static inline uint32_t dl_get_u32(const uint8_t *p)
{
    return (uint32_t)p[0] | ((uint32_t)p[1] << 8) | ((uint32_t)p[2] << 16) | ((uint32_t)p[3] << 24);
}

static inline int32_t dl_get_i32(const uint8_t *p)
{
    return (int32_t)dl_get_u32(p);
}

static inline void dl_put_u16(uint8_t *p, uint16_t v)
{
    p[0] = (uint8_t)v;
    p[1] = (uint8_t)(v >> 8);
}

static inline void dl_put_i16(uint8_t *p, int16_t v)
{
    dl_put_u16(p, (uint16_t)v);
}

static inline void dl_put_u32(uint8_t *p, uint32_t v)
{
    p[0] = (uint8_t)v;
    p[1] = (uint8_t)(v >> 8);
    p[2] = (uint8_t)(v >> 16);
    p[3] = (uint8_t)(v >> 24);
}

static inline void dl_put_i32(uint8_t *p, int32_t v)
{
    dl_put_u32(p, (uint32_t)v);
}

/* ---- CRC-16/CCITT-FALSE: poly 0x1021, init 0xFFFF, no reflection, no final XOR ------------- */
/* avr-libc's _crc_xmodem_update() from <util/crc16.h> is the same update step (start it from
 * DL_CRC_INIT, not XMODEM's 0); dl_crc16_update is a faster byte-wise form of it. */

/* One byte into a running CRC. */
uint16_t dl_crc16_update(uint16_t crc, uint8_t byte);
/* The CRC of len bytes (DL_CRC_CHECK for the ASCII bytes "123456789"). */
uint16_t dl_crc16(const uint8_t *data, size_t len);

/* ---- COBS ------------------------------------------------------------------------------------ */

/* Encodes len <= 253 bytes of src (one frame body) into dst (capacity cap; no delimiter written).
 * Returns the encoded length, exactly len + 1, or 0 if len > 253 or dst is too small. */
size_t dl_cobs_encode(const uint8_t *src, size_t len, uint8_t *dst, size_t cap);
/* Decodes one frame of at most 255 bytes (without its delimiter) from src into dst; dst may equal
 * src (decoding in place is safe: output never overtakes input). Returns the decoded length, or -1
 * if the input is malformed, longer than 255 bytes, or dst too small. */
int dl_cobs_decode(const uint8_t *src, size_t len, uint8_t *dst, size_t cap);

/* ---- Frames ---------------------------------------------------------------------------------- */

/* What became of a received frame. Corrupt frames (COBS, SHORT, CRC, OVERSIZE) are dropped
 * silently and counted in Telemetry.rx_errors; the others are answered with a Nack. */
typedef enum {
    DL_NONE = 0,      /* no frame completed yet */
    DL_FRAME,         /* a frame of this version, known type and right size: see dl_frame */
    DL_ERR_COBS,      /* malformed COBS */
    DL_ERR_SHORT,     /* shorter than header + CRC */
    DL_ERR_CRC,       /* CRC mismatch */
    DL_ERR_OVERSIZE,  /* more than DL_MAX_ENCODED bytes before a delimiter */
    DL_ERR_VERSION,   /* intact, another version: Nack DL_NACK_VERSION, detail DL_LINK_VERSION */
    DL_ERR_TYPE,      /* intact, unknown type: Nack DL_NACK_UNKNOWN_TYPE, detail the type */
    DL_ERR_LENGTH     /* intact, wrong payload size: Nack DL_NACK_BAD_LENGTH, detail the length */
} dl_result;

/* A received frame; payload points into the receiver's buffer, valid until the next byte. */
typedef struct {
    uint8_t version;
    uint8_t type;
    uint16_t seq;
    uint8_t payload_len;
    const uint8_t *payload;
} dl_frame;

/* The payload size of a type code, or -1 for a code this version does not define. */
int dl_payload_size(uint8_t type);

/* Writes the frame of one message into out (capacity cap >= DL_MAX_WIRE suffices): header, the
 * payload_len bytes of payload, CRC, COBS, delimiter. Returns the bytes to send, 0 on overflow. */
size_t dl_frame_encode(uint8_t type, uint16_t seq, const uint8_t *payload, size_t payload_len,
                       uint8_t *out, size_t cap);

/* Checks a decoded body (after COBS): size, CRC, version, type, payload size, in that order. On
 * DL_FRAME fills *frame (and on VERSION/TYPE/LENGTH fills version, type and seq for the Nack). */
dl_result dl_body_decode(const uint8_t *body, size_t len, dl_frame *frame);

/* The streaming receiver: feed it every byte the UART delivers. 78 bytes of RAM. */
typedef struct {
    uint8_t buf[DL_MAX_ENCODED];
    uint8_t len;
    uint8_t overflow; /* nonzero while discarding an oversize frame */
} dl_rx;

void dl_rx_init(dl_rx *rx);
/* One byte in. At a delimiter returns what the frame was (DL_FRAME with *frame filled, or an
 * error); otherwise DL_NONE. Empty frames (0x00 0x00) are skipped. */
dl_result dl_rx_push(dl_rx *rx, uint8_t byte, dl_frame *frame);

#ifdef __cplusplus
}
#endif

#endif /* DELTA_LINK_H */

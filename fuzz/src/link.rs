//! The serial link targets: the PC's streaming [`Decoder`] on any byte stream, and the board model
//! ([`Board`], the firmware's twin and the board emulator's core) on the PC → board direction.

use delta_core::board::{Board, Identity, Inputs, MemoryPort};
use delta_core::link::frame::{CRC_SIZE, HEADER_SIZE, MAX_BODY, encode};
use delta_core::link::{Decoder, LINK_VERSION, MessageType, cobs, crc};

/// The longest stream looked at, bytes: a few dozen frames.
pub const MAX_STREAM: usize = 4 * 1024;

/// Bytes as a serial port might deliver them: the first byte sets the chunk sizes (1 to 64), the
/// rest is the stream. Every frame decoded must encode back to a frame that decodes to itself, and the
/// decoder's counters add up.
pub fn link_decoder(data: &[u8]) {
    let Some((&chunking, stream)) = data.split_first() else {
        return;
    };
    let chunk = 1 + usize::from(chunking % 64);
    let mut decoder = Decoder::new();
    let mut results = 0u64;
    for piece in stream.chunks(chunk) {
        for result in decoder.feed(piece) {
            results += 1;
            let Ok(frame) = result else { continue };
            let wire = encode(frame.version, frame.seq, &frame.message);
            let mut again = Decoder::new();
            let back: Vec<_> = again.feed(wire.as_bytes()).collect();
            assert!(
                matches!(back.as_slice(), [Ok(f)] if *f == frame),
                "{frame:?} re-encoded as {wire:?} decodes as {back:?}"
            );
        }
        // The partial frame (held, or being discarded for its length) is what came since the
        // last delimiter.
        assert!(decoder.pending() as u64 <= decoder.stats().bytes);
    }
    let stats = decoder.stats();
    assert_eq!(stats.bytes, stream.len() as u64);
    assert_eq!(stats.frames + stats.dropped(), results, "{stats:?}");
    let delimiters = stream.iter().filter(|&&b| b == 0).count() as u64;
    assert!(
        results <= delimiters,
        "{results} frames from {delimiters} delimiters"
    );
}

/// The PC → board direction, as records: a tag byte, a length byte, then that many bytes.
/// - tag 0 (mod 4): raw bytes for the UART;
/// - tag 1: a frame of this protocol version with a correct CRC: a type byte (mod 16), a sequence
///   byte, then the payload, so that the fuzzer reaches the board's field checks and rules;
/// - tag 2: one 1 kHz tick, its inputs from the bytes;
/// - tag 3: a frame as tag 1 of the version in the first byte.
///
/// Whatever comes, every frame the board sends must decode on the PC's side.
pub fn board_frames(data: &[u8]) {
    let mut board = Board::new(Identity::EMULATOR);
    let mut port = MemoryPort::default();
    let mut pc = Decoder::new();
    board.boot(&mut port);
    let mut rest = data;
    while let [tag, len, tail @ ..] = rest {
        let n = usize::from(*len).min(tail.len());
        let (bytes, after) = tail.split_at(n);
        rest = after;
        match tag % 4 {
            0 => board.receive(bytes, &mut port),
            1 => board.receive(&valid_frame(LINK_VERSION, bytes), &mut port),
            2 => {
                board.tick(&inputs(bytes));
                board.service(&mut port);
            }
            _ => {
                let (version, bytes) = bytes.split_first().unwrap_or((&0, &[]));
                board.receive(&valid_frame(*version, bytes), &mut port);
            }
        }
        for result in pc.feed(&port.take_output()) {
            assert!(
                result.is_ok(),
                "the board sent a frame the PC refuses: {result:?}"
            );
        }
        let (counts, mask) = port.take_set_counts();
        assert!(
            mask <= 0b111,
            "SetEncoders of joints {mask:#b} ({counts:?})"
        );
    }
}

/// A COBS frame with a correct CRC and its delimiter: `version`, then from `bytes` a type (one of
/// the known codes, picked by the byte), a sequence number and the payload.
fn valid_frame(version: u8, bytes: &[u8]) -> Vec<u8> {
    let (&kind, bytes) = bytes.split_first().unwrap_or((&0, &[]));
    let (&seq, payload) = bytes.split_first().unwrap_or((&0, &[]));
    let kind = MessageType::ALL[usize::from(kind) % MessageType::ALL.len()];
    let payload = &payload[..payload.len().min(MAX_BODY - HEADER_SIZE - CRC_SIZE)];
    let mut body = vec![version, kind.code(), seq, 0];
    body.extend_from_slice(payload);
    let crc = crc::crc16(&body);
    body.extend_from_slice(&crc.to_le_bytes());
    let mut wire = vec![0u8; cobs::max_encoded_len(body.len()) + 1];
    let n = match cobs::encode(&body, &mut wire) {
        Ok(n) => n,
        Err(e) => panic!("a {}-byte body does not COBS-encode: {e:?}", body.len()),
    };
    wire.truncate(n);
    wire.push(0);
    wire
}

/// A tick's inputs from up to 15 bytes (missing ones are zero).
fn inputs(bytes: &[u8]) -> Inputs {
    let mut b = [0u8; 15];
    let n = bytes.len().min(b.len());
    b[..n].copy_from_slice(&bytes[..n]);
    let i32_at = |i: usize| i32::from_le_bytes([b[i], b[i + 1], b[i + 2], 0]) - (1 << 23);
    let u16_at = |i: usize| u16::from_le_bytes([b[i], b[i + 1]]) & 0x3FF;
    Inputs {
        counts: [i32_at(0), i32_at(3), i32_at(6)],
        adc: [u16_at(9), u16_at(11), u16_at(13)],
        adc_valid: b[14] & 1 != 0,
        encoder_errors: (b[14] >> 1) & 0b111,
        rx_overrun: b[14] & 0x10 != 0,
        loop_overrun: b[14] & 0x20 != 0,
    }
}

//! WebSocket frames as the server sends them (RFC 6455 §5.2), laid out once into bytes that every
//! client on a stream gets as they are: a server's frames are never masked, so one frame's bytes
//! are the same on every socket. That is what lets the stream writer ([`crate::fanout`]) frame a
//! state once and hand the same buffer to fifty sockets, where a WebSocket library per connection
//! would format and copy it fifty times.
//!
//! ```text
//! byte 0      FIN (0x80) | opcode (0x1 text, 0x2 binary, 0x8 close)
//! byte 1      payload length: 0-125 itself; 126: a u16 follows; 127: a u64 follows (big-endian);
//!             mask bit 0 (server to client)
//! then        the payload: for a close frame, the code (u16, big-endian) and the reason in UTF-8
//! ```

use bytes::{BufMut, Bytes, BytesMut};

/// What a frame carries.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Opcode {
    /// UTF-8 text: a JSON frame.
    Text = 0x1,
    /// Bytes: a MessagePack frame.
    Binary = 0x2,
    /// The closing handshake.
    Close = 0x8,
}

/// Largest close reason that fits a control frame's 125-byte payload beside its code.
const CLOSE_REASON_MAX: usize = 123;

/// One whole (FIN) unmasked frame carrying `payload`.
pub fn frame(opcode: Opcode, payload: &[u8]) -> Bytes {
    let mut out = BytesMut::with_capacity(payload.len() + 10);
    out.put_u8(0x80 | opcode as u8);
    match payload.len() {
        n @ 0..=125 => out.put_u8(n as u8),
        n @ 126..=0xffff => {
            out.put_u8(126);
            out.put_u16(n as u16);
        }
        n => {
            out.put_u8(127);
            out.put_u64(n as u64);
        }
    }
    out.put_slice(payload);
    out.freeze()
}

/// A close frame with `code` and `reason` (cut at a character boundary to fit a control frame).
pub fn close(code: u16, reason: &str) -> Bytes {
    let mut end = reason.len().min(CLOSE_REASON_MAX);
    while !reason.is_char_boundary(end) {
        end -= 1;
    }
    let mut payload = Vec::with_capacity(2 + end);
    payload.extend_from_slice(&code.to_be_bytes());
    payload.extend_from_slice(&reason.as_bytes()[..end]);
    frame(Opcode::Close, &payload)
}

#[cfg(test)]
mod tests {
    use super::*;
    use tungstenite::protocol::frame::coding::{CloseCode, Data, OpCode};
    use tungstenite::protocol::frame::{CloseFrame, Frame};

    /// The bytes tungstenite itself writes for the same frame.
    fn theirs(frame: Frame) -> Vec<u8> {
        let mut out = Vec::new();
        frame.format(&mut out).expect("format");
        out
    }

    #[test]
    fn data_frames_are_laid_out_as_tungstenite_lays_them_out_at_every_length_encoding() {
        for len in [0, 1, 125, 126, 600, 0xffff, 0x1_0000, 70_000] {
            let payload: Vec<u8> = (0..len).map(|i| (i % 251) as u8).collect();
            for (ours, op) in [(Opcode::Text, Data::Text), (Opcode::Binary, Data::Binary)] {
                let expected = theirs(Frame::message(payload.clone(), OpCode::Data(op), true));
                assert_eq!(
                    frame(ours, &payload).as_ref(),
                    expected,
                    "{len} bytes, {ours:?}"
                );
            }
        }
    }

    #[test]
    fn a_close_frame_carries_its_code_and_a_reason_cut_to_fit() {
        let expected = theirs(Frame::close(Some(CloseFrame {
            code: CloseCode::Away,
            reason: "server shutting down".into(),
        })));
        assert_eq!(close(1001, "server shutting down").as_ref(), expected);
        let long = "é".repeat(100);
        let cut = close(1009, &long);
        assert_eq!(cut[1] as usize, cut.len() - 2, "one length byte");
        assert!(
            cut.len() - 2 <= 125,
            "a control frame's payload fits 125 bytes"
        );
        assert!(
            std::str::from_utf8(&cut[4..]).is_ok(),
            "cut at a character boundary"
        );
    }
}

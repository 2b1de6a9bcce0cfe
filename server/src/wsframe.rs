//! WebSocket frames as the server sends them (RFC 6455 §5.2), laid out once into bytes that every
//! client on a stream gets as they are: a server's frames are never masked, so one frame's bytes
//! are the same on every socket. That is what lets the stream writer ([`crate::fanout`]) frame a
//! state once and hand the same buffer to fifty sockets, where a WebSocket library per connection
//! would format and copy it fifty times.
//!
//! The layout is tungstenite's own (`Frame::format`), the library that reads the clients' commands
//! on the same sockets: one whole (FIN), unmasked frame. What it costs: the payload is moved into
//! the frame without a copy (a `String` or `Vec` becomes `Bytes` as it is), and copied once behind
//! the header into the buffer every client is sent, as the layout by hand copied it; the frame is
//! laid out once per state per stream, not per client.

use bytes::Bytes;
use tungstenite::protocol::frame::coding::{CloseCode, Control, Data, OpCode};
use tungstenite::protocol::frame::{CloseFrame, Frame, FrameHeader};

/// What a frame carries.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Opcode {
    /// UTF-8 text: a JSON frame.
    Text,
    /// Bytes: a MessagePack frame.
    Binary,
    /// The closing handshake.
    Close,
}

impl From<Opcode> for OpCode {
    fn from(opcode: Opcode) -> Self {
        match opcode {
            Opcode::Text => OpCode::Data(Data::Text),
            Opcode::Binary => OpCode::Data(Data::Binary),
            Opcode::Close => OpCode::Control(Control::Close),
        }
    }
}

/// Largest close reason that fits a control frame's 125-byte payload beside its code: tungstenite
/// lays out a longer one as it is, which a client's library refuses as a protocol error.
const CLOSE_REASON_MAX: usize = 123;

/// One whole (FIN) unmasked frame carrying `payload`.
pub fn frame(opcode: Opcode, payload: impl Into<Bytes>) -> Bytes {
    let header = FrameHeader {
        opcode: opcode.into(),
        ..FrameHeader::default()
    };
    lay_out(Frame::from_payload(header, payload.into()))
}

/// A close frame with `code` and `reason` (cut at a character boundary to fit a control frame).
pub fn close(code: u16, reason: &str) -> Bytes {
    let mut end = reason.len().min(CLOSE_REASON_MAX);
    while !reason.is_char_boundary(end) {
        end -= 1;
    }
    lay_out(Frame::close(Some(CloseFrame {
        code: CloseCode::from(code),
        reason: reason[..end].into(),
    })))
}

/// `frame`'s bytes on the wire, in one buffer of their exact size.
fn lay_out(frame: Frame) -> Bytes {
    let mut out = Vec::with_capacity(frame.len());
    // Writing into a `Vec` does not fail, and an unmasked frame has nothing else to fail on.
    let _ = frame.format(&mut out);
    Bytes::from(out)
}

#[cfg(test)]
mod tests {
    use std::io::Cursor;

    use super::*;

    /// The bytes tungstenite itself writes for the same frame.
    fn theirs(frame: Frame) -> Vec<u8> {
        let mut out = Vec::new();
        frame.format(&mut out).expect("format");
        out
    }

    /// What tungstenite reads back from `bytes`: the header, and the payload's length.
    fn parsed(bytes: &[u8]) -> (FrameHeader, u64) {
        FrameHeader::parse(&mut Cursor::new(bytes))
            .expect("a header")
            .expect("a whole header")
    }

    #[test]
    fn data_frames_are_laid_out_as_tungstenite_lays_them_out_at_every_length_encoding() {
        // 0-125: the length in byte 1; 126-65535: 126 and a u16; beyond: 127 and a u64.
        for (len, length_byte, header_len) in [
            (0, 0, 2),
            (1, 1, 2),
            (125, 125, 2),
            (126, 126, 4),
            (600, 126, 4),
            (0xffff, 126, 4),
            (0x1_0000, 127, 10),
            (70_000, 127, 10),
        ] {
            let payload: Vec<u8> = (0..len).map(|i| (i % 251) as u8).collect();
            for (ours, op) in [(Opcode::Text, Data::Text), (Opcode::Binary, Data::Binary)] {
                let expected = theirs(Frame::message(payload.clone(), OpCode::Data(op), true));
                let bytes = frame(ours, payload.clone());
                assert_eq!(bytes.as_ref(), expected, "{len} bytes, {ours:?}");
                assert_eq!(bytes[1], length_byte, "{len} bytes: unmasked, its length");
                assert_eq!(bytes.len(), header_len + len, "{len} bytes");
                assert_eq!(&bytes[header_len..], payload.as_slice(), "{len} bytes");
            }
        }
    }

    #[test]
    fn each_opcode_is_a_whole_frame_of_its_own_code() {
        for (ours, code, theirs) in [
            (Opcode::Text, 0x1, OpCode::Data(Data::Text)),
            (Opcode::Binary, 0x2, OpCode::Data(Data::Binary)),
            (Opcode::Close, 0x8, OpCode::Control(Control::Close)),
        ] {
            let bytes = frame(ours, vec![3, 0xe9]);
            assert_eq!(bytes[0], 0x80 | code, "{ours:?}: FIN and its code");
            let (header, len) = parsed(&bytes);
            assert_eq!(header.opcode, theirs, "{ours:?}");
            assert!(header.is_final && header.mask.is_none(), "{ours:?}");
            assert_eq!(len, 2);
        }
    }

    #[test]
    fn a_close_frame_carries_its_code_and_a_reason_cut_to_fit() {
        let expected = theirs(Frame::close(Some(CloseFrame {
            code: CloseCode::Away,
            reason: "server shutting down".into(),
        })));
        let bytes = close(1001, "server shutting down");
        assert_eq!(bytes.as_ref(), expected);
        assert_eq!(
            &bytes[..4],
            [0x88, 22, 0x03, 0xe9],
            "FIN close, 22 bytes, 1001"
        );
        // 100 two-byte characters: 123 bytes would split the 62nd, so 61 of them are kept.
        let long = "é".repeat(100);
        let cut = close(1009, &long);
        let (header, len) = parsed(&cut);
        assert_eq!(header.opcode, OpCode::Control(Control::Close));
        assert_eq!(len as usize, cut.len() - 2, "one length byte");
        assert_eq!(len, 2 + 122, "a control frame's payload fits 125 bytes");
        assert_eq!(&cut[2..4], 1009u16.to_be_bytes());
        assert_eq!(
            std::str::from_utf8(&cut[4..]),
            Ok("é".repeat(61).as_str()),
            "cut at a character boundary"
        );
        // A reason that fits is kept whole, up to the last byte.
        let fits = "x".repeat(CLOSE_REASON_MAX);
        assert_eq!(close(1000, &fits).len(), 2 + 2 + CLOSE_REASON_MAX);
    }
}

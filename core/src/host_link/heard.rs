//! What the port said while the first handshake waited: nothing, garbage, or frames that were not
//! the answer. The start-up error that stops the server quotes it, so that a person at the bench
//! knows whether to check the cable, the baud rate or the firmware.

use crate::link::LinkError;

/// Bytes quoted from the start of what arrived.
const QUOTED: usize = 12;

/// The tally.
#[derive(Debug, Clone, Default)]
pub struct Heard {
    bytes: u64,
    first: [u8; QUOTED],
    first_len: usize,
    frames: u64,
    crc_errors: u64,
    other_errors: u64,
    lost: Option<String>,
}

impl Heard {
    /// Bytes arrived.
    pub fn bytes(&mut self, bytes: &[u8]) {
        for &b in bytes {
            if self.first_len < QUOTED {
                self.first[self.first_len] = b;
                self.first_len += 1;
            }
        }
        self.bytes += bytes.len() as u64;
    }

    /// A valid frame that was not the answer.
    pub fn frame(&mut self) {
        self.frames += 1;
    }

    /// A frame that could not be read.
    pub fn error(&mut self, e: &LinkError) {
        match e {
            LinkError::Crc { .. } => self.crc_errors += 1,
            _ => self.other_errors += 1,
        }
    }

    /// The port went away while waiting.
    pub fn port_lost(&mut self, reason: &str) {
        self.lost = Some(reason.to_owned());
    }

    /// "heard nothing (0 bytes)", "heard 37 bytes but no valid frame (2 CRC errors, ...)", ...
    pub fn describe(&self) -> String {
        if self.bytes == 0 {
            let lost = self
                .lost
                .as_ref()
                .map(|r| format!(", and the port went away ({r})"))
                .unwrap_or_default();
            return format!("heard nothing (0 bytes){lost}");
        }
        let quoted: Vec<String> = self.first[..self.first_len]
            .iter()
            .map(|b| format!("{b:02x}"))
            .collect();
        let what = if self.frames > 0 {
            format!(
                "{} valid frame{} but no HelloReply to the server's Hello",
                self.frames,
                if self.frames == 1 { "" } else { "s" }
            )
        } else {
            "no valid frame".to_owned()
        };
        format!(
            "heard {} bytes, {what} ({} CRC errors, {} other bad frames; the first bytes: {})",
            self.bytes,
            self.crc_errors,
            self.other_errors,
            quoted.join(" ")
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn silence_garbage_and_stray_frames_read_differently() {
        assert_eq!(Heard::default().describe(), "heard nothing (0 bytes)");
        let mut h = Heard::default();
        h.bytes(b"hello world, at 9600 baud");
        h.error(&LinkError::Crc {
            computed: 1,
            received: 2,
        });
        let text = h.describe();
        assert!(
            text.starts_with("heard 25 bytes, no valid frame (1 CRC errors"),
            "{text}"
        );
        assert!(text.contains("68 65 6c 6c 6f"), "{text}");
        h.frame();
        assert!(h.describe().contains("1 valid frame but no HelloReply"));
    }
}

//! Little-endian field readers and writers over a payload, with no way to panic: the frame layer
//! checks a payload's length against its type's fixed size before a reader sees it, and a writer
//! owns a buffer as large as the largest payload.

use super::message::MAX_PAYLOAD;

/// Writes fields one after another into a payload buffer.
#[derive(Debug, Clone)]
pub(crate) struct Writer {
    buf: [u8; MAX_PAYLOAD],
    len: usize,
}

impl Writer {
    pub(crate) fn new() -> Self {
        Self {
            buf: [0; MAX_PAYLOAD],
            len: 0,
        }
    }

    /// The bytes written so far.
    pub(crate) fn as_bytes(&self) -> &[u8] {
        &self.buf[..self.len]
    }

    fn put<const N: usize>(&mut self, bytes: [u8; N]) {
        // Every layout is at most MAX_PAYLOAD bytes (tests check each); a longer one would be cut.
        if let Some(dst) = self.buf.get_mut(self.len..self.len + N) {
            dst.copy_from_slice(&bytes);
            self.len += N;
        }
    }

    pub(crate) fn u8(&mut self, v: u8) {
        self.put([v]);
    }
    pub(crate) fn u16(&mut self, v: u16) {
        self.put(v.to_le_bytes());
    }
    pub(crate) fn i16(&mut self, v: i16) {
        self.put(v.to_le_bytes());
    }
    pub(crate) fn u32(&mut self, v: u32) {
        self.put(v.to_le_bytes());
    }
    pub(crate) fn i32(&mut self, v: i32) {
        self.put(v.to_le_bytes());
    }
    pub(crate) fn u16s(&mut self, v: &[u16; 3]) {
        v.iter().for_each(|&x| self.u16(x));
    }
    pub(crate) fn i16s(&mut self, v: &[i16; 3]) {
        v.iter().for_each(|&x| self.i16(x));
    }
    pub(crate) fn i32s(&mut self, v: &[i32; 3]) {
        v.iter().for_each(|&x| self.i32(x));
    }
}

/// Reads fields one after another from a payload whose length the caller has checked.
#[derive(Debug, Clone)]
pub(crate) struct Reader<'a> {
    bytes: &'a [u8],
    pos: usize,
}

impl<'a> Reader<'a> {
    pub(crate) fn new(bytes: &'a [u8]) -> Self {
        Self { bytes, pos: 0 }
    }

    /// Offset of the next field, bytes: where a field error points.
    pub(crate) fn offset(&self) -> usize {
        self.pos
    }

    fn take<const N: usize>(&mut self) -> [u8; N] {
        let mut out = [0; N];
        if let Some(src) = self.bytes.get(self.pos..self.pos + N) {
            out.copy_from_slice(src);
        }
        self.pos += N;
        out
    }

    pub(crate) fn u8(&mut self) -> u8 {
        self.take::<1>()[0]
    }
    pub(crate) fn u16(&mut self) -> u16 {
        u16::from_le_bytes(self.take())
    }
    pub(crate) fn i16(&mut self) -> i16 {
        i16::from_le_bytes(self.take())
    }
    pub(crate) fn u32(&mut self) -> u32 {
        u32::from_le_bytes(self.take())
    }
    pub(crate) fn i32(&mut self) -> i32 {
        i32::from_le_bytes(self.take())
    }
    pub(crate) fn u16s(&mut self) -> [u16; 3] {
        [self.u16(), self.u16(), self.u16()]
    }
    pub(crate) fn i16s(&mut self) -> [i16; 3] {
        [self.i16(), self.i16(), self.i16()]
    }
    pub(crate) fn i32s(&mut self) -> [i32; 3] {
        [self.i32(), self.i32(), self.i32()]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn little_endian_round_trip() {
        let mut w = Writer::new();
        w.u8(0xAB);
        w.u16(0x1234);
        w.i16(-2);
        w.u32(0xDEAD_BEEF);
        w.i32(-100_000);
        assert_eq!(
            w.as_bytes(),
            [
                0xAB, 0x34, 0x12, 0xFE, 0xFF, 0xEF, 0xBE, 0xAD, 0xDE, 0x60, 0x79, 0xFE, 0xFF
            ]
        );
        let mut r = Reader::new(w.as_bytes());
        assert_eq!(r.u8(), 0xAB);
        assert_eq!(r.u16(), 0x1234);
        assert_eq!(r.i16(), -2);
        assert_eq!(r.u32(), 0xDEAD_BEEF);
        assert_eq!(r.i32(), -100_000);
        assert_eq!(r.offset(), 13);
    }

    #[test]
    fn reading_past_the_end_gives_zeros() {
        let mut r = Reader::new(&[1]);
        assert_eq!(r.u32(), 0);
    }
}

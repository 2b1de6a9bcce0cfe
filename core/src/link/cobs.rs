//! Consistent Overhead Byte Stuffing (Cheshire and Baker, 1999): rewrites a frame so that it holds no
//! 0x00 byte, which then marks the end of every frame on the wire. A reader that joins mid-stream, or
//! loses bytes, is back in step at the next 0x00.
//!
//! Each run of up to 254 non-zero bytes is preceded by a code byte, one more than the run's length;
//! a code below 0xFF stands for the run followed by a zero (dropped after the last run). A frame of
//! n ≤ 253 bytes — every frame of this protocol — encodes to exactly n + 1 bytes.
//!
//! Both directions are bounded by the caller's buffers and never panic.

/// Encoded length of an `n`-byte input in the worst case: one code byte per started run of 254.
pub const fn max_encoded_len(n: usize) -> usize {
    n + n / 254 + 1
}

/// Why a COBS encode or decode stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CobsError {
    /// The output buffer is too small.
    OutputFull,
    /// A code byte points past the end of the input, or the input holds a zero.
    Malformed,
}

/// Encodes `src` into `dst`, returning the encoded length (no delimiter is written).
pub fn encode(src: &[u8], dst: &mut [u8]) -> Result<usize, CobsError> {
    let mut code_at = 0;
    let mut out = 1;
    let mut code: u8 = 1;
    for &byte in src {
        if byte == 0 {
            put(dst, code_at, code)?;
            code_at = out;
            out += 1;
            code = 1;
        } else {
            put(dst, out, byte)?;
            out += 1;
            code += 1;
            if code == 0xFF {
                put(dst, code_at, code)?;
                code_at = out;
                out += 1;
                code = 1;
            }
        }
    }
    put(dst, code_at, code)?;
    Ok(out)
}

/// Decodes `src` (one frame, without its delimiter) into `dst`, returning the decoded length.
pub fn decode(src: &[u8], dst: &mut [u8]) -> Result<usize, CobsError> {
    let mut i = 0;
    let mut out = 0;
    while let Some(&code) = src.get(i) {
        if code == 0 {
            return Err(CobsError::Malformed);
        }
        i += 1;
        let run = usize::from(code) - 1;
        let data = src.get(i..i + run).ok_or(CobsError::Malformed)?;
        if data.contains(&0) {
            return Err(CobsError::Malformed);
        }
        dst.get_mut(out..out + run)
            .ok_or(CobsError::OutputFull)?
            .copy_from_slice(data);
        i += run;
        out += run;
        if code != 0xFF && i < src.len() {
            put(dst, out, 0)?;
            out += 1;
        }
    }
    Ok(out)
}

fn put(dst: &mut [u8], at: usize, byte: u8) -> Result<(), CobsError> {
    *dst.get_mut(at).ok_or(CobsError::OutputFull)? = byte;
    Ok(())
}

#[cfg(test)]
mod tests {
    use proptest::prelude::*;

    use super::*;

    fn round_trip(src: &[u8]) -> Vec<u8> {
        let mut enc = vec![0u8; max_encoded_len(src.len())];
        let n = encode(src, &mut enc).expect("buffer of the worst-case size");
        assert!(!enc[..n].contains(&0), "encoded frame holds a zero");
        let mut dec = vec![0u8; src.len()];
        let m = decode(&enc[..n], &mut dec).expect("own encoding decodes");
        dec.truncate(m);
        dec
    }

    #[test]
    fn known_vectors() {
        // From the COBS paper and its common test vectors.
        let cases: [(&[u8], &[u8]); 6] = [
            (&[], &[0x01]),
            (&[0x00], &[0x01, 0x01]),
            (&[0x00, 0x00], &[0x01, 0x01, 0x01]),
            (&[0x11, 0x22, 0x00, 0x33], &[0x03, 0x11, 0x22, 0x02, 0x33]),
            (&[0x11, 0x22, 0x33, 0x44], &[0x05, 0x11, 0x22, 0x33, 0x44]),
            (&[0x11, 0x00, 0x00, 0x00], &[0x02, 0x11, 0x01, 0x01, 0x01]),
        ];
        for (src, want) in cases {
            let mut enc = [0u8; 16];
            let n = encode(src, &mut enc).unwrap();
            assert_eq!(&enc[..n], want, "encode {src:02x?}");
            let mut dec = [0u8; 16];
            let m = decode(want, &mut dec).unwrap();
            assert_eq!(&dec[..m], src, "decode {want:02x?}");
        }
    }

    #[test]
    fn long_runs_split_at_254() {
        for len in [253, 254, 255, 508, 509, 600] {
            let src: Vec<u8> = (0..len).map(|i| (i % 255 + 1) as u8).collect();
            assert_eq!(round_trip(&src), src, "len {len}");
            let mut enc = vec![0u8; max_encoded_len(len)];
            assert!(encode(&src, &mut enc).unwrap() <= max_encoded_len(len));
        }
    }

    #[test]
    fn small_frames_cost_one_byte() {
        for len in 0..=253 {
            let src = vec![0x5Au8; len];
            let mut enc = vec![0u8; 300];
            assert_eq!(encode(&src, &mut enc).unwrap(), len + 1);
        }
    }

    #[test]
    fn malformed_input_is_refused() {
        let mut dst = [0u8; 16];
        assert_eq!(decode(&[0x05, 0x11], &mut dst), Err(CobsError::Malformed));
        assert_eq!(decode(&[0x02, 0x00], &mut dst), Err(CobsError::Malformed));
        assert_eq!(decode(&[0x00], &mut dst), Err(CobsError::Malformed));
        assert_eq!(
            decode(&[0x03, 0x11, 0x22, 0x02], &mut [0u8; 2]),
            Err(CobsError::OutputFull)
        );
        assert_eq!(
            encode(&[1, 2, 3], &mut [0u8; 3]),
            Err(CobsError::OutputFull)
        );
    }

    proptest! {
        #[test]
        fn round_trips(src in proptest::collection::vec(any::<u8>(), 0..700)) {
            prop_assert_eq!(round_trip(&src), src);
        }

        #[test]
        fn decoding_never_panics(src in proptest::collection::vec(any::<u8>(), 0..300)) {
            let mut dst = [0u8; 256];
            let _ = decode(&src, &mut dst);
        }
    }
}

//! CRC-16/CCITT-FALSE (also catalogued as CRC-16/IBM-3740): polynomial 0x1021, initial value 0xFFFF,
//! no reflection of input or output, no final XOR. Its check value (the CRC of the ASCII bytes
//! "123456789") is 0x29B1.
//!
//! On the board, avr-libc's `_crc_xmodem_update(crc, byte)` (`<util/crc16.h>`) computes the same
//! CRC byte by byte when started from 0xFFFF instead of XMODEM's 0.

/// The generator polynomial, x¹⁶ + x¹² + x⁵ + 1, without its x¹⁶ term.
pub const POLY: u16 = 0x1021;
/// The register's value before the first byte.
pub const INIT: u16 = 0xFFFF;
/// The CRC of b"123456789", the catalogue's check value.
pub const CHECK: u16 = 0x29B1;

/// The CRC register after each possible top byte, so a byte costs one lookup.
const TABLE: [u16; 256] = {
    let mut table = [0u16; 256];
    let mut i = 0;
    while i < 256 {
        let mut crc = (i as u16) << 8;
        let mut bit = 0;
        while bit < 8 {
            crc = if crc & 0x8000 != 0 {
                (crc << 1) ^ POLY
            } else {
                crc << 1
            };
            bit += 1;
        }
        table[i] = crc;
        i += 1;
    }
    table
};

/// Feeds `bytes` into a running CRC register (start from [`INIT`]).
pub fn update(crc: u16, bytes: &[u8]) -> u16 {
    bytes.iter().fold(crc, |crc, &b| {
        (crc << 8) ^ TABLE[usize::from((crc >> 8) as u8 ^ b)]
    })
}

/// The CRC of `bytes`.
pub fn crc16(bytes: &[u8]) -> u16 {
    update(INIT, bytes)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The reference definition, one bit at a time, as the firmware may write it.
    fn bitwise(bytes: &[u8]) -> u16 {
        let mut crc = INIT;
        for &b in bytes {
            crc ^= u16::from(b) << 8;
            for _ in 0..8 {
                crc = if crc & 0x8000 != 0 {
                    (crc << 1) ^ POLY
                } else {
                    crc << 1
                };
            }
        }
        crc
    }

    #[test]
    fn check_value() {
        assert_eq!(crc16(b"123456789"), CHECK);
        assert_eq!(bitwise(b"123456789"), CHECK);
    }

    #[test]
    fn empty_input_is_the_initial_value() {
        assert_eq!(crc16(&[]), INIT);
    }

    #[test]
    fn table_matches_the_bitwise_definition() {
        let bytes: Vec<u8> = (0..=255u8).chain((0..=255u8).rev()).collect();
        for len in 0..bytes.len() {
            assert_eq!(crc16(&bytes[..len]), bitwise(&bytes[..len]), "len {len}");
        }
    }

    #[test]
    fn update_is_incremental() {
        let (a, b) = b"123456789".split_at(4);
        assert_eq!(update(update(INIT, a), b), CHECK);
    }
}

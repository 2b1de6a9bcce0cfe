//! Damage done to the line on purpose, by the benches that stand in for a board
//! (`delta-server emulate-board`, `delta-hil`): their `corrupt P` flips one bit in a share of the
//! board's frames, so the PC's decoder, its counters and the session's recovery meet real CRC
//! errors. [`Splitter`] cuts a raw byte stream into frames at their 0x00 delimiters, so that a
//! bench can act on whole frames; [`Corrupter`] picks the frames and the bits, repeatably.

use crate::rng::Rng;

/// Collects bytes into frames.
#[derive(Debug, Default)]
pub struct Splitter {
    partial: Vec<u8>,
}

impl Splitter {
    /// Feeds bytes; calls `frame` with each completed frame, its delimiter included. A lone
    /// delimiter (the firmware sends one at boot) is a frame of one byte.
    pub fn feed(&mut self, bytes: &[u8], mut frame: impl FnMut(&mut Vec<u8>)) {
        for &b in bytes {
            self.partial.push(b);
            if b == 0x00 {
                frame(&mut self.partial);
                self.partial.clear();
            }
        }
    }

    /// Forgets a partial frame (when the link is cut).
    pub fn clear(&mut self) {
        self.partial.clear();
    }
}

/// Corrupts a share of frames: one bit of one byte (never the delimiter) flipped.
#[derive(Debug)]
pub struct Corrupter {
    share: f64,
    rng: Rng,
    corrupted: u64,
}

impl Corrupter {
    /// Corrupts nothing until told to; `seed` makes the choice of frames and bits repeatable.
    pub fn new(seed: u64) -> Self {
        Self {
            share: 0.0,
            rng: Rng::new(seed),
            corrupted: 0,
        }
    }

    /// The share of frames to corrupt, 0..=1.
    pub fn set_share(&mut self, share: f64) {
        self.share = share.clamp(0.0, 1.0);
    }

    /// Frames corrupted so far.
    pub fn corrupted(&self) -> u64 {
        self.corrupted
    }

    /// Maybe flips a bit in `frame` (its last byte is the delimiter).
    pub fn apply(&mut self, frame: &mut [u8]) {
        let body = frame.len().saturating_sub(1);
        if body == 0 || self.share <= 0.0 || self.rng.uniform() >= self.share {
            return;
        }
        let at = ((self.rng.uniform() * body as f64) as usize).min(body - 1);
        let bit = ((self.rng.uniform() * 8.0) as u32).min(7);
        frame[at] ^= 1 << bit;
        self.corrupted += 1;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frames_end_at_delimiters_and_partials_wait() {
        let mut s = Splitter::default();
        let mut got = Vec::new();
        s.feed(&[0, 1, 2, 0, 3], |f| got.push(f.clone()));
        assert_eq!(got, vec![vec![0], vec![1, 2, 0]]);
        s.feed(&[4, 0], |f| got.push(f.clone()));
        assert_eq!(got.last(), Some(&vec![3, 4, 0]));
    }

    #[test]
    fn the_share_of_corrupted_frames_is_the_share_asked_and_only_one_bit_moves() {
        let mut c = Corrupter::new(7);
        let clean = [5u8, 6, 7, 8, 0];
        let mut f = clean;
        c.apply(&mut f);
        assert_eq!(f, clean, "share 0 corrupts nothing");
        c.set_share(0.25);
        let n = 4000;
        for _ in 0..n {
            let mut f = clean;
            c.apply(&mut f);
            let flipped: u32 = f
                .iter()
                .zip(&clean)
                .map(|(a, b)| (a ^ b).count_ones())
                .sum();
            assert!(flipped <= 1);
            assert_eq!(f[4], 0, "the delimiter stays");
        }
        let share = c.corrupted() as f64 / f64::from(n);
        assert!((share - 0.25).abs() < 0.03, "{share}");
    }
}

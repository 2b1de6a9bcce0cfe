//! Counting lost frames from sequence numbers. Each side numbers its frames 0, 1, 2, … (wrapping at
//! 2¹⁶); a receiver that sees a jump knows how many frames the link lost, including those lost
//! whole, which no CRC error counts.

/// Tracks one peer's sequence numbers.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct SeqTracker {
    last: Option<u16>,
    /// Frames observed.
    pub received: u64,
    /// Frames missing between those observed.
    pub lost: u64,
    /// Frames that came with a sequence number at or before the last one (repeats, reordering, or
    /// a peer that restarted its count).
    pub stale: u64,
}

impl SeqTracker {
    /// A tracker that has seen nothing.
    pub fn new() -> Self {
        Self::default()
    }

    /// Records frame `seq`; returns how many frames were lost just before it. A jump back of up to
    /// half the sequence space counts as stale (not as 65 000 lost frames).
    pub fn observe(&mut self, seq: u16) -> u16 {
        self.received += 1;
        let Some(last) = self.last else {
            self.last = Some(seq);
            return 0;
        };
        let gap = seq.wrapping_sub(last.wrapping_add(1));
        if gap < 0x8000 {
            self.lost += u64::from(gap);
            self.last = Some(seq);
            gap
        } else {
            self.stale += 1;
            0
        }
    }

    /// Forgets the last number (after a reconnect: the peer may have restarted at 0).
    pub fn reset(&mut self) {
        self.last = None;
    }

    /// The last sequence number seen in order.
    pub fn last(&self) -> Option<u16> {
        self.last
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn counts_gaps_across_the_wrap() {
        let mut t = SeqTracker::new();
        assert_eq!(t.observe(65_534), 0);
        assert_eq!(t.observe(65_535), 0);
        assert_eq!(t.observe(2), 2);
        assert_eq!((t.received, t.lost, t.stale), (3, 2, 0));
    }

    #[test]
    fn repeats_are_stale_not_lost() {
        let mut t = SeqTracker::new();
        t.observe(10);
        assert_eq!(t.observe(10), 0);
        assert_eq!(t.observe(9), 0);
        assert_eq!(t.observe(11), 0);
        assert_eq!((t.lost, t.stale), (0, 2));
    }
}

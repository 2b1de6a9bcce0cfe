//! Quadrature signals of an incremental encoder: the channel levels that show a count, and the
//! single-channel steps that move the pins from one count to another, as a real encoder's disc
//! does (the harness drives these edges into the firmware's external interrupts).

/// Channel levels (A, B) at `count`: counting up runs 00, 10, 11, 01 (A leads B), the order
/// `firmware/src/periph.c` decodes as +1.
pub fn levels(count: i32) -> (bool, bool) {
    match count.rem_euclid(4) {
        0 => (false, false),
        1 => (true, false),
        2 => (true, true),
        _ => (false, true),
    }
}

/// One count step of one joint's encoder.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Step {
    /// The joint.
    pub joint: usize,
    /// +1 or −1.
    pub direction: i32,
}

/// The steps from counts `from` to counts `to`, the joints taking turns (so that, spread over a
/// substep, no joint's edges bunch up).
pub fn steps(from: [i32; 3], to: [i32; 3]) -> Vec<Step> {
    let mut left = [0, 1, 2].map(|j| to[j].abs_diff(from[j]));
    let mut out = Vec::with_capacity(left.iter().map(|&n| n as usize).sum());
    while left.iter().any(|&n| n > 0) {
        for joint in 0..3 {
            if left[joint] > 0 {
                left[joint] -= 1;
                out.push(Step {
                    joint,
                    direction: if to[joint] > from[joint] { 1 } else { -1 },
                });
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_count_step_flips_exactly_one_channel() {
        for count in -9..9 {
            let (a0, b0) = levels(count);
            let (a1, b1) = levels(count + 1);
            assert_eq!(u8::from(a0 != a1) + u8::from(b0 != b1), 1, "at {count}");
        }
        assert_eq!(levels(0), levels(4));
        assert_eq!(levels(-1), levels(3));
    }

    #[test]
    fn steps_interleave_the_joints_and_add_up() {
        let s = steps([0, 5, 0], [2, 3, 0]);
        assert_eq!(s.len(), 4);
        assert_eq!(
            s.iter().map(|s| (s.joint, s.direction)).collect::<Vec<_>>(),
            [(0, 1), (1, -1), (0, 1), (1, -1)]
        );
        assert!(steps([7; 3], [7; 3]).is_empty());
    }
}

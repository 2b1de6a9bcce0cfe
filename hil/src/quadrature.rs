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

/// One quadrature edge of one joint's encoder within a substep.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Edge {
    /// When, as a fraction of the substep (0 its start, 1 its end).
    pub at: f64,
    /// The joint.
    pub joint: usize,
    /// +1 or −1.
    pub direction: i32,
}

/// The edges that take each joint's shown count `from[j]` to `to[j]`, each at the moment the
/// joint's position, moving linearly over the substep from `start[j]` to `end[j]` (in counts,
/// the encoder's continuous reading), crosses that edge's window boundary: a count c is shown
/// for positions in [c − ½, c + ½), so c → c + 1 happens at c + ½ and c → c − 1 at c − ½. As
/// a real disc does, a joint's edges come as far apart as its speed makes them, and the joints'
/// edges are independent (two may coincide). Sorted by time, ties in joint order.
pub fn edges(from: [i32; 3], to: [i32; 3], start: [f64; 3], end: [f64; 3]) -> Vec<Edge> {
    let mut out = Vec::new();
    for joint in 0..3 {
        let direction = if to[joint] > from[joint] { 1 } else { -1 };
        let span = end[joint] - start[joint];
        for k in 0..to[joint].abs_diff(from[joint]) {
            let k = i32::try_from(k).unwrap_or(i32::MAX);
            let boundary = f64::from(from[joint]) + f64::from(direction) * (f64::from(k) + 0.5);
            let at = (boundary - start[joint]) / span;
            // Outside the substep (the shown count lagged, or a stand-still): at its end.
            let at = if at.is_finite() {
                at.clamp(0.0, 1.0)
            } else {
                1.0
            };
            out.push(Edge {
                at,
                joint,
                direction,
            });
        }
    }
    // Stable: each joint's own edges keep their order, and ties go in joint order.
    out.sort_by(|a, b| a.at.total_cmp(&b.at));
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
    fn edges_come_when_the_position_crosses_each_window() {
        // Joint 0 moves 4 counts at constant speed (from the middle of count 0's window to the
        // middle of count 4's): an edge every quarter substep, at ⅛, ⅜, ⅝, ⅞.
        let e = edges([0, 5, 0], [4, 4, 0], [0.0, 5.0, 0.0], [4.0, 4.4, 0.0]);
        let j0: Vec<f64> = e.iter().filter(|e| e.joint == 0).map(|e| e.at).collect();
        assert_eq!(j0, [0.125, 0.375, 0.625, 0.875]);
        // Joint 1 moves down 0.6 counts, crossing 4.5 at 5/6 of the substep.
        let j1: Vec<&Edge> = e.iter().filter(|e| e.joint == 1).collect();
        assert_eq!(j1.len(), 1);
        assert_eq!(j1[0].direction, -1);
        assert!((j1[0].at - 0.5 / 0.6).abs() < 1e-12);
        // In time order across joints.
        assert!(e.windows(2).all(|w| w[0].at <= w[1].at));
        assert!(edges([7; 3], [7; 3], [7.0; 3], [7.2; 3]).is_empty());
    }

    #[test]
    fn a_fast_joint_keeps_its_edges_as_far_apart_as_its_speed_makes_them() {
        // The old harness spread all joints' edges evenly over the substep, taking turns: a
        // joint moving 3 counts beside one moving 1 got two edges one fifth of the substep apart
        // (320 cycles) at a speed that spaces them a third (533 cycles).
        let e = edges([0; 3], [3, 1, 0], [0.0; 3], [3.0, 1.0, 0.0]);
        let j0: Vec<f64> = e.iter().filter(|e| e.joint == 0).map(|e| e.at).collect();
        let gaps: Vec<f64> = j0.windows(2).map(|w| w[1] - w[0]).collect();
        assert!(
            gaps.iter().all(|g| (g - 1.0 / 3.0).abs() < 1e-12),
            "{gaps:?}"
        );
        // Fewer counts than the positions say (a lagging display): the rest at the end.
        let late = edges([0; 3], [2, 0, 0], [5.0, 0.0, 0.0], [6.0, 0.0, 0.0]);
        assert!(late.iter().all(|e| e.at == 0.0 || e.at == 1.0));
        assert_eq!(late.len(), 2);
    }
}

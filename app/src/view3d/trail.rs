//! The end-effector's recent path, drawn live behind the platform (the VCA paper's Fig. 8, the
//! circle traced in the workspace, as it happens).
//!
//! A bounded ring of positions from the state stream: a point is kept only once the platform has
//! moved [`MIN_STEP_M`] from the last kept one (a robot holding still adds nothing, a 1 kHz stream
//! costs no more than a 10 Hz one), points older than [`TRAIL_SECONDS`] of stream time drop off,
//! and never more than [`MAX_POINTS`] are held. The newest sample is always the trail's head, so
//! the line reaches the platform. Time going backwards (a replay seeked, another server) starts
//! a new trail; so does a lost link ([`Trail::clear`]).
//!
//! It is painted over the 3D pass as a 2D line (projected through the camera), fading from the
//! newest point back: the path runs through the platform's centre, where the platform itself would
//! hide a line drawn in the scene, and a line costs the 3D pass nothing.

use std::collections::VecDeque;

use egui::{Color32, Painter, Pos2, Rect, Stroke};

use super::camera::OrbitCamera;
use super::mesh::Vec3;

/// How much of the past the trail shows, s of stream time.
pub const TRAIL_SECONDS: f64 = 5.0;
/// The least distance between kept points, m (0.5 mm: the 4 mm circle gets ~50 points a lap).
pub const MIN_STEP_M: f32 = 0.0005;
/// The most points kept.
pub const MAX_POINTS: usize = 2000;
/// The line's width, points, and colour (sRGB); the oldest end fades to transparent.
const WIDTH: f32 = 2.0;
const COLOUR: Color32 = Color32::from_rgb(190, 240, 80);

/// The recent path: kept points (stream time, position) and the newest sample.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Trail {
    kept: VecDeque<(f64, Vec3)>,
    head: Option<(f64, Vec3)>,
}

impl Trail {
    /// Takes the end-effector position `ee` (m) at stream time `t` (s). Non-finite input is
    /// ignored.
    pub fn observe(&mut self, t: f64, ee: [f64; 3]) {
        let p = Vec3::new(ee[0] as f32, ee[1] as f32, ee[2] as f32);
        if !(t.is_finite() && p.iter().all(|c| c.is_finite())) {
            return;
        }
        if self.head.is_some_and(|(last, _)| t < last) {
            self.clear();
        }
        if self
            .kept
            .back()
            .is_none_or(|&(_, last)| (p - last).norm() >= MIN_STEP_M)
        {
            self.kept.push_back((t, p));
        }
        self.head = Some((t, p));
        while self
            .kept
            .front()
            .is_some_and(|&(t0, _)| t - t0 > TRAIL_SECONDS)
            || self.kept.len() > MAX_POINTS
        {
            self.kept.pop_front();
        }
    }

    /// Forgets the path.
    pub fn clear(&mut self) {
        self.kept.clear();
        self.head = None;
    }

    /// The points drawn, oldest first: the kept ones, then the newest sample where it is not
    /// the last kept one.
    pub fn points(&self) -> Vec<Vec3> {
        let mut points: Vec<Vec3> = self.kept.iter().map(|&(_, p)| p).collect();
        if let Some((_, head)) = self.head
            && points.last() != Some(&head)
        {
            points.push(head);
        }
        points
    }

    /// How many points [`Self::points`] returns.
    pub fn len(&self) -> usize {
        self.points().len()
    }

    /// True when there is no path to draw.
    pub fn is_empty(&self) -> bool {
        self.head.is_none()
    }

    /// The path as line segments on screen, oldest first, each with its colour: `project` maps a
    /// robot-frame point to the screen (None: not drawable, that segment is skipped). Fully
    /// opaque at the newest end, fading linearly to transparent at the oldest.
    pub fn strokes(&self, project: impl Fn(Vec3) -> Option<Pos2>) -> Vec<([Pos2; 2], Color32)> {
        let points: Vec<Option<Pos2>> = self.points().into_iter().map(project).collect();
        let n = points.len();
        points
            .windows(2)
            .enumerate()
            .filter_map(|(k, pair)| {
                let (a, b) = (pair[0]?, pair[1]?);
                let share = (k + 1) as f32 / (n - 1) as f32;
                Some(([a, b], COLOUR.gamma_multiply(share)))
            })
            .collect()
    }

    /// Paints the path over the view `rect` seen by `camera`.
    pub fn paint(&self, painter: &Painter, camera: &OrbitCamera, rect: Rect) {
        for (segment, colour) in self.strokes(|p| camera.project(rect, p)) {
            painter.line_segment(segment, Stroke::new(WIDTH, colour));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_robot_holding_still_adds_nothing() {
        let mut trail = Trail::default();
        for k in 0..1000 {
            trail.observe(k as f64 * 1e-3, [0.0, 0.0, 0.16]);
        }
        assert_eq!(trail.len(), 1);
        assert!(trail.strokes(|p| Some(Pos2::new(p.x, p.y))).is_empty());
    }

    #[test]
    fn points_are_decimated_by_distance_and_the_head_follows_the_platform() {
        let mut trail = Trail::default();
        // 0.2 mm per sample: one point kept every third sample (0.6 mm apart).
        for k in 0..=30 {
            trail.observe(k as f64 * 1e-3, [k as f64 * 2e-4, 0.0, 0.16]);
        }
        let points = trail.points();
        assert_eq!(points.len(), 11, "{points:?}");
        for pair in points.windows(2) {
            assert!((pair[1] - pair[0]).norm() >= MIN_STEP_M * 0.999);
        }
        assert!((points[10].x - 0.006).abs() < 1e-6);
        trail.observe(0.031, [0.00602, 0.0, 0.16]);
        assert_eq!(
            trail.points().len(),
            12,
            "the head is drawn past the last kept point"
        );
    }

    #[test]
    fn the_line_fades_from_the_newest_point_back_and_skips_what_cannot_be_drawn() {
        let mut trail = Trail::default();
        for k in 0..5 {
            trail.observe(f64::from(k), [f64::from(k) * 1e-3, 0.0, 0.0]);
        }
        let strokes = trail.strokes(|p| Some(Pos2::new(p.x * 1e3, 0.0)));
        assert_eq!(strokes.len(), 4);
        assert_eq!(strokes[3].1, COLOUR);
        for pair in strokes.windows(2) {
            assert!(pair[0].1.a() < pair[1].1.a(), "{:?}", pair);
            assert_eq!(pair[0].0[1], pair[1].0[0], "unbroken");
        }
        let hidden = trail.strokes(|p| (p.x < 0.0025).then(|| Pos2::new(p.x, 0.0)));
        assert_eq!(hidden.len(), 2);
    }

    #[test]
    fn the_trail_is_bounded_in_time_and_size() {
        let mut trail = Trail::default();
        // A 4 mm circle at 1 Hz, sampled at 1 kHz for 20 s.
        for k in 0..20_000 {
            let t = k as f64 * 1e-3;
            let a = std::f64::consts::TAU * t;
            trail.observe(t, [0.004 * a.cos(), 0.004 * a.sin(), 0.16]);
        }
        let n = trail.len();
        // 5 s of a 25 mm lap at ≥ 0.5 mm apart: about 250 points.
        assert!((200..=260).contains(&n), "{n}");
        assert!(
            trail
                .kept
                .front()
                .is_some_and(|&(t0, _)| 19.999 - t0 <= TRAIL_SECONDS)
        );
        let mut fast = Trail::default();
        for k in 0..10_000 {
            fast.observe(k as f64 * 1e-4, [k as f64 * 1e-3, 0.0, 0.0]);
        }
        assert!(fast.len() <= MAX_POINTS + 1);
    }

    #[test]
    fn time_going_back_or_clear_starts_again_and_nonsense_is_ignored() {
        let mut trail = Trail::default();
        trail.observe(10.0, [0.0, 0.0, 0.16]);
        trail.observe(10.1, [0.01, 0.0, 0.16]);
        assert_eq!(trail.len(), 2);
        trail.observe(f64::NAN, [0.0; 3]);
        trail.observe(10.2, [f64::INFINITY, 0.0, 0.0]);
        assert_eq!(trail.len(), 2);
        trail.observe(3.0, [0.02, 0.0, 0.16]);
        assert_eq!(trail.len(), 1);
        trail.clear();
        assert!(trail.is_empty());
        assert_eq!(trail.points(), Vec::<Vec3>::new());
    }
}

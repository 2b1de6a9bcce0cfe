//! The limit band as screen-aligned rectangles.
//!
//! The decimated band is a staircase: each bucket's lowest low and highest high, flat from its
//! first sample to its last, then a step to the next bucket over the 1 ms between them. Drawn as
//! a strip (as it was), each bucket was a quad the plot's height and two pixels wide, and each
//! step another quad a hundredth of a pixel wide: hundreds of tall slivers. On a CPU renderer
//! (lavapipe, which rasterises in 64×64 tiles of 4×4 blocks) a triangle costs per tile and block
//! it touches, so those slivers cost several times their pixels (`docs/PERFORMANCE.md`).
//!
//! Here the band is cut into pieces along x (a bucket's flat part, a step split half-way, a
//! sloped stretch wider than a column in column-wide steps), equal neighbours merged, and then
//! covered by disjoint rectangles: the widest rectangle inside a stretch of pieces (from the
//! lowest top to the highest bottom), and what is left above and below it as the steps of a
//! histogram, each rectangle as wide as the pieces it spans. A quiet band is a few rectangles;
//! every pixel is covered once (the fill is translucent: an overlap would show).

use std::ops::RangeInclusive;

use egui::epaint::Mesh;
use egui::{Color32, Rect, Shape, Ui, pos2};
use egui_plot::{PlotBounds, PlotGeometry, PlotItem, PlotItemBase, PlotPoint, PlotTransform};

/// One piece of the band along x, screen space: `x` from..to, `y` top..bottom (top < bottom).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Piece {
    pub x: [f32; 2],
    pub y: [f32; 2],
}

/// The limit band: runs of `[t, low, high]` filled in one translucent colour, no edges, no
/// hover (as the `FilledArea` it replaces).
pub struct Band {
    base: PlotItemBase,
    runs: Vec<Vec<[f64; 3]>>,
    fill: Color32,
}

impl Band {
    /// The band over `runs`, each a run of `[t, low, high]` in time order.
    pub fn new(name: impl Into<String>, runs: Vec<Vec<[f64; 3]>>, fill: Color32) -> Self {
        Self {
            base: PlotItemBase::new(name.into()),
            runs,
            fill,
        }
    }
}

impl PlotItem for Band {
    fn shapes(&self, ui: &Ui, transform: &PlotTransform, shapes: &mut Vec<Shape>) {
        let pixels_per_point = ui.ctx().pixels_per_point();
        let column = super::PIXELS_PER_BUCKET / pixels_per_point;
        let mut mesh = Mesh::default();
        for run in &self.runs {
            let points: Vec<(f32, [f32; 2])> = run
                .iter()
                .map(|&[t, low, high]| {
                    let x = transform.position_from_point_x(t);
                    let [a, b] = [low, high].map(|v| transform.position_from_point_y(v));
                    (x, [a.min(b), a.max(b)])
                })
                .filter(|(x, [a, b])| x.is_finite() && a.is_finite() && b.is_finite())
                .collect();
            for rect in cover(&snap(&pieces(&points, column), pixels_per_point)) {
                mesh.add_colored_rect(rect, self.fill);
            }
        }
        if !mesh.indices.is_empty() {
            shapes.push(Shape::mesh(mesh));
        }
    }

    fn initialize(&mut self, _x_range: RangeInclusive<f64>) {}

    fn color(&self) -> Color32 {
        self.fill
    }

    fn allow_hover(&self) -> bool {
        false
    }

    fn geometry(&self) -> PlotGeometry<'_> {
        PlotGeometry::None
    }

    fn bounds(&self) -> PlotBounds {
        let mut bounds = PlotBounds::NOTHING;
        for &[t, low, high] in self.runs.iter().flatten() {
            bounds.extend_with(&PlotPoint::new(t, low));
            bounds.extend_with(&PlotPoint::new(t, high));
        }
        bounds
    }

    fn base(&self) -> &PlotItemBase {
        &self.base
    }

    fn base_mut(&mut self) -> &mut PlotItemBase {
        &mut self.base
    }
}

/// The pieces along x of the band through `points` (x, [top, bottom]), in x order: between two
/// points of one value, one piece of it; between two that differ, a step half-way where they are
/// closer than `column` (a bucket's step, 1 ms wide), else the slope in `column`-wide steps, each
/// at the band's value in its middle. Equal neighbours are merged.
pub fn pieces(points: &[(f32, [f32; 2])], column: f32) -> Vec<Piece> {
    let mut out: Vec<Piece> = Vec::new();
    let mut push = |x: [f32; 2], y: [f32; 2]| {
        if x[1] <= x[0] {
            return;
        }
        match out.last_mut() {
            Some(last) if last.y == y && last.x[1] == x[0] => last.x[1] = x[1],
            _ => out.push(Piece { x, y }),
        }
    };
    if let [(x, y)] = points {
        push([x - 0.5 * column, x + 0.5 * column], *y);
    }
    for pair in points.windows(2) {
        let ((xa, a), (xb, b)) = (pair[0], pair[1]);
        let width = xb - xa;
        if width <= 0.0 {
            continue;
        }
        if a == b {
            push([xa, xb], a);
        } else if width < column {
            let middle = 0.5 * (xa + xb);
            push([xa, middle], a);
            push([middle, xb], b);
        } else {
            let steps = (width / column).round().clamp(1.0, 4096.0) as usize;
            let step = width / steps as f32;
            for i in 0..steps {
                let f = (i as f32 + 0.5) / steps as f32;
                let y = [a[0] + f * (b[0] - a[0]), a[1] + f * (b[1] - a[1])];
                let x0 = xa + i as f32 * step;
                let x1 = if i + 1 == steps { xb } else { x0 + step };
                push([x0, x1], y);
            }
        }
    }
    out
}

/// `pieces` with their edges moved to the nearest pixel boundary (`pixels_per_point` pixels a
/// point), those left empty dropped and equal neighbours merged again. The band is drawn without
/// feathering, so a pixel is filled when its centre is inside: an edge anywhere between two
/// pixel centres fills the same pixels as the boundary between them (only an edge exactly on a
/// centre may move it by one). Snapped, the histogram of [`cover`] has a level only where the
/// pixels change: fewer rectangles where the edges wander by fractions of a pixel, and none too
/// thin to hold a pixel centre (each still a triangle pair for the rasteriser to set up).
pub fn snap(pieces: &[Piece], pixels_per_point: f32) -> Vec<Piece> {
    let grid = |v: f32| (v * pixels_per_point).round() / pixels_per_point;
    let mut out: Vec<Piece> = Vec::with_capacity(pieces.len());
    for p in pieces {
        let (x, y) = (p.x.map(grid), p.y.map(grid));
        if x[1] <= x[0] {
            // Holds no pixel column: its neighbours, snapped, meet where it was. (One too thin
            // to hold a pixel row is kept, empty, so the pieces stay contiguous for `cover`.)
            continue;
        }
        match out.last_mut() {
            Some(last) if last.y == y && last.x[1] == x[0] => last.x[1] = x[1],
            _ => out.push(Piece { x, y }),
        }
    }
    out
}

/// Disjoint rectangles covering `pieces` (contiguous along x), see the module's comment.
pub fn cover(pieces: &[Piece]) -> Vec<Rect> {
    let mut out = Vec::new();
    // Stretches still to cover, as index ranges into `pieces`.
    let mut todo = vec![(0, pieces.len())];
    while let Some((from, to)) = todo.pop() {
        let stretch = &pieces[from..to];
        let (Some(first), Some(last)) = (stretch.first(), stretch.last()) else {
            continue;
        };
        let top = stretch.iter().map(|p| p.y[0]).fold(f32::MIN, f32::max);
        let bottom = stretch.iter().map(|p| p.y[1]).fold(f32::MAX, f32::min);
        if top < bottom || stretch.len() == 1 {
            let (top, bottom) = if top < bottom {
                (top, bottom)
            } else {
                (first.y[0], first.y[1])
            };
            push(&mut out, [first.x[0], last.x[1]], [top, bottom]);
            steps(stretch, top, Edge::Top, &mut out);
            steps(stretch, bottom, Edge::Bottom, &mut out);
        } else {
            // Too steep to share a rectangle across: halve it.
            let middle = from + stretch.len() / 2;
            todo.push((from, middle));
            todo.push((middle, to));
        }
    }
    out
}

/// Adds the rectangle `x` by `y` to `out` unless it is empty.
fn push(out: &mut Vec<Rect>, x: [f32; 2], y: [f32; 2]) {
    if x[0] < x[1] && y[0] < y[1] {
        out.push(Rect::from_min_max(pos2(x[0], y[0]), pos2(x[1], y[1])));
    }
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Edge {
    Top,
    Bottom,
}

/// What of `pieces` lies beyond `level` on the `edge` side, as the steps of a histogram: the
/// whole stretch up to the piece nearest `level`, then each stretch between such pieces on
/// from there.
fn steps(pieces: &[Piece], level: f32, edge: Edge, out: &mut Vec<Rect>) {
    // How far beyond `level` each piece reaches: its top above it, its bottom below.
    let reach = |p: &Piece| match edge {
        Edge::Top => level - p.y[0],
        Edge::Bottom => p.y[1] - level,
    };
    let mut todo = vec![(0, pieces.len(), 0.0f32)];
    while let Some((from, to, base)) = todo.pop() {
        let stretch = &pieces[from..to];
        let (Some(first), Some(last)) = (stretch.first(), stretch.last()) else {
            continue;
        };
        let least = stretch.iter().map(reach).fold(f32::MAX, f32::min);
        if least > base {
            let [a, b] = match edge {
                Edge::Top => [level - least, level - base],
                Edge::Bottom => [level + base, level + least],
            };
            push(out, [first.x[0], last.x[1]], [a, b]);
        }
        let base = least.max(base);
        let mut start = None;
        for (i, p) in stretch.iter().enumerate() {
            match (reach(p) > base, start) {
                (true, None) => start = Some(i),
                (false, Some(s)) => {
                    todo.push((from + s, from + i, base));
                    start = None;
                }
                _ => {}
            }
        }
        if let Some(s) = start {
            todo.push((from + s, to, base));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every pixel centre of `pieces` is covered by exactly one of `rects`, and none outside.
    fn covered_once(pieces: &[Piece], rects: &[Rect]) {
        let inside =
            |r: &Rect, x: f32, y: f32| r.min.x <= x && x < r.max.x && r.min.y <= y && y < r.max.y;
        for x in (0..200).map(|i| i as f32 * 0.5 + 0.25) {
            for y in (0..400).map(|i| i as f32 * 0.5 + 0.25) {
                let want = pieces
                    .iter()
                    .any(|p| p.x[0] <= x && x < p.x[1] && p.y[0] <= y && y < p.y[1]);
                let n = rects.iter().filter(|r| inside(r, x, y)).count();
                assert_eq!(n, usize::from(want), "at {x},{y}: {n} rectangles");
            }
        }
    }

    #[test]
    fn a_bucket_staircase_is_flat_pieces_with_steps_half_way() {
        // Two buckets, each its first and last sample, a 0.01 px step between them.
        let points = [
            (0.0, [10.0, 20.0]),
            (1.99, [10.0, 20.0]),
            (2.0, [12.0, 22.0]),
            (3.99, [12.0, 22.0]),
        ];
        let p = pieces(&points, 2.0);
        assert_eq!(p.len(), 2, "{p:?}");
        assert_eq!(p[0].x, [0.0, 1.995]);
        assert_eq!(p[1].x, [1.995, 3.99]);
        assert_eq!(p[1].y, [12.0, 22.0]);
    }

    #[test]
    fn a_slope_is_steps_a_column_wide() {
        let p = pieces(&[(0.0, [0.0, 10.0]), (8.0, [8.0, 18.0])], 2.0);
        assert_eq!(p.len(), 4);
        assert_eq!(p[0].y, [1.0, 11.0]);
        assert_eq!(p[3].x, [6.0, 8.0]);
    }

    #[test]
    fn a_quiet_band_is_one_rectangle() {
        let points: Vec<(f32, [f32; 2])> =
            (0..50).map(|i| (2.0 * i as f32, [30.0, 80.0])).collect();
        let p = pieces(&points, 2.0);
        assert_eq!(
            cover(&p),
            [Rect::from_min_max(pos2(0.0, 30.0), pos2(98.0, 80.0))]
        );
    }

    #[test]
    fn a_wavy_band_and_a_snake_are_covered_once() {
        let wavy: Vec<(f32, [f32; 2])> = (0..50)
            .map(|i| {
                let y = 8.0 * (i as f32 * 0.4).sin();
                (2.0 * i as f32, [60.0 + y, 120.0 - 0.5 * y])
            })
            .collect();
        let snake: Vec<(f32, [f32; 2])> = (0..50)
            .map(|i| {
                let y = 70.0 * (i as f32 * 0.3).sin();
                (2.0 * i as f32 + 0.3, [90.0 + y, 110.0 + y])
            })
            .collect();
        for points in [wavy, snake] {
            let p = pieces(&points, 2.0);
            let rects = cover(&p);
            covered_once(&p, &rects);
            assert!(rects.len() < 3 * p.len(), "{} rectangles", rects.len());
        }
    }

    #[test]
    fn snapped_the_band_fills_the_same_pixels_with_fewer_rectangles() {
        // Edges wandering by fractions of a pixel, and steeply.
        let points: Vec<(f32, [f32; 2])> = (0..80)
            .map(|i| {
                let x = 2.0 * i as f32 + 0.37;
                let y = 0.45 * (i as f32 * 0.7).sin() + 6.0 * (i as f32 * 0.05).sin();
                (x, [40.13 + y, 90.71 + 0.3 * y])
            })
            .collect();
        let p = pieces(&points, 2.0);
        let snapped = snap(&p, 1.0);
        let rects = cover(&snapped);
        for x in (0..170).map(|i| i as f32 + 0.5) {
            for y in (0..120).map(|i| i as f32 + 0.5) {
                let want = p
                    .iter()
                    .any(|p| p.x[0] <= x && x < p.x[1] && p.y[0] <= y && y < p.y[1]);
                let n = rects.iter().filter(|r| r.contains(pos2(x, y))).count();
                assert_eq!(n, usize::from(want), "at {x},{y}: {n} rectangles");
            }
        }
        let before = cover(&p).len();
        assert!(
            rects.len() < before,
            "{} rectangles, {before} unsnapped",
            rects.len()
        );
    }

    #[test]
    fn one_point_is_a_column_and_none_is_nothing() {
        let p = pieces(&[(5.0, [1.0, 3.0])], 2.0);
        assert_eq!(
            p,
            [Piece {
                x: [4.0, 6.0],
                y: [1.0, 3.0]
            }]
        );
        assert!(cover(&pieces(&[], 2.0)).is_empty());
    }
}

//! A decimated trace drawn as a filled envelope: per column (a decimation bucket wide, 2 px),
//! one opaque span over the column's points (a bucket's min and max) and where the line crosses
//! its centre, widened by the line's width, as one triangle strip (two vertices and two
//! triangles a column, fewer where the trace is straight).
//!
//! Why not a [`egui_plot::Line`]: decimation keeps a min/max pair per bucket, so a noisy trace is
//! a polyline zigzagging between them. egui strokes every segment as its own feathered quad, and
//! a near-vertical zigzag covers each pixel of the band about twice, plus the feathering,
//! alpha-blended, in slivers; a dense trace (a coil current with the 500 Hz test signal) is such
//! a band the whole window long. On a CPU renderer (lavapipe) the frame is fill-bound. The
//! envelope covers each pixel once and looks much the same: the zigzag of a line `w` wide covers
//! `lo - w/2 ..= hi + w/2` of a column too. Its edges are not feathered (they alias).
//!
//! Hovering behaves as for a line: the nearest of the trace's points, under the item's name.

use std::ops::RangeInclusive;

use egui::epaint::{Mesh, Vertex, WHITE_UV};
use egui::{Color32, Pos2, Rangef, Shape, Ui, pos2};
use egui_plot::{PlotBounds, PlotGeometry, PlotItem, PlotItemBase, PlotPoints, PlotTransform};

/// More columns than any screen has: a trace wider than this is not drawn (a transform gone
/// wrong, not a plot).
const MAX_COLUMNS: usize = 16_384;

/// An envelope's columns are the decimation's buckets wide, so that each holds about one
/// bucket's min and max and covers its whole width: with narrower columns, a bucket whose two
/// extremes fall in one column would leave its other column covered only by the segment to the
/// next bucket, and a dense trace would show as spikes with gaps instead of the band it is.
const PIXELS_PER_BUCKET: f32 = super::PIXELS_PER_BUCKET;

/// How far a simplified edge may stray from the column's own, pixels: under half a pixel, so
/// no pixel row is gained or lost for it.
const TOLERANCE_PX: f32 = 0.4;

/// The most columns one trapezoid of a simplified strip spans (bounds the simplification's
/// work: each try checks every column it would skip).
const MAX_RUN: usize = 64;

/// One trace as an envelope.
pub struct Envelope {
    base: PlotItemBase,
    points: PlotPoints<'static>,
    colour: Color32,
    /// The line's width, points: what a quiet trace looks like.
    width: f32,
}

impl Envelope {
    /// The trace through `points` (in time order), `width` points wide where it is quiet.
    pub fn new(
        name: impl Into<String>,
        points: impl IntoIterator<Item = [f64; 2]>,
        colour: Color32,
        width: f32,
    ) -> Self {
        Self {
            base: PlotItemBase::new(name.into()),
            points: PlotPoints::new(points.into_iter().collect()),
            colour,
            width,
        }
    }
}

impl PlotItem for Envelope {
    fn shapes(&self, ui: &Ui, transform: &PlotTransform, shapes: &mut Vec<Shape>) {
        let screen: Vec<Pos2> = self
            .points
            .points()
            .iter()
            .map(|p| transform.position_from_point(p))
            .collect();
        let pixel = 1.0 / ui.ctx().pixels_per_point();
        let clip = ui.clip_rect().x_range();
        let column = PIXELS_PER_BUCKET * pixel;
        let spans = columns(&screen, clip, column, self.width);
        let spans = simplify(&spans, TOLERANCE_PX * pixel);
        let mesh = strip(&spans, self.width, self.colour);
        if !mesh.indices.is_empty() {
            shapes.push(Shape::mesh(mesh));
        }
    }

    fn initialize(&mut self, _x_range: RangeInclusive<f64>) {}

    fn color(&self) -> Color32 {
        self.colour
    }

    fn geometry(&self) -> PlotGeometry<'_> {
        PlotGeometry::Points(self.points.points())
    }

    fn bounds(&self) -> PlotBounds {
        self.points.bounds()
    }

    fn base(&self) -> &PlotItemBase {
        &self.base
    }

    fn base_mut(&mut self) -> &mut PlotItemBase {
        &mut self.base
    }
}

/// The columns `column` wide that the polyline through `points` crosses within `clip`, as
/// (the column's centre x, the y range it covers there), left to right. A column holds its
/// points (a bucket's min and max) and where the line crosses its centre; the strip between two
/// centres is their spans interpolated, which is where a sloped line is. Two neighbours more
/// than `bridge` apart (a step, a steep slope) are stretched to meet half-way, so the line
/// between them stays covered all the way up instead of thinning to a sliver.
pub fn columns(points: &[Pos2], clip: Rangef, column: f32, bridge: f32) -> Vec<(f32, Rangef)> {
    let finite: Vec<Pos2> = points.iter().copied().filter(|p| p.is_finite()).collect();
    let Some(range) = x_range(&finite) else {
        return Vec::new();
    };
    let left = range.min.max(clip.min);
    let right = range.max.min(clip.max);
    if !(column > 0.0 && left <= right) {
        return Vec::new();
    }
    let first = (left / column).floor();
    let count = ((right / column).floor() - first) as usize + 1;
    if count > MAX_COLUMNS {
        return Vec::new();
    }
    let mut spans: Vec<Option<Rangef>> = vec![None; count];
    let mut add = |i: usize, y: f32| {
        if let Some(span) = spans.get_mut(i) {
            *span = Some(span.map_or(Rangef::point(y), |s| s.union(Rangef::point(y))));
        }
    };
    for p in finite.iter().filter(|p| (left..=right).contains(&p.x)) {
        add(
            (((p.x / column).floor() - first) as usize).min(count - 1),
            p.y,
        );
    }
    for pair in finite.windows(2) {
        let (a, b) = if pair[0].x <= pair[1].x {
            (pair[0], pair[1])
        } else {
            (pair[1], pair[0])
        };
        if b.x <= a.x {
            continue;
        }
        // The column centres within the segment (and the view).
        let from = ((a.x.max(left) / column - 0.5).ceil() - first).max(0.0) as usize;
        let to = (b.x.min(right) / column - 0.5).floor() - first;
        if to < 0.0 {
            continue;
        }
        for i in from..=(to as usize).min(count - 1) {
            let x = (first + i as f32 + 0.5) * column;
            add(i, a.y + (b.y - a.y) * (x - a.x) / (b.x - a.x));
        }
    }
    let mut out: Vec<(f32, Rangef)> = spans
        .into_iter()
        .enumerate()
        .filter_map(|(i, span)| span.map(|s| ((first + i as f32 + 0.5) * column, s)))
        .collect();
    for i in 1..out.len() {
        let (below, above) = (out[i - 1].1, out[i].1);
        if above.min - below.max > bridge {
            let middle = 0.5 * (below.max + above.min);
            out[i - 1].1.max = middle;
            out[i].1.min = middle;
        } else if below.min - above.max > bridge {
            let middle = 0.5 * (above.max + below.min);
            out[i - 1].1.min = middle;
            out[i].1.max = middle;
        }
    }
    out
}

/// Drops the columns whose edges lie within `tolerance` of the straight edges between the
/// columns kept either side: where a trace is smooth, a few wide trapezoids instead of one
/// sliver per column. lavapipe rasterises in 4×4 blocks, and slivers cost it more than their
/// pixels (`docs/PERFORMANCE.md`).
pub fn simplify(spans: &[(f32, Rangef)], tolerance: f32) -> Vec<(f32, Rangef)> {
    let Some(&first) = spans.first() else {
        return Vec::new();
    };
    let mut kept = vec![first];
    let mut start = 0;
    let mut end = 1;
    while end < spans.len() {
        // Try to reach one column further from `start`; keep the one before if that fails.
        let (x0, a) = spans[start];
        let (x1, b) = spans[end];
        let straight = spans[start + 1..end].iter().all(|&(x, s)| {
            let f = (x - x0) / (x1 - x0);
            let lo = a.min + f * (b.min - a.min);
            let hi = a.max + f * (b.max - a.max);
            (s.min - lo).abs() <= tolerance && (s.max - hi).abs() <= tolerance
        });
        if straight && end - start < MAX_RUN {
            end += 1;
        } else {
            start = end - 1;
            kept.push(spans[start]);
        }
    }
    if spans.len() > 1 {
        kept.push(spans[spans.len() - 1]);
    }
    kept
}

fn x_range(points: &[Pos2]) -> Option<Rangef> {
    let (lo, hi) = points
        .iter()
        .fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), p| {
            (lo.min(p.x), hi.max(p.x))
        });
    (lo <= hi).then(|| Rangef::new(lo, hi))
}

/// The strip through `spans`, each widened by `width` (half above, half below), in one opaque
/// `colour`. A lone column is drawn `width` wide so a single sample still shows.
pub fn strip(spans: &[(f32, Rangef)], width: f32, colour: Color32) -> Mesh {
    let half = 0.5 * width;
    let lone: [(f32, Rangef); 2];
    let spans = match spans {
        [(x, span)] => {
            lone = [(x - half, *span), (x + half, *span)];
            &lone[..]
        }
        _ => spans,
    };
    let mut mesh = Mesh::default();
    mesh.reserve_vertices(2 * spans.len());
    mesh.reserve_triangles(2 * spans.len().saturating_sub(1));
    for (i, (x, span)) in spans.iter().enumerate() {
        for y in [span.min - half, span.max + half] {
            mesh.vertices.push(Vertex {
                pos: pos2(*x, y),
                uv: WHITE_UV,
                color: colour,
            });
        }
        if i > 0 {
            let v = 2 * i as u32;
            mesh.add_triangle(v - 2, v - 1, v);
            mesh.add_triangle(v - 1, v + 1, v);
        }
    }
    mesh
}

#[cfg(test)]
mod tests {
    use super::*;

    const ALL: Rangef = Rangef {
        min: f32::NEG_INFINITY,
        max: f32::INFINITY,
    };

    #[test]
    fn a_zigzag_is_one_span_per_column() {
        // Two points per column, alternating between 10 and 20.
        let points: Vec<Pos2> = (0..20)
            .map(|k| pos2(0.25 + 0.5 * k as f32, if k % 2 == 0 { 10.0 } else { 20.0 }))
            .collect();
        let spans = columns(&points, ALL, 1.0, 2.0);
        assert_eq!(spans.len(), 10);
        for (x, span) in &spans {
            assert!((x.fract() - 0.5).abs() < 1e-6, "{x}");
            assert_eq!((span.min, span.max), (10.0, 20.0));
        }
        let mesh = strip(&spans, 2.0, Color32::WHITE);
        assert_eq!(mesh.vertices.len(), 20);
        assert_eq!(mesh.indices.len(), 3 * 18);
        let ys: Vec<f32> = mesh.vertices.iter().map(|v| v.pos.y).collect();
        assert_eq!(ys[..2], [9.0, 21.0], "widened by the line's width");
    }

    #[test]
    fn a_step_between_columns_is_covered_all_the_way() {
        let points = [pos2(0.5, 0.0), pos2(1.5, 100.0)];
        let spans = columns(&points, ALL, 1.0, 2.0);
        assert_eq!(spans.len(), 2);
        assert_eq!((spans[0].1.min, spans[0].1.max), (0.0, 50.0));
        assert_eq!((spans[1].1.min, spans[1].1.max), (50.0, 100.0));
    }

    #[test]
    fn a_gentle_slope_is_not_thickened() {
        // Half a pixel up per pixel across, a point per pixel, columns two wide: each column
        // spans its own two points, not the slope across the whole column and beyond.
        let points: Vec<Pos2> = (0..20).map(|k| pos2(k as f32, 0.5 * k as f32)).collect();
        let spans = columns(&points, ALL, 2.0, 2.0);
        assert_eq!(spans.len(), 10);
        assert!(
            spans.iter().all(|(_, s)| s.span() <= 0.5 + 1e-6),
            "{spans:?}"
        );
    }

    #[test]
    fn only_the_view_and_finite_points_count() {
        let points = [
            pos2(-1000.0, 5.0),
            pos2(f32::NAN, 0.0),
            pos2(10.2, 5.0),
            pos2(1e9, 5.0),
        ];
        let spans = columns(&points, Rangef::new(0.0, 20.0), 1.0, 2.0);
        assert_eq!(spans.len(), 20);
        assert!(spans.iter().all(|(_, s)| s.min == 5.0 && s.max == 5.0));
        assert!(columns(&[], ALL, 1.0, 2.0).is_empty());
    }

    #[test]
    fn a_straight_trace_is_one_trapezoid_and_a_spike_is_kept() {
        let spans: Vec<(f32, Rangef)> = (0..50)
            .map(|k| {
                let y = 0.3 * k as f32;
                let y = if k == 30 { y + 5.0 } else { y };
                (k as f32 + 0.5, Rangef::new(y, y + 2.0))
            })
            .collect();
        let kept = simplify(&spans, 0.4);
        let xs: Vec<f32> = kept.iter().map(|(x, _)| *x).collect();
        assert_eq!(xs, [0.5, 29.5, 30.5, 31.5, 49.5], "{kept:?}");
        assert_eq!(simplify(&spans[..1], 0.4).len(), 1);
        assert!(simplify(&[], 0.4).is_empty());
    }

    #[test]
    fn a_lone_sample_is_a_square() {
        let spans = columns(&[pos2(3.2, 7.0)], ALL, 1.0, 2.0);
        let mesh = strip(&spans, 2.0, Color32::WHITE);
        assert_eq!(mesh.indices.len(), 6);
        let xs: Vec<f32> = mesh.vertices.iter().map(|v| v.pos.x).collect();
        assert_eq!(xs, [2.5, 2.5, 4.5, 4.5]);
    }
}

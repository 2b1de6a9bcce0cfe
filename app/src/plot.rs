//! The live current plots under the 3D view, one per joint side by side: the measured coil current,
//! the current the static model expects, and the band the current limit allows (expected ±
//! margin), over the last [`WINDOW_S`] of control-loop time. A measured line that reaches the band
//! edge turns amber where the limit took hold, so a person watches the limit act.
//!
//! The view is fixed to the newest 10 s and scaled to fit; the plots do not pan or zoom, so a
//! stray drag cannot leave one showing the past while the robot moves on.

use delta_core::protocol::State;
use egui::{Color32, RichText, Sense, Stroke, Ui};
use egui_plot::{
    AxisHints, FilledArea, Line, LineStyle, Plot, PlotBounds, PlotPoints, Points,
    uniform_grid_spacer,
};

use crate::history::{History, Series, WINDOW_S};
use crate::status::{AMBER, joint_look};

/// Height of the plot panel at start, points.
pub const PANEL_HEIGHT: f32 = 220.0;
/// The smallest and largest height it can be dragged to, points.
pub const PANEL_HEIGHT_RANGE: [f32; 2] = [120.0, 480.0];
/// Points drawn per line at most: about one per pixel of a plot's width.
const MAX_POINTS: usize = 400;
/// The smallest current span shown, A: keeps a steady current from being blown up into noise.
const MIN_SPAN_A: f64 = 0.2;
/// Room right of the newest point, s, so its marker is not cut in half by the edge.
const RIGHT_MARGIN_S: f64 = 0.25;

const MEASURED: Color32 = Color32::from_rgb(235, 236, 242);
const EXPECTED: Color32 = Color32::from_rgb(150, 152, 162);
const BAND_EDGE: Color32 = Color32::from_rgb(110, 200, 120);

fn band_fill() -> Color32 {
    Color32::from_rgba_unmultiplied(110, 200, 120, 40)
}

/// The panel: a legend line, then the three plots.
pub fn show(ui: &mut Ui, history: &History, state: Option<&State>) {
    ui.horizontal(|ui| {
        ui.label(RichText::new("Coil current (A)").strong());
        ui.label(
            RichText::new(format!("against t (s), last {WINDOW_S:.0} s")).color(Color32::GRAY),
        );
        ui.add_space(8.0);
        key(ui, Swatch::Line, MEASURED, "measured");
        key(ui, Swatch::Dashed, EXPECTED, "expected");
        match state.map(|s| s.compliance) {
            Some(c) if c.enabled => {
                key(
                    ui,
                    Swatch::Band,
                    BAND_EDGE,
                    &format!("limit band ±{:.2} A", c.margin),
                );
            }
            Some(_) => key(ui, Swatch::Band, Color32::GRAY, "limit off"),
            None => key(ui, Swatch::Band, Color32::GRAY, "no data yet"),
        }
        key(ui, Swatch::Line, AMBER, "limiting");
    });
    let t_end = history.latest_t().unwrap_or(0.0);
    ui.columns(3, |columns| {
        for (joint, ui) in columns.iter_mut().enumerate() {
            joint_plot(ui, joint, history, state, t_end);
        }
    });
}

/// How a legend entry's sample is drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Swatch {
    Line,
    Dashed,
    Band,
}

/// A legend entry: a small sample of the line or band, painted (no font has every line-drawing
/// glyph), then its name.
fn key(ui: &mut Ui, swatch: Swatch, colour: Color32, text: &str) {
    let (rect, _) = ui.allocate_exact_size(egui::vec2(18.0, 12.0), Sense::hover());
    let painter = ui.painter();
    let (left, right) = (rect.left_center(), rect.right_center());
    match swatch {
        Swatch::Line => {
            painter.line_segment([left, right], Stroke::new(2.0, colour));
        }
        Swatch::Dashed => {
            let dash = egui::vec2(5.0, 0.0);
            for start in [left, left + 1.3 * dash + egui::vec2(1.0, 0.0), right - dash] {
                painter.line_segment([start, start + dash], Stroke::new(1.5, colour));
            }
        }
        Swatch::Band => {
            let fill = Color32::from_rgba_unmultiplied(colour.r(), colour.g(), colour.b(), 60);
            painter.rect_filled(rect.shrink2(egui::vec2(0.0, 1.0)), 1.0, fill);
            let top = rect.shrink2(egui::vec2(0.0, 1.0));
            for y in [top.top(), top.bottom()] {
                painter.line_segment(
                    [egui::pos2(top.left(), y), egui::pos2(top.right(), y)],
                    Stroke::new(1.0, colour),
                );
            }
        }
    }
    ui.label(RichText::new(text).color(colour));
}

/// One joint's plot, titled with its number and status.
fn joint_plot(ui: &mut Ui, joint: usize, history: &History, state: Option<&State>, t_end: f64) {
    let title = format!("Joint {}", joint + 1);
    match state.and_then(|s| s.joints.get(joint)) {
        Some(j) => {
            let look = joint_look(j);
            ui.label(RichText::new(format!("{title} · {}", look.label)).color(look.colour));
        }
        None => {
            ui.label(title);
        }
    }
    let series = history.series(joint, MAX_POINTS);
    let bounds = bounds(&series, t_end);
    Plot::new(("current plot", joint))
        .height(ui.available_height().max(40.0))
        .allow_drag(false)
        .allow_zoom(false)
        .allow_scroll(false)
        .allow_boxed_zoom(false)
        .allow_double_click_reset(false)
        .allow_axis_zoom_drag(false)
        .sense(Sense::hover())
        // A line every second, a label every two: egui_plot's default labels only every 10 s
        // on a plot this narrow.
        .x_grid_spacer(uniform_grid_spacer(|_| [1.0, 2.0, 10.0]))
        .custom_x_axes(vec![AxisHints::new_x().label_spacing(36.0..=48.0)])
        .show(ui, |plot| {
            plot.set_plot_bounds(bounds);
            for (from, to) in runs(series.len(), |i| {
                series.low[i].is_finite() && series.high[i].is_finite()
            }) {
                let area = FilledArea::new(
                    "limit band",
                    &series.t[from..to],
                    &series.low[from..to],
                    &series.high[from..to],
                )
                .fill_color(band_fill())
                .stroke(Stroke::new(1.0, BAND_EDGE));
                plot.add(area);
            }
            plot.line(
                Line::new("expected", points(&series.t, &series.expected))
                    .color(EXPECTED)
                    .style(LineStyle::Dashed { length: 6.0 }),
            );
            measured(plot, &series);
        });
}

/// The measured current, white where the joint tracked and amber where the limit held it (each
/// run shares its first point with the run before, so the line has no gaps), and the newest
/// sample as a dot on a bar of the band at that instant.
fn measured(plot: &mut egui_plot::PlotUi<'_>, series: &Series) {
    let n = series.len();
    let mut start = 0;
    while start < n {
        let limiting = series.limiting[start];
        let mut end = start + 1;
        while end < n && series.limiting[end] == limiting {
            end += 1;
        }
        let from = start.saturating_sub(1);
        let (colour, name) = if limiting {
            (AMBER, "measured, limiting")
        } else {
            (MEASURED, "measured")
        };
        plot.line(
            Line::new(
                name,
                points(&series.t[from..end], &series.current[from..end]),
            )
            .color(colour)
            .width(2.0),
        );
        start = end;
    }
    if let (Some(&t), Some(&i), Some(&limiting)) = (
        series.t.last(),
        series.current.last(),
        series.limiting.last(),
    ) {
        // The band now, as a bar behind the newest point: readable even from a single sample.
        if let (Some(&low), Some(&high)) = (series.low.last(), series.high.last())
            && low.is_finite()
            && high.is_finite()
        {
            plot.line(
                Line::new("limit band now", vec![[t, low], [t, high]])
                    .color(BAND_EDGE)
                    .width(3.0),
            );
        }
        let colour = if limiting { AMBER } else { MEASURED };
        plot.points(Points::new("now", vec![[t, i]]).radius(3.0).color(colour));
    }
}

/// The view: the newest [`WINDOW_S`] across, and every plotted current with a margin up and
/// down, at least [`MIN_SPAN_A`] tall.
fn bounds(series: &Series, t_end: f64) -> PlotBounds {
    let values = series
        .current
        .iter()
        .chain(&series.expected)
        .chain(&series.low)
        .chain(&series.high)
        .copied()
        .filter(|v| v.is_finite());
    let (lo, hi) = values.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
        (lo.min(v), hi.max(v))
    });
    let (lo, hi) = if lo <= hi { (lo, hi) } else { (0.0, 0.0) };
    let centre = 0.5 * (lo + hi);
    let half = (0.5 * (hi - lo) * 1.1).max(0.5 * MIN_SPAN_A);
    PlotBounds::from_min_max(
        [t_end - WINDOW_S, centre - half],
        [t_end + RIGHT_MARGIN_S, centre + half],
    )
}

/// The runs of indices `0..n` where `keep` holds, as `(from, to)` ranges of two points or more.
fn runs(n: usize, keep: impl Fn(usize) -> bool) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    let mut i = 0;
    while i < n {
        if !keep(i) {
            i += 1;
            continue;
        }
        let from = i;
        while i < n && keep(i) {
            i += 1;
        }
        if i - from >= 2 {
            out.push((from, i));
        }
    }
    out
}

fn points(t: &[f64], y: &[f64]) -> PlotPoints<'static> {
    t.iter().zip(y).map(|(&t, &y)| [t, y]).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn runs_are_the_stretches_of_two_or_more() {
        let keep = [true, true, false, true, false, true, true, true];
        assert_eq!(runs(keep.len(), |i| keep[i]), [(0, 2), (5, 8)]);
        assert!(runs(0, |_| true).is_empty());
    }

    #[test]
    fn the_view_is_the_last_ten_seconds_and_never_flat() {
        let series = Series {
            t: vec![4.0, 5.0],
            current: vec![0.4, 0.4],
            expected: vec![0.4, 0.4],
            low: vec![f64::NAN; 2],
            high: vec![f64::NAN; 2],
            limiting: vec![false; 2],
        };
        let b = bounds(&series, 5.0);
        assert_eq!((b.min()[0], b.max()[0]), (-5.0, 5.0 + RIGHT_MARGIN_S));
        assert!((b.max()[1] - b.min()[1] - MIN_SPAN_A).abs() < 1e-12);
        assert!(b.min()[1] < 0.4 && b.max()[1] > 0.4);
        let empty = bounds(&Series::default(), 0.0);
        assert!(empty.min()[1].is_finite() && empty.max()[1].is_finite());
    }
}

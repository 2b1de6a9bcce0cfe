//! The plot panel under the 3D view: a bar to pick what is plotted (coil currents, joint angles,
//! the end-effector, forces), how many seconds are shown (2-30), to pause, and to export what is
//! shown as CSV; then three plots side by side, per joint or per axis.
//!
//! Each plot is fixed to the newest seconds and scaled to fit; the plots do not pan or zoom, so a
//! stray drag cannot leave one showing the past while the robot moves on. Pausing freezes a copy
//! of the history (the live one keeps filling, within its fixed size), so the paused plots, and
//! their export, hold still while the robot carries on; resuming drops the copy. Hovering a plot
//! reads out the time and value under the pointer, with units.

mod band;
mod currents;
mod envelope;
pub mod export;
mod lines;

use delta_core::protocol::State;
use egui::{Color32, RichText, Sense, Stroke, Ui};
use egui_plot::{AxisHints, HoverPosition, Plot, PlotBounds, uniform_grid_spacer};

use crate::history::{History, WINDOW_S};

/// Height of the plot panel at start, points.
pub const PANEL_HEIGHT: f32 = 240.0;
/// The smallest and largest height it can be dragged to, points.
pub const PANEL_HEIGHT_RANGE: [f32; 2] = [140.0, 480.0];
/// The shortest and longest window the slider offers, s.
pub const WINDOW_RANGE_S: [f64; 2] = [2.0, WINDOW_S];
/// The window shown at start, s.
pub const DEFAULT_WINDOW_S: f64 = 10.0;
/// Room right of the newest point, as a share of the window, so its marker is not cut in half by
/// the edge.
const RIGHT_MARGIN: f64 = 0.025;

/// What the plots show.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Tab {
    /// Per joint: measured and expected coil current and the limit's band, A.
    #[default]
    Currents,
    /// Per joint: measured angle and its target, degrees.
    Angles,
    /// Per axis: end-effector position and its target, mm.
    EndEffector,
    /// Per axis: the external push, and along Z the wall's, N.
    Forces,
}

impl Tab {
    /// Every tab, in the bar's order.
    pub const ALL: [Self; 4] = [
        Self::Currents,
        Self::Angles,
        Self::EndEffector,
        Self::Forces,
    ];

    /// The tab's label in the bar.
    pub fn label(self) -> &'static str {
        match self {
            Self::Currents => "Currents",
            Self::Angles => "Angles",
            Self::EndEffector => "End-effector",
            Self::Forces => "Forces",
        }
    }

    /// A short name for file names.
    pub fn slug(self) -> &'static str {
        match self {
            Self::Currents => "currents",
            Self::Angles => "angles",
            Self::EndEffector => "end-effector",
            Self::Forces => "forces",
        }
    }
}

/// What the person chose in the plot bar.
#[derive(Debug, Clone, PartialEq)]
pub struct PlotView {
    /// What is plotted.
    pub tab: Tab,
    /// How many seconds are shown, within [`WINDOW_RANGE_S`].
    pub window_s: f64,
    /// The history as it was when paused; none while live.
    frozen: Option<Box<History>>,
    /// What the last export did, for the bar.
    exported: Option<Result<String, String>>,
    /// Where a native export writes its file.
    #[cfg(not(target_arch = "wasm32"))]
    pub export_dir: std::path::PathBuf,
}

impl Default for PlotView {
    fn default() -> Self {
        Self {
            tab: Tab::default(),
            window_s: DEFAULT_WINDOW_S,
            frozen: None,
            exported: None,
            #[cfg(not(target_arch = "wasm32"))]
            export_dir: std::path::PathBuf::from("."),
        }
    }
}

impl PlotView {
    /// True while paused.
    pub fn paused(&self) -> bool {
        self.frozen.is_some()
    }

    /// Pauses on a copy of `live`, or resumes.
    pub fn set_paused(&mut self, paused: bool, live: &History) {
        self.frozen = paused.then(|| Box::new(live.clone()));
    }

    /// The history shown: the frozen copy while paused, else `live`.
    pub fn shown<'a>(&'a self, live: &'a History) -> &'a History {
        self.frozen.as_deref().unwrap_or(live)
    }

    /// The time span shown, s: the window up to the newest sample shown.
    pub fn span(&self, live: &History) -> [f64; 2] {
        let end = self.shown(live).latest_t().unwrap_or(0.0);
        [end - self.window(), end]
    }

    /// The window, s, clamped to [`WINDOW_RANGE_S`].
    pub fn window(&self) -> f64 {
        let [low, high] = WINDOW_RANGE_S;
        if self.window_s.is_finite() {
            self.window_s.clamp(low, high)
        } else {
            DEFAULT_WINDOW_S
        }
    }

    /// What is shown, as CSV (see [`export::csv`]).
    pub fn csv(&self, live: &History) -> String {
        let [t0, t1] = self.span(live);
        export::csv(self.shown(live), self.tab, t0, t1)
    }

    /// What the last export did: the file written (or downloaded), or why not.
    pub fn exported(&self) -> Option<&Result<String, String>> {
        self.exported.as_ref()
    }

    fn export(&mut self, live: &History) {
        let name = export::file_name(self.tab);
        let csv = self.csv(live);
        #[cfg(not(target_arch = "wasm32"))]
        let result = export::write(&self.export_dir.join(&name), &csv);
        #[cfg(target_arch = "wasm32")]
        let result = export::download(&name, &csv).map(|()| name);
        if let Err(e) = &result {
            log::warn!("CSV export failed: {e}");
        }
        self.exported = Some(result);
    }
}

/// The panel: the bar, a legend line, then the three plots of the chosen tab.
pub fn show(ui: &mut Ui, live: &History, state: Option<&State>, view: &mut PlotView) {
    bar(ui, live, view);
    let history = view.shown(live);
    let span = view.span(live);
    match view.tab {
        Tab::Currents => currents::show(ui, history, state, span),
        tab => lines::show(ui, tab, history, state, span),
    }
}

/// The tabs, the window slider, Pause/Resume and Export CSV.
fn bar(ui: &mut Ui, live: &History, view: &mut PlotView) {
    ui.horizontal(|ui| {
        for tab in Tab::ALL {
            if ui.selectable_label(view.tab == tab, tab.label()).clicked() {
                view.tab = tab;
            }
        }
        ui.separator();
        let [low, high] = WINDOW_RANGE_S;
        ui.add(
            egui::Slider::new(&mut view.window_s, low..=high)
                .step_by(1.0)
                .fixed_decimals(0)
                .suffix(" s")
                .text("window"),
        );
        let (label, hint) = if view.paused() {
            ("Resume plots", "follow the robot again")
        } else {
            (
                "Pause plots",
                "hold the plots still; the history keeps filling",
            )
        };
        if ui.button(label).on_hover_text(hint).clicked() {
            view.set_paused(!view.paused(), live);
        }
        let hint = "save what the plots show, every sample of the window";
        if ui.button("Export CSV").on_hover_text(hint).clicked() {
            view.export(live);
        }
        match &view.exported {
            Some(Ok(name)) => {
                ui.label(RichText::new(format!("saved {name}")).color(Color32::GRAY));
            }
            Some(Err(e)) => {
                ui.label(RichText::new(format!("export failed: {e}")).color(Color32::LIGHT_RED));
            }
            None => {}
        }
    });
}

/// How a legend entry's sample is drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Swatch {
    Line,
    /// A reference line (expected, target): 1 px and grey. Not dashed: egui draws each dash as a
    /// line of its own, and along a trace decimated to min/max per column those were a fifth of
    /// a frame's triangles.
    Thin,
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
        Swatch::Thin => {
            painter.line_segment([left, right], Stroke::new(1.0, colour));
        }
        Swatch::Band => {
            let fill = Color32::from_rgba_unmultiplied(colour.r(), colour.g(), colour.b(), 60);
            painter.rect_filled(rect.shrink2(egui::vec2(0.0, 1.0)), 1.0, fill);
        }
    }
    ui.label(RichText::new(text).color(colour));
}

/// The closest time grid lines are drawn, points.
const MIN_GRID_PX: f64 = 12.0;

/// A plot of the panel, fixed to `bounds`: no pan or zoom, a grid line every second or so, and a
/// hover readout of the time and value in `unit`.
fn fixed_plot<'a>(id: (&'static str, usize), height: f32, unit: &'static str) -> Plot<'a> {
    Plot::new(id)
        .height(height.max(40.0))
        .allow_drag(false)
        .allow_zoom(false)
        .allow_scroll(false)
        .allow_boxed_zoom(false)
        .allow_double_click_reset(false)
        .allow_axis_zoom_drag(false)
        .sense(Sense::hover())
        // On the panel's colour, not a darker fill of its own: on a CPU renderer the three
        // plots' backgrounds were two fifths of a frame's filled pixels.
        .show_background(false)
        // Lines every second, labels every two (or 5 and 10 s on a long window): egui_plot's
        // default labels only every 10 s on a plot this narrow. Seconds closer than
        // `MIN_GRID_PX` get no line: egui_plot would draw them nearly transparent (6% at 9 px,
        // a 30 s window), yet each is a feathered line the plot's height, and on a CPU
        // renderer those were a tenth of a frame's filled pixels.
        .x_grid_spacer(uniform_grid_spacer(|input| {
            let span = input.bounds.1 - input.bounds.0;
            let coarse = if span > 15.0 {
                [5.0, 10.0]
            } else {
                [2.0, 10.0]
            };
            // `base_step_size` is the time across egui_plot's smallest spacing, 8 points.
            let second_px = 8.0 / input.base_step_size;
            let fine = if second_px >= MIN_GRID_PX {
                1.0
            } else {
                coarse[0]
            };
            [fine, coarse[0], coarse[1]]
        }))
        .custom_x_axes(vec![AxisHints::new_x().label_spacing(36.0..=48.0)])
        .label_formatter(move |pos| Some(readout(pos, unit)))
}

/// The hover readout: the line's name (when near one), the time and the value.
fn readout(pos: &HoverPosition<'_>, unit: &str) -> String {
    match pos {
        HoverPosition::NearDataPoint {
            plot_name,
            position,
            ..
        } => format!(
            "{plot_name}\nt {:.3} s\n{:.3} {unit}",
            position.x, position.y
        ),
        HoverPosition::Elsewhere { position } => {
            format!("t {:.3} s\n{:.3} {unit}", position.x, position.y)
        }
    }
}

/// The view: `span` across (with a little room right), and `values` with a margin up and down,
/// at least `min_span` tall.
fn bounds(values: impl Iterator<Item = f64>, span: [f64; 2], min_span: f64) -> PlotBounds {
    let (lo, hi) = values
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
            (lo.min(v), hi.max(v))
        });
    let (lo, hi) = if lo <= hi { (lo, hi) } else { (0.0, 0.0) };
    let centre = 0.5 * (lo + hi);
    let half = (0.5 * (hi - lo) * 1.1).max(0.5 * min_span);
    let [t0, t1] = span;
    PlotBounds::from_min_max(
        [t0, centre - half],
        [t1 + RIGHT_MARGIN * (t1 - t0), centre + half],
    )
}

/// Pixel columns per decimation bucket: a min/max pair every two columns is the envelope at the
/// measured line's own width (2 px), with half the triangles of a pair per column.
pub(crate) const PIXELS_PER_BUCKET: f32 = 2.0;

/// One bucket per [`PIXELS_PER_BUCKET`] pixel columns of a plot `width` points wide.
fn buckets(ui: &Ui, width: f32) -> usize {
    let pixels = width * ui.ctx().pixels_per_point();
    (pixels / PIXELS_PER_BUCKET).round().clamp(16.0, 4096.0) as usize
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_view_is_the_window_and_never_flat() {
        let b = bounds([0.4, 0.4].into_iter(), [-5.0, 5.0], 0.2);
        assert_eq!(b.min()[0], -5.0);
        assert!((b.max()[0] - 5.25).abs() < 1e-12);
        assert!((b.max()[1] - b.min()[1] - 0.2).abs() < 1e-12);
        assert!(b.min()[1] < 0.4 && b.max()[1] > 0.4);
        let empty = bounds(std::iter::empty(), [0.0, 10.0], 1.0);
        assert!(empty.min()[1].is_finite() && empty.max()[1].is_finite());
    }

    #[test]
    fn the_window_is_clamped_and_pausing_freezes_a_copy() {
        let mut view = PlotView {
            window_s: 99.0,
            ..PlotView::default()
        };
        assert_eq!(view.window(), WINDOW_S);
        view.window_s = f64::NAN;
        assert_eq!(view.window(), DEFAULT_WINDOW_S);
        let mut live = History::default();
        let mut s = State::from(delta_core::protocol::Snapshot::default());
        s.snapshot.t = 1.0;
        live.push(&s);
        view.set_paused(true, &live);
        s.snapshot.t = 2.0;
        live.push(&s);
        assert_eq!(view.span(&live)[1], 1.0, "paused");
        view.set_paused(false, &live);
        assert_eq!(view.span(&live)[1], 2.0, "live again");
    }

    #[test]
    fn the_readout_has_units() {
        let position = egui_plot::PlotPoint::new(1.23456, 0.5);
        let near = HoverPosition::NearDataPoint {
            plot_name: "measured",
            position,
            index: 0,
        };
        assert_eq!(readout(&near, "A"), "measured\nt 1.235 s\n0.500 A");
        let elsewhere = HoverPosition::Elsewhere { position };
        assert_eq!(readout(&elsewhere, "mm"), "t 1.235 s\n0.500 mm");
    }
}

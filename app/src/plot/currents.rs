//! The Currents tab, one plot per joint: the measured coil current, the current the static model
//! expects, and the band the current limit allows (expected ± margin). A measured line that
//! reaches the band edge turns amber where the limit took hold, so a person watches the limit act.

use delta_core::protocol::State;
use egui::{Color32, RichText, Ui};
use egui_plot::{Line, PlotUi, Points};

use super::band::Band;
use super::envelope::Envelope;
use super::{Swatch, bounds, buckets, fixed_plot, key};
use crate::decimate::Decimated;
use crate::decimate::cache::decimate;
use crate::history::{Channel, History};
use crate::status::{AMBER, joint_look};

/// The smallest current span shown, A: keeps a steady current from being blown up into noise.
const MIN_SPAN_A: f64 = 0.2;

pub(super) const MEASURED: Color32 = Color32::from_rgb(235, 236, 242);
pub(super) const EXPECTED: Color32 = Color32::from_rgb(150, 152, 162);
const BAND_EDGE: Color32 = Color32::from_rgb(110, 200, 120);

/// The band is a fill without edge lines: on a CPU renderer its two edges cost more triangles
/// than the rest of the plot (egui strokes a filled area's outline as a feathered path).
fn band_fill() -> Color32 {
    Color32::from_rgba_unmultiplied(110, 200, 120, 60)
}

/// The channels of joint `j`, in the order [`decimate`] is asked for them.
fn channels(j: usize) -> [Channel; 4] {
    [
        Channel::Current(j),
        Channel::Expected(j),
        Channel::BandLow(j),
        Channel::BandHigh(j),
    ]
}

/// The legend line, then the three plots over `span`, s.
pub fn show(ui: &mut Ui, history: &History, state: Option<&State>, span: [f64; 2]) {
    ui.horizontal(|ui| {
        ui.label(RichText::new("Coil current (A)").strong());
        ui.label(RichText::new("against t (s)").color(Color32::GRAY));
        ui.add_space(8.0);
        key(ui, Swatch::Line, MEASURED, "measured");
        key(ui, Swatch::Thin, EXPECTED, "expected");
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
    // One pass over the window for all three plots.
    let all: Vec<Channel> = (0..3).flat_map(channels).collect();
    let width = ui.available_width() / 3.0;
    let id = egui::Id::unique("decimated currents");
    let data = decimate(ui, id, history, &all, span, buckets(ui, width));
    ui.columns(3, |columns| {
        for (joint, ui) in columns.iter_mut().enumerate() {
            joint_plot(ui, joint, &data, state, span);
        }
    });
}

/// One joint's plot, titled with its number and status.
fn joint_plot(ui: &mut Ui, joint: usize, data: &Decimated, state: Option<&State>, span: [f64; 2]) {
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
    let k = 4 * joint;
    let [current, expected, _, _] = channels(joint);
    let measured = data.line(k, current, Some(joint));
    let expected = data.line(k + 1, expected, None);
    let band = data.band(k + 2, k + 3);
    let values = measured
        .iter()
        .chain(&expected)
        .map(|(p, _)| p[1])
        .chain(band.iter().flatten().flat_map(|p| [p[1], p[2]]));
    let view = bounds(values, span, MIN_SPAN_A);
    fixed_plot(("current plot", joint), ui.available_height(), "A").show(ui, |plot| {
        plot.set_plot_bounds(view);
        plot.add(Band::new("limit band", band, band_fill()));
        let expected = expected.iter().map(|(p, _)| *p);
        plot.add(Envelope::new("expected", expected, EXPECTED, 1.0));
        measured_line(plot, &measured);
        now(plot, data, joint);
    });
}

/// The measured current (an envelope, see [`super::envelope`]), white where the joint tracked and amber where the limit held it (each
/// run shares its first point with the run before, so the line has no gaps).
fn measured_line(plot: &mut PlotUi<'_>, points: &[([f64; 2], bool)]) {
    let n = points.len();
    let mut start = 0;
    while start < n {
        let limiting = points[start].1;
        let mut end = start + 1;
        while end < n && points[end].1 == limiting {
            end += 1;
        }
        let from = start.saturating_sub(1);
        let (colour, name) = if limiting {
            (AMBER, "measured, limiting")
        } else {
            (MEASURED, "measured")
        };
        let line = points[from..end].iter().map(|(p, _)| *p);
        plot.add(Envelope::new(name, line, colour, 2.0));
        start = end;
    }
}

/// The newest sample as a dot on a bar of the band at that instant: readable even from a single
/// sample.
fn now(plot: &mut PlotUi<'_>, data: &Decimated, joint: usize) {
    let Some(last) = &data.last else {
        return;
    };
    let value = |c: Channel| f64::from(last.get(c));
    let [current, _, low, high] = channels(joint).map(value);
    if !current.is_finite() {
        return;
    }
    if low.is_finite() && high.is_finite() {
        plot.line(
            Line::new("limit band now", vec![[last.t, low], [last.t, high]])
                .color(BAND_EDGE)
                .width(3.0),
        );
    }
    let colour = if last.limiting[joint] {
        AMBER
    } else {
        MEASURED
    };
    plot.points(
        Points::new("now", vec![[last.t, current]])
            .radius(3.0)
            .color(colour),
    );
}

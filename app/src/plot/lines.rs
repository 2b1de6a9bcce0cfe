//! The Angles, End-effector and Forces tabs: three plots of plain lines, per joint (the measured
//! angle and its target, in degrees) or per axis (the end-effector and its target, in mm; the
//! external push, and along Z the wall's, in N). Measured lines are 2 px wide, targets 1 px
//! and grey (thin rather than dashed: see `Swatch::Thin`), each drawn as an envelope (see
//! [`super::envelope`]).

use delta_core::protocol::State;
use egui::{Color32, RichText, Ui};
use egui_plot::Points;

use super::currents::{EXPECTED, MEASURED};
use super::envelope::Envelope;
use super::{Swatch, Tab, bounds, buckets, fixed_plot, key};
use crate::decimate::cache::decimate;
use crate::history::{Channel, History};
use crate::status::joint_look;

const PUSH: Color32 = Color32::from_rgb(240, 150, 60);
const WALL: Color32 = Color32::from_rgb(110, 170, 240);
const AXES: [&str; 3] = ["X", "Y", "Z"];

/// One line of a plot.
#[derive(Debug, Clone, Copy)]
struct Trace {
    channel: Channel,
    name: &'static str,
    colour: Color32,
    /// A reference (a target), drawn thin and grey beside the measured line.
    reference: bool,
}

/// What a tab plots: its heading, unit, scale from SI, smallest span, and lines per plot.
struct Layout {
    heading: &'static str,
    unit: &'static str,
    scale: f64,
    min_span: f64,
    plots: [Vec<Trace>; 3],
}

fn solid(channel: Channel, name: &'static str, colour: Color32) -> Trace {
    Trace {
        channel,
        name,
        colour,
        reference: false,
    }
}

fn reference(channel: Channel, name: &'static str) -> Trace {
    Trace {
        channel,
        name,
        colour: EXPECTED,
        reference: true,
    }
}

fn layout(tab: Tab) -> Layout {
    match tab {
        Tab::Angles | Tab::Currents => Layout {
            heading: "Joint angle (°)",
            unit: "°",
            scale: 180.0 / std::f64::consts::PI,
            min_span: 1.0,
            plots: std::array::from_fn(|j| {
                vec![
                    solid(Channel::Angle(j), "angle", MEASURED),
                    reference(Channel::AngleTarget(j), "target"),
                ]
            }),
        },
        Tab::EndEffector => Layout {
            heading: "End-effector (mm)",
            unit: "mm",
            scale: 1e3,
            min_span: 1.0,
            plots: std::array::from_fn(|a| {
                vec![
                    solid(Channel::Position(a), "position", MEASURED),
                    reference(Channel::Target(a), "target"),
                ]
            }),
        },
        Tab::Forces => Layout {
            heading: "Force (N)",
            unit: "N",
            scale: 1.0,
            min_span: 1.0,
            plots: std::array::from_fn(|a| {
                let mut lines = vec![solid(Channel::ForceExt(a), "push", PUSH)];
                if a == 2 {
                    lines.push(solid(Channel::ForceWall, "wall", WALL));
                }
                lines
            }),
        },
    }
}

/// The legend line, then the three plots of `tab` over `span`, s.
pub fn show(ui: &mut Ui, tab: Tab, history: &History, state: Option<&State>, span: [f64; 2]) {
    let layout = layout(tab);
    ui.horizontal(|ui| {
        ui.label(RichText::new(layout.heading).strong());
        ui.label(RichText::new("against t (s)").color(Color32::GRAY));
        ui.add_space(8.0);
        let mut named = Vec::new();
        for trace in layout.plots.iter().flatten() {
            if !named.contains(&trace.name) {
                named.push(trace.name);
                let swatch = if trace.reference {
                    Swatch::Thin
                } else {
                    Swatch::Line
                };
                key(ui, swatch, trace.colour, trace.name);
            }
        }
    });
    let all: Vec<Channel> = layout.plots.iter().flatten().map(|t| t.channel).collect();
    let width = ui.available_width() / 3.0;
    // One cache per tab, so going back to a tab finds its buckets still there.
    let id = egui::Id::unique(("decimated", tab.slug()));
    let data = decimate(ui, id, history, &all, span, buckets(ui, width));
    ui.columns(3, |columns| {
        let mut k = 0;
        for (i, ui) in columns.iter_mut().enumerate() {
            title(ui, tab, i, state);
            let lines: Vec<(Trace, Vec<[f64; 2]>)> = layout.plots[i]
                .iter()
                .map(|trace| {
                    let points = data.line(k, trace.channel, None);
                    k += 1;
                    let scaled = points
                        .iter()
                        .map(|(p, _)| [p[0], p[1] * layout.scale])
                        .collect();
                    (*trace, scaled)
                })
                .collect();
            let values = lines
                .iter()
                .flat_map(|(_, points)| points.iter().map(|p| p[1]));
            let view = bounds(values, span, layout.min_span);
            let id = ("trace plot", 3 * tab as usize + i);
            fixed_plot(id, ui.available_height(), layout.unit).show(ui, |plot| {
                plot.set_plot_bounds(view);
                for (trace, points) in &lines {
                    let newest = points.last().copied();
                    let width = if trace.reference { 1.0 } else { 2.0 };
                    let points = points.iter().copied();
                    plot.add(Envelope::new(trace.name, points, trace.colour, width));
                    if let Some(p) = newest.filter(|_| !trace.reference) {
                        plot.points(Points::new("now", vec![p]).radius(3.0).color(trace.colour));
                    }
                }
            });
        }
    });
}

/// A plot's title: the joint and its status, or the axis.
fn title(ui: &mut Ui, tab: Tab, i: usize, state: Option<&State>) {
    match tab {
        Tab::Angles | Tab::Currents => {
            let title = format!("Joint {}", i + 1);
            match state.and_then(|s| s.joints.get(i)) {
                Some(j) => {
                    let look = joint_look(j);
                    ui.label(RichText::new(format!("{title} · {}", look.label)).color(look.colour));
                }
                None => {
                    ui.label(title);
                }
            }
        }
        Tab::EndEffector | Tab::Forces => {
            ui.label(AXES[i]);
        }
    }
}

//! The Trajectory section: the VCA paper's circle (radius, period), a straight line to a point,
//! a list of waypoints (rows added and removed), a line home, stop; and how far along the one
//! being followed is, from the state's `trajectory.progress`.
//!
//! Numbers are checked before they go, by the server's own check
//! ([`ClientMessage::check_numbers`]); whether the path is reachable only the server knows, and
//! its refusal shows here, under the buttons that asked.

use delta_core::limits;
use delta_core::protocol::{ClientMessage, CommandKind, State, TrajectoryKind, TrajectoryRequest};
use egui::{Button, DragValue, ProgressBar, RichText, Ui};

use super::{Controls, PanelModel, hint};
use crate::status::RED;

/// The circle at start: the VCA paper's Fig. 8, radius 4 mm, mm.
pub const CIRCLE_RADIUS_MM: f64 = 4.0;
/// The circle's period at start, s.
pub const CIRCLE_PERIOD_S: f64 = 4.0;
/// How far from the target a new line end or waypoint starts, mm.
const NEW_POINT_OFFSET_MM: f64 = 2.0;

/// The section's fields, kept between frames.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct TrajectoryFields {
    /// The line's end, mm; none until the first state gives a target to start from.
    pub line_to_mm: Option<[f64; 3]>,
    /// The waypoints, mm, in order.
    pub waypoints_mm: Vec<[f64; 3]>,
    /// Why the last request was not sent.
    pub invalid: Option<String>,
}

/// The circle about home of `radius_mm` and `period_s`, until stopped.
pub fn circle(radius_mm: f64, period_s: f64) -> ClientMessage {
    ClientMessage::Trajectory(TrajectoryRequest::Circle {
        center: None,
        radius: radius_mm * 1e-3,
        period: period_s,
        revolutions: None,
    })
}

/// A line to `to_mm`, at the speed limit.
pub fn line(to_mm: [f64; 3]) -> ClientMessage {
    ClientMessage::Trajectory(TrajectoryRequest::Line {
        to: to_mm.map(|c| c * 1e-3),
        speed: None,
    })
}

/// Lines through `points_mm` in turn, at the speed limit.
pub fn waypoints(points_mm: &[[f64; 3]]) -> ClientMessage {
    ClientMessage::Trajectory(TrajectoryRequest::Waypoints {
        points: points_mm.iter().map(|p| p.map(|c| c * 1e-3)).collect(),
        speed: None,
    })
}

/// "none", or "circle, 3.2 s".
pub fn summary(state: &State) -> String {
    let t = &state.trajectory;
    if t.kind == TrajectoryKind::None {
        "none".to_owned()
    } else if t.elapsed.is_finite() {
        format!("{}, {:.1} s", t.kind, t.elapsed)
    } else {
        t.kind.name().to_owned()
    }
}

/// The section.
pub fn show(
    ui: &mut Ui,
    enabled: bool,
    model: &PanelModel<'_>,
    controls: &mut Controls,
    commands: &mut Vec<ClientMessage>,
) {
    let target_mm = model.state.map(|s| s.target.map(|c| c * 1e3));
    let refusal = controls
        .refusal_of(CommandKind::Trajectory)
        .map(str::to_owned);
    let fields = &mut controls.trajectory;
    if fields.line_to_mm.is_none()
        && let Some([x, y, z]) = target_mm
    {
        fields.line_to_mm = Some([x + NEW_POINT_OFFSET_MM, y, z]);
    }
    let mut asked = None;
    ui.horizontal(|ui| {
        let radius = DragValue::new(&mut controls.circle_radius_mm)
            .prefix("radius ")
            .suffix(" mm")
            .range(limits::CIRCLE_RADIUS.scaled(1e3))
            .speed(0.05)
            .fixed_decimals(2);
        ui.add(radius);
        let period = DragValue::new(&mut controls.circle_period_s)
            .prefix("period ")
            .suffix(" s")
            .range(limits::CIRCLE_PERIOD.range())
            .speed(0.05)
            .fixed_decimals(1);
        ui.add(period);
        if ui
            .add_enabled(enabled, Button::new("Start circle"))
            .on_hover_text("A horizontal circle about home, until stopped")
            .clicked()
        {
            asked = Some(circle(controls.circle_radius_mm, controls.circle_period_s));
        }
    });
    let fields = &mut controls.trajectory;
    if let Some(to) = fields.line_to_mm.as_mut() {
        ui.horizontal(|ui| {
            point(ui, to, "line to");
            if ui
                .add_enabled(enabled, Button::new("Line to"))
                .on_hover_text("A straight line to this point at the speed limit")
                .clicked()
            {
                asked = Some(line(*to));
            }
        });
    }
    waypoint_rows(ui, enabled, fields, target_mm, &mut asked);
    ui.horizontal(|ui| {
        let size = egui::vec2(88.0, 24.0);
        if ui
            .add_enabled(enabled, Button::new("Line home").min_size(size))
            .on_hover_text("A straight line home at the speed limit")
            .clicked()
        {
            asked = Some(ClientMessage::Trajectory(TrajectoryRequest::Home {
                speed: None,
            }));
        }
        if ui
            .add_enabled(enabled, Button::new("Stop").min_size(size))
            .on_hover_text("Stop where the setpoint can, along its present motion")
            .clicked()
        {
            asked = Some(ClientMessage::Trajectory(TrajectoryRequest::Stop));
        }
    });
    if let Some(command) = asked {
        match command.check_numbers() {
            Ok(()) => {
                fields.invalid = None;
                commands.push(command);
            }
            Err(e) => fields.invalid = Some(e.to_string()),
        }
    }
    if let Some(state) = model.state {
        progress(ui, state);
    }
    if let Some(why) = &fields.invalid {
        ui.label(RichText::new(why).color(RED));
    }
    if let Some(why) = refusal {
        ui.label(RichText::new(format!("server refused: {why}")).color(RED));
    }
    hint(
        ui,
        "Jogs, Home and trajectories move the robot in position mode only",
    );
}

/// Three fields for a point, mm, named `name x` and so on.
fn point(ui: &mut Ui, p: &mut [f64; 3], name: &str) {
    let range = limits::POSITION.scaled(1e3);
    for (c, axis) in p.iter_mut().zip(["x", "y", "z"]) {
        let drag = DragValue::new(c)
            .range(range.clone())
            .speed(0.1)
            .fixed_decimals(1);
        ui.add_sized([56.0, 20.0], drag)
            .accessible_name(format!("{name} {axis} mm"));
    }
    ui.label("mm");
}

/// The waypoint rows, each with a remove button, `Add point` and `Run waypoints`.
fn waypoint_rows(
    ui: &mut Ui,
    enabled: bool,
    fields: &mut TrajectoryFields,
    target_mm: Option<[f64; 3]>,
    asked: &mut Option<ClientMessage>,
) {
    let mut remove = None;
    for (i, p) in fields.waypoints_mm.iter_mut().enumerate() {
        ui.horizontal(|ui| {
            ui.label(format!("{}", i + 1));
            point(ui, p, &format!("point {}", i + 1));
            if ui
                .small_button("remove")
                .accessible_name(format!("remove point {}", i + 1))
                .clicked()
            {
                remove = Some(i);
            }
        });
    }
    if let Some(i) = remove {
        fields.waypoints_mm.remove(i);
    }
    ui.horizontal(|ui| {
        if ui
            .button("Add point")
            .on_hover_text("A waypoint a little off the last one (or the target)")
            .clicked()
        {
            let last = fields.waypoints_mm.last().copied().or(target_mm);
            let [x, y, z] = last.unwrap_or_default();
            fields.waypoints_mm.push([x + NEW_POINT_OFFSET_MM, y, z]);
        }
        let run = Button::new("Run waypoints");
        if ui
            .add_enabled(enabled && !fields.waypoints_mm.is_empty(), run)
            .on_hover_text("Straight lines through the points in turn, at the speed limit")
            .clicked()
        {
            *asked = Some(waypoints(&fields.waypoints_mm));
        }
    });
}

/// The trajectory being followed and how far along it is.
fn progress(ui: &mut Ui, state: &State) {
    let t = &state.trajectory;
    if matches!(t.kind, TrajectoryKind::None | TrajectoryKind::Velocity) {
        return;
    }
    match t.progress {
        Some(p) if p.is_finite() => {
            let bar = ProgressBar::new(p as f32)
                .text(format!("{} {:.0}%, {:.1} s", t.kind, p * 1e2, t.elapsed))
                .desired_height(16.0);
            ui.add(bar);
        }
        _ => {
            ui.label(format!("{}, {:.1} s, until stopped", t.kind, t.elapsed));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn requests_are_in_metres() {
        assert_eq!(
            line([1.0, -2.0, 150.0]),
            ClientMessage::Trajectory(TrajectoryRequest::Line {
                to: [1e-3, -2e-3, 0.15],
                speed: None
            })
        );
        let ClientMessage::Trajectory(TrajectoryRequest::Waypoints { points, .. }) =
            waypoints(&[[1.0, 0.0, 0.0], [0.0, 2.0, 0.0]])
        else {
            panic!("not waypoints")
        };
        assert_eq!(points, [[1e-3, 0.0, 0.0], [0.0, 2e-3, 0.0]]);
        assert!(
            waypoints(&[]).check_numbers().is_err(),
            "one point at least"
        );
    }
}

//! The loads of the simulated plant that are not in its dynamics' own equations: each leg's tension
//! spring, applied with the leg's as-built rate and free length ([`super::AsBuilt`]).
//!
//! The static model's loads (VCA paper eqs. 4-10, nominal parameters) are in
//! [`crate::statics::loads`]; only this formula of a tension spring and the value of gravity are
//! shared between model and plant, never the parameters.

use crate::robot::Spring;

/// Standard gravity, m/s².
pub const GRAVITY: f64 = 9.806_65;

/// One leg's spring, in the leg plane: where its ends are and what it does at angle θ1.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SpringState {
    /// Extension beyond the free length, m (0 when slack).
    pub extension: f64,
    /// Tension, N (0 when slack: a tension spring cannot push).
    pub force: f64,
    /// Torque about the actuator axis that the actuator must supply to hold against it, N·m.
    pub torque: f64,
}

/// The tension spring `s` of one leg for a known sin θ1 and cos θ1 (VCA paper eqs. 5-7: force k·Δx
/// along the unit vector from the link mount r to the base mount s1, torque (r × F)·k̂).
pub fn spring_at(s: &Spring, sin: f64, cos: f64) -> SpringState {
    let span = [
        s.link_mount * cos - s.base_mount[0],
        s.link_mount * sin - s.base_mount[1],
    ];
    let length = (span[0] * span[0] + span[1] * span[1]).sqrt();
    let extension = length - s.rest_length;
    if extension <= 0.0 || length == 0.0 {
        return SpringState {
            extension: 0.0,
            force: 0.0,
            torque: 0.0,
        };
    }
    let force = s.stiffness * extension;
    // dV/dθ = k·Δx·∂|span|/∂θ, with ∂(link mount)/∂θ = r (−sin θ, cos θ).
    let torque = force * s.link_mount * (cos * span[1] - sin * span[0]) / length;
    SpringState {
        extension,
        force,
        torque,
    }
}

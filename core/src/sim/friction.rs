//! Joint friction of the plant: Karnopp's model (D. Karnopp, "Computer simulation of stick-slip
//! friction in mechanical dynamic systems", 1985).
//!
//! - **Slipping**, |ω| ≥ [`STICK_VELOCITY`]: Coulomb plus viscous, τ_f = τ_c sgn ω + b ω.
//! - **Sticking**, |ω| < [`STICK_VELOCITY`]: the friction takes whatever torque the rest of the robot
//!   puts on the joint, up to the stiction τ_s, so a joint at rest under a net torque below τ_s
//!   stays at rest, and one above it breaks away with τ_s opposing. A small damping inside the band,
//!   [`STICK_DAMPING`], takes out what velocity is left when a joint enters it.
//!
//! Why Karnopp and not a Stribeck curve: a Stribeck curve is a function of velocity alone, so at
//! ω = 0 it gives no force at all, and a joint under a steady small torque creeps (at a speed set by
//! how steeply the curve is regularised through zero: the old ramp's 0.2 N·m·s/rad).
//! Holding still under a small net torque needs a friction that depends on the applied torque, which
//! is what Karnopp's stick band is; it needs no extra state and no event detection, so it suits a
//! fixed-step integrator. What it leaves out is the Stribeck dip (friction falling from τ_s to τ_c
//! over a velocity scale): here it drops at the band's edge. The joint loop never sees the
//! difference: its encoder resolves 0.8 mrad, and a joint leaves the band within a few milliseconds.

use crate::robot::Friction;

/// Half-width of the stick band, rad/s. Wider than the velocity friction alone changes a joint's by
/// in one step (τ_c h / I ≈ 3 mrad/s at h = 1 ms), so a joint slowing down lands in the band rather
/// than jumping across it, and well under the joint speeds of a trajectory (the 4 mm circle peaks at
/// about 70 mrad/s).
pub const STICK_VELOCITY: f64 = 0.01;

/// Damping inside the stick band, N·m·s/rad: brings a sticking joint's leftover velocity to zero in
/// 4-20 ms (I/c with I ≈ 0.2-1 g·m²) and stays stable for steps up to 2I/c ≈ 8 ms.
pub const STICK_DAMPING: f64 = 0.05;

/// The friction torque opposing a joint turning at `omega` while the rest of the robot puts
/// `applied` on it (motor, gravity, spring, stops, the other joints' coupling), N·m. The joint's
/// net torque is `applied − friction_torque(…)`.
pub fn friction_torque(f: &Friction, omega: f64, applied: f64) -> f64 {
    if f.stiction > 0.0 && omega.abs() < STICK_VELOCITY {
        (applied + STICK_DAMPING * omega).clamp(-f.stiction, f.stiction)
    } else {
        let dry = if omega > 0.0 {
            f.coulomb
        } else if omega < 0.0 {
            -f.coulomb
        } else {
            0.0
        };
        dry + f.viscous * omega
    }
}

/// The longest step at which the stick band works for a joint of inertia at least `inertia`
/// (kg·m²), s; unbounded without stiction (no band).
///
/// Two conditions, both on the joint's own friction (its own entry of M⁻¹ is at most 1/I_axis):
/// - a joint slipping just outside the band must land in it rather than jump across it: its
///   friction alone changes its rate by at most (τ_c + b v_s) h / I in a step, which must stay
///   under the band's full width 2 v_s;
/// - the band's damping, applied explicitly in the kicks, must stay well inside its stability
///   limit h < 2 I / c: h ≤ I / c.
///
/// For the shipped robot (I_axis 0.19 g·m²) both allow about 2 ms, so its 1 kHz steps stand; a
/// lighter joint gets shorter steps from [`crate::sim::Plant::advance`].
pub fn max_step(f: &Friction, inertia: f64) -> f64 {
    if f.stiction <= 0.0 || inertia.is_nan() || inertia <= 0.0 {
        return f64::INFINITY;
    }
    let slip = f.coulomb.max(0.0) + f.viscous.max(0.0) * STICK_VELOCITY;
    let cross = if slip > 0.0 {
        2.0 * STICK_VELOCITY * inertia / slip
    } else {
        f64::INFINITY
    };
    cross.min(inertia / STICK_DAMPING)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_step_bound_keeps_a_slipping_joint_from_jumping_the_band() {
        let inertia = 3e-5;
        let h = max_step(&F, inertia);
        // The friction alone changes the rate by at most the band's width in a step.
        assert!((F.coulomb + F.viscous * STICK_VELOCITY) * h / inertia <= 2.0 * STICK_VELOCITY);
        assert!(h * STICK_DAMPING / inertia <= 1.0);
        assert_eq!(max_step(&Friction::default(), inertia), f64::INFINITY);
    }

    const F: Friction = Friction {
        coulomb: 2e-3,
        stiction: 3e-3,
        viscous: 1e-4,
    };

    #[test]
    fn at_rest_it_takes_a_small_torque_whole() {
        for applied in [-2.9e-3, -1e-3, 0.0, 1e-3, 2.9e-3] {
            assert_eq!(friction_torque(&F, 0.0, applied), applied);
        }
    }

    #[test]
    fn at_rest_it_gives_at_most_the_stiction() {
        assert_eq!(friction_torque(&F, 0.0, 5e-3), 3e-3);
        assert_eq!(friction_torque(&F, 0.0, -5e-3), -3e-3);
    }

    #[test]
    fn sliding_it_is_coulomb_plus_viscous() {
        let w = 0.5;
        assert!((friction_torque(&F, w, 1.0) - (2e-3 + 1e-4 * w)).abs() < 1e-15);
        assert!((friction_torque(&F, -w, 1.0) + (2e-3 + 1e-4 * w)).abs() < 1e-15);
    }

    #[test]
    fn no_friction_is_no_torque() {
        let none = Friction::default();
        assert_eq!(friction_torque(&none, 0.0, 1.0), 0.0);
        assert_eq!(friction_torque(&none, 1.0, 1.0), 0.0);
    }
}

//! Impedance ([FF] Figs. 5 and 8): the device measures position and displays force.
//!
//! The outer loop sets the force to display from the measured motion: a virtual spring-damper towards
//! an anchor and the virtual wall, F_des = −k (p − p₀) − b ṗ + F_wall. The inner loop, which the paper
//! closes on its force sensor ("an inner loop controls the force, and the outer loop establishes the
//! set point for the control in the inner loop", §3, Fig. 5), makes the force the hand feels follow it.
//! The paper prints no equation for either loop (its Figs. 5-8 are block diagrams, lost to the OCR);
//! implemented, per Cartesian axis (the paper's "for each Cartesian direction, a SISO control"):
//!
//! - F_hand = −F_S: the sensor measures the hand's push on the platform ([FF] eq. 4's F_S), so the
//!   force displayed to the hand is its opposite;
//! - e = F_des − F_hand = F_des + F_S;
//! - F_cmd = F_des + K_f e + K_i ∫e dt: the desired force fed forward, plus a PI on the force error,
//!   the integral clamped to ±[`INTEGRAL_LIMIT`];
//!
//! and then τ = Jᵀ F_cmd at the joints (the supervisor adds the static model's holding torque and turns
//! τ into PWM by the motor model). With K_f = K_i = 0, or no force sensor, it is the open-loop τ = Jᵀ F_des.
//! In steady state the integral drives e to zero, so the hand feels F_des whatever the model's errors in
//! torque constant and friction; open loop it feels them.

use nalgebra::Vector3;

use super::Wall;

/// The largest force the inner loop's integral may hold, N: beyond what either shipped robot can
/// exert, so it never limits a reachable force, while a sensor fault cannot wind it up without bound.
pub const INTEGRAL_LIMIT: f64 = 20.0;

/// A virtual spring-damper per axis towards an anchor, displayed through an inner force loop.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Impedance {
    /// Virtual stiffness, N/m.
    pub stiffness: f64,
    /// Virtual damping, N·s/m.
    pub damping: f64,
    /// Where the spring pulls, m.
    pub anchor: Vector3<f64>,
    /// Inner loop proportional gain K_f.
    pub force_gain: f64,
    /// Inner loop integral gain K_i, 1/s.
    pub force_integral: f64,
    integral: Vector3<f64>,
}

/// What one impedance cycle decided, N (Cartesian, at the platform).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ForceCommand {
    /// F_des: what the virtual spring-damper and the wall ask the hand to feel.
    pub desired: Vector3<f64>,
    /// F_hand = −F_S: what the force sensor says the hand feels, if there is one.
    pub displayed: Option<Vector3<f64>>,
    /// F_cmd: what the actuators are asked to push the platform with.
    pub command: Vector3<f64>,
}

impl Impedance {
    /// A spring-damper with the inner force loop's gains, anchored at `anchor`.
    pub fn new(
        stiffness: f64,
        damping: f64,
        anchor: Vector3<f64>,
        force_gain: f64,
        force_integral: f64,
    ) -> Self {
        Self {
            stiffness,
            damping,
            anchor,
            force_gain,
            force_integral,
            integral: Vector3::zeros(),
        }
    }

    /// Forgets the inner loop's integral (entering the mode, or after a fault).
    pub fn reset(&mut self) {
        self.integral = Vector3::zeros();
    }

    /// The inner loop's integral term now, K_i ∫e dt, N.
    pub fn integral(&self) -> Vector3<f64> {
        self.integral
    }

    /// The outer loop: the force to display for the platform at `p` moving at `v`, wall included, N.
    pub fn force(&self, p: &Vector3<f64>, v: &Vector3<f64>, wall: &Wall) -> Vector3<f64> {
        let mut f = -self.stiffness * (p - self.anchor) - self.damping * v;
        f.z += wall.force(p.z, v.z);
        f
    }

    /// One cycle: F_des from the measured motion, then the inner loop on `sensor` (F_S, the force the
    /// sensor passes from the hand to the platform) over `dt`. Without a sensor reading, or with a
    /// non-finite one or a bad `dt`, the command is F_des and the integral holds.
    pub fn update(
        &mut self,
        p: &Vector3<f64>,
        v: &Vector3<f64>,
        sensor: Option<&Vector3<f64>>,
        wall: &Wall,
        dt: f64,
    ) -> ForceCommand {
        let desired = self.force(p, v, wall);
        let sensor = sensor.filter(|f| f.iter().all(|c| c.is_finite()));
        let Some(f_s) = sensor else {
            return ForceCommand {
                desired,
                displayed: None,
                command: desired,
            };
        };
        let displayed = -f_s;
        let error = desired - displayed;
        if dt.is_finite() && dt > 0.0 {
            self.integral = (self.integral + self.force_integral * dt * error)
                .map(|c| c.clamp(-INTEGRAL_LIMIT, INTEGRAL_LIMIT));
        }
        ForceCommand {
            desired,
            displayed: Some(displayed),
            command: desired + self.force_gain * error + self.integral,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn impedance_pulls_to_the_anchor() {
        let i = Impedance::new(100.0, 2.0, Vector3::zeros(), 0.0, 0.0);
        let f = i.force(
            &Vector3::new(0.01, 0.0, 0.0),
            &Vector3::zeros(),
            &Wall::disabled(-1.0),
        );
        assert!((f - Vector3::new(-1.0, 0.0, 0.0)).norm() < 1e-12);
    }

    /// A platform pressed by a hand through an actuator that gives only `efficiency` of what it is
    /// asked: the displayed force is the actuator's, F_hand = efficiency · F_cmd (a quasi-static
    /// contact). The inner loop must make it F_des anyway.
    fn displayed_after(gain: f64, integral: f64, efficiency: f64) -> (Vector3<f64>, Vector3<f64>) {
        let mut i = Impedance::new(1000.0, 0.0, Vector3::zeros(), gain, integral);
        let p = Vector3::new(0.0, 0.0, -3e-3);
        let off = Wall::disabled(-1.0);
        let mut displayed = Vector3::zeros();
        let mut desired = Vector3::zeros();
        for _ in 0..5000 {
            let c = i.update(&p, &Vector3::zeros(), Some(&-displayed), &off, 1e-3);
            displayed = efficiency * c.command;
            desired = c.desired;
        }
        (desired, displayed)
    }

    #[test]
    fn the_inner_loop_makes_the_displayed_force_the_desired_one() {
        let (desired, open) = displayed_after(0.0, 0.0, 0.8);
        assert!((desired.z - 3.0).abs() < 1e-12);
        assert!((open - 0.8 * desired).norm() < 1e-9, "open loop: 20% short");
        let (_, closed) = displayed_after(1.0, 10.0, 0.8);
        assert!(
            (closed - desired).norm() < 1e-3 * desired.norm(),
            "{closed} vs {desired}"
        );
    }

    #[test]
    fn without_a_sensor_it_is_open_loop_and_the_integral_is_bounded() {
        let mut i = Impedance::new(0.0, 1.0, Vector3::zeros(), 1.0, 10.0);
        let c = i.update(
            &Vector3::zeros(),
            &Vector3::new(0.1, 0.0, 0.0),
            None,
            &Wall::default(),
            1e-3,
        );
        assert_eq!(c.command, c.desired);
        assert!(c.displayed.is_none());
        let stuck = Vector3::new(1e3, 0.0, f64::NAN);
        for _ in 0..100_000 {
            i.update(
                &Vector3::zeros(),
                &Vector3::zeros(),
                Some(&stuck),
                &Wall::default(),
                1e-3,
            );
        }
        assert_eq!(
            i.integral(),
            Vector3::zeros(),
            "a NaN reading is no reading"
        );
        let huge = Vector3::new(1e3, 0.0, 0.0);
        for _ in 0..100_000 {
            i.update(
                &Vector3::zeros(),
                &Vector3::zeros(),
                Some(&huge),
                &Wall::default(),
                1e-3,
            );
        }
        assert!((i.integral().x - INTEGRAL_LIMIT).abs() < 1e-12);
    }
}

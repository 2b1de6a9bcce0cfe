//! Checks that a parsed description describes a robot that can exist. Reads the description types;
//! loading (`load.rs`) calls it after parsing.

use super::description::{ActuatorKind, RobotDescription};
use super::error::DescriptionError;
use crate::kinematics::DeltaKinematics;

type Result<T = ()> = std::result::Result<T, DescriptionError>;

fn finite(field: &str, value: f64) -> Result {
    if value.is_finite() {
        Ok(())
    } else {
        Err(DescriptionError::invalid(
            field,
            format!("must be a finite number, got {value}"),
        ))
    }
}

fn positive(field: &str, value: f64, unit: &str) -> Result {
    finite(field, value)?;
    if value > 0.0 {
        Ok(())
    } else {
        Err(DescriptionError::invalid(
            field,
            format!("must be positive, got {value} {unit}"),
        ))
    }
}

fn non_negative(field: &str, value: f64, unit: &str) -> Result {
    finite(field, value)?;
    if value >= 0.0 {
        Ok(())
    } else {
        Err(DescriptionError::invalid(
            field,
            format!("must not be negative, got {value} {unit}"),
        ))
    }
}

impl RobotDescription {
    /// Checks every physical constraint, as loading does: for descriptions that arrive by other means
    /// (over the wire, or built in code).
    pub fn validate(&self) -> Result {
        description(self)
    }
}

/// Every physical constraint on a description, in the order a person would fix them.
fn description(d: &RobotDescription) -> Result {
    if d.name.trim().is_empty() {
        return Err(DescriptionError::invalid("name", "must not be empty"));
    }
    let g = &d.geometry;
    positive("geometry.b", g.b, "m")?;
    positive("geometry.t", g.t, "m")?;
    positive("geometry.l1", g.l1, "m")?;
    positive("geometry.l2", g.l2, "m")?;
    let [lo, hi] = g.joint_range;
    finite("geometry.joint_range", lo)?;
    finite("geometry.joint_range", hi)?;
    if lo >= hi {
        return Err(DescriptionError::invalid(
            "geometry.joint_range",
            format!("is inverted or empty: min {lo} rad must be below max {hi} rad"),
        ));
    }
    let quarter = std::f64::consts::FRAC_PI_2;
    if lo <= -quarter || hi >= quarter {
        return Err(DescriptionError::invalid(
            "geometry.joint_range",
            format!("must lie inside (-π/2, π/2), got [{lo}, {hi}] rad"),
        ));
    }
    // With all three θ1 at mid-stroke the elbows, shifted in by the platform radius, sit on a circle
    // of radius ρ; the lower links can only meet above it when l2 > ρ (VCA paper appendix, where the
    // discriminant of θ21 must stay within [-1, 1]).
    let mid = g.mid_stroke();
    let reach = (g.base_radius() + g.l1 * mid.cos() - g.platform_radius()).abs();
    if g.l2 <= reach {
        return Err(DescriptionError::invalid(
            "geometry.l2",
            format!(
                "is too short: {} m cannot reach the platform from the elbows at mid-stroke; it must \
                 exceed {reach:.4} m",
                g.l2
            ),
        ));
    }

    let m = &d.masses;
    non_negative("masses.upper_link", m.upper_link, "kg")?;
    non_negative("masses.lower_link", m.lower_link, "kg")?;
    non_negative("masses.platform", m.platform, "kg")?;
    non_negative("masses.payload", m.payload, "kg")?;

    let a = &d.actuator;
    positive("actuator.torque_constant", a.torque_constant, "N·m/A")?;
    positive("actuator.resistance", a.resistance, "Ω")?;
    positive("actuator.inductance", a.inductance, "H")?;
    positive("actuator.rotor_inertia", a.rotor_inertia, "kg·m²")?;
    positive(
        "actuator.end_stop_stiffness",
        a.end_stop_stiffness,
        "N·m/rad",
    )?;
    non_negative("actuator.end_stop_damping", a.end_stop_damping, "N·m·s/rad")?;

    positive("actuator.gear_ratio", a.gear_ratio, "")?;
    if a.kind == ActuatorKind::VoiceCoil && a.gear_ratio != 1.0 {
        return Err(DescriptionError::invalid(
            "actuator.gear_ratio",
            format!(
                "is {} but a voice coil is a direct drive (1); a geared motor is kind = \"geared_dc\"",
                a.gear_ratio
            ),
        ));
    }

    let s = &d.spring;
    non_negative("spring.stiffness", s.stiffness, "N/m")?;
    // A leg without a spring (zero rate) needs no mounts.
    if !s.is_absent() {
        positive("spring.link_mount", s.link_mount, "m")?;
        if s.link_mount > g.l1 {
            return Err(DescriptionError::invalid(
                "spring.link_mount",
                format!(
                    "{} m lies beyond the end of the upper link (l1 = {} m)",
                    s.link_mount, g.l1
                ),
            ));
        }
        finite("spring.base_mount", s.base_mount[0])?;
        finite("spring.base_mount", s.base_mount[1])?;
        positive("spring.rest_length", s.rest_length, "m")?;
    }

    let e = &d.electronics;
    positive("electronics.supply_voltage", e.supply_voltage, "V")?;
    if e.pwm_max == 0 {
        return Err(DescriptionError::invalid(
            "electronics.pwm_max",
            "must be at least 1",
        ));
    }
    positive("electronics.current_clamp", e.current_clamp, "A")?;
    positive("electronics.pwm_frequency", e.pwm_frequency, "Hz")?;

    let se = &d.sensors;
    if se.encoder_ppr == 0 {
        return Err(DescriptionError::invalid(
            "sensors.encoder_ppr",
            "must be at least 1",
        ));
    }
    if !matches!(se.encoder_decoding, 1 | 2 | 4) {
        return Err(DescriptionError::invalid(
            "sensors.encoder_decoding",
            format!(
                "must be 1, 2 or 4 (quadrature ×1/×2/×4), got {}",
                se.encoder_decoding
            ),
        ));
    }

    positive("sensors.current_sensitivity", se.current_sensitivity, "V/A")?;
    non_negative("sensors.current_noise_pp", se.current_noise_pp, "V")?;
    positive("sensors.current_bandwidth", se.current_bandwidth, "Hz")?;
    if !(1..=16).contains(&se.adc_bits) {
        return Err(DescriptionError::invalid(
            "sensors.adc_bits",
            format!("must be between 1 and 16, got {}", se.adc_bits),
        ));
    }
    positive("sensors.adc_reference", se.adc_reference, "V")?;
    plant(d)?;
    if let Some(c) = &d.calibration {
        calibration(c)?;
    }

    let sim = &d.simulation;
    positive("simulation.physics_rate", sim.physics_rate, "Hz")?;

    let c = &d.control;
    for (name, gains, unit) in [
        ("control.kp", c.kp, "PWM/count"),
        ("control.ki", c.ki, "PWM/(count·s)"),
        ("control.kd", c.kd, "PWM·s/count"),
    ] {
        for g in gains {
            non_negative(name, g, unit)?;
        }
    }
    non_negative("control.derivative_filter", c.derivative_filter, "s")?;
    positive("control.compliance_margin", c.compliance_margin, "A")?;

    let h = &d.haptics;
    positive("haptics.admittance_mass", h.admittance_mass, "kg")?;
    positive("haptics.admittance_damping", h.admittance_damping, "N·s/m")?;
    non_negative("haptics.impedance_stiffness", h.impedance_stiffness, "N/m")?;
    non_negative("haptics.impedance_damping", h.impedance_damping, "N·s/m")?;
    non_negative("haptics.force_gain", h.force_gain, "")?;
    non_negative("haptics.force_integral", h.force_integral, "1/s")?;

    let f = &d.force_sensor;
    positive("force_sensor.mass", f.mass, "kg")?;
    positive("force_sensor.stiffness", f.stiffness, "N/m")?;
    non_negative("force_sensor.damping", f.damping, "N·s/m")?;
    non_negative("force_sensor.noise", f.noise, "N")?;

    let mo = &d.motion;
    positive("motion.max_speed", mo.max_speed, "m/s")?;
    positive("motion.max_acceleration", mo.max_acceleration, "m/s²")?;
    positive("motion.deadman", mo.deadman, "s")?;

    // Finally the whole chain: home must be an assembled, non-singular pose inside the stroke.
    let kinematics = DeltaKinematics::new(g);
    kinematics.home().map_err(|e| {
        DescriptionError::invalid("geometry", format!("home pose is unusable: {e}"))
    })?;
    Ok(())
}

/// Each entry of `assumed` must name a field that the file has, so the list cannot rot.
pub(super) fn assumed_paths_exist(raw: &toml::Table, assumed: &[String]) -> Result {
    for path in assumed {
        let mut node: Option<&toml::Value> = None;
        let mut table = Some(raw);
        for key in path.split('.') {
            node = table.and_then(|t| t.get(key));
            table = node.and_then(|n| n.as_table());
        }
        if node.is_none() {
            return Err(DescriptionError::invalid(
                "assumed",
                format!("names `{path}`, which is not a field of this description"),
            ));
        }
    }
    Ok(())
}

/// A fitted model must describe a robot too: positive torque constants, springs that pull.
fn calibration(c: &super::description::Calibration) -> Result {
    for j in 0..3 {
        positive("calibration.torque_constant", c.torque_constant[j], "N·m/A")?;
        non_negative("calibration.spring_rate", c.spring_rate[j], "N/m")?;
        finite("calibration.spring_preload", c.spring_preload[j])?;
        non_negative("calibration.coulomb_friction", c.coulomb_friction[j], "N·m")?;
    }
    Ok(())
}

/// A fraction that a tolerance could plausibly give: finite and within ±50%.
fn fraction(field: &str, value: f64) -> Result {
    finite(field, value)?;
    if value.abs() < 0.5 {
        Ok(())
    } else {
        Err(DescriptionError::invalid(
            field,
            format!("{value} is not a plausible error (a fraction, e.g. 0.05 for 5%)"),
        ))
    }
}

/// `[plant]`: deviations a robot as built could have, with the as-built robot still a robot.
fn plant(d: &RobotDescription) -> Result {
    let p = &d.plant;
    for (field, values) in [
        ("plant.torque_constant", p.torque_constant),
        ("plant.resistance", p.resistance),
        ("plant.spring_rate", p.spring_rate),
        ("plant.current_gain_error", p.current_gain_error),
    ] {
        for v in values {
            fraction(field, v)?;
        }
    }
    for v in p.spring_preload {
        finite("plant.spring_preload", v)?;
    }
    let g = &d.geometry;
    for (field, error, length) in [("plant.l1", p.l1, g.l1), ("plant.l2", p.l2, g.l2)] {
        finite(field, error)?;
        if error.abs() >= 0.05 * length {
            return Err(DescriptionError::invalid(
                field,
                format!(
                    "{error} m is not a machining error of a {length} m link (keep it under 5%)"
                ),
            ));
        }
    }
    let stroke = g.joint_range[1] - g.joint_range[0];
    for v in p.encoder_zero {
        finite("plant.encoder_zero", v)?;
        if v.abs() >= 0.25 * stroke {
            return Err(DescriptionError::invalid(
                "plant.encoder_zero",
                format!("{v} rad is more than a quarter of the {stroke} rad stroke"),
            ));
        }
    }
    for v in p.current_offset {
        finite("plant.current_offset", v)?;
        if v.abs() >= 0.5 * d.sensors.adc_reference {
            return Err(DescriptionError::invalid(
                "plant.current_offset",
                format!("{v} V puts the zero-current output outside the ADC range"),
            ));
        }
    }
    let f = &p.friction;
    non_negative("plant.friction.coulomb", f.coulomb, "N·m")?;
    non_negative("plant.friction.stiction", f.stiction, "N·m")?;
    non_negative("plant.friction.viscous", f.viscous, "N·m·s/rad")?;
    if f.stiction < f.coulomb {
        return Err(DescriptionError::invalid(
            "plant.friction.stiction",
            format!(
                "{} N·m is below the Coulomb friction {} N·m: a joint that slides must also stick",
                f.stiction, f.coulomb
            ),
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use crate::robot::{DescriptionError, RobotDescription};

    const SHIPPED: &str = include_str!("../../../assets/robots/vca-delta.toml");

    /// Loads the shipped file with one line replaced, and returns the error.
    fn with(line_start: &str, replacement: &str) -> DescriptionError {
        let mut found = false;
        let text: String = SHIPPED
            .lines()
            .map(|l| {
                if l.trim_start().starts_with(line_start) && !found {
                    found = true;
                    replacement.to_owned()
                } else {
                    l.to_owned()
                }
            })
            .collect::<Vec<_>>()
            .join("\n");
        assert!(found, "no line starts with {line_start}");
        RobotDescription::from_toml(&text).expect_err("should be refused")
    }

    #[test]
    fn negative_length_names_the_field() {
        let e = with("l1 =", "l1 = -0.09");
        assert_eq!(e.field(), Some("geometry.l1"));
        assert!(e.to_string().contains("geometry.l1"), "{e}");
    }

    #[test]
    fn short_lower_link_names_l2() {
        let e = with("l2 =", "l2 = 0.05");
        assert_eq!(e.field(), Some("geometry.l2"));
        assert!(e.to_string().contains("too short"), "{e}");
    }

    #[test]
    fn inverted_range_names_joint_range() {
        let e = with("joint_range", "joint_range = [0.2, 0.1]");
        assert_eq!(e.field(), Some("geometry.joint_range"));
        assert!(e.to_string().contains("inverted"), "{e}");
    }

    #[test]
    fn malformed_toml_is_a_parse_error() {
        let e = RobotDescription::from_toml("name = \"x\"\n[geometry\n").expect_err("bad toml");
        assert!(matches!(e, DescriptionError::Parse { .. }), "{e}");
    }

    #[test]
    fn unknown_and_missing_fields_are_named() {
        let e = with("l2 =", "l2 = 0.2\nl3 = 0.2");
        assert_eq!(e.field(), Some("geometry.l3"), "{e}");
        let e = with("l2 =", "l3 = 0.2");
        assert!(e.to_string().contains("l2"), "missing l2: {e}");
        let e = with("torque_constant", "torque_constant = \"big\"");
        assert!(e.to_string().contains("torque_constant"), "{e}");
    }

    #[test]
    fn bad_assumed_entry_is_refused() {
        let e = with("\"control.kp\"", "\"control.kq\",");
        assert_eq!(e.field(), Some("assumed"));
    }

    #[test]
    fn other_constraints() {
        assert_eq!(
            with("pwm_max", "pwm_max = 0").field(),
            Some("electronics.pwm_max")
        );
        assert_eq!(
            with("encoder_decoding", "encoder_decoding = 3").field(),
            Some("sensors.encoder_decoding")
        );
        assert_eq!(
            with("link_mount", "link_mount = 0.5").field(),
            Some("spring.link_mount")
        );
        assert_eq!(
            with("platform =", "platform = -1.0").field(),
            Some("masses.platform")
        );
        assert_eq!(
            with("joint_range", "joint_range = [-2.0, 0.1]").field(),
            Some("geometry.joint_range")
        );
        assert_eq!(
            with("stiction", "stiction = 1.0e-3").field(),
            Some("plant.friction.stiction"),
            "stiction below Coulomb friction"
        );
        assert_eq!(
            with("torque_constant = [", "torque_constant = [0.6, 0.0, 0.0]").field(),
            Some("plant.torque_constant")
        );
        assert_eq!(
            with("encoder_zero", "encoder_zero = [0.1, 0.0, 0.0]").field(),
            Some("plant.encoder_zero")
        );
    }
}

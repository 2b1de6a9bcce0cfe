//! Loading a description: parse the TOML (refusing unknown fields), then validate it; and the paper's
//! robot compiled in for tests and scenarios. The one module that both parses and validates, so the
//! description types (`description.rs`) know nothing of either and the checks (`validate.rs`) only
//! read them.

use super::description::RobotDescription;
use super::error::DescriptionError;
use super::validate;

/// The paper's robot, `assets/robots/vca-delta.toml`, compiled in. Programs find robots through
/// `delta-assets` (which ships the same file); this copy is for what in and under this crate needs a
/// robot without I/O: its tests, benches and the app's tests.
const VCA_DELTA: &str = include_str!("../../../assets/robots/vca-delta.toml");

/// The force-feedback paper's robot, `assets/robots/haptic-delta.toml`, compiled in likewise.
const HAPTIC_DELTA: &str = include_str!("../../../assets/robots/haptic-delta.toml");

impl RobotDescription {
    /// Parses and validates a description from TOML text. Unknown fields are errors.
    pub fn from_toml(text: &str) -> Result<Self, DescriptionError> {
        let parse_error = |e: toml::de::Error| DescriptionError::Parse {
            message: e.to_string(),
        };
        let raw: toml::Table = text.parse().map_err(parse_error)?;
        let mut unknown = Vec::new();
        let description: RobotDescription = serde_ignored::deserialize(
            toml::Deserializer::parse(text).map_err(parse_error)?,
            |path| unknown.push(path.to_string()),
        )
        .map_err(parse_error)?;
        if let Some(field) = unknown.into_iter().next() {
            return Err(DescriptionError::invalid(
                field,
                "is not a field of a robot description (a typo?)",
            ));
        }
        validate::assumed_paths_exist(&raw, &description.assumed)?;
        description.validate()?;
        Ok(description)
    }

    /// The paper's VCA delta, for tests, benches and scenarios (programs resolve robots with
    /// `delta_assets::resolve`).
    pub fn vca_delta() -> Self {
        match Self::from_toml(VCA_DELTA) {
            Ok(robot) => robot,
            // The shipped file is checked by the tests below; reaching this is a build defect.
            Err(e) => panic!("the built-in vca-delta description is invalid: {e}"),
        }
    }

    /// The force-feedback paper's haptic delta (geared DC motors, a force sensor), for tests and
    /// scenarios.
    pub fn haptic_delta() -> Self {
        match Self::from_toml(HAPTIC_DELTA) {
            Ok(robot) => robot,
            // Checked by the tests below, as the VCA robot is.
            Err(e) => panic!("the built-in haptic-delta description is invalid: {e}"),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robot::ActuatorKind;

    #[test]
    fn shipped_robot_loads() {
        let robot = RobotDescription::vca_delta();
        assert_eq!(robot.name, "vca-delta");
        assert!((robot.geometry.joint_range[1].to_degrees() - 15.0).abs() < 1e-9);
        assert!((robot.spring.stiffness - 250.0).abs() < 1e-12, "0.25 N/mm");
        assert_eq!(robot.actuator.kind, ActuatorKind::VoiceCoil);
        assert_eq!(robot.actuator.gear_ratio, 1.0, "direct drive");
    }

    #[test]
    fn the_haptic_robot_loads_with_geared_motors_and_no_spring() {
        let robot = RobotDescription::haptic_delta();
        assert_eq!(robot.name, "haptic-delta");
        assert_eq!(robot.actuator.kind, ActuatorKind::GearedDc);
        let a = &robot.actuator;
        assert!((a.joint_torque_constant() - a.gear_ratio * a.torque_constant).abs() < 1e-15);
        assert!(
            (a.reflected_inertia() - 100.0 * a.rotor_inertia).abs() < 1e-18,
            "n² J"
        );
        assert!(robot.spring.is_absent(), "no [spring]");
        assert!(robot.force_sensor.enabled);
        assert!(robot.haptics.force_gain > 0.0 && robot.haptics.force_integral > 0.0);
        robot.validate().expect("valid");
    }

    #[test]
    fn a_voice_coil_with_a_gear_is_refused() {
        let text = VCA_DELTA.replace(
            "model = \"BEIKIMCO RA60-10-001A\"",
            "model = \"BEIKIMCO RA60-10-001A\"\ngear_ratio = 5.0",
        );
        let e = RobotDescription::from_toml(&text).expect_err("voice coils are direct drives");
        assert_eq!(e.field(), Some("actuator.gear_ratio"));
        let text = HAPTIC_DELTA.replace("gear_ratio = 10.0", "gear_ratio = -1.0");
        let e = RobotDescription::from_toml(&text).expect_err("negative ratio");
        assert_eq!(e.field(), Some("actuator.gear_ratio"));
    }
}

//! Loading a description: parse the TOML (refusing unknown fields), then validate it; and the robots
//! that ship inside the binaries. The one module that both parses and validates, so the description
//! types (`description.rs`) know nothing of either and the checks (`validate.rs`) only read them.

use super::description::RobotDescription;
use super::error::DescriptionError;
use super::validate;

/// Robots that ship inside the binaries, so `--robot vca-delta` works from any directory.
const BUILTIN: &[(&str, &str)] = &[(
    "vca-delta",
    include_str!("../../../assets/robots/vca-delta.toml"),
)];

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

    /// The robot shipped under `name`, if there is one.
    pub fn builtin(name: &str) -> Option<Result<Self, DescriptionError>> {
        BUILTIN
            .iter()
            .find(|(n, _)| *n == name)
            .map(|(_, text)| Self::from_toml(text))
    }

    /// Names of the shipped robots.
    pub fn builtin_names() -> impl Iterator<Item = &'static str> {
        BUILTIN.iter().map(|(n, _)| *n)
    }

    /// The default robot: the paper's VCA delta.
    pub fn vca_delta() -> Self {
        match Self::builtin("vca-delta") {
            Some(Ok(robot)) => robot,
            // The shipped file is checked by the tests below; reaching this is a build defect.
            Some(Err(e)) => panic!("the built-in vca-delta description is invalid: {e}"),
            None => panic!("the built-in vca-delta description is missing"),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shipped_robot_loads() {
        let robot = RobotDescription::vca_delta();
        assert_eq!(robot.name, "vca-delta");
        assert!((robot.geometry.joint_range[1].to_degrees() - 15.0).abs() < 1e-9);
        assert!((robot.spring.stiffness - 250.0).abs() < 1e-12, "0.25 N/mm");
        assert_eq!(
            RobotDescription::builtin_names().collect::<Vec<_>>(),
            ["vca-delta"]
        );
        assert!(RobotDescription::builtin("nope").is_none());
    }
}

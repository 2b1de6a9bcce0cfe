//! Robot descriptions: the types (`description`, and the actuator's in `actuator`), the checks that
//! a description can exist (`validate`, which reads the types) and loading (`load`: parse the TOML,
//! then validate; the papers' robots compiled in). Imports run one way: load → validate →
//! description → actuator.

mod actuator;
mod description;
mod error;
mod load;
mod validate;

pub use description::{
    Actuator, ActuatorKind, Calibration, Control, Electronics, ForceSensor, Friction, Geometry,
    Haptics, Masses, Motion, Mounting, PidForm, PlantDeviations, RobotDescription, Sensors,
    Simulation, Spring,
};
pub use error::DescriptionError;

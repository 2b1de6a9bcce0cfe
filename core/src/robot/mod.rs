//! Robot descriptions: the types (`description`), the checks that a description can exist
//! (`validate`, which reads the types) and loading (`load`: parse the TOML, then validate; the paper's
//! robot compiled in). Imports run one way: load → validate → description.

mod description;
mod error;
mod load;
mod validate;

pub use description::{
    Actuator, Calibration, Control, Electronics, ForceSensor, Friction, Geometry, Haptics, Masses,
    Motion, Mounting, PidForm, PlantDeviations, RobotDescription, Sensors, Simulation, Spring,
};
pub use error::DescriptionError;

//! Robot descriptions: parsing, validation and the robots that ship with the project.

mod description;
mod error;
mod validate;

pub use description::{
    Actuator, Control, Electronics, ForceSensor, Geometry, Haptics, Masses, Motion, Mounting,
    RobotDescription, Sensors, Simulation, Spring,
};
pub use error::DescriptionError;

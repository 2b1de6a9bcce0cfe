//! `delta-core`: the pure models of delta-teleop.
//!
//! No I/O, no async, no clocks: everything here is a function of its inputs, so the same code runs in
//! the server's control loop, in tests far faster than real time, and in the browser.
//!
//! - [`robot`]: the robot description (TOML) and its validation;
//! - [`kinematics`]: inverse, forward and Jacobian of the delta;
//! - [`driver`]: the hardware boundary (`read` measurements, `write` commands);
//! - [`sim`]: the simulated robot, a [`driver::Driver`] like any other;
//! - [`control`]: controllers, pure `update(&measurement, dt) -> command`;
//! - [`motion`]: the setpoint's shaper and trajectories;
//! - [`supervisor`]: modes, targets, e-stop and faults around the controller, the commands it takes
//!   and the snapshot it reports each cycle;
//! - [`limits`]: the ranges every commanded number must lie in, defined once;
//! - [`scenarios`]: the papers' experiments on the simulator;
//! - [`link`]: the board link protocol (frames, messages, fixed-point formats);
//! - [`board`]: a pure model of the board's firmware on that link, and the rig that wires it to the
//!   simulator;
//! - [`protocol`]: the messages the server and the app exchange, built on the domain types.

pub mod board;
pub mod calibration;
pub mod control;
pub mod driver;
pub mod host_link;
pub mod injection;
pub mod kinematics;
pub mod limits;
pub mod link;
pub mod motion;
pub mod protocol;
pub mod rng;
pub mod robot;
pub mod scenarios;
pub mod sim;
pub mod statics;
pub mod supervisor;

//! The offline tools of `delta-server`: the kinematics and statics for people and scripts (`info`,
//! `ik`, `fk`, `statics`), the papers' experiments as figures (`report`), gain tuning (`tune`) and
//! the static model's calibration (`calibrate`) and the simulator's speed (`bench-sim`).
//! They run the models of `delta-core` and never the server, so they live in the binary, not the
//! library: the library does not link `plotters` (nor `toml_edit`), which only they need.

pub mod bench_sim;
pub mod calibrate;
pub mod kinematics;
pub mod report;
pub mod tune;

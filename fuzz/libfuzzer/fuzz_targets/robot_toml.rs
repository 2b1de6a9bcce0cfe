#![no_main]
//! `cargo xtask fuzz`'s `robot_toml` target: [`delta_fuzz::Target::RobotToml`].

libfuzzer_sys::fuzz_target!(|data: &[u8]| delta_fuzz::Target::RobotToml.run(data));

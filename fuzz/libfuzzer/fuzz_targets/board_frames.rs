#![no_main]
//! `cargo xtask fuzz`'s `board_frames` target: [`delta_fuzz::Target::BoardFrames`].

libfuzzer_sys::fuzz_target!(|data: &[u8]| delta_fuzz::Target::BoardFrames.run(data));

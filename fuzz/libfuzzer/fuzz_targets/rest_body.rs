#![no_main]
//! `cargo xtask fuzz`'s `rest_body` target: [`delta_fuzz::Target::RestBody`].

libfuzzer_sys::fuzz_target!(|data: &[u8]| delta_fuzz::Target::RestBody.run(data));

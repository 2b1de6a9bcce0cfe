#![no_main]
//! `cargo xtask fuzz`'s `link_decoder` target: [`delta_fuzz::Target::LinkDecoder`].

libfuzzer_sys::fuzz_target!(|data: &[u8]| delta_fuzz::Target::LinkDecoder.run(data));

#![no_main]
//! `cargo xtask fuzz`'s `ws_command` target: [`delta_fuzz::Target::WsCommand`].

libfuzzer_sys::fuzz_target!(|data: &[u8]| delta_fuzz::Target::WsCommand.run(data));

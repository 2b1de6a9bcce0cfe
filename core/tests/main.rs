//! The models against the papers' numbers, one test binary: the simulator against the static
//! torque model (`physics`) and the control acceptance (`control`). Run one with a filter:
//! `cargo test -p delta-core --test acceptance control::`.

mod control;
mod physics;

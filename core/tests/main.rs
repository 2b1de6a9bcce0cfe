//! The models against the papers' numbers, one test binary: the simulator against the static
//! torque model (`physics`), the control acceptance (`control`) and the feedforward's effect and
//! restart (`feedforward`). Run one with a filter:
//! `cargo test -p delta-core --test acceptance control::`.

mod control;
mod feedforward;
mod noise;
mod physics;

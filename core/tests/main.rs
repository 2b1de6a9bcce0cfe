//! The models against the papers' numbers, one test binary: the simulator against the static
//! torque model (`physics`), the control acceptance (`control`), the feedforward's effect and
//! restart (`feedforward`), and the control cycle's allocations (`allocations`). Run one with a filter:
//! `cargo test -p delta-core --test acceptance control::`.

mod allocations;
mod control;
mod feedforward;
mod haptic;
mod noise;
mod physics;

//! End-to-end tests of the real `delta-server` binary: one test binary, so the whole dependency
//! tree links once, with a module per area. Cargo builds the server for it and says where it is
//! (`CARGO_BIN_EXE_delta-server`). Tests run two at a time (one per core); `common::machine` says
//! which must not meet. Run one area with a filter:
//! `cargo test -p delta-server --test e2e recording::`.

mod common;

mod api;
mod browser;
mod calibrate;
mod cli;
mod control;
mod emulator;
mod faults;
mod foxglove;
mod haptic_robot;
mod load;
mod offline_demo;
mod operate;
mod private;
mod python_client;
mod realtime;
mod recording;
mod refusals;
mod security;
mod serial;
mod sides;
mod soak;
mod websocket;

//! The HTTP handlers, one file per surface. None imports another: what they share (the command
//! path, the extractors, the error type, the shared state) lies below them.

pub mod api;
pub mod guard;
pub mod metrics;
pub mod token_limit;
pub mod web;
pub mod ws;

//! The app's tests, one test binary so wgpu and egui link once: egui_kittest harnesses clicked by
//! label and checked against the exact commands the app sends (offline, no GPU), golden-image
//! snapshots rendered by wgpu on lavapipe, the real `delta-app` binary in snapshot mode, and the
//! live link against a stand-in server. Run one area with a filter:
//! `cargo test -p delta-app --test app snapshots::`.

mod common;

mod cli;
mod controls;
mod gains;
mod interaction;
mod live_link;
mod plots;
mod scene;
mod session;
mod snapshots;
mod topbar;
mod trajectories;

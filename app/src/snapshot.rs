//! One frame of the whole UI, rendered offscreen through wgpu with no window and no display.
//!
//! This is the path behind `delta-app --snapshot` and the golden-image tests alike: egui_kittest
//! drives [`DeltaApp::snapshot`] for a few passes and renders the result with its wgpu test
//! renderer, which prefers a software adapter (lavapipe) so images match across machines.

use std::path::Path;

use anyhow::{Context as _, anyhow, bail};
use delta_core::protocol::{ServerMessage, State};
use delta_core::robot::RobotDescription;
use egui_kittest::Harness;
use egui_kittest::wgpu::WgpuTestRenderer;
use egui_wgpu::RendererOptions;

use crate::app::DeltaApp;
use crate::backdrop::Backdrop;

/// The default snapshot size, pixels (at one pixel per point).
pub const DEFAULT_SIZE: [u32; 2] = [1280, 800];
/// The largest snapshot edge accepted, pixels: the texture limit of the adapters we render on.
pub const MAX_EDGE: u32 = 8192;

/// Renders `robot` in `state` as the app would show it, `size` pixels, one pixel per point.
pub fn render(
    robot: &RobotDescription,
    state: &State,
    size: [u32; 2],
) -> anyhow::Result<image::RgbaImage> {
    render_history(robot, std::slice::from_ref(state), size)
}

/// Renders `robot` after the app has taken in `states` in turn, oldest first: the panel and the
/// 3D view show the last, the current plots all of them.
pub fn render_history(
    robot: &RobotDescription,
    states: &[State],
    size: [u32; 2],
) -> anyhow::Result<image::RgbaImage> {
    let mut harness = harness(robot, states, size)?;
    finish(&mut harness, size)
}

/// The offscreen app of [`render_history`], settled but not yet rendered, for a caller that
/// clicks something first (open a panel section, say) and then calls [`finish`].
pub fn harness(
    robot: &RobotDescription,
    states: &[State],
    size: [u32; 2],
) -> anyhow::Result<Harness<'static, DeltaApp>> {
    harness_on(
        robot,
        states,
        size,
        render_state(RendererOptions::PREDICTABLE)?,
    )
}

/// [`harness`], and the wgpu device it renders on, for a caller that draws its frames as a window
/// does (into one target, with no read-back): the frame-time bench. The device's renderer is set
/// up as eframe sets up a window's ([`WINDOW_RENDERER`]), and the app leaves the background to
/// the caller's clear ([`Backdrop::Cleared`]), as in a window.
pub fn harness_with_gpu(
    robot: &RobotDescription,
    states: &[State],
    size: [u32; 2],
) -> anyhow::Result<(Harness<'static, DeltaApp>, egui_wgpu::RenderState)> {
    let gpu = render_state(WINDOW_RENDERER)?;
    let mut harness = harness_on(robot, states, size, gpu.clone())?;
    harness.state_mut().set_backdrop(Backdrop::Cleared);
    Ok((harness, gpu))
}

/// The renderer's options in a window, as eframe's defaults set them (native and web): hardware
/// texture filtering, dithering on, no multisampling. The golden images use egui_kittest's
/// [`RendererOptions::PREDICTABLE`] instead, the same on every device.
pub const WINDOW_RENDERER: RendererOptions = RendererOptions {
    msaa_samples: 0,
    depth_stencil_format: None,
    dithering: true,
    predictable_texture_filtering: false,
};

fn harness_on(
    robot: &RobotDescription,
    states: &[State],
    size: [u32; 2],
    gpu: egui_wgpu::RenderState,
) -> anyhow::Result<Harness<'static, DeltaApp>> {
    let Some((first, rest)) = states.split_first() else {
        bail!("no state to render");
    };
    let (robot, first) = (robot.clone(), first.clone());
    let mut harness = harness_of_on(size, gpu, move |cc| DeltaApp::snapshot(cc, &robot, first))?;
    for state in rest {
        harness
            .state_mut()
            .receive(ServerMessage::State(state.clone()));
    }
    settle(&mut harness);
    Ok(harness)
}

/// The offscreen app showing `robot` after its link dropped with `error`
/// ([`DeltaApp::snapshot_disconnected`]), settled but not yet rendered.
pub fn harness_disconnected(
    robot: &RobotDescription,
    error: &str,
    size: [u32; 2],
) -> anyhow::Result<Harness<'static, DeltaApp>> {
    let (robot, error) = (robot.clone(), error.to_owned());
    let mut harness = harness_of(size, move |cc| {
        DeltaApp::snapshot_disconnected(cc, &robot, &error)
    })?;
    settle(&mut harness);
    Ok(harness)
}

/// The offline demo ([`DeltaApp::demo`]) offscreen, `size` pixels, after `seconds` of its
/// simulation: egui_kittest's clock steps a quarter second a frame, of which the demo's loop runs
/// its catch-up cap ([`crate::offline_demo::MAX_CATCH_UP_S`]), so the frames run whole and the
/// picture is the same on every machine. The demo never stops asking for frames, so this runs a
/// fixed count of them rather than until the UI is idle.
pub fn demo_harness(size: [u32; 2], seconds: f64) -> anyhow::Result<Harness<'static, DeltaApp>> {
    let mut harness = harness_of(size, DeltaApp::demo)?;
    let frames = (seconds / crate::offline_demo::MAX_CATCH_UP_S).ceil() as usize;
    harness.run_steps(frames.max(1));
    Ok(harness)
}

/// An offscreen harness of `size` pixels around the app `make` builds.
fn harness_of(
    size: [u32; 2],
    make: impl FnOnce(&eframe::CreationContext<'_>) -> DeltaApp + 'static,
) -> anyhow::Result<Harness<'static, DeltaApp>> {
    harness_of_on(size, render_state(RendererOptions::PREDICTABLE)?, make)
}

/// [`harness_of`] on the device `gpu`.
fn harness_of_on(
    size: [u32; 2],
    gpu: egui_wgpu::RenderState,
    make: impl FnOnce(&eframe::CreationContext<'_>) -> DeltaApp + 'static,
) -> anyhow::Result<Harness<'static, DeltaApp>> {
    let [width, height] = size;
    if !(1..=MAX_EDGE).contains(&width) || !(1..=MAX_EDGE).contains(&height) {
        bail!("snapshot size {width}x{height} is outside 1..={MAX_EDGE} pixels per edge");
    }
    let renderer = WgpuTestRenderer::from_render_state(gpu);
    Ok(Harness::builder()
        .with_size(egui::vec2(width as f32, height as f32))
        .with_pixels_per_point(1.0)
        // A snapshot must not panic over a widget's accessible name; the interaction tests
        // check those on the same UI.
        .with_accessibility_check(false)
        .renderer(renderer)
        .build_eframe(move |cc| {
            // egui_kittest clears to transparent: the app paints the panels' colour itself.
            let mut app = make(cc);
            app.set_backdrop(Backdrop::Painted);
            app
        }))
}

/// Lets the UI settle and renders it, checking the image is `size` pixels.
pub fn finish(
    harness: &mut Harness<'static, DeltaApp>,
    size: [u32; 2],
) -> anyhow::Result<image::RgbaImage> {
    settle(harness);
    let image = harness
        .render()
        .map_err(|e| anyhow!("rendering failed: {e}"))?;
    let [width, height] = size;
    if image.dimensions() != (width, height) {
        bail!(
            "rendered {:?} pixels instead of {width}x{height}",
            image.dimensions()
        );
    }
    Ok(image)
}

/// A few passes let egui settle its layout (grids measure their columns on the first one).
fn settle(harness: &mut Harness<'static, DeltaApp>) {
    if let Err(e) = harness.try_run() {
        log::warn!("the UI did not settle: {e}");
    }
}

/// A wgpu device for offscreen rendering, as egui_kittest sets it up (software adapters first),
/// but failing with an error rather than a panic when there is no adapter at all.
///
/// Vulkan is tried alone first: lavapipe is what the golden images are made with, and the GL
/// backend would probe for a display server (and complain on stderr when there is none). Other
/// backends are the fallback; `WGPU_BACKEND` overrides both.
fn render_state(options: RendererOptions) -> anyhow::Result<egui_wgpu::RenderState> {
    let all_native = wgpu::Backends::all() - wgpu::Backends::BROWSER_WEBGPU;
    let attempts = match wgpu::Backends::from_env() {
        Some(chosen) => vec![chosen],
        None => vec![wgpu::Backends::VULKAN, all_native],
    };
    let mut errors = Vec::new();
    for backends in attempts {
        let mut setup = egui_kittest::wgpu::default_wgpu_setup();
        if let egui_wgpu::WgpuSetup::CreateNew(create) = &mut setup {
            create.instance_descriptor.backends = backends;
        }
        let instance = pollster::block_on(setup.new_instance());
        let config = egui_wgpu::WgpuConfiguration {
            wgpu_setup: setup,
            ..Default::default()
        };
        match pollster::block_on(egui_wgpu::RenderState::create(
            &config, &instance, None, options,
        )) {
            Ok(render_state) => return Ok(render_state),
            Err(e) => errors.push(format!("{backends:?}: {e}")),
        }
    }
    bail!(
        "no usable GPU or software renderer (is Mesa's lavapipe installed?): {}",
        errors.join("; ")
    )
}

/// Renders and writes a PNG to `out`.
pub fn write_png(
    robot: &RobotDescription,
    state: &State,
    size: [u32; 2],
    out: &Path,
) -> anyhow::Result<()> {
    let image = render(robot, state, size)?;
    image
        .save_with_format(out, image::ImageFormat::Png)
        .with_context(|| format!("cannot write {}", out.display()))
}

/// Parses `WIDTHxHEIGHT`, e.g. `1280x800`.
pub fn parse_size(text: &str) -> Result<[u32; 2], String> {
    let bad = || format!("`{text}` is not a size like 1280x800");
    let (w, h) = text.split_once(['x', 'X']).ok_or_else(bad)?;
    let edge = |s: &str| {
        s.trim()
            .parse::<u32>()
            .ok()
            .filter(|v| (1..=MAX_EDGE).contains(v))
    };
    match (edge(w), edge(h)) {
        (Some(w), Some(h)) => Ok([w, h]),
        _ => Err(format!("{}; each edge must be 1..={MAX_EDGE}", bad())),
    }
}

/// A state as `GET /api/state` returns it (a bare `State`; a `"type"` field is ignored).
pub fn load_state(path: &Path) -> anyhow::Result<State> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
    serde_json::from_str(&text).with_context(|| format!("{} is not a robot state", path.display()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_parse() {
        assert_eq!(parse_size("1280x800"), Ok([1280, 800]));
        assert_eq!(parse_size("64X48"), Ok([64, 48]));
        for bad in ["", "1280", "0x800", "1280x", "axb", "99999x10", "-1x5"] {
            assert!(parse_size(bad).is_err(), "{bad}");
        }
    }
}

//! The whole UI's frame time, offscreen: the app as `delta-app --snapshot` renders it (1280×800,
//! egui_kittest's wgpu renderer, lavapipe where there is no GPU), with 30 s of 1 kHz trace samples
//! in the history and the plots' window at 30 s, so every plot of the shown tab draws 30 000
//! samples (decimated to its pixels). Each frame first takes in a batch of 33 new samples and a
//! state frame every other frame, as the live stream brings them, so the plots move every frame.
//!
//! Per tab, the frame is timed without the 3D pass (the 3D view's place left empty), then on the
//! Currents tab with it; the 3D pass is the difference of the two medians. A frame is `step`
//! (egui's pass as eframe's window runs it: `Context::run_ui` around the app's `logic` and `ui`,
//! i.e. the app's work, egui's layout and the shapes), `tess` (the shapes to triangles) and `draw`
//! (as a window draws: the frame's texture changes uploaded, the triangles and the 3D view's paint
//! callback rendered by egui-wgpu into one target texture kept from frame to frame, then a wait for
//! the device, which on lavapipe is the CPU rasterising; no read-back, no new texture a frame as
//! `Harness::render` makes for a snapshot). Not counted: winit's event handling and the surface's
//! acquire and present, which have no offscreen equivalent.
//!
//! The window's pass builds no AccessKit tree: eframe turns AccessKit on only when an assistive
//! technology asks the window for its tree (`accesskit_winit`'s `InitialTreeRequested`, then
//! `Context::enable_accesskit`), and egui builds the tree only while it is on. egui_kittest turns
//! it on for good and reads the tree after every `Harness::step`, so each tab also has a
//! `kittest` row: the same frames stepped through the harness, AccessKit included (what this bench
//! reported as `step` before), for what a screen reader's frame costs.
//!
//! `cargo bench -p delta-app --bench ui_frame` (or `cargo xtask bench`) prints a table; the goal
//! (issue 13) is a frame under 8 ms on lavapipe without the 3D pass. Its `kpx` column is the
//! pixels the frame's triangles cover (thousands, overlaps counted again). With
//! `DELTA_BENCH_MESHES=1` it also prints, per tab, each mesh's clip rectangle, triangles, pixels
//! and the time it adds to an empty frame's draw: where the draw goes.

use std::time::{Duration, Instant};

use delta_app::DeltaApp;
use delta_app::plot::Tab;
use delta_app::snapshot;
use delta_core::kinematics::DeltaKinematics;
use delta_core::protocol::{
    JointState, JointStatus, ServerMessage, Snapshot, State, TraceBatch, TraceSample,
};
use delta_core::robot::RobotDescription;
use eframe::App as _;
use egui_kittest::Harness;

const FRAMES: usize = 60;
const WARM_UP: usize = 5;
const RATE_HZ: u64 = 1000;
const BATCH: u64 = 33;
/// The clock's step between two window passes, s: the time the batch a frame takes in spans, so
/// the app's clock keeps pace with its data (egui_kittest's steps a quarter second a frame).
const FRAME_DT: f32 = BATCH as f32 / RATE_HZ as f32;

/// The loop's sample `k` (1 ms apart): currents and angles moving as on a circle, with ripple.
fn trace(k: u64, mid: f64) -> TraceSample {
    let t = k as f64 / RATE_HZ as f64;
    let phase = |j: usize| t * std::f64::consts::TAU / 4.0 + j as f64 * 2.1;
    TraceSample {
        seq: k,
        t,
        t_ns: 0,
        current: std::array::from_fn(|j| 0.5 + 0.2 * phase(j).sin() + 0.01 * (t * 700.0).sin()),
        current_expected: std::array::from_fn(|j| 0.5 + 0.19 * phase(j).sin()),
        theta: std::array::from_fn(|j| mid + 0.05 * phase(j).sin()),
        pwm: [0; 3],
    }
}

/// The state at sample `k`: the traced angles, their end-effector, a push and the limit on.
fn state(k: u64, robot: &RobotDescription, kin: &DeltaKinematics) -> State {
    let mid = robot.geometry.mid_stroke();
    let s = trace(k, mid);
    let ee = kin
        .forward(&s.theta)
        .map_or([0.0, 0.0, 0.15], |p| p.p.into());
    let joints = std::array::from_fn(|j| JointState {
        theta: s.theta[j],
        theta_target: s.theta[j] + 0.001,
        current: s.current[j],
        current_expected: s.current_expected[j],
        current_limit: 6.0,
        status: JointStatus::Tracking,
        ..JointState::default()
    });
    let mut snapshot = Snapshot {
        seq: k,
        t: s.t,
        ee,
        target: ee,
        setpoint: ee,
        force_ext: [0.5 * (s.t).sin(), 0.0, -1.0],
        joints,
        ..Snapshot::default()
    };
    snapshot.compliance.enabled = true;
    snapshot.compliance.margin = 0.3;
    State::from(snapshot)
}

fn batch(from: u64, n: u64, mid: f64) -> ServerMessage {
    ServerMessage::Trace(TraceBatch {
        samples: (from..from + n).map(|k| trace(k, mid)).collect(),
        lost: 0,
    })
}

/// Frame timings, sorted each.
struct Times {
    step: Vec<Duration>,
    tessellate: Vec<Duration>,
    draw: Vec<Duration>,
    total: Vec<Duration>,
    /// Meshes (draw calls) and triangles of the last frame.
    meshes: usize,
    triangles: usize,
    /// Pixels the last frame's triangles cover, overlaps counted again.
    covered: f32,
}

/// Draws frames as a window does: into one target texture, kept, with nothing read back.
struct WindowDraw {
    gpu: egui_wgpu::RenderState,
    view: wgpu::TextureView,
    size: [u32; 2],
    /// What the target is cleared to first: the app's clear colour, as eframe clears a window.
    clear: wgpu::Color,
}

impl WindowDraw {
    fn new(gpu: egui_wgpu::RenderState, size: [u32; 2], clear: [f32; 4]) -> Self {
        let texture = gpu.device.create_texture(&wgpu::TextureDescriptor {
            label: Some("bench frame"),
            size: wgpu::Extent3d {
                width: size[0],
                height: size[1],
                depth_or_array_layers: 1,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: gpu.target_format,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT,
            view_formats: &[],
        });
        let view = texture.create_view(&wgpu::TextureViewDescriptor::default());
        let [r, g, b, a] = clear.map(f64::from);
        let clear = wgpu::Color { r, g, b, a };
        Self {
            gpu,
            view,
            size,
            clear,
        }
    }

    /// Renders `jobs` and waits until the device has finished them.
    fn draw(&self, jobs: &[egui::ClippedPrimitive], pixels_per_point: f32) {
        self.draw_with(jobs, egui::TexturesDelta::default(), pixels_per_point);
    }

    /// [`Self::draw`] with the frame's texture changes, uploaded first and freed after as
    /// egui-wgpu's window painter does.
    fn draw_with(
        &self,
        jobs: &[egui::ClippedPrimitive],
        mut textures: egui::TexturesDelta,
        pixels_per_point: f32,
    ) {
        {
            let mut renderer = self.gpu.renderer.write();
            for (id, images) in &textures.set {
                for image in images {
                    renderer.update_texture(&self.gpu.device, &self.gpu.queue, *id, image);
                }
            }
        }
        self.render(jobs, pixels_per_point);
        let mut renderer = self.gpu.renderer.write();
        for id in &textures.free {
            renderer.free_texture(id);
        }
        // Applied: epaint asserts (debug builds) that no delta is dropped unapplied.
        textures.clear();
    }

    fn render(&self, jobs: &[egui::ClippedPrimitive], pixels_per_point: f32) {
        let screen = egui_wgpu::ScreenDescriptor {
            size_in_pixels: self.size,
            pixels_per_point,
        };
        let (device, queue) = (&self.gpu.device, &self.gpu.queue);
        let mut renderer = self.gpu.renderer.write();
        let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor {
            label: Some("bench frame"),
        });
        let user = renderer.update_buffers(device, queue, &mut encoder, jobs, &screen);
        {
            let mut pass = encoder
                .begin_render_pass(&wgpu::RenderPassDescriptor {
                    label: Some("bench frame"),
                    color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                        view: &self.view,
                        resolve_target: None,
                        ops: wgpu::Operations {
                            load: wgpu::LoadOp::Clear(self.clear),
                            store: wgpu::StoreOp::Store,
                        },
                        depth_slice: None,
                    })],
                    ..Default::default()
                })
                .forget_lifetime();
            renderer.render(&mut pass, jobs, &screen);
        }
        queue.submit(user.into_iter().chain(std::iter::once(encoder.finish())));
        device
            .poll(wgpu::PollType::Wait {
                submission_index: None,
                timeout: Some(Duration::from_secs(30)),
            })
            .expect("the device finished the frame");
    }
}

/// Meshes and triangles in a frame's primitives (a paint callback counts as one mesh, no
/// triangles), and the pixels their triangles cover, overlaps counted again (not clipped: what
/// the rasteriser fills, to within the clip rectangles' cut), since lavapipe's draw is fill-bound.
fn count(jobs: &[egui::ClippedPrimitive], pixels_per_point: f32) -> (usize, usize, f32) {
    jobs.iter()
        .fold((0, 0, 0.0), |(meshes, triangles, area), job| {
            match &job.primitive {
                egui::epaint::Primitive::Mesh(mesh) => (
                    meshes + 1,
                    triangles + mesh.indices.len() / 3,
                    area + mesh_area(mesh) * pixels_per_point * pixels_per_point,
                ),
                egui::epaint::Primitive::Callback(_) => (meshes + 1, triangles, area),
            }
        })
}

/// Per mesh of a frame (with `DELTA_BENCH_MESHES` set): its clip rectangle, triangles, covered
/// pixels and the time it adds to an empty frame's draw (medians of 15), to see what a frame's
/// draw goes to.
fn print_meshes(window: &WindowDraw, jobs: &[egui::ClippedPrimitive], pixels_per_point: f32) {
    let time = |jobs: &[egui::ClippedPrimitive]| {
        let mut t: Vec<Duration> = (0..15)
            .map(|_| {
                let start = Instant::now();
                window.draw(jobs, pixels_per_point);
                start.elapsed()
            })
            .collect();
        t.sort();
        percentile(&t, 0.5)
    };
    let empty = time(&[]);
    println!("  empty frame's draw: {empty:.2} ms");
    for job in jobs {
        if let egui::epaint::Primitive::Mesh(mesh) = &job.primitive {
            let r = job.clip_rect;
            println!(
                "  mesh clip {:.0},{:.0} {:.0}×{:.0}: {} triangles, {:.1} kpx, +{:.2} ms",
                r.min.x,
                r.min.y,
                r.width(),
                r.height(),
                mesh.indices.len() / 3,
                mesh_area(mesh) * pixels_per_point * pixels_per_point / 1e3,
                time(std::slice::from_ref(job)) - empty,
            );
        }
    }
}

/// The summed area of `mesh`'s triangles, points².
fn mesh_area(mesh: &egui::Mesh) -> f32 {
    mesh.indices
        .chunks_exact(3)
        .map(|t| {
            let [a, b, c] = [t[0], t[1], t[2]].map(|i| mesh.vertices[i as usize].pos);
            0.5 * ((b - a).x * (c - a).y - (b - a).y * (c - a).x).abs()
        })
        .sum()
}

fn percentile(sorted: &[Duration], p: f64) -> f64 {
    let i = ((sorted.len() - 1) as f64 * p).round() as usize;
    sorted[i].as_secs_f64() * 1e3
}

/// How a frame's egui pass is run.
#[derive(Clone, Copy, PartialEq)]
enum Pass {
    /// As eframe runs a window's: `Context::run_ui` with the app's `logic` and `ui`, AccessKit
    /// off (as until an assistive technology asks for the tree), the texture changes uploaded
    /// with the draw.
    Window,
    /// egui_kittest's `Harness::step`: the same, plus the AccessKit tree built and handed to
    /// kittest's query state every frame.
    Kittest,
}

/// One egui pass as eframe's window runs it (`eframe::native::epi_integration`'s `update`): the
/// raw input a window gives each frame (its size, the clock a frame on), then the app's `logic`
/// and `ui` inside `Context::run_ui`.
fn window_step(h: &mut Harness<'static, DeltaApp>, frame: &mut eframe::Frame) -> egui::FullOutput {
    let ctx = h.ctx.clone();
    let [width, height] = snapshot::DEFAULT_SIZE.map(|e| e as f32);
    let mut input = egui::RawInput {
        screen_rect: Some(egui::Rect::from_min_size(
            egui::Pos2::ZERO,
            egui::vec2(width, height) / ctx.pixels_per_point(),
        )),
        time: Some(ctx.input(|i| i.time) + f64::from(FRAME_DT)),
        predicted_dt: FRAME_DT,
        ..Default::default()
    };
    if let Some(viewport) = input.viewports.get_mut(&egui::ViewportId::ROOT) {
        viewport.native_pixels_per_point = Some(ctx.pixels_per_point());
    }
    let app = h.state_mut();
    ctx.run_ui(input, |ui| {
        app.logic(ui.ctx(), frame);
        app.ui(ui, frame);
    })
}

fn frames(
    h: &mut Harness<'static, DeltaApp>,
    window: &WindowDraw,
    pass: Pass,
    k: &mut u64,
    robot: &RobotDescription,
    kin: &DeltaKinematics,
) -> Times {
    let mut eframe_frame = eframe::Frame::_new_kittest();
    match pass {
        Pass::Window => h.ctx.disable_accesskit(),
        Pass::Kittest => h.ctx.enable_accesskit(),
    }
    let mid = robot.geometry.mid_stroke();
    let mut times = Times {
        step: Vec::new(),
        tessellate: Vec::new(),
        draw: Vec::new(),
        total: Vec::new(),
        meshes: 0,
        triangles: 0,
        covered: 0.0,
    };
    for frame in 0..WARM_UP + FRAMES {
        let app = h.state_mut();
        app.receive(batch(*k, BATCH, mid));
        *k += BATCH;
        if frame % 2 == 0 {
            app.receive(ServerMessage::State(state(*k - 1, robot, kin)));
        }
        let start = Instant::now();
        let (shapes, textures) = match pass {
            Pass::Window => {
                let output = window_step(h, &mut eframe_frame);
                (output.shapes, output.textures_delta)
            }
            Pass::Kittest => {
                // kittest has uploaded the texture changes itself.
                h.step();
                (h.output().shapes.clone(), egui::TexturesDelta::default())
            }
        };
        let stepped = Instant::now();
        let jobs = h.ctx.tessellate(shapes, h.ctx.pixels_per_point());
        let tessellated = Instant::now();
        window.draw_with(&jobs, textures, h.ctx.pixels_per_point());
        let end = Instant::now();
        (times.meshes, times.triangles, times.covered) = count(&jobs, h.ctx.pixels_per_point());
        if frame + 1 == WARM_UP + FRAMES && std::env::var_os("DELTA_BENCH_MESHES").is_some() {
            print_meshes(window, &jobs, h.ctx.pixels_per_point());
        }
        if frame >= WARM_UP {
            times.step.push(stepped - start);
            times.tessellate.push(tessellated - stepped);
            times.draw.push(end - tessellated);
            times.total.push(end - start);
        }
    }
    for t in [
        &mut times.step,
        &mut times.tessellate,
        &mut times.draw,
        &mut times.total,
    ] {
        t.sort();
    }
    times
}

fn row(name: &str, t: &Times) -> f64 {
    let median = percentile(&t.total, 0.5);
    println!(
        "| {name:<28} | {:>7.2} | {:>7.2} | {:>7.2} | {:>7.2} | {:>7.2} | {median:>7.2} | {:>7.2} | {:>6} | {:>7} | {:>7.0} |",
        percentile(&t.step, 0.5),
        percentile(&t.step, 0.95),
        percentile(&t.tessellate, 0.5),
        percentile(&t.draw, 0.5),
        percentile(&t.draw, 0.95),
        percentile(&t.total, 0.95),
        t.meshes,
        t.triangles,
        t.covered / 1e3,
    );
    median
}

fn main() {
    // `cargo test --all-targets` runs bench binaries too, without `--bench`: measure only when asked.
    if !std::env::args().any(|a| a == "--bench") {
        println!("benchmark: run it with `cargo bench` (or `cargo xtask bench`)");
        return;
    }
    let robot = RobotDescription::vca_delta();
    let kin = DeltaKinematics::new(&robot.geometry);
    let (mut h, gpu) =
        snapshot::harness_with_gpu(&robot, &[state(0, &robot, &kin)], snapshot::DEFAULT_SIZE)
            .expect("offscreen harness (is Mesa's lavapipe installed?)");
    println!("adapter: {:?}", gpu.adapter.get_info().name);
    let clear = delta_app::backdrop::clear_color(&h.ctx.global_style().visuals);
    let window = WindowDraw::new(gpu, snapshot::DEFAULT_SIZE, clear);
    let mid = robot.geometry.mid_stroke();
    // 30 s of samples before the first frame timed.
    let mut k = 1;
    while k < 30 * RATE_HZ {
        let app = h.state_mut();
        app.receive(batch(k, BATCH, mid));
        k += BATCH;
        app.receive(ServerMessage::State(state(k - 1, &robot, &kin)));
    }
    h.state_mut().plots_mut().window_s = 30.0;
    let samples = h.state().history().len();
    println!("1280×800, {samples} samples in the history, 30 s window, {FRAMES} frames each (ms):");
    println!(
        "| {:<28} | {:>7} | {:>7} | {:>7} | {:>7} | {:>7} | {:>7} | {:>7} | {:>6} | {:>7} | {:>7} |",
        "frame", "step", "p95", "tess", "draw", "p95", "frame", "p95", "meshes", "tris", "kpx"
    );
    println!(
        "|{:-<30}|{:-<9}|{:-<9}|{:-<9}|{:-<9}|{:-<9}|{:-<9}|{:-<9}|{:-<8}|{:-<9}|{:-<9}|",
        "", "", "", "", "", "", "", "", "", "", ""
    );
    h.state_mut().set_3d(false);
    let mut without = f64::NAN;
    for tab in Tab::ALL {
        h.state_mut().plots_mut().tab = tab;
        let times = frames(&mut h, &window, Pass::Window, &mut k, &robot, &kin);
        let median = row(&format!("{}, no 3D", tab.label()), &times);
        let kittest = frames(&mut h, &window, Pass::Kittest, &mut k, &robot, &kin);
        row(&format!("{}, no 3D, kittest", tab.label()), &kittest);
        println!(
            "@figure\tUI frame, {} tab, no 3D (lavapipe, 1280×800, 30 s of 1 kHz traces)\tmedian {median:.2} ms, p95 {:.2} ms\t< 8 ms (issue 13)",
            tab.label(),
            percentile(&times.total, 0.95)
        );
        if tab == Tab::Currents {
            without = median;
        }
    }
    h.state_mut().set_3d(true);
    h.state_mut().plots_mut().tab = Tab::Currents;
    let times = frames(&mut h, &window, Pass::Window, &mut k, &robot, &kin);
    let with = row("Currents, with 3D", &times);
    println!(
        "3D pass (with − without, Currents, medians): {:.2} ms",
        with - without
    );
    println!(
        "@figure\tUI 3D pass (with − without, Currents tab)\t{:.2} ms\treported on its own (issue 13)",
        with - without
    );
    snapshot_time(&robot, &kin);
}

/// A whole `delta-app --snapshot` image: device, app, settling, rendering and reading back
/// the 1280×800 frame, as CI renders its pictures (PNG encoding aside).
fn snapshot_time(robot: &RobotDescription, kin: &DeltaKinematics) {
    let mut times: Vec<Duration> = (0..5)
        .map(|_| {
            let start = Instant::now();
            let image = snapshot::render(robot, &state(0, robot, kin), snapshot::DEFAULT_SIZE)
                .expect("snapshot");
            std::hint::black_box(image);
            start.elapsed()
        })
        .collect();
    times.sort();
    let median = percentile(&times, 0.5);
    println!("snapshot image (device to pixels), median of 5: {median:.0} ms");
    println!(
        "@figure\tsnapshot render (1280×800, device to pixels, lavapipe)\t{median:.0} ms\t< 1 s a picture (ours)"
    );
}

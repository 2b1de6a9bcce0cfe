//! GPU side of the 3D view: an egui paint callback that renders the scene offscreen in
//! `prepare()` and copies it into egui's pass in `paint()`.
//!
//! Rendering into our own colour + depth texture means the view does not care whether egui's pass
//! has a depth buffer or multisampling (it has neither by default), and keeps every feature within
//! WebGL2: a uniform buffer, plain vertex attributes, a sampled texture of egui's own target format.
//!
//! Two vertex buffers: the robot's parts, rebuilt every frame, and the static parts (floor, axes,
//! workspace envelope), uploaded once per robot. Draw order: static opaque, moving opaque (depth
//! written), then the see-through parts blended without depth writes, so they never hide what
//! lies behind them: the workspace envelope over everything (it surrounds the platform, which
//! would hide it), then the wall and the ghost depth-tested.

use std::sync::Arc;

use egui::epaint::ViewportInPixels;
use egui_wgpu::{CallbackResources, CallbackTrait, ScreenDescriptor, wgpu};
use wgpu::util::DeviceExt as _;

use super::camera::OrbitCamera;
use super::mesh::Mesh;
use super::pipelines::{DEPTH_FORMAT, Pipelines, Uniforms};
use super::statics::StaticScene;

/// Multisampling of the offscreen pass, when the adapter supports it for our formats.
const SCENE_SAMPLES: u32 = 4;
/// Share of the light that reaches faces turned away from the key light.
const AMBIENT: f32 = 0.3;
/// Background of the view (sRGB).
pub const BACKGROUND: egui::Color32 = egui::Color32::from_rgb(28, 30, 36);

/// Installs the view's GPU resources into egui's renderer. Call once, when the app is created.
pub fn install(render_state: &egui_wgpu::RenderState) {
    let resources = SceneRenderer::new(render_state);
    render_state
        .renderer
        .write()
        .callback_resources
        .insert(resources);
}

/// What one frame of the view needs: where it goes, the camera and the meshes.
pub struct SceneCallback {
    /// The view's rectangle, points (the same rect the paint callback is given).
    pub rect: egui::Rect,
    /// The camera for this frame.
    pub camera: OrbitCamera,
    /// The meshes for this frame: the opaque ones, then the see-through ones.
    pub mesh: Mesh,
    /// Where the see-through meshes start in `mesh.indices`.
    pub translucent_from: usize,
    /// The parts that depend only on the robot, if it is known.
    pub statics: Option<Arc<StaticScene>>,
    /// Whether to draw the workspace envelope (part of `statics`).
    pub show_envelope: bool,
}

/// Pipelines, buffers and the offscreen targets, kept in egui's `callback_resources`.
struct SceneRenderer {
    pipelines: Pipelines,
    sampler: wgpu::Sampler,
    uniforms: wgpu::Buffer,
    uniform_bind_group: wgpu::BindGroup,
    vertices: GrowingBuffer,
    indices: GrowingBuffer,
    index_count: u32,
    /// Where the see-through triangles start, in indices.
    translucent_from: u32,
    /// The static parts' buffers, the id of the [`StaticScene`] in them, and where its
    /// envelope starts and ends, in indices.
    static_vertices: GrowingBuffer,
    static_indices: GrowingBuffer,
    static_id: Option<u64>,
    static_ranges: [u32; 2],
    color_format: wgpu::TextureFormat,
    samples: u32,
    max_size: u32,
    target: Option<Offscreen>,
}

/// Offscreen colour (resolved, sampled by the copy), optional MSAA colour, and depth.
struct Offscreen {
    size: [u32; 2],
    msaa: Option<wgpu::TextureView>,
    resolved: wgpu::TextureView,
    depth: wgpu::TextureView,
    blit_bind_group: wgpu::BindGroup,
}

/// A vertex or index buffer that grows (never shrinks) to fit the frame's data.
struct GrowingBuffer {
    buffer: wgpu::Buffer,
    usage: wgpu::BufferUsages,
    label: &'static str,
}

impl GrowingBuffer {
    fn new(device: &wgpu::Device, label: &'static str, usage: wgpu::BufferUsages) -> Self {
        let usage = usage | wgpu::BufferUsages::COPY_DST;
        let buffer = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some(label),
            size: 1 << 16,
            usage,
            mapped_at_creation: false,
        });
        Self {
            buffer,
            usage,
            label,
        }
    }

    fn write(&mut self, device: &wgpu::Device, queue: &wgpu::Queue, data: &[u8]) {
        let needed = data.len() as wgpu::BufferAddress;
        if needed > self.buffer.size() {
            let size = needed.next_power_of_two();
            self.buffer = device.create_buffer(&wgpu::BufferDescriptor {
                label: Some(self.label),
                size,
                usage: self.usage,
                mapped_at_creation: false,
            });
        }
        if !data.is_empty() {
            queue.write_buffer(&self.buffer, 0, data);
        }
    }
}

impl SceneRenderer {
    fn new(render_state: &egui_wgpu::RenderState) -> Self {
        let device = &render_state.device;
        let color_format = render_state.target_format;
        let supports = |format: wgpu::TextureFormat| {
            render_state
                .adapter
                .get_texture_format_features(format)
                .flags
                .sample_count_supported(SCENE_SAMPLES)
        };
        let samples = if supports(color_format) && supports(DEPTH_FORMAT) {
            SCENE_SAMPLES
        } else {
            1
        };
        log::info!("3D view: {color_format:?}, {samples}x multisampling");

        let uniforms = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("delta scene uniforms"),
            contents: bytemuck::bytes_of(&Uniforms {
                view_proj: [[0.0; 4]; 4],
                light_dir: [0.0; 4],
                params: [0.0; 4],
            }),
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
        });
        let pipelines = Pipelines::new(device, color_format, samples);
        let uniform_bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("delta scene uniforms"),
            layout: &pipelines.uniform_layout,
            entries: &[wgpu::BindGroupEntry {
                binding: 0,
                resource: uniforms.as_entire_binding(),
            }],
        });
        // Nearest: the texture has exactly the viewport's pixels, so each fragment reads its texel.
        let sampler = device.create_sampler(&wgpu::SamplerDescriptor {
            label: Some("delta scene copy"),
            ..Default::default()
        });

        Self {
            pipelines,
            sampler,
            uniforms,
            uniform_bind_group,
            vertices: GrowingBuffer::new(
                device,
                "delta scene vertices",
                wgpu::BufferUsages::VERTEX,
            ),
            indices: GrowingBuffer::new(device, "delta scene indices", wgpu::BufferUsages::INDEX),
            index_count: 0,
            translucent_from: 0,
            static_vertices: GrowingBuffer::new(
                device,
                "delta static vertices",
                wgpu::BufferUsages::VERTEX,
            ),
            static_indices: GrowingBuffer::new(
                device,
                "delta static indices",
                wgpu::BufferUsages::INDEX,
            ),
            static_id: None,
            static_ranges: [0, 0],
            color_format,
            samples,
            max_size: device.limits().max_texture_dimension_2d,
            target: None,
        }
    }

    /// (Re)creates the offscreen targets when the view's pixel size changes.
    fn ensure_target(&mut self, device: &wgpu::Device, size: [u32; 2]) {
        let size = size.map(|s| s.clamp(1, self.max_size));
        if self.target.as_ref().is_none_or(|t| t.size != size) {
            self.target = Some(self.create_target(device, size));
        }
    }

    fn create_target(&self, device: &wgpu::Device, [width, height]: [u32; 2]) -> Offscreen {
        let texture = |label, format, samples, usage| {
            device
                .create_texture(&wgpu::TextureDescriptor {
                    label: Some(label),
                    size: wgpu::Extent3d {
                        width,
                        height,
                        depth_or_array_layers: 1,
                    },
                    mip_level_count: 1,
                    sample_count: samples,
                    dimension: wgpu::TextureDimension::D2,
                    format,
                    usage,
                    view_formats: &[],
                })
                .create_view(&wgpu::TextureViewDescriptor::default())
        };
        let attachment = wgpu::TextureUsages::RENDER_ATTACHMENT;
        let resolved = texture(
            "delta scene colour",
            self.color_format,
            1,
            attachment | wgpu::TextureUsages::TEXTURE_BINDING,
        );
        let msaa = (self.samples > 1).then(|| {
            texture(
                "delta scene msaa",
                self.color_format,
                self.samples,
                attachment,
            )
        });
        let depth = texture("delta scene depth", DEPTH_FORMAT, self.samples, attachment);
        let blit_bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("delta scene copy"),
            layout: &self.pipelines.blit_layout,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: wgpu::BindingResource::TextureView(&resolved),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: wgpu::BindingResource::Sampler(&self.sampler),
                },
            ],
        });
        Offscreen {
            size: [width, height],
            msaa,
            resolved,
            depth,
            blit_bind_group,
        }
    }

    /// Uploads `statics` unless it is what the static buffers hold already.
    fn upload_statics(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        statics: &StaticScene,
    ) {
        if self.static_id == Some(statics.id) {
            return;
        }
        let mesh = &statics.mesh;
        self.static_vertices
            .write(device, queue, bytemuck::cast_slice(&mesh.vertices));
        self.static_indices
            .write(device, queue, bytemuck::cast_slice(&mesh.indices));
        let count = u32::try_from(mesh.indices.len()).unwrap_or(0);
        let from = u32::try_from(statics.envelope_from)
            .unwrap_or(u32::MAX)
            .min(count);
        self.static_ranges = [from, count];
        self.static_id = Some(statics.id);
    }

    /// The clear colour as the colour attachment stores it.
    fn background(&self) -> wgpu::Color {
        let [r, g, b, _] = if self.color_format.is_srgb() {
            egui::Rgba::from(BACKGROUND).to_array()
        } else {
            BACKGROUND.to_normalized_gamma_f32()
        };
        wgpu::Color {
            r: f64::from(r),
            g: f64::from(g),
            b: f64::from(b),
            a: 1.0,
        }
    }
}

impl CallbackTrait for SceneCallback {
    fn prepare(
        &self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        screen: &ScreenDescriptor,
        encoder: &mut wgpu::CommandEncoder,
        resources: &mut CallbackResources,
    ) -> Vec<wgpu::CommandBuffer> {
        let Some(renderer) = resources.get_mut::<SceneRenderer>() else {
            log::warn!("3D view: GPU resources were never installed");
            return Vec::new();
        };
        let px = ViewportInPixels::from_points(
            &self.rect,
            screen.pixels_per_point,
            screen.size_in_pixels,
        );
        let (Ok(width), Ok(height)) = (u32::try_from(px.width_px), u32::try_from(px.height_px))
        else {
            return Vec::new();
        };
        if width == 0 || height == 0 {
            return Vec::new();
        }

        // An sRGB target encodes on store; any other target gets gamma-encoded values from us.
        let encode_gamma = if renderer.color_format.is_srgb() {
            0.0
        } else {
            1.0
        };
        let uniforms = Uniforms {
            view_proj: self.camera.view_proj(width as f32 / height as f32).into(),
            light_dir: self.camera.light_direction().push(0.0).into(),
            params: [AMBIENT, encode_gamma, 0.0, 0.0],
        };
        queue.write_buffer(&renderer.uniforms, 0, bytemuck::bytes_of(&uniforms));
        renderer
            .vertices
            .write(device, queue, bytemuck::cast_slice(&self.mesh.vertices));
        renderer
            .indices
            .write(device, queue, bytemuck::cast_slice(&self.mesh.indices));
        renderer.index_count = u32::try_from(self.mesh.indices.len()).unwrap_or(0);
        renderer.translucent_from = u32::try_from(self.translucent_from)
            .unwrap_or(u32::MAX)
            .min(renderer.index_count);

        match &self.statics {
            Some(statics) => renderer.upload_statics(device, queue, statics),
            None => renderer.static_ranges = [0, 0],
        }
        let [envelope_from, static_count] = renderer.static_ranges;
        let envelope = if self.show_envelope {
            envelope_from..static_count
        } else {
            envelope_from..envelope_from
        };

        let background = renderer.background();
        renderer.ensure_target(device, [width, height]);
        let Some(target) = renderer.target.as_ref() else {
            return Vec::new();
        };
        let (view, resolve_target) = match &target.msaa {
            Some(msaa) => (msaa, Some(&target.resolved)),
            None => (&target.resolved, None),
        };
        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("delta scene"),
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view,
                resolve_target,
                depth_slice: None,
                ops: wgpu::Operations {
                    load: wgpu::LoadOp::Clear(background),
                    store: wgpu::StoreOp::Store,
                },
            })],
            depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                view: &target.depth,
                depth_ops: Some(wgpu::Operations {
                    load: wgpu::LoadOp::Clear(1.0),
                    store: wgpu::StoreOp::Discard,
                }),
                stencil_ops: None,
            }),
            ..Default::default()
        });
        let (opaque, clear) = (
            0..renderer.translucent_from,
            renderer.translucent_from..renderer.index_count,
        );
        pass.set_bind_group(0, &renderer.uniform_bind_group, &[]);
        let draws = [
            (false, 0..envelope_from, &renderer.pipelines.scene),
            (true, opaque, &renderer.pipelines.scene),
            (false, envelope, &renderer.pipelines.xray),
            (true, clear, &renderer.pipelines.translucent),
        ];
        for (moving, range, pipeline) in draws {
            if range.is_empty() {
                continue;
            }
            let (vertices, indices) = if moving {
                (&renderer.vertices, &renderer.indices)
            } else {
                (&renderer.static_vertices, &renderer.static_indices)
            };
            pass.set_pipeline(pipeline);
            pass.set_vertex_buffer(0, vertices.buffer.slice(..));
            pass.set_index_buffer(indices.buffer.slice(..), wgpu::IndexFormat::Uint32);
            pass.draw_indexed(range, 0, 0..1);
        }
        Vec::new()
    }

    fn paint(
        &self,
        _info: egui::PaintCallbackInfo,
        pass: &mut wgpu::RenderPass<'static>,
        resources: &CallbackResources,
    ) {
        let Some(renderer) = resources.get::<SceneRenderer>() else {
            return;
        };
        let Some(target) = &renderer.target else {
            return;
        };
        pass.set_pipeline(&renderer.pipelines.blit);
        pass.set_bind_group(0, &target.blit_bind_group, &[]);
        pass.draw(0..3, 0..1);
    }
}

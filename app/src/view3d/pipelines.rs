//! The 3D view's two render pipelines, and the interface they share with their shaders.
//!
//! - scene (`scene.wgsl`): the opaque meshes into the offscreen colour + depth targets;
//! - translucent (the same shader): see-through meshes over them, blended, testing depth but
//!   not writing it, so they hide nothing behind them;
//! - x-ray (the same shader): the workspace envelope, blended over everything without a depth
//!   test, since the platform it surrounds would otherwise hide most of it;
//! - copy (`blit.wgsl`): the resolved offscreen colour into egui's render pass.

use std::borrow::Cow;

use egui_wgpu::wgpu;

use super::mesh::Vertex;

/// Samples of egui's own render pass. eframe (native and web) and egui_kittest all default to
/// one sample and no depth; `main.rs` and `web.rs` keep those defaults so the copy pipeline,
/// which must match egui's pass, can be built ahead of time.
pub const EGUI_PASS_SAMPLES: u32 = 1;

/// Depth format of the offscreen pass: renderable and multisampled everywhere, WebGL2 included.
pub const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth24Plus;

/// The scene shader's uniform block (`Uniforms` in `scene.wgsl`): 16-byte aligned members only,
/// as WebGL2's std140 layout wants.
#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
pub struct Uniforms {
    /// Clip from world.
    pub view_proj: [[f32; 4]; 4],
    /// xyz: unit vector towards the key light.
    pub light_dir: [f32; 4],
    /// x: ambient share; y: 1 when the shader must gamma-encode (non-sRGB target).
    pub params: [f32; 4],
}

/// Both pipelines and the layouts their bind groups are made with.
pub struct Pipelines {
    /// Draws the opaque meshes offscreen.
    pub scene: wgpu::RenderPipeline,
    /// Draws the see-through meshes offscreen, after the opaque ones.
    pub translucent: wgpu::RenderPipeline,
    /// Draws a see-through mesh over everything (no depth test).
    pub xray: wgpu::RenderPipeline,
    /// Copies the offscreen colour into egui's pass.
    pub blit: wgpu::RenderPipeline,
    /// Group 0 of the scene pipeline: the uniform buffer.
    pub uniform_layout: wgpu::BindGroupLayout,
    /// Group 0 of the copy pipeline: the scene texture and its sampler.
    pub blit_layout: wgpu::BindGroupLayout,
}

impl Pipelines {
    /// Pipelines that render into `color_format` (egui's target format): the scene with
    /// `samples` samples, the copy with [`EGUI_PASS_SAMPLES`].
    pub fn new(device: &wgpu::Device, color_format: wgpu::TextureFormat, samples: u32) -> Self {
        let uniform_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("delta scene uniforms"),
            entries: &[wgpu::BindGroupLayoutEntry {
                binding: 0,
                visibility: wgpu::ShaderStages::VERTEX | wgpu::ShaderStages::FRAGMENT,
                ty: wgpu::BindingType::Buffer {
                    ty: wgpu::BufferBindingType::Uniform,
                    has_dynamic_offset: false,
                    min_binding_size: wgpu::BufferSize::new(size_of::<Uniforms>() as u64),
                },
                count: None,
            }],
        });
        let blit_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("delta scene copy"),
            entries: &[
                wgpu::BindGroupLayoutEntry {
                    binding: 0,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Texture {
                        sample_type: wgpu::TextureSampleType::Float { filterable: true },
                        view_dimension: wgpu::TextureViewDimension::D2,
                        multisampled: false,
                    },
                    count: None,
                },
                wgpu::BindGroupLayoutEntry {
                    binding: 1,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Filtering),
                    count: None,
                },
            ],
        });
        Self {
            scene: scene_pipeline(device, &uniform_layout, color_format, samples, Pass::Opaque),
            translucent: scene_pipeline(
                device,
                &uniform_layout,
                color_format,
                samples,
                Pass::Translucent,
            ),
            xray: scene_pipeline(device, &uniform_layout, color_format, samples, Pass::Xray),
            blit: blit_pipeline(device, &blit_layout, color_format),
            uniform_layout,
            blit_layout,
        }
    }
}

fn shader(device: &wgpu::Device, label: &str, source: &'static str) -> wgpu::ShaderModule {
    device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some(label),
        source: wgpu::ShaderSource::Wgsl(Cow::Borrowed(source)),
    })
}

/// Blends colour by the fragment's alpha, and keeps the target's alpha at 1 (the copy ignores it,
/// but a snapshot's readback should not be see-through).
const TRANSLUCENT_BLEND: wgpu::BlendState = wgpu::BlendState {
    color: wgpu::BlendComponent {
        src_factor: wgpu::BlendFactor::SrcAlpha,
        dst_factor: wgpu::BlendFactor::OneMinusSrcAlpha,
        operation: wgpu::BlendOperation::Add,
    },
    alpha: wgpu::BlendComponent::OVER,
};

/// Which of the scene shader's three pipelines.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Pass {
    /// Depth tested and written, no blending.
    Opaque,
    /// Depth tested, not written, blended.
    Translucent,
    /// Not depth tested, blended.
    Xray,
}

fn scene_pipeline(
    device: &wgpu::Device,
    layout: &wgpu::BindGroupLayout,
    format: wgpu::TextureFormat,
    samples: u32,
    pass: Pass,
) -> wgpu::RenderPipeline {
    let module = shader(device, "delta scene", include_str!("scene.wgsl"));
    let translucent = pass != Pass::Opaque;
    let label = match pass {
        Pass::Opaque => "delta scene",
        Pass::Translucent => "delta scene translucent",
        Pass::Xray => "delta scene x-ray",
    };
    let layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
        label: Some(label),
        bind_group_layouts: &[Some(layout)],
        immediate_size: 0,
    });
    device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
        label: Some(label),
        layout: Some(&layout),
        vertex: wgpu::VertexState {
            module: &module,
            entry_point: Some("vs_main"),
            compilation_options: wgpu::PipelineCompilationOptions::default(),
            buffers: &[Some(wgpu::VertexBufferLayout {
                array_stride: size_of::<Vertex>() as wgpu::BufferAddress,
                step_mode: wgpu::VertexStepMode::Vertex,
                attributes: &wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3, 2 => Float32x4],
            })],
        },
        // Meshes are closed and the depth test hides their far sides, so no culling is needed
        // and winding mistakes cannot make parts vanish.
        primitive: wgpu::PrimitiveState { cull_mode: None, ..Default::default() },
        depth_stencil: Some(wgpu::DepthStencilState {
            format: DEPTH_FORMAT,
            depth_write_enabled: Some(!translucent),
            depth_compare: Some(if pass == Pass::Xray {
                wgpu::CompareFunction::Always
            } else {
                wgpu::CompareFunction::Less
            }),
            stencil: wgpu::StencilState::default(),
            bias: wgpu::DepthBiasState::default(),
        }),
        multisample: wgpu::MultisampleState { count: samples, ..Default::default() },
        fragment: Some(wgpu::FragmentState {
            module: &module,
            entry_point: Some("fs_main"),
            compilation_options: wgpu::PipelineCompilationOptions::default(),
            targets: &[Some(wgpu::ColorTargetState {
                format,
                blend: translucent.then_some(TRANSLUCENT_BLEND),
                write_mask: wgpu::ColorWrites::ALL,
            })],
        }),
        multiview_mask: None,
        cache: None,
    })
}

fn blit_pipeline(
    device: &wgpu::Device,
    layout: &wgpu::BindGroupLayout,
    format: wgpu::TextureFormat,
) -> wgpu::RenderPipeline {
    let module = shader(device, "delta scene copy", include_str!("blit.wgsl"));
    let layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
        label: Some("delta scene copy"),
        bind_group_layouts: &[Some(layout)],
        immediate_size: 0,
    });
    device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
        label: Some("delta scene copy"),
        layout: Some(&layout),
        vertex: wgpu::VertexState {
            module: &module,
            entry_point: Some("vs_main"),
            compilation_options: wgpu::PipelineCompilationOptions::default(),
            buffers: &[],
        },
        primitive: wgpu::PrimitiveState::default(),
        depth_stencil: None,
        multisample: wgpu::MultisampleState {
            count: EGUI_PASS_SAMPLES,
            ..Default::default()
        },
        fragment: Some(wgpu::FragmentState {
            module: &module,
            entry_point: Some("fs_main"),
            compilation_options: wgpu::PipelineCompilationOptions::default(),
            targets: &[Some(format.into())],
        }),
        multiview_mask: None,
        cache: None,
    })
}

//! The render pipeline: the targets a frame is drawn into, the instanced-box pipeline
//! and its camera uniform's layout, and the one render pass of a frame.

use super::Renderer;
use super::readback::padded;
use super::upload::{self, Instance};

/// The render targets: colour with the id in alpha, linear depth bits, the z-buffer,
/// and where each lands in the readback buffer.
pub(super) struct Targets {
    pub(super) color_tex: wgpu::Texture,
    pub(super) color_view: wgpu::TextureView,
    pub(super) aux_tex: wgpu::Texture,
    pub(super) aux_view: wgpu::TextureView,
    pub(super) depth_view: wgpu::TextureView,
    pub(super) color_row: u32,
    pub(super) aux_row: u32,
}

impl Targets {
    pub(super) fn new(device: &wgpu::Device, w: u32, h: u32) -> Self {
        let texture = |format, label, usage| {
            device.create_texture(&wgpu::TextureDescriptor {
                label: Some(label),
                size: wgpu::Extent3d {
                    width: w,
                    height: h,
                    depth_or_array_layers: 1,
                },
                mip_level_count: 1,
                sample_count: 1,
                dimension: wgpu::TextureDimension::D2,
                format,
                usage,
                view_formats: &[],
            })
        };
        let readable = wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC;
        let color_tex = texture(wgpu::TextureFormat::Rgba8Unorm, "color", readable);
        let aux_tex = texture(wgpu::TextureFormat::R32Uint, "linear depth", readable);
        let depth_tex = texture(
            wgpu::TextureFormat::Depth32Float,
            "z-buffer",
            wgpu::TextureUsages::RENDER_ATTACHMENT,
        );
        let color_row = padded(4 * w);
        Self {
            color_view: color_tex.create_view(&Default::default()),
            aux_view: aux_tex.create_view(&Default::default()),
            depth_view: depth_tex.create_view(&Default::default()),
            color_tex,
            aux_tex,
            color_row,
            aux_row: padded(4 * w),
        }
    }
}
/// The layout of the camera uniform.
fn camera_layout(device: &wgpu::Device) -> wgpu::BindGroupLayout {
    device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
        label: Some("camera"),
        entries: &[wgpu::BindGroupLayoutEntry {
            binding: 0,
            visibility: wgpu::ShaderStages::VERTEX,
            ty: wgpu::BindingType::Buffer {
                ty: wgpu::BufferBindingType::Uniform,
                has_dynamic_offset: false,
                min_binding_size: None,
            },
            count: None,
        }],
    })
}

/// The instanced-box pipeline and the layout of its camera uniform.
pub(super) fn box_pipeline(device: &wgpu::Device) -> (wgpu::RenderPipeline, wgpu::BindGroupLayout) {
    let shader = device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some("boxes"),
        source: wgpu::ShaderSource::Wgsl(include_str!("shader.wgsl").into()),
    });
    let bgl = camera_layout(device);
    let layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
        label: Some("boxes"),
        bind_group_layouts: &[Some(&bgl)],
        immediate_size: 0,
    });
    let attributes = wgpu::vertex_attr_array![
        0 => Float32x4, 1 => Float32x4, 2 => Float32x4, 3 => Float32x4,
        4 => Float32x4, 5 => Uint32
    ];
    let pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
        label: Some("boxes"),
        layout: Some(&layout),
        vertex: wgpu::VertexState {
            module: &shader,
            entry_point: Some("vs_main"),
            compilation_options: Default::default(),
            buffers: &[Some(wgpu::VertexBufferLayout {
                array_stride: std::mem::size_of::<Instance>() as u64,
                step_mode: wgpu::VertexStepMode::Instance,
                attributes: &attributes,
            })],
        },
        primitive: wgpu::PrimitiveState {
            topology: wgpu::PrimitiveTopology::TriangleList,
            // Faces wind counter-clockwise seen from outside (u × v = n in the shader).
            cull_mode: Some(wgpu::Face::Back),
            ..Default::default()
        },
        depth_stencil: Some(wgpu::DepthStencilState {
            format: wgpu::TextureFormat::Depth32Float,
            depth_write_enabled: Some(true),
            depth_compare: Some(wgpu::CompareFunction::Less),
            stencil: Default::default(),
            bias: Default::default(),
        }),
        multisample: Default::default(),
        fragment: Some(wgpu::FragmentState {
            module: &shader,
            entry_point: Some("fs_main"),
            compilation_options: Default::default(),
            targets: &[
                Some(wgpu::TextureFormat::Rgba8Unorm.into()),
                Some(wgpu::TextureFormat::R32Uint.into()),
            ],
        }),
        multiview_mask: None,
        cache: None,
    });
    (pipeline, bgl)
}

/// Sky colour, seen above the walls; its alpha 0 is the id of nothing.
const SKY: wgpu::Color = wgpu::Color {
    r: 0.62,
    g: 0.76,
    b: 0.92,
    a: 0.0,
};

// Ids travel in the colour target's 8-bit alpha channel.
const _: () = assert!(
    (crate::scene::object_id::BLOCK_BASE as u32 + crate::config::MAX_BLOCKS) < 256,
    "object ids must fit in 8 bits"
);

impl Renderer {
    /// The one render pass of a frame: colour (id in alpha) and linear depth.
    pub(super) fn encode_pass_into(
        &self,
        enc: &mut wgpu::CommandEncoder,
        upload: &upload::Upload,
        slot: upload::Slot,
        color_view: &wgpu::TextureView,
        aux_view: &wgpu::TextureView,
    ) {
        let target = |view, clear| {
            Some(wgpu::RenderPassColorAttachment {
                view,
                depth_slice: None,
                resolve_target: None,
                ops: wgpu::Operations {
                    load: wgpu::LoadOp::Clear(clear),
                    store: wgpu::StoreOp::Store,
                },
            })
        };
        // +inf depth where nothing is hit.
        let no_hit = wgpu::Color {
            r: f64::from(f32::INFINITY.to_bits()),
            g: 0.0,
            b: 0.0,
            a: 0.0,
        };
        let mut pass = enc.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("camera"),
            color_attachments: &[target(color_view, SKY), target(aux_view, no_hit)],
            depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                view: &self.depth_view,
                depth_ops: Some(wgpu::Operations {
                    load: wgpu::LoadOp::Clear(1.0),
                    store: wgpu::StoreOp::Discard,
                }),
                stencil_ops: None,
            }),
            timestamp_writes: None,
            occlusion_query_set: None,
            multiview_mask: None,
        });
        pass.set_pipeline(&self.pipeline);
        pass.set_bind_group(0, upload.bind_group(slot), &[]);
        pass.set_vertex_buffer(0, upload.instances().slice(slot.instances_at..));
        pass.draw(0..36, 0..slot.count);
    }
}

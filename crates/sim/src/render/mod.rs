//! Headless RGB-D rendering with wgpu: colour `rgb8`, linear depth `f32` (metres along
//! the optical axis, `+inf` where nothing is hit) and an object-id mask `u16`.
//!
//! Everything the renderer needs per frame (textures, the readback buffer, the
//! instance buffer and the output [`Image`]) is allocated once, in [`Renderer::new`].

mod batch;
mod camera;
mod identity;
mod map;
mod unpack;
mod upload;

pub use batch::Scene;
pub use identity::{IdentityError, RenderIdentity};

use camera::outside_frustum;
pub use camera::{Intrinsics, view_matrix};

use crate::config::{Backend, CameraConfig, RenderConfig};
use crate::scene::SceneBox;
use bytemuck::{Pod, Zeroable};
use rapier3d::glamx::Mat4;
use rapier3d::math::{Pose, Vec3};

/// The most boxes one frame may hold.
pub const MAX_BOXES: usize = 256;
/// Environment variable that overrides `render.backend`.
pub const BACKEND_ENV: &str = "MARTA_BACKEND";

/// Why the renderer could not be built or could not render.
#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    /// No adapter on any backend that was tried.
    #[error("no graphics adapter found; backends tried: {tried}")]
    NoAdapter {
        /// The backends that were asked, e.g. `vulkan, gl`.
        tried: String,
    },
    /// `MARTA_BACKEND` holds something that is not a backend.
    #[error("environment variable {BACKEND_ENV}: {0}")]
    BadBackendEnv(String),
    /// The adapter refused to give a device.
    #[error("the {backend} adapter refused a device: {source}")]
    Device {
        /// The adapter's backend.
        backend: String,
        /// What wgpu said.
        source: wgpu::RequestDeviceError,
    },
    /// Reading the frame back failed.
    #[error("reading the frame back failed: {0}")]
    Readback(String),
    /// Sending the frame's uniforms and instances failed.
    #[error("uploading the scene failed: {0}")]
    Upload(String),
    /// The scene holds more boxes than the renderer was sized for.
    #[error("the scene has {0} boxes; the renderer holds at most {MAX_BOXES}")]
    TooManyBoxes(usize),
}

/// One rendered frame, row-major with row 0 at the top.
#[derive(Debug, Clone, PartialEq)]
pub struct Image {
    /// Image width, pixels.
    pub width: u32,
    /// Image height, pixels.
    pub height: u32,
    /// Colour, 3 bytes per pixel.
    pub rgb: Vec<u8>,
    /// Linear depth along the optical axis, metres; `+inf` where nothing was hit.
    pub depth: Vec<f32>,
    /// Object ids (see [`crate::object_id`]).
    pub ids: Vec<u16>,
}

/// Caller-owned buffers a frame is rendered into (at least width × height pixels).
#[derive(Debug)]
pub struct ImageMut<'a> {
    /// Colour, 3 bytes per pixel.
    pub rgb: &'a mut [u8],
    /// Linear depth, metres.
    pub depth: &'a mut [f32],
    /// Object ids.
    pub ids: &'a mut [u16],
}

impl Default for Image {
    fn default() -> Self {
        Self::new(0, 0)
    }
}

impl Image {
    /// Its buffers, to render into.
    pub fn view_mut(&mut self) -> ImageMut<'_> {
        ImageMut {
            rgb: &mut self.rgb,
            depth: &mut self.depth,
            ids: &mut self.ids,
        }
    }

    /// A black frame of the given size with infinite depth.
    pub fn new(width: u32, height: u32) -> Self {
        let n = (width * height) as usize;
        Self {
            width,
            height,
            rgb: vec![0; 3 * n],
            depth: vec![f32::INFINITY; n],
            ids: vec![0; n],
        }
    }
}

#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable)]
struct Instance {
    model: [[f32; 4]; 4],
    color: [f32; 4],
    id: u32,
    _pad: [u32; 3],
}

#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
struct CameraUniform {
    view_proj: [[f32; 4]; 4],
    view: [[f32; 4]; 4],
    light: [f32; 4],
}

/// Where the last frame's time went, on the calling thread (the driver's own threads
/// do the drawing inside `submit` on GL and inside `wait` on Vulkan).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct FrameTimes {
    /// Instances, uniforms and the command encoder.
    pub record: std::time::Duration,
    /// `queue.submit`.
    pub submit: std::time::Duration,
    /// Mapping the readback buffer: waiting for the GPU.
    pub wait: std::time::Duration,
    /// Unpacking the readback into the output buffers.
    pub unpack: std::time::Duration,
}

/// Rows of a buffer copy are padded to this many bytes.
const ROW_ALIGN: u32 = wgpu::COPY_BYTES_PER_ROW_ALIGNMENT;

fn padded(bytes: u32) -> u32 {
    bytes.div_ceil(ROW_ALIGN) * ROW_ALIGN
}

/// The headless renderer of Marta's camera.
pub struct Renderer {
    device: wgpu::Device,
    queue: wgpu::Queue,
    info: wgpu::AdapterInfo,
    intrinsics: Intrinsics,
    pipeline: wgpu::RenderPipeline,
    /// The uniform and instances of a single frame.
    upload: upload::Upload,
    color_view: wgpu::TextureView,
    color_tex: wgpu::Texture,
    aux_view: wgpu::TextureView,
    aux_tex: wgpu::Texture,
    depth_view: wgpu::TextureView,
    readback: wgpu::Buffer,
    color_row: u32,
    aux_row: u32,
    map_state: map::MapState,
    times: FrameTimes,
    frame_size: (u32, u32),
    frame: Image,
    /// The layers of [`Renderer::render_batch`], made on its first call.
    batch: Option<batch::Batch>,
}

/// The backends to try for a setting, in order of preference.
fn backends_for(backend: Backend) -> Vec<wgpu::Backends> {
    match backend {
        Backend::Auto => vec![wgpu::Backends::VULKAN, wgpu::Backends::GL],
        Backend::Vulkan => vec![wgpu::Backends::VULKAN],
        Backend::Gl => vec![wgpu::Backends::GL],
    }
}

/// The backend setting after the `MARTA_BACKEND` override; a pin (see
/// [`RenderConfig::pin`]) beats both.
pub fn resolve_backend(config: &RenderConfig) -> Result<Backend, RenderError> {
    if let Some(p) = config.pin {
        return Ok(p);
    }
    match std::env::var(BACKEND_ENV) {
        Ok(v) if !v.is_empty() => v
            .parse::<Backend>()
            .map_err(|e| RenderError::BadBackendEnv(e.reason)),
        _ => Ok(config.backend),
    }
}

fn device_rank(t: wgpu::DeviceType) -> u8 {
    match t {
        wgpu::DeviceType::DiscreteGpu => 0,
        wgpu::DeviceType::IntegratedGpu => 1,
        wgpu::DeviceType::VirtualGpu => 2,
        wgpu::DeviceType::Cpu => 3,
        wgpu::DeviceType::Other => 4,
    }
}

/// Picks the best adapter: a real GPU over a software one, and among equals the
/// first backend in preference order.
fn pick_adapter(backend: Backend) -> Result<wgpu::Adapter, RenderError> {
    let order = backends_for(backend);
    let all = order.iter().fold(wgpu::Backends::empty(), |a, b| a | *b);
    let instance = wgpu::Instance::new(wgpu::InstanceDescriptor {
        backends: all,
        flags: wgpu::InstanceFlags::empty(),
        memory_budget_thresholds: Default::default(),
        backend_options: Default::default(),
        display: None,
    });
    let mut candidates = Vec::new();
    for (pref, b) in order.iter().enumerate() {
        for a in pollster::block_on(instance.enumerate_adapters(*b)) {
            let rank = device_rank(a.get_info().device_type);
            candidates.push((rank, pref, a));
        }
    }
    candidates.sort_by_key(|(rank, pref, _)| (*rank, *pref));
    candidates
        .into_iter()
        .next()
        .map(|(_, _, a)| a)
        .ok_or_else(|| RenderError::NoAdapter {
            tried: order
                .iter()
                .map(|b| {
                    if *b == wgpu::Backends::VULKAN {
                        "vulkan"
                    } else {
                        "gl"
                    }
                })
                .collect::<Vec<_>>()
                .join(", "),
        })
}

impl Renderer {
    /// Creates the device, the pipeline and every buffer for `camera`'s resolution.
    pub fn new(camera: &CameraConfig, render: &RenderConfig) -> Result<Self, RenderError> {
        let (device, queue, info) = open_device(render)?;
        let (w, h) = (camera.width, camera.height);
        let targets = Targets::new(&device, w, h);
        let buffer = |label, size, usage| {
            device.create_buffer(&wgpu::BufferDescriptor {
                label: Some(label),
                size,
                usage,
                mapped_at_creation: false,
            })
        };
        let readback = buffer(
            "readback",
            readback_bytes(targets.color_row, targets.aux_row, h, 1),
            wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
        );
        let (pipeline, camera_layout) = box_pipeline(&device);
        let upload = upload::Upload::new(&device, &camera_layout, 1);
        Ok(Self {
            device,
            queue,
            info,
            intrinsics: Intrinsics::new(camera),
            pipeline,
            upload,
            color_view: targets.color_view,
            color_tex: targets.color_tex,
            aux_view: targets.aux_view,
            aux_tex: targets.aux_tex,
            depth_view: targets.depth_view,
            readback,
            color_row: targets.color_row,
            aux_row: targets.aux_row,
            map_state: map::MapState::new(false),
            times: FrameTimes::default(),
            frame_size: (w, h),
            frame: Image::new(w, h),
            batch: None,
        })
    }

    /// The adapter in use (name, backend, driver).
    pub fn adapter_info(&self) -> &wgpu::AdapterInfo {
        &self.info
    }

    /// The backend in use, lower-case (`vulkan`, `gl`, ...).
    pub fn backend_name(&self) -> String {
        format!("{:?}", self.info.backend).to_lowercase()
    }

    /// The backend and adapter in use, as a run or a recording stores them.
    pub fn identity(&self) -> RenderIdentity {
        RenderIdentity::of(&self.info)
    }

    /// The camera's intrinsics (resolution and focal length).
    pub fn intrinsics(&self) -> &Intrinsics {
        &self.intrinsics
    }

    /// Renders the scene from `camera` into the renderer's own frame.
    pub fn render(&mut self, scene: &[SceneBox], camera: &Pose) -> Result<&Image, RenderError> {
        let mut f = std::mem::take(&mut self.frame);
        let r = self.render_into(scene, camera, f.view_mut());
        self.frame = f;
        r.map(|()| &self.frame)
    }

    /// Renders the scene from `camera` straight into caller-owned buffers (for
    /// example a shared-memory message), with one readback.
    pub fn render_into(
        &mut self,
        scene: &[SceneBox],
        camera: &Pose,
        mut out: ImageMut<'_>,
    ) -> Result<(), RenderError> {
        let n = (self.frame_size.0 * self.frame_size.1) as usize;
        if out.rgb.len() < 3 * n || out.depth.len() < n || out.ids.len() < n {
            return Err(RenderError::Readback(format!(
                "the output buffers hold fewer than {n} pixels"
            )));
        }
        let t0 = std::time::Instant::now();
        self.upload.packed.clear();
        let slot = pack_scene(&self.intrinsics, scene, camera, &mut self.upload.packed)?;
        let mut enc = self.device.create_command_encoder(&Default::default());
        self.upload.encode(&mut enc)?;
        self.encode_pass_into(
            &mut enc,
            &self.upload,
            slot,
            &self.color_view,
            &self.aux_view,
        );
        self.encode_copies_of(&mut enc, &self.color_tex, &self.aux_tex, 1, &self.readback);
        let t1 = std::time::Instant::now();
        self.queue.submit(Some(enc.finish()));
        self.upload.remap();
        let t2 = std::time::Instant::now();
        self.map_buffer(&self.readback)?;
        let t3 = std::time::Instant::now();
        let r = (|| {
            let data = self
                .readback
                .get_mapped_range(..)
                .map_err(|e| RenderError::Readback(e.to_string()))?;
            self.unpack_from(&data, (0, 1), &mut out)
        })();
        self.readback.unmap();
        self.times = FrameTimes {
            record: t1 - t0,
            submit: t2 - t1,
            wait: t3 - t2,
            unpack: t3.elapsed(),
        };
        r
    }

    /// Where the last single frame's time went ([`Renderer::render`] and
    /// [`Renderer::render_into`]).
    pub fn frame_times(&self) -> FrameTimes {
        self.times
    }

    /// The one render pass of a frame: colour (id in alpha) and linear depth.
    fn encode_pass_into(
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

    /// Copies the first `layers` layers of both targets into `readback` with two
    /// copies: every layer's colour rows, then every layer's depth rows.
    fn encode_copies_of(
        &self,
        enc: &mut wgpu::CommandEncoder,
        color_tex: &wgpu::Texture,
        aux_tex: &wgpu::Texture,
        layers: u32,
        readback: &wgpu::Buffer,
    ) {
        let (w, h) = self.frame_size;
        let size = wgpu::Extent3d {
            width: w,
            height: h,
            depth_or_array_layers: layers,
        };
        for (tex, offset, row) in [
            (color_tex, 0, self.color_row),
            (aux_tex, self.aux_block(layers), self.aux_row),
        ] {
            enc.copy_texture_to_buffer(
                wgpu::TexelCopyTextureInfo {
                    texture: tex,
                    mip_level: 0,
                    origin: wgpu::Origin3d::ZERO,
                    aspect: wgpu::TextureAspect::All,
                },
                wgpu::TexelCopyBufferInfo {
                    buffer: readback,
                    layout: wgpu::TexelCopyBufferLayout {
                        offset,
                        bytes_per_row: Some(row),
                        rows_per_image: Some(h),
                    },
                },
                size,
            );
        }
    }

    /// Where the depth rows start in a readback of `layers` layers.
    fn aux_block(&self, layers: u32) -> u64 {
        readback_bytes(self.color_row, 0, self.frame_size.1, layers)
    }

    /// The size of a readback of `layers` layers.
    fn readback_bytes(&self, layers: u32) -> u64 {
        readback_bytes(self.color_row, self.aux_row, self.frame_size.1, layers)
    }

    /// Maps `buffer` for reading and waits for it.
    fn map_buffer(&self, buffer: &wgpu::Buffer) -> Result<(), RenderError> {
        self.map_state.request(buffer, wgpu::MapMode::Read);
        self.device
            .poll(wgpu::PollType::wait_indefinitely())
            .map_err(|e| RenderError::Readback(e.to_string()))?;
        if !self.map_state.is_mapped() {
            return Err(RenderError::Readback(
                "the buffer could not be mapped".into(),
            ));
        }
        Ok(())
    }

    /// Unpacks layer `layer` of a readback of `layers` layers into the output: rgb
    /// and id from the colour rows, depth bits from the auxiliary ones.
    fn unpack_from(
        &self,
        data: &[u8],
        (layer, layers): (u32, u32),
        out: &mut ImageMut<'_>,
    ) -> Result<(), RenderError> {
        let (cr, ar) = (self.color_row as usize, self.aux_row as usize);
        let (w, h) = (self.frame_size.0 as usize, self.frame_size.1 as usize);
        if layer >= layers || (data.len() as u64) < self.readback_bytes(layers) {
            return Err(RenderError::Readback("the readback is too short".into()));
        }
        let color0 = layer as usize * cr * h;
        let aux0 = self.aux_block(layers) as usize + layer as usize * ar * h;
        // Rows without padding (widths of a multiple of 64) are one run of pixels.
        let (rows, w) = if cr == 4 * w && ar == 4 * w {
            (1, w * h)
        } else {
            (h, w)
        };
        for y in 0..rows {
            unpack::unpack_color(
                &data[color0 + y * cr..color0 + y * cr + 4 * w],
                &mut out.rgb[3 * w * y..3 * w * (y + 1)],
                &mut out.ids[y * w..(y + 1) * w],
            );
            // The target holds the f32's bits in native byte order: a plain copy.
            let depth: &mut [u8] = bytemuck::cast_slice_mut(&mut out.depth[y * w..(y + 1) * w]);
            depth.copy_from_slice(&data[aux0 + y * ar..aux0 + y * ar + 4 * w]);
        }
        Ok(())
    }

    /// The image size, (width, height) in pixels.
    pub fn size(&self) -> (u32, u32) {
        self.frame_size
    }

    /// The last rendered frame.
    pub fn frame(&self) -> &Image {
        &self.frame
    }
}

/// The bytes of a readback of `layers` layers of `h` rows: every layer's colour rows,
/// then every layer's depth rows.
fn readback_bytes(color_row: u32, aux_row: u32, h: u32, layers: u32) -> u64 {
    u64::from(layers) * u64::from(color_row + aux_row) * u64::from(h)
}

/// The adapter the setting picks, and its device.
fn open_device(
    render: &RenderConfig,
) -> Result<(wgpu::Device, wgpu::Queue, wgpu::AdapterInfo), RenderError> {
    let backend = resolve_backend(render)?;
    let adapter = pick_adapter(backend)?;
    let info = adapter.get_info();
    let reason = match backend {
        _ if render.pin.is_some() => "the backend stored with the run or recording",
        // On llvmpipe the two backends measured within run-to-run noise of each
        // other at 64² to 256², so auto has no resolution rule.
        Backend::Auto => "auto: a hardware GPU over a software one, then Vulkan over GL",
        Backend::Vulkan | Backend::Gl => "as set",
    };
    tracing::info!(
        backend = ?info.backend,
        adapter = %info.name,
        driver = %info.driver,
        reason,
        "renderer adapter"
    );
    let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
        label: Some("marta"),
        required_features: wgpu::Features::empty(),
        required_limits: adapter.limits(),
        ..Default::default()
    }))
    .map_err(|source| RenderError::Device {
        backend: format!("{:?}", info.backend),
        source,
    })?;
    Ok((device, queue, info))
}

/// The render targets: colour with the id in alpha, linear depth bits, the z-buffer,
/// and where each lands in the readback buffer.
struct Targets {
    color_tex: wgpu::Texture,
    color_view: wgpu::TextureView,
    aux_tex: wgpu::Texture,
    aux_view: wgpu::TextureView,
    depth_view: wgpu::TextureView,
    color_row: u32,
    aux_row: u32,
}

impl Targets {
    fn new(device: &wgpu::Device, w: u32, h: u32) -> Self {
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

/// Packs `scene` seen from `camera` into the submission: its camera uniform and the
/// instances of the boxes in view.
fn pack_scene(
    intrinsics: &Intrinsics,
    scene: &[SceneBox],
    camera: &Pose,
    packed: &mut upload::Packed,
) -> Result<upload::Slot, RenderError> {
    if scene.len() > MAX_BOXES {
        return Err(RenderError::TooManyBoxes(scene.len()));
    }
    let view = view_matrix(camera);
    let view_proj = intrinsics.projection() * view;
    let light = Vec3::new(0.3, 0.5, 0.8).normalize();
    let uniform = CameraUniform {
        view_proj: view_proj.to_cols_array_2d(),
        view: view.to_cols_array_2d(),
        light: [light.x, light.y, light.z, 0.0],
    };
    // A box wholly outside the view draws no pixel, so leaving it out keeps the
    // frame's bits and spares llvmpipe its vertices.
    let in_view = scene.iter().filter_map(|b| {
        let m = b.pose.to_mat4() * Mat4::from_scale(b.half_extents);
        (!outside_frustum(&(view_proj * m))).then(|| Instance {
            model: m.to_cols_array_2d(),
            color: [b.color[0], b.color[1], b.color[2], 1.0],
            id: u32::from(b.id),
            _pad: [0; 3],
        })
    });
    Ok(packed.push(&uniform, in_view))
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
fn box_pipeline(device: &wgpu::Device) -> (wgpu::RenderPipeline, wgpu::BindGroupLayout) {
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

/// Prepares the process for headless rendering; call it first thing in `main`, before
/// any other thread exists. Each variable is set only when the user has not set it:
/// - Mesa's Vulkan device-selection layer picks the GPU that drives the desktop by
///   connecting to Wayland, which prints "XDG_RUNTIME_DIR is invalid or not set" on a
///   machine without a session. marta picks its adapter itself (see
///   [`resolve_backend`]), so it turns that layer off (`NODEVICE_SELECT=1`, the
///   layer's own switch).
/// - llvmpipe, the software renderer, hands each frame to raster threads of its own
///   and waits for them (`LP_NUM_THREADS`, one per core by default). marta's frames are
///   small and its batches already keep a worker on every core, so the hand-offs cost
///   more than they give: marta has llvmpipe rasterise on the thread that submits
///   (`LP_NUM_THREADS=0`). The pixels are the same: each tile is drawn whole by one
///   thread either way. A real GPU ignores the variable.
pub fn prepare_headless_process() {
    for (name, value) in [("NODEVICE_SELECT", "1"), ("LP_NUM_THREADS", "0")] {
        if std::env::var_os(name).is_none() {
            // SAFETY: setting a variable races with other threads reading the
            // environment; callers run this before they start any thread.
            #[allow(unsafe_code)]
            unsafe {
                std::env::set_var(name, value);
            }
        }
    }
}

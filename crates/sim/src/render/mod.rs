//! Headless RGB-D rendering with wgpu: colour `rgb8`, linear depth `f32` (metres along
//! the optical axis, `+inf` where nothing is hit) and an object-id mask `u16`.
//!
//! Everything the renderer needs per frame (textures, the readback buffer, the
//! instance buffer and the output [`Image`]) is allocated once, in [`Renderer::new`].

mod batch;
mod camera;
mod device;
mod identity;
mod map;
mod pipeline;
mod readback;
mod unpack;
mod upload;

pub use batch::Scene;
pub use device::{prepare_headless_process, resolve_backend};
pub use identity::{IdentityError, RenderIdentity};

pub use camera::{Intrinsics, view_matrix};

use crate::config::{CameraConfig, RenderConfig};
use crate::scene::SceneBox;
use device::open_device;
use pipeline::{Targets, box_pipeline};
use rapier3d::math::Pose;
use readback::readback_bytes;
use upload::pack_scene;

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

    /// The image size, (width, height) in pixels.
    pub fn size(&self) -> (u32, u32) {
        self.frame_size
    }

    /// The last rendered frame.
    pub fn frame(&self) -> &Image {
        &self.frame
    }
}

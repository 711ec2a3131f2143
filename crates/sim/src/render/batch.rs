//! Many scenes in one submission: each scene is drawn by its own render pass into its
//! own layer of two array textures (colour with the id in alpha, linear depth bits),
//! two copies take every layer into one readback buffer (each texture's layers one
//! after the other), and the buffer is mapped once. A layer's pass is the single
//! renderer's pass with that scene's uniform and instances, so each frame has the bits
//! that rendering its scene alone gives.

use super::upload::{Upload, pack_scene};
use super::{ImageMut, RenderError, Renderer, SceneBox};
use rapier3d::math::Pose;

/// One scene of a batch: its boxes and the camera that sees them.
#[derive(Debug, Clone, Copy)]
pub struct Scene<'a> {
    /// The boxes.
    pub boxes: &'a [SceneBox],
    /// The camera pose.
    pub camera: &'a Pose,
}

/// The per-layer resources of a batch of `capacity` scenes.
pub(super) struct Batch {
    capacity: usize,
    color_tex: wgpu::Texture,
    aux_tex: wgpu::Texture,
    layers: Vec<Layer>,
    /// Every scene's uniform and instances, copied from one staging buffer.
    upload: Upload,
    readback: wgpu::Buffer,
}

struct Layer {
    color_view: wgpu::TextureView,
    aux_view: wgpu::TextureView,
}

impl Batch {
    fn new(r: &Renderer, capacity: usize) -> Self {
        let (w, h) = r.frame_size;
        let texture = |format, label| {
            r.device.create_texture(&wgpu::TextureDescriptor {
                label: Some(label),
                size: wgpu::Extent3d {
                    width: w,
                    height: h,
                    depth_or_array_layers: capacity as u32,
                },
                mip_level_count: 1,
                sample_count: 1,
                dimension: wgpu::TextureDimension::D2,
                format,
                usage: wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC,
                view_formats: &[],
            })
        };
        let color_tex = texture(wgpu::TextureFormat::Rgba8Unorm, "batch color");
        let aux_tex = texture(wgpu::TextureFormat::R32Uint, "batch linear depth");
        let layout = r.pipeline.get_bind_group_layout(0);
        let layer_view = |tex: &wgpu::Texture, k: usize| {
            tex.create_view(&wgpu::TextureViewDescriptor {
                dimension: Some(wgpu::TextureViewDimension::D2),
                base_array_layer: k as u32,
                array_layer_count: Some(1),
                ..Default::default()
            })
        };
        let layers = (0..capacity)
            .map(|k| Layer {
                color_view: layer_view(&color_tex, k),
                aux_view: layer_view(&aux_tex, k),
            })
            .collect();
        let readback = r.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("batch readback"),
            size: r.readback_bytes(capacity as u32),
            usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
            mapped_at_creation: false,
        });
        Self {
            capacity,
            color_tex,
            aux_tex,
            layers,
            upload: Upload::new(&r.device, &layout, capacity),
            readback,
        }
    }
}

impl Renderer {
    /// Renders every scene in one submission with one readback, scene k into
    /// `outs[k]`; each frame has the bits [`Renderer::render`] gives its scene alone.
    pub fn render_batch(
        &mut self,
        scenes: &[Scene<'_>],
        outs: &mut [ImageMut<'_>],
    ) -> Result<(), RenderError> {
        if scenes.len() != outs.len() {
            return Err(RenderError::Readback(format!(
                "{} scenes for {} output frames",
                scenes.len(),
                outs.len()
            )));
        }
        let n = (self.frame_size.0 * self.frame_size.1) as usize;
        if outs
            .iter()
            .any(|o| o.rgb.len() < 3 * n || o.depth.len() < n || o.ids.len() < n)
        {
            return Err(RenderError::Readback(format!(
                "an output frame holds fewer than {n} pixels"
            )));
        }
        // An array texture has at most this many layers: larger batches go in parts.
        let most = self.device.limits().max_texture_array_layers.max(1) as usize;
        for (scenes, outs) in scenes.chunks(most).zip(outs.chunks_mut(most)) {
            self.render_part(scenes, outs)?;
        }
        Ok(())
    }

    /// One submission of at most as many scenes as an array texture has layers.
    fn render_part(
        &mut self,
        scenes: &[Scene<'_>],
        outs: &mut [ImageMut<'_>],
    ) -> Result<(), RenderError> {
        if self
            .batch
            .as_ref()
            .is_none_or(|b| b.capacity < scenes.len())
        {
            self.batch = Some(Batch::new(self, scenes.len()));
        }
        let Some(mut batch) = self.batch.take() else {
            return Ok(());
        };
        let r = self.draw_batch(&mut batch, scenes, outs);
        self.batch = Some(batch);
        r
    }

    fn draw_batch(
        &mut self,
        batch: &mut Batch,
        scenes: &[Scene<'_>],
        outs: &mut [ImageMut<'_>],
    ) -> Result<(), RenderError> {
        batch.upload.packed.clear();
        for scene in scenes {
            pack_scene(
                &self.intrinsics,
                scene.boxes,
                scene.camera,
                &mut batch.upload.packed,
            )?;
        }
        let mut enc = self.device.create_command_encoder(&Default::default());
        batch.upload.encode(&mut enc)?;
        for (slot, layer) in batch.upload.packed.slots().iter().zip(&batch.layers) {
            self.encode_pass_into(
                &mut enc,
                &batch.upload,
                *slot,
                &layer.color_view,
                &layer.aux_view,
            );
        }
        let layers = scenes.len() as u32;
        self.encode_copies_of(
            &mut enc,
            &batch.color_tex,
            &batch.aux_tex,
            layers,
            &batch.readback,
        );
        self.queue.submit(Some(enc.finish()));
        batch.upload.remap();
        self.map_buffer(&batch.readback)?;
        let result = (|| {
            let data = batch
                .readback
                .get_mapped_range(..)
                .map_err(|e| RenderError::Readback(e.to_string()))?;
            for (k, out) in (0..layers).zip(outs.iter_mut()) {
                self.unpack_from(&data, (k, layers), out)?;
            }
            Ok(())
        })();
        batch.readback.unmap();
        result
    }
}

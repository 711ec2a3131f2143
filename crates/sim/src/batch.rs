//! Many independent worlds stepped together. The worlds are split into parts, one
//! per core, each part with a renderer of its own; the parts step at once, each on its
//! own thread: its worlds' physics, then its frames in one submission by
//! [`Renderer::render_batch`]. So one part's physics runs while another's frames are
//! drawn, and both cores stay busy although a software renderer draws a small frame
//! on one thread. A world's frame has the bits the sim codelet gives it alone.

use crate::codelet::{Rig, SimCodelet, images};
use crate::config::SimConfig;
use crate::render::{ImageMut, RenderError, Renderer, Scene};
use marta_runtime::messages::{Body, Command, Frame};
use marta_runtime::{Codelet, CodeletError};

/// Why a batch of worlds could not be built.
#[derive(Debug, thiserror::Error)]
pub enum BatchError {
    /// A batch needs at least one world.
    #[error("a batch needs at least one world")]
    Empty,
    /// The worlds of one batch share one camera and one renderer.
    #[error(
        "world {index} of the batch has another camera or renderer ({found}) than world 0 ({expected}); a batch draws every world with one camera setting"
    )]
    MixedCameras {
        /// The first world that differs.
        index: usize,
        /// World 0's camera.
        expected: String,
        /// That world's camera.
        found: String,
    },
    /// The renderer could not be made.
    #[error(transparent)]
    Render(#[from] RenderError),
}

/// A camera and renderer setting, as an error names it.
fn describe(c: &SimConfig) -> String {
    format!(
        "{}×{} px, {}° fov, backend {:?}",
        c.camera.width,
        c.camera.height,
        c.camera.fov_deg,
        c.render.pin.unwrap_or(c.render.backend)
    )
    .to_lowercase()
}

/// One world's messages for a tick: the command in, the frame and body out.
pub type WorldIo<'a> = (&'a Command, &'a mut Frame, &'a mut Body);

/// N worlds (each of its own config: worlds of different stages may share a batch
/// when their cameras agree) in parts of `part` worlds, a renderer to each part.
pub struct WorldBatch {
    /// World 0's config: the camera and renderer every world shares.
    first: SimConfig,
    rigs: Vec<Rig>,
    /// One per part, all of one camera and renderer setting.
    renderers: Vec<Renderer>,
    /// Worlds per part (the last part may hold fewer).
    part: usize,
}

impl WorldBatch {
    /// One world per config, in a part per core; every config must have the same
    /// camera and renderer.
    pub fn new(configs: &[SimConfig]) -> Result<Self, BatchError> {
        let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
        Self::with_parts(configs, cores)
    }

    /// One world per config, in at most `parts` parts (each with a renderer of its
    /// own, stepped on a thread of its own); every config must have the same camera
    /// and renderer.
    pub fn with_parts(configs: &[SimConfig], parts: usize) -> Result<Self, BatchError> {
        let first = configs.first().ok_or(BatchError::Empty)?;
        if let Some(index) = configs
            .iter()
            .position(|c| c.camera != first.camera || c.render != first.render)
        {
            return Err(BatchError::MixedCameras {
                index,
                expected: describe(first),
                found: describe(&configs[index]),
            });
        }
        let part = configs.len().div_ceil(parts.clamp(1, configs.len()));
        let renderers = (0..configs.len().div_ceil(part))
            .map(|_| Renderer::new(&first.camera, &first.render))
            .collect::<Result<Vec<_>, _>>()?;
        Ok(Self {
            first: first.clone(),
            rigs: configs.iter().map(Rig::new).collect(),
            renderers,
            part,
        })
    }

    /// Whether a world of `config` may join: its camera and renderer are the batch's.
    pub fn accepts(&self, config: &SimConfig) -> bool {
        config.camera == self.first.camera && config.render == self.first.render
    }

    /// Puts a new world of `config` in place of world `k` (another run takes its
    /// place); its camera and renderer must be the batch's.
    pub fn replace(&mut self, k: usize, config: &SimConfig) -> Result<(), BatchError> {
        if !self.accepts(config) {
            return Err(BatchError::MixedCameras {
                index: k,
                expected: describe(&self.first),
                found: describe(config),
            });
        }
        if let Some(rig) = self.rigs.get_mut(k) {
            *rig = Rig::new(config);
        }
        Ok(())
    }

    /// How many worlds.
    pub fn len(&self) -> usize {
        self.rigs.len()
    }

    /// Whether there are none (never, once built).
    pub fn is_empty(&self) -> bool {
        self.rigs.is_empty()
    }

    /// The renderer of the first part (every part's has the same setting).
    pub fn renderer(&self) -> &Renderer {
        &self.renderers[0]
    }

    /// Steps world k with `io[k]` (a world whose entry is `None` waits this tick),
    /// then renders every stepped world's frame; the parts step at once.
    pub fn process(&mut self, io: &mut [Option<WorldIo<'_>>]) -> Result<(), CodeletError> {
        if io.len() != self.rigs.len() {
            return Err(CodeletError::failed(
                SimCodelet::NAME,
                format!("{} inputs for {} worlds", io.len(), self.rigs.len()),
            ));
        }
        let alone = self.renderers.len() < 2 || io.iter().filter(|s| s.is_some()).count() < 2;
        let mut parts = self
            .renderers
            .iter_mut()
            .zip(self.rigs.chunks_mut(self.part))
            .zip(io.chunks_mut(self.part));
        if alone {
            return parts.try_for_each(|((r, rigs), io)| step_part(r, rigs, io));
        }
        std::thread::scope(|s| {
            let handles: Vec<_> = parts
                .map(|((r, rigs), io)| s.spawn(move || step_part(r, rigs, io)))
                .collect();
            handles.into_iter().try_for_each(|h| {
                h.join().map_err(|_| {
                    CodeletError::failed(SimCodelet::NAME, "a part of the batch panicked")
                })?
            })
        })
    }
}

/// One part's tick: each stepped world's physics, then its frames in one submission.
fn step_part(
    renderer: &mut Renderer,
    rigs: &mut [Rig],
    io: &mut [Option<WorldIo<'_>>],
) -> Result<(), CodeletError> {
    let mut cameras = Vec::with_capacity(io.len());
    for (rig, slot) in rigs.iter_mut().zip(io.iter_mut()) {
        cameras.push(match slot {
            Some((cmd, frame, body)) => Some(rig.advance(cmd, frame, body)?),
            None => None,
        });
    }
    let size = renderer.size();
    let mut scenes = Vec::with_capacity(io.len());
    let mut outs: Vec<ImageMut<'_>> = Vec::with_capacity(io.len());
    for ((rig, slot), camera) in rigs.iter().zip(io.iter_mut()).zip(&cameras) {
        if let (Some((_, frame, _)), Some(camera)) = (slot, camera) {
            scenes.push(Scene {
                boxes: rig.scene(),
                camera,
            });
            outs.push(images(frame, size));
        }
    }
    renderer
        .render_batch(&scenes, &mut outs)
        .map_err(|e| CodeletError::failed(SimCodelet::NAME, e))
}

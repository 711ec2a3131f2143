//! Many independent worlds stepped together: each world's physics on its own (over
//! the cores when there are several), then every frame drawn in one submission by
//! [`Renderer::render_batch`]. A world's frame has the bits the sim codelet gives it
//! alone.

use crate::codelet::{Rig, SimCodelet, images};
use crate::config::SimConfig;
use crate::render::{ImageMut, RenderError, Renderer, Scene};
use marta_runtime::messages::{Body, Command, Frame};
use marta_runtime::{Codelet, CodeletError};
use rapier3d::math::Pose;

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
/// when their cameras agree) and the renderer they share.
pub struct WorldBatch {
    /// World 0's config: the camera and renderer every world shares.
    first: SimConfig,
    rigs: Vec<Rig>,
    renderer: Renderer,
    threads: usize,
}

impl WorldBatch {
    /// One world per config; every config must have the same camera and renderer.
    pub fn new(configs: &[SimConfig]) -> Result<Self, BatchError> {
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
        Ok(Self {
            first: first.clone(),
            rigs: configs.iter().map(Rig::new).collect(),
            renderer: Renderer::new(&first.camera, &first.render)?,
            threads: std::thread::available_parallelism().map_or(1, |n| n.get()),
        })
    }

    /// Puts a new world of `config` in place of world `k` (another run takes its
    /// place); its camera and renderer must be the batch's.
    pub fn replace(&mut self, k: usize, config: &SimConfig) -> Result<(), BatchError> {
        let first = &self.first;
        if config.camera != first.camera || config.render != first.render {
            return Err(BatchError::MixedCameras {
                index: k,
                expected: describe(first),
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

    /// The renderer they share.
    pub fn renderer(&self) -> &Renderer {
        &self.renderer
    }

    /// Steps world k with `io[k]` (a world whose entry is `None` waits this tick),
    /// then renders every stepped world's frame in one batch.
    pub fn process(&mut self, io: &mut [Option<WorldIo<'_>>]) -> Result<(), CodeletError> {
        if io.len() != self.rigs.len() {
            return Err(CodeletError::failed(
                SimCodelet::NAME,
                format!("{} inputs for {} worlds", io.len(), self.rigs.len()),
            ));
        }
        let cameras = self.advance(io)?;
        let mut scenes = Vec::with_capacity(io.len());
        let mut outs: Vec<ImageMut<'_>> = Vec::with_capacity(io.len());
        let size = self.renderer.size();
        for ((rig, slot), camera) in self.rigs.iter().zip(io.iter_mut()).zip(&cameras) {
            if let (Some((_, frame, _)), Some(camera)) = (slot, camera) {
                scenes.push(Scene {
                    boxes: rig.scene(),
                    camera,
                });
                outs.push(images(frame, size));
            }
        }
        self.renderer
            .render_batch(&scenes, &mut outs)
            .map_err(|e| CodeletError::failed(SimCodelet::NAME, e))
    }

    /// Each world's physics, split over the cores; the camera pose of each stepped
    /// world.
    fn advance(
        &mut self,
        io: &mut [Option<WorldIo<'_>>],
    ) -> Result<Vec<Option<Pose>>, CodeletError> {
        let step = |rigs: &mut [Rig], io: &mut [Option<WorldIo<'_>>]| {
            rigs.iter_mut()
                .zip(io.iter_mut())
                .map(|(rig, slot)| match slot {
                    Some((cmd, frame, body)) => rig.advance(cmd, frame, body).map(Some),
                    None => Ok(None),
                })
                .collect::<Result<Vec<_>, _>>()
        };
        let active = io.iter().filter(|s| s.is_some()).count();
        if self.threads < 2 || active < 2 {
            return step(&mut self.rigs, io);
        }
        let (n, chunk) = (self.rigs.len(), self.rigs.len().div_ceil(self.threads));
        std::thread::scope(|s| {
            let handles: Vec<_> = self
                .rigs
                .chunks_mut(chunk)
                .zip(io.chunks_mut(chunk))
                .map(|(rigs, io)| s.spawn(move || step(rigs, io)))
                .collect();
            let mut cameras = Vec::with_capacity(n);
            for h in handles {
                let part = h.join().map_err(|_| {
                    CodeletError::failed(SimCodelet::NAME, "a world's physics panicked")
                })?;
                cameras.extend(part?);
            }
            Ok(cameras)
        })
    }
}

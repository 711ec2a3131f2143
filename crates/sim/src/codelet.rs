//! The sim actor's adapter: a [`Command`] in, a rendered [`Frame`] and the [`Body`]
//! out. A `Begin` command resets the world; its frame begins the episode.

use crate::config::SimConfig;
use crate::render::{ImageMut, RenderError, Renderer};
use crate::scene::SceneBox;
use crate::world::{JointTargets, World};
use marta_runtime::messages::{Body, Command, CommandKind, Frame, Message, Phase, body_flags};
use marta_runtime::{Codelet, CodeletError};
use rapier3d::math::Pose;

/// One world as the commands move it: the physics, the joint targets and the scene
/// to draw. The sim codelet renders it alone; a [`crate::WorldBatch`] renders many.
pub struct Rig {
    world: World,
    targets: JointTargets,
    scene: Vec<SceneBox>,
}

impl Rig {
    /// The world of `config` (the first episode starts with a `Begin`).
    pub fn new(config: &SimConfig) -> Self {
        Self {
            world: World::new(config, 0),
            targets: JointTargets::default(),
            scene: Vec::with_capacity(64),
        }
    }

    /// The world.
    pub fn world(&self) -> &World {
        &self.world
    }

    /// Checks and applies the command, then writes everything but the images into
    /// `frame` and `body`; returns the camera pose the images are drawn from.
    pub fn advance(
        &mut self,
        cmd: &Command,
        frame: &mut Frame,
        body: &mut Body,
    ) -> Result<Pose, CodeletError> {
        cmd.check()?;
        let phase = self.apply(cmd)?;
        let camera = self.observe(frame, body);
        let (episode, step) = match phase {
            Phase::Begin => (cmd.header.episode, 0),
            Phase::Step => (cmd.header.episode, cmd.header.step + 1),
        };
        frame.stamp_phase(episode, step, phase);
        body.stamp_phase(episode, step, phase);
        Ok(camera)
    }

    /// The boxes of the world as last advanced.
    pub fn scene(&self) -> &[SceneBox] {
        &self.scene
    }

    /// Applies the command to the world; returns the phase of the frame it makes.
    fn apply(&mut self, cmd: &Command) -> Result<Phase, CodeletError> {
        match cmd.kind()? {
            CommandKind::Begin => {
                let info = self.world.reset(cmd.seed);
                self.targets = JointTargets {
                    yaw: info.yaw,
                    pitch: info.pitch,
                };
                Ok(Phase::Begin)
            }
            CommandKind::Step => {
                let t = JointTargets {
                    yaw: self.targets.yaw + cmd.yaw_delta,
                    pitch: self.targets.pitch + cmd.pitch_delta,
                };
                // The motors hold the clamped target.
                self.targets = self.world.step(t).targets;
                Ok(Phase::Step)
            }
            CommandKind::Shutdown => Err(CodeletError::failed(
                SimCodelet::NAME,
                "a shutdown command cannot be processed",
            )),
        }
    }

    /// Writes the body's state and the camera's pose into the messages and gathers
    /// the scene.
    fn observe(&mut self, frame: &mut Frame, body: &mut Body) -> Pose {
        let info = self.world.info();
        let flag = |on: bool, bit: u32| if on { bit } else { 0 };
        body.flags = flag(info.fell, body_flags::FELL)
            | flag(info.pioneer_hidden, body_flags::PIONEER_HIDDEN)
            | flag(info.pioneer_in_gaze, body_flags::PIONEER_IN_GAZE);
        body.limit = marta_vocab::OptionalCode::code(info.limit);
        (body.yaw, body.pitch) = (info.yaw, info.pitch);
        let c = info.camera;
        frame.yaw = info.yaw;
        frame.pitch = info.pitch;
        frame.camera = info.camera_array();
        frame.pioneer = [info.pioneer.x, info.pioneer.y, info.pioneer.heading];
        self.world.scene(&mut self.scene);
        c
    }
}

/// The frame's images, to render into.
pub(crate) fn images(frame: &mut Frame, (w, h): (u32, u32)) -> ImageMut<'_> {
    frame.width = w;
    frame.height = h;
    ImageMut {
        rgb: &mut frame.rgb,
        depth: &mut frame.depth,
        ids: &mut frame.ids,
    }
}

/// The world, its renderer and the joint targets the commands move.
pub struct SimCodelet {
    rig: Rig,
    renderer: Renderer,
}

impl SimCodelet {
    /// Builds the world and the renderer (the first episode starts with a `Begin`).
    pub fn new(config: &SimConfig) -> Result<Self, RenderError> {
        let renderer = Renderer::new(&config.camera, &config.render)?;
        Ok(Self {
            rig: Rig::new(config),
            renderer,
        })
    }

    /// The world.
    pub fn world(&self) -> &World {
        self.rig.world()
    }

    /// The renderer.
    pub fn renderer(&self) -> &Renderer {
        &self.renderer
    }
}

impl Codelet for SimCodelet {
    const NAME: &'static str = "sim";
    type Input<'a> = &'a Command;
    type Output<'a> = (&'a mut Frame, &'a mut Body);

    fn process(
        &mut self,
        cmd: &Command,
        (frame, body): (&mut Frame, &mut Body),
    ) -> Result<(), CodeletError> {
        let camera = self.rig.advance(cmd, frame, body)?;
        let size = self.renderer.size();
        self.renderer
            .render_into(self.rig.scene(), &camera, images(frame, size))
            .map_err(|e| CodeletError::failed(Self::NAME, e))
    }
}

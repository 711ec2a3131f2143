//! The sim actor's adapter: a [`Command`] in, a rendered [`Frame`] out.

use crate::config::SimConfig;
use crate::render::{RenderError, Renderer};
use crate::scene::SceneBox;
use crate::world::{JointTargets, World};
use marta_runtime::messages::{Command, Frame, Message, command_kind, frame_flags};
use marta_runtime::{Codelet, CodeletError};

/// The world, its renderer and the joint targets the commands move.
pub struct SimCodelet {
    world: World,
    renderer: Renderer,
    targets: JointTargets,
    scene: Vec<SceneBox>,
}

impl SimCodelet {
    /// Builds the world and the renderer (the first episode starts with a `RESET`).
    pub fn new(config: &SimConfig) -> Result<Self, RenderError> {
        let renderer = Renderer::new(&config.camera, &config.render)?;
        let world = World::new(config, 0);
        Ok(Self {
            world,
            renderer,
            targets: JointTargets::default(),
            scene: Vec::with_capacity(64),
        })
    }

    /// The world.
    pub fn world(&self) -> &World {
        &self.world
    }

    /// The renderer.
    pub fn renderer(&self) -> &Renderer {
        &self.renderer
    }
}

impl Codelet for SimCodelet {
    const NAME: &'static str = "sim";
    type Input<'a> = &'a Command;
    type Output<'a> = &'a mut Frame;

    fn process(&mut self, cmd: &Command, frame: &mut Frame) -> Result<(), CodeletError> {
        cmd.check()?;
        match cmd.kind {
            command_kind::RESET => {
                let info = self.world.reset(cmd.seed);
                self.targets = JointTargets {
                    yaw: info.yaw,
                    pitch: info.pitch,
                };
            }
            command_kind::STEP => {
                let t = JointTargets {
                    yaw: self.targets.yaw + cmd.yaw_delta,
                    pitch: self.targets.pitch + cmd.pitch_delta,
                };
                // The motors hold the clamped target.
                self.targets = self.world.step(t).targets;
            }
            other => {
                return Err(CodeletError::failed(
                    Self::NAME,
                    format!("unexpected command kind {other}"),
                ));
            }
        }
        let info = self.world.info();
        let mut flags = 0;
        if info.fell {
            flags |= frame_flags::FELL;
        }
        if info.limit_exceeded {
            flags |= frame_flags::LIMIT_EXCEEDED;
        }
        let c = info.camera;
        frame.flags = flags;
        frame.yaw = info.yaw;
        frame.pitch = info.pitch;
        frame.camera = [
            c.translation.x,
            c.translation.y,
            c.translation.z,
            c.rotation.x,
            c.rotation.y,
            c.rotation.z,
            c.rotation.w,
        ];
        frame.pioneer = [info.pioneer.x, info.pioneer.y, info.pioneer.heading];
        self.world.scene(&mut self.scene);
        let camera = info.camera;
        let f = self
            .renderer
            .render(&self.scene, &camera)
            .map_err(|e| CodeletError::failed(Self::NAME, e))?;
        let n = (f.width * f.height) as usize;
        frame.width = f.width;
        frame.height = f.height;
        frame.rgb[..3 * n].copy_from_slice(&f.rgb);
        frame.depth[..n].copy_from_slice(&f.depth);
        frame.ids[..n].copy_from_slice(&f.ids);
        frame.stamp(
            cmd.header.episode,
            if cmd.kind == command_kind::RESET {
                0
            } else {
                cmd.header.step + 1
            },
        );
        Ok(())
    }
}

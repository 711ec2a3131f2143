//! Marta's simulated world (rapier3d) and its headless RGB-D renderer (wgpu).
//!
//! The world is a plain library: [`World::reset`] and [`World::step`] advance it, and
//! [`Renderer::render`] draws Marta's camera view of it into colour, linear depth and
//! object-id buffers.

pub mod batch;
pub mod codelet;
pub mod config;
pub mod render;
pub mod scene;
pub mod world;

pub use batch::{BatchError, WorldBatch, WorldIo};
pub use codelet::Rig;
pub use config::{Backend, CameraConfig, InvalidValue, SimConfig};
pub use render::{
    FrameTimes, IdentityError, Image, ImageMut, Intrinsics, RenderError, RenderIdentity, Renderer,
    Scene, prepare_headless_process,
};
pub use scene::{SceneBox, object_id};
pub use world::{BlockInfo, JointTargets, PioneerState, StepInfo, World, head_chain};

/// glam itself (matrices for cameras), as re-exported by rapier.
pub use rapier3d::glamx;
/// The math vocabulary of the whole project: rapier's own glam-based types.
pub use rapier3d::math;

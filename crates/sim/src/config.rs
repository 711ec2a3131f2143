//! Serde configuration of the world, the physics, the camera and the renderer.
//!
//! Every struct rejects unknown keys; [`SimConfig::validate`] range-checks every value
//! and names the offending key as `section.key`.

use serde::{Deserialize, Serialize};

/// A value in a configuration that is out of its allowed range.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("invalid value for `{key}`: {reason}")]
pub struct InvalidValue {
    /// Dotted path of the key, e.g. `camera.fov_deg`.
    pub key: String,
    /// What is wrong with it.
    pub reason: String,
}

impl InvalidValue {
    /// Builds an error for `key` with a human-readable `reason`.
    pub fn new(key: impl Into<String>, reason: impl Into<String>) -> Self {
        Self {
            key: key.into(),
            reason: reason.into(),
        }
    }
}

/// Checks `lo <= v <= hi` (and finiteness) for the key `key`.
pub fn check_range(key: &str, v: f32, lo: f32, hi: f32) -> Result<(), InvalidValue> {
    if !v.is_finite() || v < lo || v > hi {
        return Err(InvalidValue::new(
            key,
            format!("{v} is outside the allowed range [{lo}, {hi}]"),
        ));
    }
    Ok(())
}

/// Checks `v > 0` (and finiteness) for the key `key`.
pub fn check_positive(key: &str, v: f32) -> Result<(), InvalidValue> {
    if !v.is_finite() || v <= 0.0 {
        return Err(InvalidValue::new(
            key,
            format!("{v} must be a finite number > 0"),
        ));
    }
    Ok(())
}

/// Everything the simulator needs: world, physics, camera and renderer.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct SimConfig {
    /// Arena, blocks, Pioneer and Marta.
    pub world: WorldConfig,
    /// Time step and sub-steps.
    pub physics: PhysicsConfig,
    /// Marta's pinhole RGB-D camera.
    pub camera: CameraConfig,
    /// Which wgpu backend renders.
    pub render: RenderConfig,
}

impl SimConfig {
    /// Range-checks every value; the error names the key.
    pub fn validate(&self) -> Result<(), InvalidValue> {
        self.world.validate()?;
        self.physics.validate()?;
        self.camera.validate()?;
        Ok(())
    }
}

/// The arena and what is in it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct WorldConfig {
    /// Side of the square arena, in metres.
    pub arena_size: f32,
    /// Centre of the arena in the world frame (Marta sits at the origin facing +x).
    pub arena_center: [f32; 2],
    /// Height of the arena walls, in metres.
    pub wall_height: f32,
    /// Radius around Marta kept free of blocks and of the Pioneer's start pose.
    pub clear_zone: f32,
    /// Seed of the block layout (fixed across episodes, like the paper's scene).
    pub layout_seed: u64,
    /// Coloured blocks.
    pub blocks: BlocksConfig,
    /// The red Pioneer P3DX.
    pub pioneer: PioneerConfig,
    /// Marta's joints.
    pub marta: MartaConfig,
    /// Opaque screens between Marta and the arena (stage 4, ours); none by default.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub screens: Vec<ScreenConfig>,
}

/// The most screens a world can hold (ids 8..8+MAX_SCREENS).
pub const MAX_SCREENS: usize = 8;

/// An opaque screen: an upright box standing on the floor.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScreenConfig {
    /// Centre on the floor `[x, y]`, metres.
    pub center: [f32; 2],
    /// `[thickness, width, height]`, metres (thickness along its facing, +x at yaw 0).
    pub size: [f32; 3],
    /// Turn about the vertical, radians (0: its face looks along x, toward Marta).
    #[serde(default)]
    pub yaw: f32,
}

impl ScreenConfig {
    fn validate(&self, i: usize) -> Result<(), InvalidValue> {
        let key = |k: &str| format!("world.screens[{i}].{k}");
        for (j, c) in self.center.iter().enumerate() {
            check_range(&format!("{}[{j}]", key("center")), *c, -100.0, 100.0)?;
        }
        for (j, c) in self.size.iter().enumerate() {
            check_range(&format!("{}[{j}]", key("size")), *c, 0.01, 10.0)?;
        }
        check_range(&key("yaw"), self.yaw, -7.0, 7.0)?;
        if self.center[0].hypot(self.center[1]) < 0.5 {
            return Err(InvalidValue::new(
                key("center"),
                "a screen must stand at least 0.5 m from Marta (at the origin)",
            ));
        }
        Ok(())
    }
}

impl Default for WorldConfig {
    fn default() -> Self {
        Self {
            arena_size: 6.0,
            arena_center: [2.5, 0.0],
            wall_height: 0.5,
            clear_zone: 0.9,
            layout_seed: 7,
            blocks: BlocksConfig::default(),
            pioneer: PioneerConfig::default(),
            marta: MartaConfig::default(),
            screens: Vec::new(),
        }
    }
}

impl WorldConfig {
    fn validate(&self) -> Result<(), InvalidValue> {
        check_range("world.arena_size", self.arena_size, 2.0, 100.0)?;
        for (i, c) in self.arena_center.iter().enumerate() {
            check_range(&format!("world.arena_center[{i}]"), *c, -100.0, 100.0)?;
        }
        let half = self.arena_size / 2.0;
        let [cx, cy] = self.arena_center;
        // Marta (at the origin) must sit inside the arena, clear of the walls.
        if cx.abs() > half - 0.5 || cy.abs() > half - 0.5 {
            return Err(InvalidValue::new(
                "world.arena_center",
                "Marta (at the origin) must lie at least 0.5 m inside the arena",
            ));
        }
        check_range("world.wall_height", self.wall_height, 0.05, 5.0)?;
        check_range("world.clear_zone", self.clear_zone, 0.5, half)?;
        self.blocks.validate()?;
        self.pioneer.validate()?;
        if self.screens.len() > MAX_SCREENS {
            return Err(InvalidValue::new(
                "world.screens",
                format!(
                    "{} screens is more than the maximum of {MAX_SCREENS}",
                    self.screens.len()
                ),
            ));
        }
        for (i, s) in self.screens.iter().enumerate() {
            s.validate(i)?;
        }
        self.marta.validate()
    }
}

/// Blue and green cuboids placed at random outside the clear zone.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct BlocksConfig {
    /// How many blocks (they alternate blue and green).
    pub count: u32,
    /// Smallest side of a block, in metres.
    pub min_size: f32,
    /// Largest side of a block, in metres.
    pub max_size: f32,
}

impl Default for BlocksConfig {
    fn default() -> Self {
        Self {
            count: 10,
            min_size: 0.1,
            max_size: 0.25,
        }
    }
}

/// The most blocks a world can hold (ids 16..16+MAX_BLOCKS).
pub const MAX_BLOCKS: u32 = 64;

impl BlocksConfig {
    fn validate(&self) -> Result<(), InvalidValue> {
        if self.count > MAX_BLOCKS {
            return Err(InvalidValue::new(
                "world.blocks.count",
                format!(
                    "{} blocks is more than the maximum of {MAX_BLOCKS}",
                    self.count
                ),
            ));
        }
        check_range("world.blocks.min_size", self.min_size, 0.01, 1.0)?;
        check_range("world.blocks.max_size", self.max_size, 0.01, 1.0)?;
        if self.min_size > self.max_size {
            return Err(InvalidValue::new(
                "world.blocks.min_size",
                "must not exceed world.blocks.max_size",
            ));
        }
        Ok(())
    }
}

/// The Pioneer's Braitenberg controller and its start.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PioneerConfig {
    /// Constant forward speed, m/s (0 keeps it fixed).
    pub speed: f32,
    /// Sonar range, metres.
    pub sonar_range: f32,
    /// Braitenberg gain: how strongly a detection (in [0, 1]) slows a wheel, in units
    /// of the forward speed.
    pub avoid_gain: f32,
    /// Fixed start pose `[x, y, heading]`; absent: a random pose in the arena.
    pub start: Option<[f32; 3]>,
    /// Per-episode jitter of the start `[metres, degrees]`: each episode moves the
    /// Pioneer by up to ± the first in x and in y and turns it by up to ± the second,
    /// drawn from the episode's seed; absent: no jitter.
    pub jitter: Option<[f32; 2]>,
    /// Waypoints `[x, y]` it drives through in turn, looping, at `speed` (stage 4,
    /// ours): it steers toward the next and ignores its sonar; absent: the
    /// Braitenberg wandering.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub route: Option<Vec<[f32; 2]>>,
}

impl Default for PioneerConfig {
    fn default() -> Self {
        Self {
            speed: 0.1,
            sonar_range: 1.0,
            avoid_gain: 1.0,
            start: None,
            jitter: None,
            route: None,
        }
    }
}

impl PioneerConfig {
    fn validate(&self) -> Result<(), InvalidValue> {
        check_range("world.pioneer.speed", self.speed, 0.0, 2.0)?;
        check_range("world.pioneer.sonar_range", self.sonar_range, 0.1, 5.0)?;
        check_range("world.pioneer.avoid_gain", self.avoid_gain, 0.0, 10.0)?;
        if let Some(s) = self.start {
            for (i, v) in s.iter().enumerate() {
                check_range(&format!("world.pioneer.start[{i}]"), *v, -100.0, 100.0)?;
            }
        }
        if let Some([metres, degrees]) = self.jitter {
            check_range("world.pioneer.jitter[0]", metres, 0.0, 1.0)?;
            check_range("world.pioneer.jitter[1]", degrees, 0.0, 180.0)?;
        }
        if let Some(route) = &self.route {
            if route.len() < 2 {
                return Err(InvalidValue::new(
                    "world.pioneer.route",
                    "a route needs at least 2 waypoints",
                ));
            }
            for (i, w) in route.iter().enumerate() {
                for (j, c) in w.iter().enumerate() {
                    check_range(&format!("world.pioneer.route[{i}][{j}]"), *c, -100.0, 100.0)?;
                }
            }
        }
        Ok(())
    }
}

/// Marta's neck joints.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MartaConfig {
    /// Yaw limits `[min, max]`, radians (positive turns left).
    pub yaw_limits: [f32; 2],
    /// Pitch limits `[min, max]`, radians (positive looks down).
    pub pitch_limits: [f32; 2],
    /// Start pitch, radians (yaw starts at 0).
    pub start_pitch: f32,
    /// Half-width of the uniform noise added to the start joint angles, radians.
    pub joint_noise: f32,
    /// Servo gain, 1/s: commanded joint speed per radian of error.
    pub servo_gain: f32,
    /// Largest joint speed, rad/s.
    pub max_speed: f32,
    /// A head pitched down past this (radians) counts as a fall, as a head pitched far
    /// down in the authors' scene did; `inf` (the default) never.
    pub fall_pitch: f32,
}

impl Default for MartaConfig {
    fn default() -> Self {
        Self {
            yaw_limits: [-1.4, 1.4],
            pitch_limits: [-0.4, 0.6],
            start_pitch: 0.0,
            joint_noise: 0.02,
            servo_gain: 12.0,
            max_speed: 4.0,
            fall_pitch: f32::INFINITY,
        }
    }
}

impl MartaConfig {
    fn validate(&self) -> Result<(), InvalidValue> {
        let pi = std::f32::consts::PI;
        for (name, lim, bound) in [
            ("yaw_limits", self.yaw_limits, pi),
            ("pitch_limits", self.pitch_limits, pi / 2.0),
        ] {
            check_range(&format!("world.marta.{name}[0]"), lim[0], -bound, bound)?;
            check_range(&format!("world.marta.{name}[1]"), lim[1], -bound, bound)?;
            if lim[0] >= lim[1] {
                return Err(InvalidValue::new(
                    format!("world.marta.{name}"),
                    "the lower limit must be below the upper limit",
                ));
            }
        }
        let [lo, hi] = self.pitch_limits;
        check_range("world.marta.start_pitch", self.start_pitch, lo, hi)?;
        check_range("world.marta.joint_noise", self.joint_noise, 0.0, 0.2)?;
        check_range("world.marta.servo_gain", self.servo_gain, 0.1, 100.0)?;
        check_range("world.marta.max_speed", self.max_speed, 0.01, 20.0)?;
        if self.fall_pitch.is_nan() || self.fall_pitch <= 0.0 {
            return Err(InvalidValue::new(
                "world.marta.fall_pitch",
                format!("{} must be a pitch > 0 (or inf: never)", self.fall_pitch),
            ));
        }
        Ok(())
    }
}

/// Time step of one agent action and its physics sub-steps.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PhysicsConfig {
    /// Simulated seconds per agent step (the codelets ran every 200 ms).
    pub step_seconds: f32,
    /// Physics sub-steps per agent step.
    pub substeps: u32,
}

impl Default for PhysicsConfig {
    fn default() -> Self {
        Self {
            step_seconds: 0.2,
            substeps: 4,
        }
    }
}

impl PhysicsConfig {
    fn validate(&self) -> Result<(), InvalidValue> {
        check_range("physics.step_seconds", self.step_seconds, 0.001, 10.0)?;
        if self.substeps == 0 || self.substeps > 1000 {
            return Err(InvalidValue::new(
                "physics.substeps",
                format!("{} must lie in 1..=1000", self.substeps),
            ));
        }
        Ok(())
    }
}

/// Marta's pinhole camera.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CameraConfig {
    /// Image width in pixels (a multiple of 16).
    pub width: u32,
    /// Image height in pixels (a multiple of 16).
    pub height: u32,
    /// Vertical field of view in degrees, in (0, 180).
    pub fov_deg: f32,
    /// Near clipping distance, metres.
    pub near: f32,
    /// Far clipping distance, metres.
    pub far: f32,
}

impl Default for CameraConfig {
    fn default() -> Self {
        Self {
            width: 64,
            height: 64,
            fov_deg: 45.0,
            near: 0.02,
            far: 50.0,
        }
    }
}

/// The largest image side the renderer and the messages are sized for.
pub const MAX_RESOLUTION: u32 = 256;

impl CameraConfig {
    /// The gaze cone's half angle, radians: half the field of view of the smaller
    /// axis (validation's cone, the same).
    pub fn gaze_cone(&self) -> f32 {
        let vertical = self.fov_deg.to_radians();
        let aspect = self.width as f32 / self.height as f32;
        let horizontal = 2.0 * ((vertical / 2.0).tan() * aspect).atan();
        vertical.min(horizontal) / 2.0
    }

    fn validate(&self) -> Result<(), InvalidValue> {
        for (key, v) in [("camera.width", self.width), ("camera.height", self.height)] {
            if v == 0 || !v.is_multiple_of(16) || v > MAX_RESOLUTION {
                return Err(InvalidValue::new(
                    key,
                    format!("{v} must be a positive multiple of 16, at most {MAX_RESOLUTION}"),
                ));
            }
        }
        if !self.fov_deg.is_finite() || self.fov_deg <= 0.0 || self.fov_deg >= 180.0 {
            return Err(InvalidValue::new(
                "camera.fov_deg",
                format!(
                    "{} must lie strictly between 0 and 180 degrees",
                    self.fov_deg
                ),
            ));
        }
        check_positive("camera.near", self.near)?;
        check_positive("camera.far", self.far)?;
        if self.near >= self.far {
            return Err(InvalidValue::new("camera.near", "must be below camera.far"));
        }
        Ok(())
    }
}

/// Which graphics backend wgpu uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Backend {
    /// Vulkan first (lavapipe or a GPU), then GL (llvmpipe).
    #[default]
    Auto,
    /// Vulkan only.
    Vulkan,
    /// OpenGL / GLES only (Mesa llvmpipe through surfaceless EGL).
    Gl,
}

impl std::str::FromStr for Backend {
    type Err = InvalidValue;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s.to_ascii_lowercase().as_str() {
            "auto" => Ok(Self::Auto),
            "vulkan" => Ok(Self::Vulkan),
            "gl" | "gles" | "opengl" => Ok(Self::Gl),
            other => Err(InvalidValue::new(
                "render.backend",
                format!("`{other}` is not one of auto, vulkan, gl"),
            )),
        }
    }
}

impl Backend {
    /// Its name as the files and `MARTA_BACKEND` spell it.
    pub fn name(self) -> &'static str {
        match self {
            Self::Auto => "auto",
            Self::Vulkan => "vulkan",
            Self::Gl => "gl",
        }
    }
}

impl std::fmt::Display for Backend {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// The renderer's settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct RenderConfig {
    /// The backend; the environment variable `MARTA_BACKEND` overrides it.
    pub backend: Backend,
    /// The backend a stored [`crate::RenderIdentity`] pins (a resumed run, a verified
    /// recording), after [`crate::RenderIdentity::choose`] checked it against what was
    /// asked for; it beats `MARTA_BACKEND`. Never read from or written to a file.
    #[serde(skip)]
    pub pin: Option<Backend>,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_valid() {
        assert_eq!(SimConfig::default().validate(), Ok(()));
    }

    #[test]
    fn resolution_not_multiple_of_16_is_rejected() {
        let mut c = SimConfig::default();
        c.camera.width = 100;
        assert_eq!(c.validate().map_err(|e| e.key), Err("camera.width".into()));
    }

    #[test]
    fn fov_bounds_are_rejected() {
        for fov in [0.0, -3.0, 180.0, 200.0, f32::NAN] {
            let mut c = SimConfig::default();
            c.camera.fov_deg = fov;
            assert_eq!(
                c.validate().map_err(|e| e.key),
                Err("camera.fov_deg".into())
            );
        }
    }

    #[test]
    fn negative_size_is_rejected() {
        let mut c = SimConfig::default();
        c.world.blocks.min_size = -0.1;
        assert_eq!(
            c.validate().map_err(|e| e.key),
            Err("world.blocks.min_size".into())
        );
        let mut c = SimConfig::default();
        c.world.arena_size = -6.0;
        assert_eq!(
            c.validate().map_err(|e| e.key),
            Err("world.arena_size".into())
        );
    }

    #[test]
    fn pioneer_jitter_out_of_range_is_rejected() {
        for (jitter, key) in [
            ([-0.1, 15.0], "world.pioneer.jitter[0]"),
            ([2.0, 15.0], "world.pioneer.jitter[0]"),
            ([0.1, 200.0], "world.pioneer.jitter[1]"),
            ([0.1, f32::NAN], "world.pioneer.jitter[1]"),
        ] {
            let mut c = SimConfig::default();
            c.world.pioneer.jitter = Some(jitter);
            assert_eq!(c.validate().map_err(|e| e.key), Err(key.into()));
        }
        let mut c = SimConfig::default();
        c.world.pioneer.jitter = Some([0.1, 15.0]);
        assert_eq!(c.validate(), Ok(()));
    }

    #[test]
    fn unknown_key_is_rejected_by_serde() {
        let err = toml::from_str::<SimConfig>("[camera]\nwidht = 64\n").unwrap_err();
        assert!(err.to_string().contains("widht"), "{err}");
    }
}

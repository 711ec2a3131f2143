//! Stage configuration files: one TOML file per stage, read through serde with unknown
//! keys rejected and every value range-checked. Errors name the file and the key.

use marta_attention::AttentionConfig;
use marta_cognition::CognitionConfig;
use marta_sim::config::{
    CameraConfig, InvalidValue, PhysicsConfig, RenderConfig, SimConfig, WorldConfig,
};
use marta_vocab::Stage;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// A configuration file that could not be used.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    /// The file could not be read.
    #[error("{}: cannot read the file: {error}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// Why.
        error: std::io::Error,
    },
    /// The file is not valid TOML, has an unknown key or a value of the wrong type.
    #[error("{}: {message}", path.display())]
    Parse {
        /// The file.
        path: PathBuf,
        /// The TOML error, with the key, line and column.
        message: String,
    },
    /// A value is out of range.
    #[error("{}: {reason}", path.display())]
    Invalid {
        /// The file.
        path: PathBuf,
        /// The key and what is wrong with it.
        reason: InvalidValue,
    },
}

/// One stage's configuration file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct StageConfig {
    /// Piaget substage, 1 to 3.
    pub stage: Stage,
    /// Arena, blocks, Pioneer and Marta.
    pub world: WorldConfig,
    /// Time step and sub-steps.
    pub physics: PhysicsConfig,
    /// Marta's camera.
    pub camera: CameraConfig,
    /// Renderer backend.
    pub render: RenderConfig,
    /// The attentional system.
    pub attention: AttentionConfig,
    /// The cognitive system.
    pub cognition: CognitionConfig,
    /// Episodes and seed of a training run.
    pub training: TrainingConfig,
}

/// How a stage is trained.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TrainingConfig {
    /// Episodes per stage (200 in the paper).
    pub episodes: u32,
    /// The run's seed; every random draw derives from it.
    pub seed: u64,
}

impl Default for TrainingConfig {
    fn default() -> Self {
        Self {
            episodes: 200,
            seed: 1,
        }
    }
}

impl Default for StageConfig {
    fn default() -> Self {
        let sim = SimConfig::default();
        Self {
            stage: Stage::One,
            world: sim.world,
            physics: sim.physics,
            camera: sim.camera,
            render: sim.render,
            attention: AttentionConfig::default(),
            cognition: CognitionConfig::default(),
            training: TrainingConfig::default(),
        }
    }
}

impl StageConfig {
    /// The simulator's part of the configuration.
    pub fn sim(&self) -> SimConfig {
        SimConfig {
            world: self.world.clone(),
            physics: self.physics.clone(),
            camera: self.camera.clone(),
            render: self.render.clone(),
        }
    }

    /// Range-checks every value.
    pub fn validate(&self) -> Result<(), InvalidValue> {
        if self.training.episodes == 0 || self.training.episodes > 1_000_000 {
            return Err(InvalidValue::new(
                "training.episodes",
                format!("{} must lie in 1..=1000000", self.training.episodes),
            ));
        }
        self.sim().validate()?;
        self.attention
            .validate()
            .map_err(|e| InvalidValue::new(e.key, e.reason))?;
        self.cognition
            .validate()
            .map_err(|e| InvalidValue::new(e.key, e.reason))
    }

    /// Parses and validates TOML text; `path` only labels the errors.
    pub fn from_toml(text: &str, path: &Path) -> Result<Self, ConfigError> {
        let cfg: Self = toml::from_str(text).map_err(|e| ConfigError::Parse {
            path: path.to_path_buf(),
            message: e.to_string().trim_end().to_string(),
        })?;
        cfg.validate().map_err(|reason| ConfigError::Invalid {
            path: path.to_path_buf(),
            reason,
        })?;
        Ok(cfg)
    }

    /// Reads, parses and validates a stage file.
    pub fn load(path: &Path) -> Result<Self, ConfigError> {
        let text = std::fs::read_to_string(path).map_err(|error| ConfigError::Io {
            path: path.to_path_buf(),
            error,
        })?;
        Self::from_toml(&text, path)
    }
}

/// `marta config check`: the file with every value resolved, after a header line.
pub fn check(path: &Path) -> Result<String, ConfigError> {
    let cfg = StageConfig::load(path)?;
    let text = toml::to_string_pretty(&cfg).map_err(|e| ConfigError::Parse {
        path: path.to_path_buf(),
        message: e.to_string(),
    })?;
    Ok(format!("# {}: valid\n{text}", path.display()))
}

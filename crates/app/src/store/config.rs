//! Stage configuration files: one TOML file per stage, read through serde with unknown
//! keys rejected and every value range-checked. Errors name the file and the key.

use marta_attention::AttentionConfig;
use marta_cognition::CognitionConfig;
use marta_record::RecordSettings;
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
    /// The file's content is not what its kind of file holds (for the TOML itself, see
    /// [`ConfigError::Toml`]).
    #[error("{}: {message}", path.display())]
    Parse {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// The file is not valid TOML, or its TOML not the file's shape (an unknown key, a
    /// value of the wrong type), with the key, line and column.
    #[error("{}: {}", .path.display(), .source.to_string().trim_end())]
    Toml {
        /// The file.
        path: PathBuf,
        /// The TOML error.
        source: toml::de::Error,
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
    /// What is recorded and served live (no effect on the run's bits).
    pub record: RecordSettings,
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
            record: RecordSettings::default(),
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
            .map_err(|e| InvalidValue::new(e.key, e.reason))?;
        self.record.validate()
    }

    /// The configuration recording nothing, not even live.
    pub fn without_recording_at_all(&self) -> Self {
        let mut c = self.clone();
        c.record.episodes = marta_record::Episodes::None;
        c.record.live.clear();
        c
    }

    /// The configuration without what only concerns recording: two runs whose
    /// configurations have the same bits produce the same bits.
    pub fn without_recording(&self) -> Self {
        Self {
            record: RecordSettings::default(),
            ..self.clone()
        }
    }

    /// Parses and validates TOML text; `path` only labels the errors.
    pub fn from_toml(text: &str, path: &Path) -> Result<Self, ConfigError> {
        Self::from_toml_with(text, path, &[])
    }

    /// Parses TOML text, applies the overrides that concern its stage, and validates.
    pub fn from_toml_with(
        text: &str,
        path: &Path,
        overrides: &[Override],
    ) -> Result<Self, ConfigError> {
        let parse = |source| ConfigError::Toml {
            path: path.to_path_buf(),
            source,
        };
        let mut table: toml::Table = toml::from_str(text).map_err(parse)?;
        if !overrides.is_empty() {
            // The stage number decides which `stage<k>.` overrides apply.
            let stage: Self = toml::from_str(text).map_err(parse)?;
            for o in overrides {
                o.apply(&mut table, stage.stage);
            }
        }
        let cfg = Self::deserialize(table).map_err(parse)?;
        cfg.validate().map_err(|reason| ConfigError::Invalid {
            path: path.to_path_buf(),
            reason,
        })?;
        Ok(cfg)
    }

    /// The repository's own configuration of `stage` (`configs/stage<N>.toml`, built
    /// in), with `overrides`.
    pub fn builtin(stage: Stage, overrides: &[Override]) -> Result<Self, ConfigError> {
        let text = match stage {
            Stage::One => include_str!("../../../../configs/stage1.toml"),
            Stage::Two => include_str!("../../../../configs/stage2.toml"),
            Stage::Three => include_str!("../../../../configs/stage3.toml"),
            Stage::Four => include_str!("../../../../configs/stage4.toml"),
        };
        let path = format!("configs/stage{stage}.toml");
        Self::from_toml_with(text, Path::new(&path), overrides)
    }

    /// Reads, parses and validates a stage file.
    pub fn load(path: &Path) -> Result<Self, ConfigError> {
        Self::load_with(path, &[])
    }

    /// Reads a stage file, applies the overrides and validates.
    pub fn load_with(path: &Path, overrides: &[Override]) -> Result<Self, ConfigError> {
        let text = std::fs::read_to_string(path).map_err(|error| ConfigError::Io {
            path: path.to_path_buf(),
            error,
        })?;
        Self::from_toml_with(&text, path, overrides)
    }
}

/// Why a `key=value` override cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum OverrideError {
    /// It is not written `key=value`.
    #[error("`{text}`: write KEY=VALUE")]
    Form {
        /// What was written.
        text: String,
    },
    /// The key names no setting.
    #[error("`{key}`: not a config key")]
    Key {
        /// The key.
        key: String,
    },
    /// The value has the wrong type, or the key is unknown.
    #[error("`{key}`: {message}")]
    Type {
        /// The key.
        key: String,
        /// The TOML error.
        message: String,
    },
    /// The value is out of range.
    #[error("`{key}`: {reason}")]
    Invalid {
        /// The key.
        key: String,
        /// What is wrong with the value.
        reason: InvalidValue,
    },
}

/// One `key = value` change of the stage files: `section.key` sets the key in every
/// stage, `stage<k>.section.key` in stage k only (for example `stage1.camera.fov_deg`).
/// In a request file it is the string `key=value`, as on the command line.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "String", into = "String")]
pub struct Override {
    /// The dotted key as written.
    pub key: String,
    /// The value.
    pub value: toml::Value,
}

impl Override {
    /// Parses `key=value`; the value is read as TOML, or else taken as a string.
    pub fn parse(text: &str) -> Result<Self, OverrideError> {
        let (key, raw) = text.split_once('=').ok_or_else(|| OverrideError::Form {
            text: text.to_string(),
        })?;
        let raw = raw.trim();
        let value = toml::from_str::<toml::Table>(&format!("v = {raw}"))
            .ok()
            .and_then(|mut t| t.remove("v"))
            .unwrap_or_else(|| toml::Value::String(raw.to_string()));
        Self::new(key.trim(), value)
    }

    /// An override of `key`, checked alone against a default stage file: an unknown
    /// key, a wrong type or a value out of range is an error naming the key.
    pub fn new(key: &str, value: toml::Value) -> Result<Self, OverrideError> {
        let o = Self {
            key: key.to_string(),
            value,
        };
        let (stage, path) = o.target();
        if path.is_empty() || path.iter().any(|p| p.is_empty()) {
            return Err(OverrideError::Key { key: key.into() });
        }
        let mut table = toml::Table::new();
        let stage = stage.unwrap_or(Stage::Three);
        table.insert("stage".into(), toml::Value::Integer(stage.number().into()));
        o.apply(&mut table, stage);
        let cfg = StageConfig::deserialize(table).map_err(|e| OverrideError::Type {
            key: key.into(),
            message: e.to_string().trim_end().to_string(),
        })?;
        cfg.validate().map_err(|reason| OverrideError::Invalid {
            key: key.into(),
            reason,
        })?;
        Ok(o)
    }

    /// The stage it is limited to, and the key path within a stage file.
    fn target(&self) -> (Option<Stage>, Vec<&str>) {
        let mut parts: Vec<&str> = self.key.split('.').collect();
        let stage = parts
            .first()
            .and_then(|p| p.strip_prefix("stage"))
            .and_then(|n| n.parse::<u8>().ok())
            .and_then(|n| Stage::try_from(n).ok());
        if stage.is_some() {
            parts.remove(0);
        }
        (stage, parts)
    }

    /// Sets the key in `table` (creating its sections) when it concerns `stage`.
    fn apply(&self, table: &mut toml::Table, stage: Stage) {
        let (only, path) = self.target();
        if only.is_some_and(|s| s != stage) {
            return;
        }
        let Some((last, sections)) = path.split_last() else {
            return;
        };
        let mut t = table;
        for s in sections {
            let entry = t
                .entry(s.to_string())
                .or_insert_with(|| toml::Value::Table(toml::Table::new()));
            if !entry.is_table() {
                *entry = toml::Value::Table(toml::Table::new());
            }
            let Some(next) = entry.as_table_mut() else {
                return;
            };
            t = next;
        }
        t.insert(last.to_string(), self.value.clone());
    }

    /// The override as `key=value` for a command line.
    pub fn to_arg(&self) -> String {
        format!("{}={}", self.key, self.value)
    }
}

impl TryFrom<String> for Override {
    type Error = OverrideError;
    fn try_from(text: String) -> Result<Self, OverrideError> {
        Self::parse(&text)
    }
}

impl From<Override> for String {
    fn from(o: Override) -> String {
        o.to_arg()
    }
}

/// The kinds of config file, told apart by their keys.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ConfigKind {
    /// One stage (`configs/stage<k>.toml`).
    Stage,
    /// A curriculum (`stages = […]`).
    Curriculum,
    /// A validation scenario (`experiment` and `[[judge]]`).
    Scenario,
    /// A study (`[[variant]]`).
    Study,
}

impl ConfigKind {
    /// The kind of the parsed file `table`.
    pub fn of(table: &toml::Table) -> Self {
        if table.contains_key("variant") {
            Self::Study
        } else if table.contains_key("experiment") || table.contains_key("judge") {
            Self::Scenario
        } else if table.contains_key("stages") {
            Self::Curriculum
        } else {
            Self::Stage
        }
    }

    /// How the header line names it.
    pub fn name(self) -> &'static str {
        match self {
            Self::Stage => "stage file",
            Self::Curriculum => "curriculum file",
            Self::Scenario => "validation scenario",
            Self::Study => "study file",
        }
    }
}

/// A variant whose `set` holds an override that cannot be used.
#[derive(Debug, thiserror::Error)]
#[error("variant `{variant}`: set.{error}")]
pub struct VariantError {
    /// The variant's name.
    pub variant: String,
    /// What is wrong with the override.
    pub error: OverrideError,
}

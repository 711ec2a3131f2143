//! `marta curriculum`: the paper's three stages with reuse (each stage starts from the
//! previous stage's procedural memory) and, in parallel after stage 1, the from-scratch
//! ablation of stages 2 and 3.
//!
//! This module holds the curriculum file; `plan.rs` lays out its stage jobs and arms,
//! `stages.rs` trains the stages of both arms
//! and sums them up, `seeds.rs` makes one child run of this executable per seed and
//! sums the seeds up. The whole command is `commands::curriculum`'s.

mod plan;
mod seeds;
mod stages;

pub use plan::*;
pub use seeds::*;
pub use stages::*;

/// The curriculum file `marta` runs without a command, and `marta curriculum` by
/// default.
pub const DEFAULT_FILE: &str = "configs/curriculum.toml";

use crate::hosting::agent::Transport;
use crate::store::config::{ConfigError, Override, StageConfig};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// The curriculum file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CurriculumConfig {
    /// The three stage files, relative to the curriculum file.
    pub stages: [PathBuf; 3],
    /// Overrides every stage's `training.seed`.
    pub seed: Option<u64>,
    /// Overrides every stage's `training.episodes`.
    pub episodes: Option<u32>,
    /// Run the from-scratch ablation of stages 2 and 3 as well.
    pub scratch: bool,
    /// Transport of every stage.
    pub transport: Transport,
    /// The run folder.
    pub out: PathBuf,
}

impl Default for CurriculumConfig {
    fn default() -> Self {
        Self {
            stages: [
                "stage1.toml".into(),
                "stage2.toml".into(),
                "stage3.toml".into(),
            ],
            seed: None,
            episodes: None,
            scratch: true,
            transport: Transport::Processes,
            out: "runs/curriculum".into(),
        }
    }
}

impl CurriculumConfig {
    /// Reads the curriculum file and its three stage files, with `overrides` applied.
    pub fn load(
        path: &Path,
        overrides: &[Override],
    ) -> Result<(Self, [StageConfig; 3]), ConfigError> {
        let text = std::fs::read_to_string(path).map_err(|error| ConfigError::Io {
            path: path.to_path_buf(),
            error,
        })?;
        let cfg: Self = toml::from_str(&text).map_err(|e| ConfigError::Parse {
            path: path.to_path_buf(),
            message: e.to_string().trim_end().to_string(),
        })?;
        let base = path.parent().unwrap_or(Path::new("."));
        let mut stages = Vec::with_capacity(3);
        for (i, rel) in cfg.stages.iter().enumerate() {
            let mut s = StageConfig::load_with(&base.join(rel), overrides)?;
            if usize::from(s.stage.number()) != i + 1 {
                return Err(ConfigError::Invalid {
                    path: path.to_path_buf(),
                    reason: marta_sim::InvalidValue::new(
                        format!("stages[{i}]"),
                        format!(
                            "{} is a stage-{} file, expected stage {}",
                            rel.display(),
                            s.stage,
                            i + 1
                        ),
                    ),
                });
            }
            if let Some(seed) = cfg.seed {
                s.training.seed = seed;
            }
            if let Some(e) = cfg.episodes {
                s.training.episodes = e;
            }
            stages.push(s);
        }
        let stages: [StageConfig; 3] = stages.try_into().map_err(|_| ConfigError::Parse {
            path: path.to_path_buf(),
            message: "three stages are needed".into(),
        })?;
        Ok((cfg, stages))
    }
}

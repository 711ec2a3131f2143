//! `marta curriculum`: the stages a curriculum file declares, shared or in two arms,
//! reuse (a stage starts from the memory of the stage it reuses) and, in parallel,
//! the from-scratch ablation; the paper's is stage 1, then stages 2 and 3 in each arm.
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
use crate::running::claims::Comparison;
use crate::store::config::{ConfigError, Override, StageConfig};
use serde::{Deserialize, Deserializer, Serialize};
use std::path::{Path, PathBuf};

/// The curriculum file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CurriculumConfig {
    /// The stages in the order they train (`[[stages]]`; a bare list of files is the
    /// paper's shape: the first shared, each later one in both arms reusing the one
    /// before).
    #[serde(default = "paper_stages", deserialize_with = "stages")]
    pub stages: Vec<StageEntry>,
    /// The comparisons the run is judged by, numbered in this order.
    #[serde(default = "paper_claims")]
    pub claims: Vec<Comparison>,
    /// Overrides every stage's `training.seed`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub seed: Option<u64>,
    /// Overrides every stage's `training.episodes`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub episodes: Option<u32>,
    /// Run the from-scratch arm as well.
    #[serde(default = "yes")]
    pub scratch: bool,
    /// Transport of every stage.
    #[serde(default = "processes")]
    pub transport: Transport,
    /// The run folder.
    #[serde(default = "default_out")]
    pub out: PathBuf,
}

/// The paper's curriculum file, whose stages and claims are every curriculum's
/// defaults.
const PAPER: &str = include_str!("../../../../../configs/curriculum.toml");

/// The stages and claims of [`PAPER`].
#[derive(Deserialize)]
struct Paper {
    #[serde(deserialize_with = "stages")]
    stages: Vec<StageEntry>,
    claims: Vec<Comparison>,
}

/// [`PAPER`], parsed once.
fn paper() -> &'static Paper {
    static P: std::sync::LazyLock<Paper> = std::sync::LazyLock::new(|| {
        // The file is part of the build and a test parses it.
        toml::from_str(PAPER).unwrap_or_else(|e| panic!("configs/curriculum.toml: {e}"))
    });
    &P
}

fn paper_stages() -> Vec<StageEntry> {
    paper().stages.clone()
}

fn paper_claims() -> Vec<Comparison> {
    paper().claims.clone()
}

fn yes() -> bool {
    true
}

fn processes() -> Transport {
    Transport::Processes
}

fn default_out() -> PathBuf {
    "runs/curriculum".into()
}

/// A stage as declared: a whole entry, or only its file.
#[derive(Deserialize)]
#[serde(untagged)]
enum Declared {
    File(PathBuf),
    Entry(StageEntry),
}

/// Reads the stages, giving bare files the paper's shape.
fn stages<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<StageEntry>, D::Error> {
    let declared = Vec::<Declared>::deserialize(d)?;
    let mut out: Vec<StageEntry> = Vec::with_capacity(declared.len());
    for decl in declared {
        let entry = match decl {
            Declared::Entry(e) => e,
            Declared::File(file) => StageEntry {
                name: file
                    .file_stem()
                    .map(|s| s.to_string_lossy().into_owned())
                    .unwrap_or_default(),
                reuses: out.last().map(|e| e.name.clone()),
                arms: if out.is_empty() {
                    vec![]
                } else {
                    vec![Arm::Reuse, Arm::Scratch]
                },
                file,
            },
        };
        out.push(entry);
    }
    Ok(out)
}

impl Default for CurriculumConfig {
    fn default() -> Self {
        Self {
            stages: paper_stages(),
            claims: paper_claims(),
            seed: None,
            episodes: None,
            scratch: true,
            transport: Transport::Processes,
            out: default_out(),
        }
    }
}

impl CurriculumConfig {
    /// Parses a curriculum file's text and checks its stages and claims; `path`
    /// labels the errors.
    pub fn parse(text: &str, path: &Path) -> Result<Self, ConfigError> {
        let cfg = Self::parse_unchecked(text, path)?;
        cfg.checked(path)
    }

    fn parse_unchecked(text: &str, path: &Path) -> Result<Self, ConfigError> {
        toml::from_str(text).map_err(|source| ConfigError::Toml {
            path: path.to_path_buf(),
            source,
        })
    }

    fn checked(self, path: &Path) -> Result<Self, ConfigError> {
        self.check().map_err(|(key, why)| ConfigError::Invalid {
            path: path.to_path_buf(),
            reason: marta_sim::InvalidValue::new(key, why),
        })?;
        Ok(self)
    }

    /// The curriculum a run folder holds (`curriculum.toml`, or its first seed's).
    pub fn of_run(run: &Path) -> Result<Self, ConfigError> {
        let first = crate::store::run::seed_runs(run).swap_remove(0);
        let path = first.join("curriculum.toml");
        let text = std::fs::read_to_string(&path).map_err(|error| ConfigError::Io {
            path: path.clone(),
            error,
        })?;
        Self::parse(&text, &path)
    }

    /// The stage folders of its run, in table order.
    pub fn folders(&self) -> Vec<StageFolder> {
        folders(&self.stages, self.scratch)
    }

    /// The folder of the stage named `name` in `arm` (its shared folder if the arms
    /// share it).
    pub fn dir_of(&self, arm: Arm, name: &str) -> Option<String> {
        let e = self.stages.iter().find(|e| e.name == name)?;
        Some(e.dir(if e.shared() { Arm::Both } else { arm }))
    }

    /// The first shared stage's folder, which every run holds first.
    pub fn first_dir(&self) -> Option<String> {
        self.stages
            .iter()
            .find(|e| e.shared())
            .map(|e| e.dir(Arm::Both))
    }

    /// The folders the reuse arm trains, with the shared ones before: the chain each
    /// stage's memory grows along.
    pub fn reuse_chain(&self) -> Vec<String> {
        self.folders()
            .into_iter()
            .filter(|f| f.arm != Arm::Scratch)
            .map(|f| f.dir)
            .collect()
    }

    /// The claims it declares, numbered in order.
    pub fn claims(&self) -> Vec<crate::running::claims::Claim> {
        crate::running::claims::number(&self.claims)
    }

    /// The first wrong key and why: names unique and plain, shared stages first, a
    /// reused stage declared before, and every claimed folder one of the run's.
    fn check(&self) -> Result<(), (String, String)> {
        let mut seen: Vec<&str> = Vec::new();
        for (i, e) in self.stages.iter().enumerate() {
            let key = |k: &str| format!("stages[{i}].{k}");
            if e.name.is_empty() || e.name.contains(['/', '\\']) || e.name.starts_with('.') {
                return Err((key("name"), format!("`{}` is not a folder name", e.name)));
            }
            if seen.contains(&e.name.as_str()) {
                return Err((key("name"), format!("`{}` is declared twice", e.name)));
            }
            if e.shared() && self.stages[..i].iter().any(|p| !p.shared()) {
                return Err((
                    key("arms"),
                    "a shared stage comes before every arm's".into(),
                ));
            }
            if e.arms.contains(&Arm::Both) {
                return Err((
                    key("arms"),
                    "use reuse or scratch; leave arms out to share it".into(),
                ));
            }
            if let Some(r) = &e.reuses
                && !seen.contains(&r.as_str())
            {
                return Err((
                    key("reuses"),
                    format!("`{r}` is not a stage declared before"),
                ));
            }
            seen.push(&e.name);
        }
        if !self.stages.iter().any(StageEntry::shared) {
            return Err((
                "stages".into(),
                "the first stage is shared by the arms".into(),
            ));
        }
        let dirs: Vec<String> = folders(&self.stages, true)
            .into_iter()
            .map(|f| f.dir)
            .collect();
        for (i, c) in self.claims.iter().enumerate() {
            for side in [&c.greater, &c.smaller] {
                if !dirs.contains(side) {
                    return Err((
                        format!("claims[{i}]"),
                        format!(
                            "`{side}` is not a stage folder of this curriculum ({})",
                            dirs.join(", ")
                        ),
                    ));
                }
            }
        }
        Ok(())
    }

    /// Reads the curriculum file and its stage files, with `overrides` applied.
    pub fn load(
        path: &Path,
        overrides: &[Override],
    ) -> Result<(Self, Vec<StageConfig>), ConfigError> {
        let text = std::fs::read_to_string(path).map_err(|error| ConfigError::Io {
            path: path.to_path_buf(),
            error,
        })?;
        // A stage file that cannot be read is named before the keys are checked.
        let cfg = Self::parse_unchecked(&text, path)?;
        let base = path.parent().unwrap_or(Path::new("."));
        let mut stages = Vec::with_capacity(cfg.stages.len());
        for entry in &cfg.stages {
            let mut s = StageConfig::load_with(&base.join(&entry.file), overrides)?;
            if let Some(seed) = cfg.seed {
                s.training.seed = seed;
            }
            if let Some(e) = cfg.episodes {
                s.training.episodes = e;
            }
            stages.push(s);
        }
        Ok((cfg.checked(path)?, stages))
    }
}

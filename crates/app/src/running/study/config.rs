//! The study file: its variants, their checked overrides, and the curricula it plans.

use crate::hosting::agent::Transport;
use crate::store::AppError;
use crate::store::config::{ConfigError, Override, VariantError};
use crate::store::profile::Profile;
use crate::store::{IoContext, Result};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// One variant: a name and the keys it changes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Variant {
    /// Its folder name: letters, digits, `-` and `_`.
    pub name: String,
    /// What it is, for the table.
    #[serde(default)]
    pub about: String,
    /// Dotted stage-file keys and their values (`stage<k>.` limits a key to stage k).
    #[serde(default)]
    pub set: toml::Table,
    /// A profile whose overrides come before `set` (a built-in name or a file).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub profile: Option<String>,
    /// Seeds of this variant, when not the study's `seeds` (the default reading runs
    /// over more seeds, so that its claims carry narrow intervals).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub seeds: Option<u32>,
    /// Episodes per validation experiment of this variant, when not the study's.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub validation_episodes: Option<u32>,
}

/// The study file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct StudyConfig {
    /// The curriculum file, relative to the study file.
    pub curriculum: PathBuf,
    /// Seeds per variant.
    pub seeds: u32,
    /// The first seed.
    pub first_seed: u64,
    /// Episodes per stage, when not the stage files' (200).
    pub episodes: Option<u32>,
    /// Curricula at a time (0: one per core).
    pub jobs: usize,
    /// The transport of every curriculum.
    pub transport: Transport,
    /// Episodes per validation experiment.
    pub validation_episodes: u32,
    /// Seeds of each variant that are validated (the first ones).
    pub validation_seeds: u32,
    /// The study folder.
    pub out: PathBuf,
    /// The variants, the default first.
    pub variant: Vec<Variant>,
}

impl Default for StudyConfig {
    fn default() -> Self {
        Self {
            curriculum: "curriculum.toml".into(),
            seeds: 5,
            first_seed: 1,
            episodes: None,
            jobs: 0,
            transport: Transport::Inproc,
            validation_episodes: 20,
            validation_seeds: 1,
            out: "runs/study".into(),
            variant: Vec::new(),
        }
    }
}

impl StudyConfig {
    /// The seeds `v` runs over.
    pub fn seeds_of(&self, v: &Variant) -> u32 {
        v.seeds.unwrap_or(self.seeds)
    }

    /// The episodes per validation experiment of `v`.
    pub fn validation_episodes_of(&self, v: &Variant) -> u32 {
        v.validation_episodes.unwrap_or(self.validation_episodes)
    }

    /// The fewest seeds of any variant.
    pub fn fewest_seeds(&self) -> u32 {
        self.variant
            .iter()
            .map(|v| self.seeds_of(v))
            .min()
            .unwrap_or(self.seeds)
    }

    /// The run folders of `v`, one per seed.
    pub fn seed_dirs(&self, v: &Variant) -> Vec<PathBuf> {
        (0..u64::from(self.seeds_of(v)))
            .map(|k| seed_dir(&self.out, &v.name, self.first_seed + k))
            .collect()
    }
}

impl Variant {
    /// The variant with its profile's overrides, then each of its own, checked alone
    /// against a stage file.
    fn checked(&self) -> Result<Checked, crate::store::AppError> {
        let set = self
            .set
            .iter()
            .map(|(k, val)| Override::new(k, val.clone()))
            .collect::<Result<Vec<_>, _>>()
            .map_err(|error| VariantError {
                variant: self.name.clone(),
                error,
            })?;
        let profile = self.profile.as_deref().map(Profile::parse).transpose()?;
        Ok(Checked {
            variant: self.clone(),
            overrides: Profile::then(profile.as_ref(), &set),
        })
    }
}

/// A variant with its overrides checked.
#[derive(Debug, Clone)]
pub struct Checked {
    /// The variant as written.
    pub variant: Variant,
    /// Its overrides.
    pub overrides: Vec<Override>,
}

/// A study file, read and checked: every override of every variant is tried on a
/// stage file, so a bad key stops the study before anything runs.
pub fn load(path: &Path) -> Result<(StudyConfig, Vec<Checked>, PathBuf)> {
    let bad = |message: String| ConfigError::Parse {
        path: path.to_path_buf(),
        message,
    };
    let text = std::fs::read_to_string(path).map_err(|error| ConfigError::Io {
        path: path.to_path_buf(),
        error,
    })?;
    let (cfg, checked) = parse(&text, path)?;
    let curriculum = path
        .parent()
        .unwrap_or(Path::new("."))
        .join(&cfg.curriculum);
    crate::running::curriculum::CurriculumConfig::load(&curriculum, &[])?;
    for c in &checked {
        crate::running::curriculum::CurriculumConfig::load(&curriculum, &c.overrides)
            .map_err(|e| bad(format!("variant `{}`: {e}", c.variant.name)))?;
    }
    Ok((cfg, checked, curriculum))
}

/// Parses a study file's text and checks its variants on their own (without the
/// curriculum it names); `path` only labels the errors.
pub fn parse(text: &str, path: &Path) -> Result<(StudyConfig, Vec<Checked>), ConfigError> {
    let bad = |message: String| ConfigError::Parse {
        path: path.to_path_buf(),
        message,
    };
    let cfg: StudyConfig = toml::from_str(text).map_err(|source| ConfigError::Toml {
        path: path.to_path_buf(),
        source,
    })?;
    if cfg.variant.is_empty() {
        return Err(bad("no [[variant]]".into()));
    }
    let seeds_ok = |n: u32| (1..=64).contains(&n);
    if !seeds_ok(cfg.seeds)
        || !cfg.variant.iter().all(|v| seeds_ok(cfg.seeds_of(v)))
        || cfg.validation_seeds > cfg.fewest_seeds()
    {
        return Err(bad(
            "`seeds` (of the study and of each variant) must lie in 1..=64 and `validation_seeds` in 0..=seeds".into(),
        ));
    }
    let mut checked = Vec::new();
    for v in &cfg.variant {
        let ok = !v.name.is_empty()
            && v.name
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_');
        if !ok || cfg.variant.iter().filter(|w| w.name == v.name).count() > 1 {
            return Err(bad(format!(
                "variant name `{}`: use a unique name of letters, digits, - and _",
                v.name
            )));
        }
        checked.push(v.checked().map_err(|e| bad(e.to_string()))?);
    }
    Ok((cfg, checked))
}

/// A variant's overrides for its runs: nothing is recorded (forty curricula of
/// recordings fill a disk) unless the variant sets `record.episodes` itself.
fn study_overrides(variant: &[Override]) -> Vec<Override> {
    let none = Override {
        key: "record.episodes".into(),
        value: toml::Value::String("none".into()),
    };
    std::iter::once(none)
        .chain(variant.iter().cloned())
        .collect()
}

/// The run folder of `variant` and `seed`.
pub fn seed_dir(out: &Path, variant: &str, seed: u64) -> PathBuf {
    out.join(variant).join(format!("seed-{seed}"))
}

/// One curriculum of the study: its variant, seed, folder and overrides, and whether
/// it is validated.
#[derive(Debug, Clone)]
pub struct PlannedRun {
    /// The variant's name.
    pub variant: String,
    /// The seed.
    pub seed: u64,
    /// Its folder, `<out>/<variant>/seed-<k>`.
    pub out: PathBuf,
    /// The overrides of its stage files.
    pub overrides: Vec<Override>,
    /// Whether the study validates it.
    pub validate: bool,
    /// Episodes per validation experiment.
    pub validation_episodes: u32,
}

/// Every curriculum of the study, variant by variant.
pub fn plan(cfg: &StudyConfig, variants: &[Checked]) -> Vec<PlannedRun> {
    let mut runs = Vec::new();
    for v in variants {
        for k in 0..u64::from(cfg.seeds_of(&v.variant)) {
            let seed = cfg.first_seed + k;
            runs.push(PlannedRun {
                variant: v.variant.name.clone(),
                seed,
                out: seed_dir(&cfg.out, &v.variant.name, seed),
                overrides: study_overrides(&v.overrides),
                validate: k < u64::from(cfg.validation_seeds),
                validation_episodes: cfg.validation_episodes_of(&v.variant),
            });
        }
    }
    runs
}

/// Reads the study recorded in `dir` (its `study.toml`), with its variants checked.
pub fn open(dir: &Path) -> Result<(StudyConfig, Vec<Checked>)> {
    let path = dir.join("study.toml");
    let text = std::fs::read_to_string(&path)
        .about(&path, || format!("{}: not a study folder", dir.display()))?;
    let mut cfg: StudyConfig = toml::from_str(&text).map_err(|source| ConfigError::Toml {
        path: path.clone(),
        source,
    })?;
    cfg.out = dir.to_path_buf();
    let variants = cfg
        .variant
        .iter()
        .map(|v| {
            v.checked()
                .map_err(|e| AppError::bad_input_at(path.display().to_string(), e))
        })
        .collect::<Result<Vec<_>>>()?;
    Ok((cfg, variants))
}

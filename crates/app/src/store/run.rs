//! A stage's run folder: the resolved `config.toml`, `backend.toml` (the renderer
//! backend and adapter that made the run), `metrics.csv` (one row per episode,
//! appended and flushed as each episode ends), one checkpoint per episode and, at the
//! end, `stage<N>.qmem`.

use crate::store::InputError;
use crate::store::config::StageConfig;
use crate::store::metrics::{self, MetricsRow, MetricsWriter};
use crate::store::write_atomic;
use crate::store::{Context, IoContext, Result};
use marta_cognition::Memory;
use marta_runtime::EpisodeSummary;
use marta_sim::RenderIdentity;
use marta_vocab::Stage;
use std::fs::File;
use std::path::{Path, PathBuf};

/// The checkpoint written when `episode` ended: one file per episode, so that the
/// checkpoint matching the episodes in `metrics.csv` always exists, whenever a run
/// stops (the one before is removed only after the newer row is written).
pub fn checkpoint_path(dir: &Path, episode: u32) -> PathBuf {
    dir.join(format!("checkpoint-{episode}.qmem"))
}

/// The final memory of a stage's run.
pub fn memory_path(dir: &Path, stage: Stage) -> PathBuf {
    dir.join(format!("stage{stage}.qmem"))
}

/// The file of a run folder that names the renderer that made the run.
pub const BACKEND_FILE: &str = "backend.toml";

/// The renderer stored in the run folder `run` (its `backend.toml`); `None` for a
/// folder made before it was stored. An unreadable file is bad input, naming it.
pub fn stored_identity(run: &Path) -> Result<Option<RenderIdentity>> {
    let path = run.join(BACKEND_FILE);
    let text = match std::fs::read_to_string(&path) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(e) => {
            let what = format!("{}: cannot read the file", path.display());
            return Err(crate::store::AppError::bad_input_at(what, e));
        }
    };
    Ok(Some(RenderIdentity::from_toml(&text, &path)?))
}

/// Writes `backend.toml` into `run`, atomically.
pub fn store_identity(run: &Path, id: &RenderIdentity) -> Result<()> {
    Ok(write_atomic(
        &run.join(BACKEND_FILE),
        id.to_toml().as_bytes(),
    )?)
}

/// Pins `cfg` to the renderer stored in the run folder `run`, after checking that the
/// user asks for it or for nothing specific (an error naming both backends and the
/// file otherwise); returns what is stored. A folder without one leaves `cfg` as it is.
pub fn pin_to_stored(cfg: &mut StageConfig, run: &Path) -> Result<Option<RenderIdentity>> {
    let Some(id) = stored_identity(run)? else {
        return Ok(None);
    };
    cfg.render.pin = Some(id.choose(&cfg.render, &run.join(BACKEND_FILE))?);
    Ok(Some(id))
}

/// One line naming the renderers that made the run folders `dirs` (`label`, folder):
/// one backend when they agree, each folder's otherwise; empty when none stores one.
pub fn renderer_line(dirs: &[(String, PathBuf)]) -> Result<String> {
    let mut found: Vec<(String, RenderIdentity)> = Vec::new();
    for (label, dir) in dirs {
        if let Some(id) = stored_identity(dir)? {
            found.push((label.clone(), id));
        }
    }
    let Some((_, first)) = found.first() else {
        return Ok(String::new());
    };
    if found.iter().all(|(_, id)| id == first) {
        return Ok(format!("Rendered with {first}.\n"));
    }
    let each: Vec<String> = found.iter().map(|(l, id)| format!("{l}: {id}")).collect();
    Ok(format!("Rendered with {}.\n", each.join("; ")))
}

/// Removes every `checkpoint-*.qmem` in `dir`.
fn remove_checkpoints(dir: &Path) {
    if let Ok(entries) = std::fs::read_dir(dir) {
        for e in entries.flatten() {
            let name = e.file_name().to_string_lossy().into_owned();
            if name.starts_with("checkpoint-") && name.ends_with(".qmem") {
                // A leftover that cannot be removed is overwritten in its turn.
                let _ = std::fs::remove_file(e.path());
            }
        }
    }
}

/// A run folder opened for training.
pub struct RunDir {
    /// The folder.
    pub dir: PathBuf,
    /// The stage.
    pub stage: Stage,
    /// `metrics.csv`, positioned at its end.
    pub metrics: MetricsWriter<File>,
    /// Episodes already in `metrics.csv`.
    pub done: Vec<EpisodeSummary>,
    /// The memory the first episode to run starts from.
    pub start_memory: Option<PathBuf>,
    /// This process's lock on the folder.
    pub lock: crate::store::folder::FolderLock,
    /// The renderer that made the run (`backend.toml`); `None` for a resumed folder
    /// made before it was stored.
    pub render: Option<RenderIdentity>,
}

impl RunDir {
    /// Creates the run folder (or, with `resume`, reopens it after checking that it is
    /// a run of this very configuration).
    pub fn open(cfg: &StageConfig, out: &Path, from: Option<&Path>, resume: bool) -> Result<Self> {
        if let Some(p) = from {
            // Fail early, naming the file, before anything is written.
            let m =
                Memory::load_for_stage(p, cfg.stage).map_err(crate::store::AppError::bad_input)?;
            m.suits(&cfg.cognition)
                .map_err(|e| crate::store::AppError::bad_input_at(p.display().to_string(), e))?;
        }
        if resume {
            return Self::reopen(cfg, out, from);
        }
        // The adapter the run's renderers will open, found before anything is written.
        let render = RenderIdentity::probe(&cfg.render)?;
        let lock = crate::store::folder::claim(out, crate::store::folder::Reuse::New)?;
        write_atomic(
            &out.join("config.toml"),
            toml::to_string_pretty(cfg)?.as_bytes(),
        )?;
        store_identity(out, &render)?;
        remove_checkpoints(out);
        let path = out.join("metrics.csv");
        let file = File::create(&path).at("cannot create", &path)?;
        let mut metrics = MetricsWriter::new(file);
        metrics.write_header(cfg.stage)?;
        Ok(Self {
            dir: out.to_path_buf(),
            stage: cfg.stage,
            metrics,
            done: Vec::new(),
            start_memory: from.map(Path::to_path_buf),
            lock,
            render: Some(render),
        })
    }

    fn reopen(cfg: &StageConfig, out: &Path, from: Option<&Path>) -> Result<Self> {
        let not_a_run =
            |why: &str| InputError(format!("{}: not a run to resume ({why})", out.display()));
        let stored = StageConfig::load(&out.join("config.toml"))
            .map_err(|_| not_a_run("no readable config.toml"))?;
        let same = |c: &StageConfig| toml::to_string_pretty(&c.without_recording());
        if same(&stored)? != same(cfg)? {
            return Err(InputError(format!(
                "{}: the run was made with another configuration; resume it with its own config.toml",
                out.display()
            ))
            .into());
        }
        let path = out.join("metrics.csv");
        if !path.exists() {
            return Err(not_a_run("no metrics.csv").into());
        }
        // The run goes on with the bits of its own renderer, or not at all.
        let render = pin_to_stored(&mut cfg.clone(), out)?;
        // Only a folder that holds a run gets a lock file.
        let lock = crate::store::folder::lock(out)?;
        let rows = metrics::read(&path)?;
        if rows.iter().any(|r| r.actions.is_none()) {
            return Err(not_a_run(
                "its metrics.csv was written before the `actions` column; it cannot be resumed",
            )
            .into());
        }
        let done: Vec<EpisodeSummary> = rows.iter().map(MetricsRow::summary).collect();
        let start_memory = if done.is_empty() {
            from.map(Path::to_path_buf)
        } else {
            let last = checkpoint_path(out, done.len() as u32);
            Memory::load_for_stage(&last, cfg.stage).map_err(crate::store::AppError::bad_input)?;
            Some(last)
        };
        let file = std::fs::OpenOptions::new()
            .append(true)
            .open(&path)
            .at("cannot append to", &path)?;
        tracing::info!(done = done.len(), "resuming");
        Ok(Self {
            dir: out.to_path_buf(),
            stage: cfg.stage,
            metrics: MetricsWriter::new(file),
            done,
            start_memory,
            lock,
            render,
        })
    }

    /// `cfg` pinned to the renderer that made the run, so that every renderer of the
    /// run (in this process or an actor's) opens that backend.
    pub fn config(&self, cfg: &StageConfig) -> StageConfig {
        let mut c = cfg.clone();
        if let Some(id) = &self.render {
            c.render.pin = Some(id.backend);
        }
        c
    }

    /// The checkpoint of the last finished episode (the memory a restart loads).
    pub fn last_checkpoint(&self) -> Option<PathBuf> {
        match self.done.len() {
            0 => self.start_memory.clone(),
            n => Some(checkpoint_path(&self.dir, n as u32)),
        }
    }

    /// Records a finished episode whose checkpoint is written: its row, then the
    /// previous checkpoint retired.
    pub fn finish_episode(&mut self, s: EpisodeSummary, rows_total: usize) -> Result<()> {
        self.metrics
            .write(&MetricsRow::new(self.stage, &s, rows_total)?)
            .with_context(|| format!("cannot write {}", self.dir.join("metrics.csv").display()))?;
        if s.episode > 1 {
            // Already gone after a restart is fine.
            let _ = std::fs::remove_file(checkpoint_path(&self.dir, s.episode - 1));
        }
        self.done.push(s);
        Ok(())
    }

    /// Syncs `metrics.csv` to disk.
    pub fn sync(&self) -> Result<()> {
        let path = self.dir.join("metrics.csv");
        self.metrics.get_ref().sync_all().at("cannot write", &path)
    }
}

/// The folders holding one curriculum each: `seed-*` subfolders, or the run itself.
pub fn seed_runs(run: &Path) -> Vec<PathBuf> {
    let mut seeds: Vec<PathBuf> = std::fs::read_dir(run)
        .map(|d| {
            d.filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|p| {
                    p.is_dir()
                        && p.file_name()
                            .is_some_and(|n| n.to_string_lossy().starts_with("seed-"))
                })
                .collect()
        })
        .unwrap_or_default();
    seeds.sort();
    if seeds.is_empty() {
        vec![run.to_path_buf()]
    } else {
        seeds
    }
}

/// A checkpoint that cannot be read back: the run cannot go on from it.
#[derive(Debug, thiserror::Error)]
#[error("the checkpoint {} cannot be read", path.display())]
pub struct CorruptCheckpoint {
    /// The file.
    pub path: PathBuf,
    /// Why.
    #[source]
    pub source: marta_cognition::memory::MemoryError,
}

//! The episode loop every trainer shares (one run in process, one lane of a batch,
//! the launcher over iceoryx2): after each episode its checkpoint, its metrics row
//! and the progress; at a stop, the folder synced and what it kept named; at the
//! end, the stage's memory and the outcome.

use crate::hosting::agent::{TrainOutcome, rate};
use crate::store::config::StageConfig;
use crate::store::run::{CorruptCheckpoint, RunDir, checkpoint_path, memory_path};
use crate::store::{AppError, Result};
use indicatif::ProgressBar;
use marta_cognition::Memory;
use marta_runtime::EpisodeSummary;
use std::path::Path;
use std::time::Duration;

/// Where an episode's checkpoint comes from.
pub enum Checkpoint<'a> {
    /// The loop writes this memory.
    Write(&'a Memory),
    /// The cognition actor wrote it (its episode-end hook); the loop reads it back.
    Written,
}

/// One run's episodes: its folder, its pinned config, its progress and its speed.
pub struct EpisodeLoop {
    /// The run folder.
    pub dir: RunDir,
    cfg: StageConfig,
    progress: ProgressBar,
    busy: Duration,
    steps: u64,
}

impl EpisodeLoop {
    /// Opens the run folder (with `resume`, what it holds) and, when `shown`, a
    /// progress bar.
    pub fn open(
        cfg: &StageConfig,
        out: &Path,
        from: Option<&Path>,
        resume: bool,
        shown: bool,
    ) -> Result<Self> {
        let dir = RunDir::open(cfg, out, from, resume)?;
        let cfg = dir.config(cfg);
        let done = dir.done.len() as u32;
        let progress = if shown {
            crate::store::progress::bar(cfg.stage, cfg.training.episodes, done)
        } else {
            ProgressBar::hidden()
        };
        Ok(Self {
            dir,
            cfg,
            progress,
            busy: Duration::ZERO,
            steps: 0,
        })
    }

    /// The config, pinned to the renderer that made the run.
    pub fn config(&self) -> &StageConfig {
        &self.cfg
    }

    /// The episode to run next; `None` once every episode is done.
    pub fn next(&self) -> Option<u32> {
        let k = self.dir.done.len() as u32 + 1;
        (k <= self.cfg.training.episodes).then_some(k)
    }

    /// Whether a stop (Ctrl-C, SIGTERM) was asked for, once the process catches them.
    pub fn stop_requested(&self) -> bool {
        crate::store::interrupt::requested()
    }

    /// Accounts a finished episode that took `took`: its checkpoint, its row (with the
    /// memory's size), the progress.
    pub fn finish(
        &mut self,
        s: EpisodeSummary,
        checkpoint: Checkpoint,
        took: Duration,
    ) -> Result<()> {
        let path = checkpoint_path(&self.dir.dir, s.episode);
        let rows = match checkpoint {
            Checkpoint::Write(m) => {
                m.save(&path)?;
                m.len()
            }
            Checkpoint::Written => Memory::load(&path)
                .map_err(|source| CorruptCheckpoint { path, source })?
                .len(),
        };
        self.busy += took;
        self.steps += u64::from(s.steps);
        self.dir.finish_episode(s, rows)?;
        crate::store::progress::advance(&self.progress, &s, self.steps_per_second());
        Ok(())
    }

    /// Agent steps per second over the time spent in episodes.
    pub fn steps_per_second(&self) -> f64 {
        rate(self.steps, self.busy)
    }

    /// Agent steps taken by this process.
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// Stops early: the folder synced, and the error naming what it keeps (`during`:
    /// the stop cut an episode).
    pub fn interrupted(&mut self, during: bool) -> AppError {
        self.progress.abandon();
        if let Err(e) = self.dir.sync() {
            return e;
        }
        let n = self.dir.done.len() as u32;
        let dir = &self.dir.dir;
        let when = if during { "during" } else { "before" };
        AppError::Interrupted(format!(
            "interrupted {when} episode {}; {n} episodes are in {} and their memory in {}",
            n + 1,
            dir.join("metrics.csv").display(),
            checkpoint_path(dir, n).display()
        ))
    }

    /// Ends the run: the folder synced, the stage's memory written (`memory`, or the
    /// last checkpoint), and the outcome. Before every episode is done (a batch
    /// stopped), only the sync, and `None`.
    pub fn close(self, memory: Option<&Memory>, restarts: u32) -> Result<Option<TrainOutcome>> {
        self.progress.finish_and_clear();
        self.dir.sync()?;
        if self.next().is_some() {
            return Ok(None);
        }
        let path = memory_path(&self.dir.dir, self.cfg.stage);
        match memory {
            Some(m) => m.save(&path)?,
            None => {
                let last = checkpoint_path(&self.dir.dir, self.cfg.training.episodes);
                Memory::load(&last)
                    .map_err(|source| CorruptCheckpoint { path: last, source })?
                    .save(&path)?
            }
        }
        let steps_per_second = self.steps_per_second();
        Ok(Some(TrainOutcome {
            episodes: self.dir.done,
            memory: path,
            steps_per_second,
            restarts,
        }))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_corrupt_checkpoint_is_an_error_naming_the_file() {
        let out = std::env::temp_dir().join(format!("marta-corrupt-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&out);
        let mut cfg = StageConfig::default().without_recording_at_all();
        cfg.training.episodes = 2;
        let mut run = EpisodeLoop::open(&cfg, &out, None, false, false).unwrap();
        let path = checkpoint_path(&out, 1);
        std::fs::write(&path, b"not a procedural memory").unwrap();
        let mut s = EpisodeSummary::new(1);
        s.end = Some(marta_vocab::EpisodeEnd::MaxSteps);
        let e = run
            .finish(s, Checkpoint::Written, Duration::ZERO)
            .unwrap_err();
        let text = e.report().to_string();
        assert!(text.contains(&path.display().to_string()), "{text}");
        assert!(
            run.dir.done.is_empty(),
            "no row for an episode without its memory"
        );
        let _ = std::fs::remove_dir_all(&out);
    }
}

//! Recording a run: the `[record]` section of the stage file applied to the steps of
//! any transport. The same sink serves the in-process trainer (called from the
//! lockstep loop) and the `recorder` actor (called by its node), so a recording does
//! not depend on how the run was made.

use crate::hosting::agent::world_seed;
use crate::store::config::{Override, StageConfig};
use crate::store::metrics::MetricsRow;
use crate::store::run::checkpoint_path;
use marta_cognition::Memory;
use marta_record::proto::AgentEpisode;
use marta_record::{EpisodeMeta, Recorder, RecorderSpec, RecorderStats, SceneStatics, SimClock};
use marta_runtime::StepSink;
use marta_runtime::codelet::BoxError;
use marta_runtime::{EpisodeSummary, Frame, Salience, StepLog};
use marta_sim::object_id;
use marta_vocab::Part;
use std::path::{Path, PathBuf};

/// The folder of a run's recordings.
pub fn recordings_dir(run: &Path) -> PathBuf {
    run.join("recordings")
}

/// The recorder of one stage's run.
pub struct RunRecorder {
    rec: Option<Recorder>,
    cfg: StageConfig,
    run: PathBuf,
    start_memory: Option<PathBuf>,
    transport: String,
    render: Option<marta_sim::RenderIdentity>,
    episode: Option<(EpisodeSummary, usize)>,
}

impl RunRecorder {
    /// The recorder of the run in `run`, whose first episode starts from
    /// `start_memory` (none: an empty memory). It records nothing when the settings
    /// select no episode and no live view. Each file stores the renderer of the run
    /// folder's `backend.toml`, when it has one.
    pub fn new(
        cfg: &StageConfig,
        run: &Path,
        start_memory: Option<PathBuf>,
        transport: &str,
    ) -> crate::store::Result<Self> {
        let render = if cfg.record.active() {
            crate::store::run::stored_identity(run)?
        } else {
            None
        };
        let rec = if cfg.record.active() {
            Some(Recorder::new(RecorderSpec {
                settings: cfg.record.clone(),
                dir: recordings_dir(run),
                stage: u32::from(cfg.stage.number()),
                episodes: cfg.training.episodes,
                clock: SimClock::new(cfg.physics.step_seconds, cfg.cognition.max_steps),
                statics: statics(cfg),
            })?)
        } else {
            None
        };
        Ok(Self {
            rec,
            cfg: cfg.clone(),
            run: run.to_path_buf(),
            start_memory,
            transport: transport.into(),
            render,
            episode: None,
        })
    }

    /// The live view's port, when it runs.
    pub fn live_port(&self) -> Option<u16> {
        self.rec.as_ref().and_then(Recorder::live_port)
    }

    /// The memory `episode` starts from: the checkpoint of the one before, or the
    /// run's start.
    fn memory_before(&self, episode: u32) -> crate::store::Result<Memory> {
        let cfg = &self.cfg;
        let file = match episode {
            1 => self.start_memory.clone(),
            k => Some(checkpoint_path(&self.run, k - 1)),
        };
        crate::hosting::agent::start_memory(cfg, file.as_deref())
    }

    fn begin(&mut self, episode: u32) -> crate::store::Result<()> {
        self.episode = None;
        if !self.rec.as_ref().is_some_and(|r| r.wants(episode)) {
            return Ok(());
        }
        let memory = match self.memory_before(episode) {
            Ok(m) => m,
            Err(e) => {
                tracing::warn!(
                    "recording episode {episode} without its memory: {}",
                    e.report()
                );
                crate::hosting::agent::empty_memory(&self.cfg)
            }
        };
        let meta = EpisodeMeta {
            episode,
            run_seed: self.cfg.training.seed,
            world_seed: world_seed(&self.cfg, episode),
            config: toml::to_string_pretty(&self.cfg)?,
            memory: memory.to_bytes(),
            transport: self.transport.clone(),
            render: self.render.clone(),
        };
        if let Some(rec) = self.rec.as_mut() {
            rec.begin(meta)?;
        }
        self.episode = Some((EpisodeSummary::new(episode), memory.len()));
        Ok(())
    }

    pub(crate) fn take(
        &mut self,
        log: &StepLog,
        frame: &Frame,
        salience: &Salience,
    ) -> crate::store::Result<()> {
        frame.check_all()?;
        salience.check_all()?;
        if frame.header.begins_episode() {
            self.begin(log.header.episode)?;
        }
        let (Some(rec), Some((summary, rows))) = (self.rec.as_mut(), self.episode.as_mut()) else {
            return Ok(());
        };
        rec.step(log, frame, salience)?;
        if summary.add(log)? {
            let rows_total = *rows + summary.new_rows as usize;
            let row = MetricsRow::new(self.cfg.stage, summary, rows_total)?;
            rec.end(episode_message(&row))?;
            self.episode = None;
        }
        Ok(())
    }

    /// Finishes every file; returns what was recorded.
    pub fn close(&mut self) -> crate::store::Result<RecorderStats> {
        match self.rec.take() {
            Some(r) => {
                let stats = r.finish()?;
                if stats.dropped > 0 {
                    tracing::warn!(
                        dropped = stats.dropped,
                        "the recorder fell behind and dropped steps"
                    );
                }
                Ok(stats)
            }
            None => Ok(RecorderStats::default()),
        }
    }
}

impl StepSink for RunRecorder {
    fn step(&mut self, log: &StepLog, frame: &Frame, salience: &Salience) -> Result<(), BoxError> {
        Ok(self.take(log, frame, salience)?)
    }

    fn settle(&mut self) -> Result<(), BoxError> {
        match self.rec.as_mut() {
            Some(rec) => Ok(rec.sync()?),
            None => Ok(()),
        }
    }

    fn finish(&mut self) -> Result<(), BoxError> {
        self.close()?;
        Ok(())
    }
}

impl Drop for RunRecorder {
    fn drop(&mut self) {
        if let Err(e) = self.close() {
            tracing::warn!("{}", e.report());
        }
    }
}

/// What of the scene does not move: floor, walls, blocks and Marta's body.
pub fn statics(cfg: &StageConfig) -> SceneStatics {
    let world = marta_sim::World::new(&cfg.sim(), 0);
    let mut boxes = Vec::new();
    world.scene(&mut boxes);
    boxes.retain(|b| b.id != object_id::PIONEER);
    SceneStatics {
        boxes,
        pioneer_half: marta_sim::world::pioneer_half_extents(),
    }
}

/// `/agent/episode`: an episode's metrics row (each reward part in the field of its
/// column; a test of the record crate checks the schema has them all).
pub fn episode_message(r: &MetricsRow) -> AgentEpisode {
    let mut m = AgentEpisode {
        stage: u32::from(r.stage.number()),
        episode: r.episode,
        steps: r.steps,
        reward: r.reward,
        new_rows: r.new_rows,
        epsilon: r.epsilon,
        end: r.end.name().into(),
        rows_total: r.rows_total as u64,
        explore: r.explore,
        exploit: r.exploit,
        curious: r.curious,
        limit: r.limit.map_or(String::new(), |l| l.name().into()),
        last_action: r.last_action.map_or(0, u32::from),
        emphasis: r.emphasis.clone(),
        goal: r.goal.clone(),
        reappeared: r.reappeared,
        ..AgentEpisode::default()
    };
    for p in Part::ALL {
        if let Some(f) = m.float_mut(p.column()) {
            *f = r.terms[p];
        }
    }
    m
}

/// What to record and serve live; each flag is a `record.` key of the stage files.
#[derive(Debug, Clone, Default, PartialEq, clap::Args, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RecordFlags {
    /// Episodes to record into `<run>/recordings/`: none, all, last, last:K, every:N
    /// or a list like 1,50,200 (default: the last of each stage).
    #[arg(long, value_name = "EPISODES")]
    pub record: Option<String>,
    /// When the recorder falls behind, drop steps and count them instead of waiting.
    #[arg(long)]
    pub record_lossy: bool,
    /// Serve the channels live over the Foxglove WebSocket protocol, on loopback
    /// unless an address says otherwise.
    #[arg(long, value_name = "ADDR", num_args = 0..=1, default_missing_value = "127.0.0.1:8765")]
    pub live: Option<String>,
}

impl RecordFlags {
    /// The flags as overrides of the stage files: `--record` sets `record.episodes`,
    /// `--record-lossy` `record.lossy`, `--live` `record.live`.
    pub fn overrides(&self) -> Result<Vec<Override>, crate::store::config::OverrideError> {
        let mut out = Vec::new();
        if let Some(e) = &self.record {
            out.push(Override::new(
                "record.episodes",
                toml::Value::String(e.clone()),
            )?);
        }
        if self.record_lossy {
            out.push(Override::new("record.lossy", toml::Value::Boolean(true))?);
        }
        if let Some(a) = &self.live {
            out.push(Override::new(
                "record.live",
                toml::Value::String(a.clone()),
            )?);
        }
        Ok(out)
    }
}

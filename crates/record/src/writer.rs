//! The recorder: a front that the actors' loop calls for every step, and a writer
//! thread that turns steps into messages and logs them to the foxglove context, whose
//! sinks are the open episode's MCAP file and the live WebSocket server.
//!
//! The front never blocks the run on encoding or compression: it copies the step into
//! a bounded queue. When the queue is full it waits (the default: every step is
//! recorded) or, with `lossy`, drops the step and counts it.

use crate::channels::{self, SceneStatics, SimClock, StepData};
use crate::proto::{AgentEpisode, AgentStep};
use crate::settings::{RecordSettings, live_address};
use foxglove::schemas::{FrameTransforms, ImageAnnotations, RawImage, SceneUpdate};
use foxglove::{
    Channel, ChannelBuilder, Context, McapAttachment, McapWriteOptions, McapWriter,
    McapWriterHandle, WebSocketServer, WebSocketServerHandle,
};
use marta_runtime::file::{AtomicWriteError, PartFile};
use marta_runtime::messages::{Frame, MESSAGE_VERSION, Salience, StepLog};
use std::collections::BTreeMap;
use std::fs::File;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::mpsc::{Receiver, SyncSender, TrySendError, sync_channel};
use std::thread::JoinHandle;

/// Steps the queue holds before the front waits or drops.
const QUEUE: usize = 32;

/// Why recording failed.
#[derive(Debug, thiserror::Error)]
pub enum RecordError {
    /// A folder could not be made.
    #[error("{}: {reason}", path.display())]
    Io {
        /// The folder.
        path: PathBuf,
        /// What went wrong.
        reason: String,
    },
    /// A recording's file could not be written whole.
    #[error(transparent)]
    Write(#[from] AtomicWriteError),
    /// The MCAP writer failed.
    #[error("{}: {reason}", path.display())]
    Mcap {
        /// What the writer said.
        reason: String,
        /// The file.
        path: PathBuf,
    },
    /// The live view could not start.
    #[error("live view at {addr}")]
    Live {
        /// The address asked for.
        addr: String,
        /// What went wrong.
        source: Box<dyn std::error::Error + Send + Sync>,
    },
    /// The writer thread stopped.
    #[error("the recording thread stopped: {0}")]
    Stopped(String),
}

/// What a recorder needs to know about its run.
#[derive(Debug, Clone)]
pub struct RecorderSpec {
    /// What to record.
    pub settings: RecordSettings,
    /// The folder of the files, `<run>/recordings`.
    pub dir: PathBuf,
    /// The stage, 1–3.
    pub stage: u32,
    /// Episodes in the stage.
    pub episodes: u32,
    /// The run's clock.
    pub clock: SimClock,
    /// The scene that does not move.
    pub statics: SceneStatics,
}

/// What a recorded file says about its episode, so that it can be re-simulated.
#[derive(Debug, Clone, Default)]
pub struct EpisodeMeta {
    /// Episode, 1-based.
    pub episode: u32,
    /// The run's seed.
    pub run_seed: u64,
    /// The world's seed for this episode.
    pub world_seed: u64,
    /// The stage configuration, TOML.
    pub config: String,
    /// The procedural memory at the episode's start, as a `.qmem` file.
    pub memory: Vec<u8>,
    /// The transport that ran it.
    pub transport: String,
    /// The renderer backend and adapter that rendered it, when the run stores them.
    pub render: Option<marta_sim::RenderIdentity>,
}

/// What a recorder did.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct RecorderStats {
    /// Files finished.
    pub files: Vec<PathBuf>,
    /// Steps written to files.
    pub steps: u64,
    /// Steps dropped because the writer was behind (`lossy` only).
    pub dropped: u64,
}

enum Job {
    Sync(SyncSender<()>),
    Begin(EpisodeMeta, bool),
    Step(Box<StepData>),
    End(AgentEpisode, u64),
}

/// The front of a recorder.
pub struct Recorder {
    spec: RecorderSpec,
    tx: Option<SyncSender<Job>>,
    worker: Option<JoinHandle<Result<RecorderStats, RecordError>>>,
    live: Option<WebSocketServerHandle>,
    open: bool,
    dropped: u64,
    dropped_total: u64,
}

impl Recorder {
    /// Starts the writer thread and, when asked, the live view.
    pub fn new(spec: RecorderSpec) -> Result<Self, RecordError> {
        let ctx = Context::new();
        // A live view that cannot start (its port taken by a parallel run) must not
        // stop the run.
        let live = match spec.settings.live.as_str() {
            "" => None,
            addr => start_live(&ctx, addr)
                .map_err(|e| {
                    tracing::warn!("{e}; the run goes on without it");
                    eprintln!("warning: {e}; the run goes on without it");
                })
                .ok(),
        };
        let (tx, rx) = sync_channel(QUEUE);
        let worker_spec = spec.clone();
        let worker = std::thread::Builder::new()
            .name("recorder".into())
            .spawn(move || Writer::new(worker_spec, ctx).run(rx))
            .map_err(|e| RecordError::Stopped(e.to_string()))?;
        Ok(Self {
            spec,
            tx: Some(tx),
            worker: Some(worker),
            live,
            open: false,
            dropped: 0,
            dropped_total: 0,
        })
    }

    /// The live view's port, when it runs.
    pub fn live_port(&self) -> Option<u16> {
        self.live.as_ref().map(WebSocketServerHandle::port)
    }

    /// Whether `episode` goes to a file.
    pub fn to_file(&self, episode: u32) -> bool {
        self.spec
            .settings
            .episodes
            .contains(episode, self.spec.episodes)
    }

    /// Whether `episode` is recorded at all (to a file or live).
    pub fn wants(&self, episode: u32) -> bool {
        self.to_file(episode) || self.live.is_some()
    }

    /// The file `episode` is recorded to.
    pub fn file_of(&self, episode: u32) -> PathBuf {
        file_name(&self.spec.dir, self.spec.stage, episode)
    }

    fn send(&mut self, job: Job) -> Result<(), RecordError> {
        let tx = self
            .tx
            .as_ref()
            .ok_or_else(|| RecordError::Stopped("finished".into()))?;
        if tx.send(job).is_err() {
            return Err(self.stopped());
        }
        Ok(())
    }

    /// The writer thread's error, once it has stopped.
    fn stopped(&mut self) -> RecordError {
        self.tx = None;
        match self.worker.take().map(JoinHandle::join) {
            Some(Ok(Err(e))) => e,
            Some(Err(_)) => RecordError::Stopped("the recording thread panicked".into()),
            _ => RecordError::Stopped("the recording thread ended".into()),
        }
    }

    /// Begins an episode that [`wants`](Self::wants) recording.
    pub fn begin(&mut self, meta: EpisodeMeta) -> Result<(), RecordError> {
        let file = self.to_file(meta.episode);
        self.open = true;
        self.dropped = 0;
        self.send(Job::Begin(meta, file))
    }

    /// Records one step of the episode begun.
    pub fn step(
        &mut self,
        log: &StepLog,
        frame: &Frame,
        salience: &Salience,
    ) -> Result<(), RecordError> {
        if !self.open {
            return Ok(());
        }
        let job = Job::Step(Box::new(StepData::new(log, frame, salience)));
        if !self.spec.settings.lossy {
            return self.send(job);
        }
        let tx = self
            .tx
            .as_ref()
            .ok_or_else(|| RecordError::Stopped("finished".into()))?;
        match tx.try_send(job) {
            Ok(()) => Ok(()),
            Err(TrySendError::Full(_)) => {
                self.dropped += 1;
                self.dropped_total += 1;
                Ok(())
            }
            Err(TrySendError::Disconnected(_)) => Err(self.stopped()),
        }
    }

    /// Ends the episode with its metrics row, finishing its file.
    pub fn end(&mut self, row: AgentEpisode) -> Result<(), RecordError> {
        if !self.open {
            return Ok(());
        }
        self.open = false;
        let dropped = self.dropped;
        self.send(Job::End(row, dropped))
    }

    /// Waits until the writer has logged every step sent so far (the open chunk stays
    /// open: this is not a flush of the file).
    pub fn sync(&mut self) -> Result<(), RecordError> {
        let (tx, rx) = sync_channel(1);
        self.send(Job::Sync(tx))?;
        rx.recv().map_err(|_| self.stopped())
    }

    /// Finishes every file (an episode still open is finalised as incomplete) and
    /// stops the live view.
    pub fn finish(mut self) -> Result<RecorderStats, RecordError> {
        self.tx = None;
        let r = match self.worker.take().map(JoinHandle::join) {
            Some(Ok(r)) => r,
            Some(Err(_)) => Err(RecordError::Stopped("the recording thread panicked".into())),
            None => Ok(RecorderStats::default()),
        };
        if let Some(live) = self.live.take() {
            live.stop().wait_blocking();
        }
        r.map(|mut s| {
            s.dropped = self.dropped_total;
            s
        })
    }
}

/// `<dir>/stage<N>-ep<k>.mcap`.
pub fn file_name(dir: &Path, stage: u32, episode: u32) -> PathBuf {
    dir.join(format!("stage{stage}-ep{episode}.mcap"))
}

fn start_live(ctx: &Arc<Context>, addr: &str) -> Result<WebSocketServerHandle, RecordError> {
    let err = |source: Box<dyn std::error::Error + Send + Sync>| RecordError::Live {
        addr: addr.into(),
        source,
    };
    let (host, port) = live_address(addr).map_err(|e| err(e.into()))?;
    let server = WebSocketServer::new()
        .name("marta")
        .bind(host.clone(), port)
        .context(ctx)
        .start_blocking()
        .map_err(|e| err(e.into()))?;
    tracing::info!("live view on ws://{host}:{}", server.port());
    eprintln!("live view on ws://{host}:{}", server.port());
    Ok(server)
}

/// The channels a recording writes (only the selected ones exist).
struct Channels {
    images: Vec<(&'static str, Channel<RawImage>)>,
    winner: Option<Channel<ImageAnnotations>>,
    tf: Option<Channel<FrameTransforms>>,
    scene: Option<Channel<SceneUpdate>>,
    step: Option<Channel<AgentStep>>,
    episode: Option<Channel<AgentEpisode>>,
}

impl Channels {
    fn new(ctx: &Arc<Context>, s: &RecordSettings) -> Self {
        fn make<T: foxglove::Encode>(
            ctx: &Arc<Context>,
            s: &RecordSettings,
            topic: &str,
        ) -> Option<Channel<T>> {
            s.records(topic)
                .then(|| ChannelBuilder::new(topic).context(ctx).build::<T>())
        }
        let image_topics = channels::CHANNELS.iter().copied().filter(|t| {
            t.starts_with("/camera/") || (t.starts_with("/attention/") && *t != channels::WINNER)
        });
        Self {
            images: image_topics
                .filter_map(|t| make(ctx, s, t).map(|c| (t, c)))
                .collect(),
            winner: make(ctx, s, channels::WINNER),
            tf: make(ctx, s, channels::TF),
            scene: make(ctx, s, channels::SCENE),
            step: make(ctx, s, channels::AGENT_STEP),
            episode: make(ctx, s, channels::AGENT_EPISODE),
        }
    }
}

/// A file being written: `<name>.part` until it is finished.
struct OpenFile {
    handle: McapWriterHandle<File>,
    part: PartFile,
    steps: u64,
}

/// The writer thread's state.
struct Writer {
    spec: RecorderSpec,
    ctx: Arc<Context>,
    channels: Channels,
    file: Option<OpenFile>,
    stats: RecorderStats,
}

impl Writer {
    fn new(spec: RecorderSpec, ctx: Arc<Context>) -> Self {
        let channels = Channels::new(&ctx, &spec.settings);
        Self {
            spec,
            ctx,
            channels,
            file: None,
            stats: RecorderStats::default(),
        }
    }

    fn run(mut self, rx: Receiver<Job>) -> Result<RecorderStats, RecordError> {
        let mut last = (0u32, 0u32);
        while let Ok(job) = rx.recv() {
            match job {
                Job::Sync(done) => {
                    let _ = done.send(());
                }
                Job::Begin(meta, file) => {
                    self.close(false, 0)?;
                    if file {
                        self.open(&meta)?;
                    }
                }
                Job::Step(s) => {
                    last = (s.log.header.episode, s.log.header.step);
                    self.step(&s);
                }
                Job::End(row, dropped) => {
                    if let Some(c) = &self.channels.episode {
                        c.log_with_time(&row, self.spec.clock.at(last.0, last.1));
                    }
                    self.close(true, dropped)?;
                }
            }
        }
        // The run stopped mid-episode (Ctrl-C, SIGTERM): keep what was recorded.
        self.close(false, 0)?;
        Ok(self.stats)
    }

    fn open(&mut self, meta: &EpisodeMeta) -> Result<(), RecordError> {
        let path = file_name(&self.spec.dir, self.spec.stage, meta.episode);
        std::fs::create_dir_all(&self.spec.dir).map_err(|e| RecordError::Io {
            path: self.spec.dir.clone(),
            reason: e.to_string(),
        })?;
        // Unbuffered: every finished chunk reaches the file at once, so a killed
        // recorder loses at most the chunk it was filling.
        let (part, file) = PartFile::create(&path, path.with_extension("mcap.part"))?;
        let s = &self.spec.settings;
        let options = McapWriteOptions::new()
            .chunk_size(Some(s.chunk_size))
            .compression(s.compression.to_mcap())
            .profile("marta");
        let mcap_err = |e: foxglove::FoxgloveError| RecordError::Mcap {
            reason: e.to_string(),
            path: part.part().to_path_buf(),
        };
        let handle = McapWriter::with_options(options)
            .context(&self.ctx)
            .create(file)
            .map_err(mcap_err)?;
        handle
            .write_metadata("marta", self.metadata(meta))
            .map_err(mcap_err)?;
        for (name, media, data) in [
            ("config.toml", "application/toml", meta.config.as_bytes()),
            ("memory.qmem", "application/octet-stream", &meta.memory[..]),
        ] {
            handle
                .attach(&McapAttachment {
                    log_time: 0,
                    create_time: 0,
                    name: name.into(),
                    media_type: media.into(),
                    data: std::borrow::Cow::Borrowed(data),
                })
                .map_err(mcap_err)?;
        }
        self.file = Some(OpenFile {
            handle,
            part,
            steps: 0,
        });
        Ok(())
    }

    fn metadata(&self, meta: &EpisodeMeta) -> BTreeMap<String, String> {
        let s = &self.spec.settings;
        [
            ("stage", self.spec.stage.to_string()),
            ("episode", meta.episode.to_string()),
            ("episodes", self.spec.episodes.to_string()),
            ("run_seed", meta.run_seed.to_string()),
            ("world_seed", meta.world_seed.to_string()),
            ("transport", meta.transport.clone()),
            ("message_version", MESSAGE_VERSION.to_string()),
            ("marta_version", env!("CARGO_PKG_VERSION").to_string()),
            ("step_ns", self.spec.clock.step_ns.to_string()),
            (
                "steps_per_episode",
                self.spec.clock.steps_per_episode.to_string(),
            ),
            ("channels", s.channels.join(",")),
            ("compression", s.compression.name().to_string()),
            ("chunk_size", s.chunk_size.to_string()),
            ("lossy", s.lossy.to_string()),
        ]
        .into_iter()
        .chain(meta.render.iter().flat_map(|r| {
            [
                ("backend", r.backend.name().to_string()),
                ("adapter", r.adapter.clone()),
            ]
        }))
        .map(|(k, v)| (k.to_string(), v))
        .collect()
    }

    /// Logs one step on every selected channel that has a sink.
    fn step(&mut self, s: &StepData) {
        let (e, k) = (s.log.header.episode, s.log.header.step);
        let ns = self.spec.clock.at(e, k);
        let f = &s.frame;
        let c = &self.channels;
        let maps = channels::maps(&s.salience);
        for (topic, ch) in &c.images {
            if !ch.has_sinks() {
                continue;
            }
            let msg = match *topic {
                channels::CAMERA_RGB => channels::camera_rgb(f, ns),
                channels::CAMERA_DEPTH => channels::camera_depth(f, ns),
                channels::CAMERA_IDS => channels::camera_ids(f, ns),
                t => match maps.iter().find(|(name, _)| *name == t) {
                    Some((_, m)) => channels::map(m, ns),
                    None => continue,
                },
            };
            ch.log_with_time(&msg, ns);
        }
        if let Some(ch) = c.winner.as_ref().filter(|c| c.has_sinks()) {
            ch.log_with_time(&channels::winner(f, &s.salience, &s.log, ns), ns);
        }
        if let Some(ch) = c.tf.as_ref().filter(|c| c.has_sinks()) {
            ch.log_with_time(&channels::transforms(f, ns), ns);
        }
        if let Some(ch) = c.scene.as_ref().filter(|c| c.has_sinks()) {
            ch.log_with_time(&channels::scene(&self.spec.statics, ns), ns);
        }
        if let Some(ch) = c.step.as_ref().filter(|c| c.has_sinks()) {
            ch.log_with_time(&channels::agent_step(self.spec.stage, &s.log), ns);
        }
        if let Some(file) = &mut self.file {
            file.steps += 1;
            self.stats.steps += 1;
        }
    }

    /// Finishes the open file: its closing metadata, summary and index, then the
    /// rename from `.part`.
    fn close(&mut self, complete: bool, dropped: u64) -> Result<(), RecordError> {
        let Some(f) = self.file.take() else {
            return Ok(());
        };
        let mcap_err = |e: foxglove::FoxgloveError| RecordError::Mcap {
            reason: e.to_string(),
            path: f.part.part().to_path_buf(),
        };
        let end: BTreeMap<String, String> = [
            ("complete", complete.to_string()),
            ("steps", f.steps.to_string()),
            ("dropped", dropped.to_string()),
        ]
        .into_iter()
        .map(|(k, v)| (k.to_string(), v))
        .collect();
        f.handle
            .write_metadata("marta.end", end)
            .map_err(mcap_err)?;
        let file = f.handle.close().map_err(mcap_err)?;
        self.stats.files.push(f.part.finish(file)?);
        Ok(())
    }
}

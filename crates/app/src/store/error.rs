//! The application's error: every failure that reaches the command line or Python,
//! the exit code each one means, and the message printed for it.

use std::error::Error as StdError;
use std::fmt;
use std::path::{Path, PathBuf};

/// Bad input from the user (a path, a flag value): exit code 2.
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct InputError(pub String);

/// A result whose error is, by default, the application's.
pub type Result<T, E = AppError> = std::result::Result<T, E>;

/// Why a command failed; each variant's doc says its exit code. Library errors are kept
/// whole (transparent), so that the printed chain of causes is theirs.
#[derive(Debug, thiserror::Error)]
pub enum AppError {
    /// Bad input from the user (a path, a flag value): exit code 2.
    #[error("{0}")]
    Input(String),
    /// A run stopped by Ctrl-C or SIGTERM, saying what it kept: exit code 130.
    #[error("{0}")]
    Interrupted(String),
    /// An input the user named (a memory, a recording) that cannot be used: exit code
    /// 2; the library's error is kept as the source.
    #[error(transparent)]
    BadInput(Box<dyn StdError + Send + Sync + 'static>),
    /// A failure told in words (a child process, a panicked thread): exit code 1.
    #[error("{0}")]
    Failed(String),
    /// A file or folder could not be used: exit code 1.
    #[error("{what}")]
    Io {
        /// What failed, naming the path, e.g. `cannot create runs/a/metrics.csv`.
        what: String,
        /// The file or folder.
        path: PathBuf,
        /// What the OS said.
        source: std::io::Error,
    },
    /// What was being done when `source` failed; its exit code is the source's.
    #[error("{what}")]
    Context {
        /// What was being done.
        what: String,
        /// Why it failed.
        source: Box<AppError>,
    },
    /// A stage config that cannot be used: exit code 2.
    #[error(transparent)]
    Config(#[from] super::config::ConfigError),
    /// A `key=value` override that cannot be used: exit code 1.
    #[error(transparent)]
    Override(#[from] super::config::OverrideError),
    /// A study variant whose override cannot be used: exit code 1.
    #[error(transparent)]
    Variant(#[from] super::config::VariantError),
    /// A profile that cannot be used: exit code 2.
    #[error(transparent)]
    Profile(#[from] super::profile::ProfileError),
    /// A checkpoint that cannot be read back (it names the file): exit code 1.
    #[error(transparent)]
    Checkpoint(#[from] super::run::CorruptCheckpoint),
    /// An attention config that cannot be used: exit code 2.
    #[error(transparent)]
    AttentionConfig(#[from] marta_attention::AttentionConfigError),
    /// A cognition config that cannot be used: exit code 2.
    #[error(transparent)]
    CognitionConfig(#[from] marta_cognition::CognitionConfigError),
    /// A file that cannot be written whole: exit code 1.
    #[error(transparent)]
    Write(#[from] marta_runtime::file::AtomicWriteError),
    /// A procedural memory that cannot be saved or loaded: exit code 1.
    #[error(transparent)]
    Memory(#[from] marta_cognition::memory::MemoryError),
    /// A stored render identity that cannot be used here: exit code 2.
    #[error(transparent)]
    Identity(#[from] marta_sim::IdentityError),
    /// The renderer failed (exit code 1), or `MARTA_BACKEND` is no backend (2).
    #[error(transparent)]
    Render(#[from] marta_sim::RenderError),
    /// A batch of worlds that cannot be built: exit code 1.
    #[error(transparent)]
    Batch(#[from] marta_sim::BatchError),
    /// An actor process failed: exit code 1, or an application error's among its causes.
    #[error(transparent)]
    Node(#[from] marta_runtime::node::NodeError),
    /// A step of the ring failed: exit code 1, or an application error's among its causes.
    #[error(transparent)]
    Step(#[from] marta_runtime::ring::StepError),
    /// The actors could not be started or stopped: exit code 1, or as [`AppError::Step`].
    #[error(transparent)]
    Supervise(#[from] marta_runtime::supervise::SuperviseError),
    /// The transport failed: exit code 1.
    #[error(transparent)]
    Ipc(#[from] marta_runtime::ipc::IpcError),
    /// A codelet failed: exit code 1.
    #[error(transparent)]
    Codelet(#[from] marta_runtime::CodeletError),
    /// A recording that cannot be read: exit code 1.
    #[error(transparent)]
    Read(#[from] marta_record::ReadError),
    /// A recording that cannot be written: exit code 1.
    #[error(transparent)]
    Record(#[from] marta_record::RecordError),
    /// Recording settings that cannot be used: exit code 1.
    #[error(transparent)]
    Settings(#[from] marta_record::SettingsError),
    /// A message that is not what this build expects: exit code 1.
    #[error(transparent)]
    Message(#[from] marta_runtime::messages::MessageError),
    /// A transport endpoint that cannot be opened: exit code 1.
    #[error(transparent)]
    Open(#[from] marta_runtime::ipc::OpenError),
    /// A message that cannot be sent: exit code 1.
    #[error(transparent)]
    Send(#[from] marta_runtime::ipc::SendError),
    /// A message that cannot be received: exit code 1.
    #[error(transparent)]
    Receive(#[from] marta_runtime::ipc::ReceiveError),
    /// An attention step that cannot run: exit code 1.
    #[error(transparent)]
    Attention(#[from] marta_attention::AttentionError),
    /// A CSV file that cannot be read or written: exit code 1.
    #[error(transparent)]
    Csv(#[from] csv::Error),
    /// A value that cannot be written as TOML: exit code 1.
    #[error(transparent)]
    Toml(#[from] toml::ser::Error),
    /// A chart that cannot be drawn: exit code 1.
    #[error(transparent)]
    Plot(#[from] PlotError),
    /// A PNG that cannot be encoded: exit code 1.
    #[error(transparent)]
    PngEncode(#[from] png::EncodingError),
    /// A PNG that cannot be decoded: exit code 1.
    #[error(transparent)]
    PngDecode(#[from] png::DecodingError),
    /// Text that cannot be formatted: exit code 1.
    #[error(transparent)]
    Fmt(#[from] std::fmt::Error),
    /// I/O that involves no file (the console, a pipe, a child process or thread):
    /// exit code 1. An error of a file is [`AppError::Io`], which names it.
    #[error(transparent)]
    Output(#[from] std::io::Error),
}

/// Why a chart could not be drawn on a bitmap.
pub type PlotError = plotters::prelude::DrawingAreaErrorKind<
    <plotters::prelude::BitMapBackend<'static> as plotters::prelude::DrawingBackend>::ErrorType,
>;

impl AppError {
    /// The process exit code: 130 for an interrupted run anywhere among the causes,
    /// else 2 for bad input anywhere among them ([`is_bad_input`]), else 1.
    pub fn exit_code(&self) -> u8 {
        let mut code = 1;
        let mut next: Option<&(dyn StdError + 'static)> = Some(self);
        while let Some(e) = next {
            let app = e.downcast_ref::<AppError>();
            if matches!(app, Some(Self::Interrupted(_))) {
                return 130;
            }
            if is_bad_input(e) {
                code = 2;
            }
            // A transparent variant's source() skips what it wraps.
            next = match app {
                Some(app) => app.wrapped(),
                None => e.source(),
            };
        }
        code
    }

    /// The library error a transparent variant wraps: where its chain of causes starts
    /// (`source()` of a transparent variant skips it).
    pub fn wrapped(&self) -> Option<&(dyn StdError + 'static)> {
        Some(match self {
            Self::Input(_) | Self::Interrupted(_) | Self::Failed(_) | Self::Io { .. } => {
                return self.source();
            }
            // The boxed application error itself, which a downcast finds.
            Self::Context { source, .. } => source.as_ref(),
            Self::BadInput(e) => e.as_ref(),
            Self::Config(e) => e,
            Self::Override(e) => e,
            Self::Variant(e) => e,
            Self::Profile(e) => e,
            Self::Checkpoint(e) => e,
            Self::AttentionConfig(e) => e,
            Self::CognitionConfig(e) => e,
            Self::Write(e) => e,
            Self::Memory(e) => e,
            Self::Identity(e) => e,
            Self::Render(e) => e,
            Self::Batch(e) => e,
            Self::Node(e) => e,
            Self::Step(e) => e,
            Self::Supervise(e) => e,
            Self::Ipc(e) => e,
            Self::Codelet(e) => e,
            Self::Read(e) => e,
            Self::Record(e) => e,
            Self::Settings(e) => e,
            Self::Message(e) => e,
            Self::Open(e) => e,
            Self::Send(e) => e,
            Self::Receive(e) => e,
            Self::Attention(e) => e,
            Self::Csv(e) => e,
            Self::Toml(e) => e,
            Self::Plot(e) => e,
            Self::PngEncode(e) => e,
            Self::PngDecode(e) => e,
            Self::Fmt(e) => e,
            Self::Output(e) => e,
        })
    }

    /// A bad input, its library error kept (exit code 2).
    pub fn bad_input(e: impl StdError + Send + Sync + 'static) -> Self {
        Self::BadInput(Box::new(e))
    }

    /// Bad input that a library error explains: `what` (naming the file or the
    /// value), then `e`, kept as its source; exit code 2.
    pub fn bad_input_at(what: impl Into<String>, e: impl StdError + Send + Sync + 'static) -> Self {
        Self::Context {
            what: what.into(),
            source: Box::new(Self::bad_input(e)),
        }
    }

    /// A failure told in words.
    pub fn failed(what: impl Into<String>) -> Self {
        Self::Failed(what.into())
    }

    /// The message, then each cause's, joined by ": " (what `error:` prints).
    pub fn report(&self) -> Report<'_> {
        Report(self)
    }
}

/// Whether `e` is an error that is always the user's: the one list of exit code 2.
fn is_bad_input(e: &(dyn StdError + 'static)) -> bool {
    matches!(
        e.downcast_ref::<AppError>(),
        Some(AppError::Input(_) | AppError::BadInput(_))
    ) || e.is::<InputError>()
        || e.is::<super::config::ConfigError>()
        || e.is::<super::profile::ProfileError>()
        || e.is::<marta_attention::AttentionConfigError>()
        || e.is::<marta_cognition::CognitionConfigError>()
        || e.is::<marta_sim::IdentityError>()
        || matches!(
            e.downcast_ref::<marta_sim::RenderError>(),
            Some(marta_sim::RenderError::BadBackendEnv(_))
        )
}

/// An error and its causes on one line, joined by ": ".
pub struct Report<'a>(pub &'a (dyn StdError + 'static));

impl fmt::Display for Report<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.0)?;
        let mut next = self.0.source();
        while let Some(e) = next {
            write!(f, ": {e}")?;
            next = e.source();
        }
        Ok(())
    }
}

/// A `metrics.csv` that cannot be read is the user's input: exit code 2.
impl From<super::metrics::MetricsError> for AppError {
    fn from(e: super::metrics::MetricsError) -> Self {
        Self::bad_input(e)
    }
}

impl From<InputError> for AppError {
    fn from(e: InputError) -> Self {
        Self::Input(e.0)
    }
}

/// Says what was being done when a result failed, or why an option is empty.
pub trait Context<T> {
    /// The error, with `what` said before its causes.
    fn context(self, what: impl Into<String>) -> Result<T>;
    /// As [`Context::context`], the words made only on failure.
    fn with_context<S: Into<String>>(self, what: impl FnOnce() -> S) -> Result<T>;
}

impl<T, E: Into<AppError>> Context<T> for std::result::Result<T, E> {
    fn context(self, what: impl Into<String>) -> Result<T> {
        self.with_context(|| what)
    }

    fn with_context<S: Into<String>>(self, what: impl FnOnce() -> S) -> Result<T> {
        self.map_err(|e| AppError::Context {
            what: what().into(),
            source: Box::new(e.into()),
        })
    }
}

impl<T> Context<T> for Option<T> {
    fn context(self, what: impl Into<String>) -> Result<T> {
        self.with_context(|| what)
    }

    fn with_context<S: Into<String>>(self, what: impl FnOnce() -> S) -> Result<T> {
        self.ok_or_else(|| AppError::Failed(what().into()))
    }
}

/// Names the file or folder an I/O error is about.
pub trait IoContext<T> {
    /// The error as [`AppError::Io`], told as `what` and the path (`cannot create a/b`).
    fn at(self, what: &str, path: &Path) -> Result<T>;
    /// The error as [`AppError::Io`] about `path`, told by `what` (which names it).
    fn about(self, path: &Path, what: impl FnOnce() -> String) -> Result<T>;
}

impl<T> IoContext<T> for std::io::Result<T> {
    fn at(self, what: &str, path: &Path) -> Result<T> {
        self.about(path, || format!("{what} {}", path.display()))
    }

    fn about(self, path: &Path, what: impl FnOnce() -> String) -> Result<T> {
        self.map_err(|source| AppError::Io {
            what: what(),
            path: path.to_owned(),
            source,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_wrapped_library_error_starts_the_chain_it_is_judged_by() {
        use marta_runtime::ipc::{ReceiveError, is_interrupted};
        let stop = AppError::from(ReceiveError::Interrupted);
        assert!(
            stop.source().is_none(),
            "transparent: source() skips the stop"
        );
        assert!(stop.wrapped().is_some_and(is_interrupted));
        let bad = AppError::from(marta_cognition::CognitionConfigError {
            key: "cognition.learner".into(),
            reason: "no".into(),
        });
        assert_eq!(bad.exit_code(), 2);
    }

    #[test]
    fn the_report_joins_the_causes_once() {
        let io = std::io::Error::other("disk full");
        let e: Result<()> = Err(io).at("cannot write", Path::new("a/b.csv"));
        let e = e.context("the run in a").err();
        let text = e.map(|e| e.report().to_string());
        assert_eq!(
            text.as_deref(),
            Some("the run in a: cannot write a/b.csv: disk full")
        );
    }

    #[test]
    fn a_context_keeps_its_source_s_exit_code() {
        let input: Result<()> = Err(InputError("--seeds 0".into()).into());
        let stop: Result<()> = Err(AppError::Interrupted("stopped".into()));
        let code = |r: Result<()>| r.context("outer").err().map(|e| e.exit_code());
        assert_eq!(code(input), Some(2));
        assert_eq!(code(stop), Some(130));
        assert_eq!(AppError::Failed("x".into()).exit_code(), 1);
    }

    #[test]
    fn an_error_boxed_in_a_library_error_decides_the_code() {
        let inner = AppError::Interrupted("stopped".into());
        let step = marta_runtime::ring::StepError::Sink(Box::new(inner));
        assert_eq!(AppError::from(step).exit_code(), 130);
    }

    #[test]
    fn a_bad_input_keeps_its_library_error_typed_and_exits_2() {
        let missing = std::io::Error::new(std::io::ErrorKind::NotFound, "no file");
        let bad = AppError::bad_input(missing);
        assert_eq!(bad.exit_code(), 2);
        let kept = bad
            .wrapped()
            .and_then(|e| e.downcast_ref::<std::io::Error>());
        assert_eq!(
            kept.map(std::io::Error::kind),
            Some(std::io::ErrorKind::NotFound)
        );
        let outer: Result<()> = Err(bad);
        assert_eq!(
            outer.context("the memory").err().map(|e| e.exit_code()),
            Some(2)
        );
    }
}

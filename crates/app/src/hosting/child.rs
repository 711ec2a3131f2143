//! Child processes of this executable. Each one is started as `marta run -` and reads
//! its request, serialized as TOML, from its standard input: the request types and
//! their defaults are the interface between a parent and its children, not the
//! command line's flags. The request's kind is its `request` key.

use crate::store::AppError;
use serde::Serialize;
use serde::de::DeserializeOwned;
use std::io::Write;
use std::path::Path;
use std::process::{Child, Command, Stdio};

/// A request that a child process runs.
pub trait Request: Serialize + DeserializeOwned {
    /// Its kind, the value of the file's `request` key.
    const KIND: &'static str;

    /// What the child is, in process lists (`ps`): its kind unless it says more.
    fn label(&self) -> String {
        Self::KIND.to_string()
    }
}

/// The request as TOML: `request = "<kind>"`, then its fields.
pub fn to_toml<R: Request>(r: &R) -> Result<String, toml::ser::Error> {
    let mut t = toml::Table::try_from(r)?;
    t.insert("request".into(), R::KIND.into());
    toml::to_string(&t)
}

/// Why a request cannot be read; each names where it came from, and keeps its cause.
#[derive(Debug, thiserror::Error)]
pub enum RequestError {
    /// The file or standard input cannot be read.
    #[error("{origin}: cannot read the request")]
    Read {
        /// The file, or standard input.
        origin: String,
        /// What the OS said.
        source: std::io::Error,
    },
    /// It is not TOML.
    #[error("{origin}")]
    Toml {
        /// The file, or standard input.
        origin: String,
        /// What `toml` said (boxed: it is large).
        source: Box<toml::de::Error>,
    },
    /// Its `request` key names no kind.
    #[error("{origin}: `request` names no request kind")]
    NoKind {
        /// The file, or standard input.
        origin: String,
    },
    /// Its fields are not a request of its kind.
    #[error("{origin}: a `{kind}` request")]
    Fields {
        /// The file, or standard input.
        origin: String,
        /// The kind it names.
        kind: &'static str,
        /// What `toml` said of the fields (boxed: it is large).
        source: Box<toml::de::Error>,
    },
}

/// A request that cannot be read is bad input: exit code 2.
impl From<RequestError> for AppError {
    fn from(e: RequestError) -> Self {
        Self::bad_input(e)
    }
}

/// A request file read: its kind and its fields.
pub struct RequestFile {
    /// The kind (`request`).
    pub kind: String,
    fields: toml::Table,
    origin: String,
}

impl RequestFile {
    /// Reads `path`, or standard input for `-`.
    pub fn read(path: &Path) -> Result<Self, RequestError> {
        let origin = if path == Path::new("-") {
            "standard input".to_string()
        } else {
            path.display().to_string()
        };
        let text = if path == Path::new("-") {
            std::io::read_to_string(std::io::stdin())
        } else {
            std::fs::read_to_string(path)
        };
        match text {
            Ok(text) => Self::parse(&text, origin),
            Err(source) => Err(RequestError::Read { origin, source }),
        }
    }

    /// Parses a request's text; `origin` names it in errors.
    pub fn parse(text: &str, origin: String) -> Result<Self, RequestError> {
        let mut fields: toml::Table = match toml::from_str(text) {
            Ok(fields) => fields,
            Err(e) => {
                return Err(RequestError::Toml {
                    origin,
                    source: Box::new(e),
                });
            }
        };
        let kind = match fields.remove("request") {
            Some(toml::Value::String(k)) => k,
            _ => return Err(RequestError::NoKind { origin }),
        };
        Ok(Self {
            kind,
            fields,
            origin,
        })
    }

    /// The request's fields, as an `R`.
    pub fn request<R: Request>(self) -> Result<R, RequestError> {
        R::deserialize(self.fields).map_err(|e| RequestError::Fields {
            origin: self.origin,
            kind: R::KIND,
            source: Box::new(e),
        })
    }
}

/// Starts `marta run - --label <label>` with `r` on its standard input; `setup` sets
/// the rest of the process (its other streams, its environment) first.
pub fn spawn<R: Request>(r: &R, setup: impl FnOnce(&mut Command)) -> std::io::Result<Child> {
    let text = to_toml(r).map_err(std::io::Error::other)?;
    let (program, prefix) = crate::hosting::marta_program()?;
    let mut c = Command::new(program);
    c.args(prefix).args(["run", "-", "--label", &r.label()]);
    setup(&mut c);
    c.stdin(Stdio::piped());
    let mut child = c.spawn()?;
    if let Some(mut stdin) = child.stdin.take() {
        // Dropping the pipe ends the child's input.
        stdin.write_all(text.as_bytes())?;
    }
    Ok(child)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::hosting::actor::{ActorRequest, ClockKind};
    use crate::store::Report;
    use marta_runtime::Actor;

    fn actor() -> ActorRequest {
        ActorRequest {
            kind: Actor::Cognition,
            run: "r1x2".into(),
            config: "runs/a/config.toml".into(),
            memory: Some("runs/a/checkpoint-3.qmem".into()),
            checkpoints: Some("runs/a".into()),
            clock: ClockKind::Free,
            period_us: 5000,
            stats: None,
        }
    }

    #[test]
    fn an_actor_request_reads_back_as_written() {
        let text = to_toml(&actor()).unwrap();
        let file = RequestFile::parse(&text, "test".into()).unwrap();
        assert_eq!(file.kind, ActorRequest::KIND);
        let back: ActorRequest = file.request().unwrap();
        assert_eq!(to_toml(&back).unwrap(), text);
    }

    #[test]
    fn a_request_without_a_kind_or_with_a_bad_field_names_its_origin() {
        let e = RequestFile::parse("kind = 1", "req.toml".into())
            .err()
            .unwrap();
        let e = Report(&e).to_string();
        assert!(e.contains("req.toml") && e.contains("`request`"), "{e}");
        let text = to_toml(&actor()).unwrap().replace("cognition", "launcher");
        let e = RequestFile::parse(&text, "req.toml".into())
            .unwrap()
            .request::<ActorRequest>()
            .err()
            .unwrap();
        let e = Report(&e).to_string();
        assert!(e.contains("req.toml") && e.contains("launcher"), "{e}");
    }
}

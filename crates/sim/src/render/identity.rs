//! The renderer backend and adapter that made a run or a recording. Vulkan (lavapipe)
//! and GL (llvmpipe) rasterise some edge pixels differently, so the backend is part of
//! a run's identity: what continues or re-simulates a run renders on the stored one,
//! and refuses when asked for another.

use super::device::pick_adapter;
use super::{BACKEND_ENV, RenderError};
use crate::config::{Backend, RenderConfig};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::sync::{Mutex, PoisonError};

/// The backend and adapter that rendered a run or a recording.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RenderIdentity {
    /// `gl` or `vulkan`, never `auto`.
    pub backend: Backend,
    /// The adapter's name, e.g. `llvmpipe (LLVM 15.0.6, 256 bits)`.
    pub adapter: String,
}

/// Why a stored identity could not be read or cannot be rendered on here.
#[derive(Debug, thiserror::Error)]
pub enum IdentityError {
    /// The stored identity is unreadable.
    #[error("{}: {reason}", path.display())]
    Invalid {
        /// The file that holds it.
        path: PathBuf,
        /// The field and what is wrong with it.
        reason: String,
    },
    /// The user asked for another backend than the stored one.
    #[error(
        "{}: it was rendered with {stored}, but {by} asks for {asked}; Vulkan and GL rasterise some edge pixels differently, so it would go on with other bits (ask for {} or auto)",
        path.display(),
        stored.backend
    )]
    Mismatch {
        /// The file that holds the identity.
        path: PathBuf,
        /// What made it.
        stored: RenderIdentity,
        /// What was asked for.
        asked: Backend,
        /// Who asked: `MARTA_BACKEND` or `render.backend`.
        by: &'static str,
    },
    /// The stored backend is not available on this machine.
    #[error(
        "{}: it was rendered with {stored}, which is not available here ({reason}); auto would render with {instead}, whose bits differ",
        path.display()
    )]
    Unavailable {
        /// The file that holds the identity.
        path: PathBuf,
        /// What made it.
        stored: RenderIdentity,
        /// Why the stored backend cannot be opened.
        reason: String,
        /// What auto picks here instead.
        instead: String,
    },
    /// `MARTA_BACKEND` is not a backend.
    #[error(transparent)]
    Env(#[from] RenderError),
}

impl std::fmt::Display for RenderIdentity {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{} ({})", self.backend, self.adapter)
    }
}

/// The backend of a wgpu adapter (the renderer's instance only enables Vulkan and GL).
fn backend_of(info: &wgpu::AdapterInfo) -> Backend {
    match info.backend {
        wgpu::Backend::Gl => Backend::Gl,
        _ => Backend::Vulkan,
    }
}

/// What `render` asks for, and who asks: the pin, `MARTA_BACKEND`, or the setting.
fn requested(render: &RenderConfig) -> Result<(Backend, &'static str), RenderError> {
    if let Some(p) = render.pin {
        return Ok((p, "the run's first stage"));
    }
    let asked = super::resolve_backend(render)?;
    let by = match std::env::var(BACKEND_ENV) {
        Ok(v) if !v.is_empty() => BACKEND_ENV,
        _ => "render.backend",
    };
    Ok((asked, by))
}

impl RenderIdentity {
    /// The identity of an adapter.
    pub fn of(info: &wgpu::AdapterInfo) -> Self {
        Self {
            backend: backend_of(info),
            adapter: info.name.clone(),
        }
    }

    /// The adapter a renderer of `render` would open here (after `MARTA_BACKEND` and
    /// the pin), without opening a device. Found once a process for each backend (see
    /// [`RenderIdentity::find`]).
    pub fn probe(render: &RenderConfig) -> Result<Self, RenderError> {
        static PROBED: Mutex<Vec<(Backend, RenderIdentity)>> = Mutex::new(Vec::new());
        let backend = super::resolve_backend(render)?;
        // Held while finding, so runs opening at once find it once. The list only ever
        // grows by whole entries, so a poisoned lock is still sound.
        let mut probed = PROBED.lock().unwrap_or_else(PoisonError::into_inner);
        if let Some((_, id)) = probed.iter().find(|(b, _)| *b == backend) {
            return Ok(id.clone());
        }
        let id = Self::find(backend)?;
        probed.push((backend, id.clone()));
        Ok(id)
    }

    /// The adapter a renderer of `backend` would open here, found afresh: it opens a
    /// graphics instance, which loads every driver on the machine.
    pub fn find(backend: Backend) -> Result<Self, RenderError> {
        Ok(Self::of(&pick_adapter(backend)?.get_info()))
    }

    /// An identity from its two fields as stored; `path` labels the errors.
    pub fn from_fields(backend: &str, adapter: &str, path: &Path) -> Result<Self, IdentityError> {
        let invalid = |reason: String| IdentityError::Invalid {
            path: path.to_path_buf(),
            reason,
        };
        let backend = match backend.parse::<Backend>() {
            Ok(Backend::Auto) => Err("`auto` is not a backend that rendered".to_string()),
            Ok(b) => Ok(b),
            Err(e) => Err(e.reason),
        }
        .map_err(|e| invalid(format!("backend `{backend}`: {e}; use vulkan or gl")))?;
        Ok(Self {
            backend,
            adapter: adapter.to_string(),
        })
    }

    /// Parses a `backend.toml`; `path` labels the errors.
    pub fn from_toml(text: &str, path: &Path) -> Result<Self, IdentityError> {
        let id: Self = toml::from_str(text).map_err(|e| IdentityError::Invalid {
            path: path.to_path_buf(),
            reason: e.to_string().trim_end().to_string(),
        })?;
        Self::from_fields(id.backend.name(), &id.adapter, path)
    }

    /// The `backend.toml` text.
    pub fn to_toml(&self) -> String {
        format!(
            "# The renderer that made this run: --resume and validate render on it, and refuse\n# another ({BACKEND_ENV} or render.backend) with exit 2.\nbackend = \"{}\"\nadapter = {}\n",
            self.backend,
            toml::Value::String(self.adapter.clone())
        )
    }

    /// The backend to render on to reproduce what this identity made (its path
    /// `path`): the stored one when `render` (after `MARTA_BACKEND`) asks for auto or
    /// for it, and it is available here; an error naming both backends otherwise.
    pub fn choose(&self, render: &RenderConfig, path: &Path) -> Result<Backend, IdentityError> {
        let (asked, by) = requested(render)?;
        decide(self, asked, by, path, |b| {
            pick_adapter(b).map(|a| Self::of(&a.get_info()).to_string())
        })
    }
}

/// [`RenderIdentity::choose`] with the adapter lookup given: `open(b)` names the
/// adapter that backend `b` opens here, or says why there is none.
fn decide(
    stored: &RenderIdentity,
    asked: Backend,
    by: &'static str,
    path: &Path,
    open: impl Fn(Backend) -> Result<String, RenderError>,
) -> Result<Backend, IdentityError> {
    if asked != Backend::Auto && asked != stored.backend {
        return Err(IdentityError::Mismatch {
            path: path.to_path_buf(),
            stored: stored.clone(),
            asked,
            by,
        });
    }
    match open(stored.backend) {
        Ok(_) => Ok(stored.backend),
        Err(e) => Err(IdentityError::Unavailable {
            path: path.to_path_buf(),
            stored: stored.clone(),
            reason: e.to_string(),
            instead: open(Backend::Auto).unwrap_or_else(|e| format!("nothing: {e}")),
        }),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn gl() -> RenderIdentity {
        RenderIdentity {
            backend: Backend::Gl,
            adapter: "llvmpipe (LLVM 15.0.6, 256 bits)".into(),
        }
    }

    fn both(b: Backend) -> Result<String, RenderError> {
        Ok(match b {
            Backend::Gl => "gl (llvmpipe)".into(),
            _ => "vulkan (lavapipe)".into(),
        })
    }

    fn vulkan_only(b: Backend) -> Result<String, RenderError> {
        match b {
            Backend::Gl => Err(RenderError::NoAdapter { tried: "gl".into() }),
            _ => Ok("vulkan (lavapipe)".into()),
        }
    }

    #[test]
    fn backend_toml_round_trips() {
        let p = Path::new("run/backend.toml");
        assert_eq!(
            RenderIdentity::from_toml(&gl().to_toml(), p).ok(),
            Some(gl())
        );
        let odd = RenderIdentity {
            backend: Backend::Vulkan,
            adapter: "a \"quoted\" name, ü\\".into(),
        };
        assert_eq!(RenderIdentity::from_toml(&odd.to_toml(), p).ok(), Some(odd));
    }

    #[test]
    fn a_bad_backend_toml_names_the_file_and_the_field() {
        let p = Path::new("run/backend.toml");
        for (text, says) in [
            ("backend = \"auto\"\nadapter = \"x\"\n", "backend `auto`"),
            ("backend = \"metal\"\nadapter = \"x\"\n", "backend"),
            ("backend = \"gl\"\n", "adapter"),
            ("backend = \"gl\"\nadapter = \"x\"\nmore = 1\n", "more"),
        ] {
            let e = RenderIdentity::from_toml(text, p).map(|_| ()).unwrap_err();
            let e = e.to_string();
            assert!(e.contains("run/backend.toml") && e.contains(says), "{e}");
        }
    }

    #[test]
    fn auto_and_the_stored_backend_render_on_it() {
        let p = Path::new("f.mcap");
        for asked in [Backend::Auto, Backend::Gl] {
            let b = decide(&gl(), asked, "render.backend", p, both).ok();
            assert_eq!(b, Some(Backend::Gl));
        }
    }

    #[test]
    fn another_backend_is_refused_naming_both_and_the_file() {
        let p = Path::new("f.mcap");
        let e = decide(&gl(), Backend::Vulkan, BACKEND_ENV, p, both).unwrap_err();
        assert!(matches!(e, IdentityError::Mismatch { .. }));
        let e = e.to_string();
        assert!(
            e.contains("f.mcap") && e.contains("rendered with gl") && e.contains("asks for vulkan"),
            "{e}"
        );
    }

    #[test]
    fn a_stored_backend_that_is_missing_is_refused_naming_both() {
        let p = Path::new("f.mcap");
        let e = decide(&gl(), Backend::Auto, "render.backend", p, vulkan_only).unwrap_err();
        assert!(matches!(e, IdentityError::Unavailable { .. }));
        let e = e.to_string();
        assert!(e.contains("gl (llvmpipe") && e.contains("vulkan"), "{e}");
    }
}

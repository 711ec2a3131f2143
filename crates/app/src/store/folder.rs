//! Who owns an output folder. A run, curriculum, study or validation takes an
//! exclusive OS lock on its folder (`<folder>/.lock`, released when the process ends,
//! however it ends), so a second run into it is refused; and a folder that already
//! holds something is refused unless the command continues it (`--resume`) or
//! replaces it (`--force`, which first moves the old one to `<folder>.old-<time>`).

use crate::store::InputError;
use crate::store::{AppError, IoContext, Result};
use nix::fcntl::{Flock, FlockArg};
use std::collections::HashMap;
use std::fs::File;
use std::io::{Read, Seek, Write};
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex, Weak};

/// The lock file inside a claimed folder.
pub const LOCK_FILE: &str = ".lock";

/// How a command may use a folder that already holds something.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Reuse {
    /// Only an absent or empty folder.
    New,
    /// Continue what it holds.
    Resume,
    /// Replace what it holds, keeping the old folder under another name.
    Force,
}

impl Reuse {
    /// `--resume` and `--force` as a [`Reuse`].
    pub fn from_flags(resume: bool, force: bool) -> Self {
        match (resume, force) {
            (true, _) => Reuse::Resume,
            (false, true) => Reuse::Force,
            (false, false) => Reuse::New,
        }
    }
}

/// An exclusive lock on a folder, held until the last clone is dropped or the
/// process ends. Claiming a folder this process already holds shares the lock.
#[derive(Debug, Clone)]
pub struct FolderLock {
    _lock: Arc<Flock<File>>,
    /// The folder.
    pub dir: PathBuf,
}

/// The locks this process holds, by folder: a second `flock` from the same process
/// through another descriptor would be refused like anybody else's.
fn held() -> &'static Mutex<HashMap<PathBuf, Weak<Flock<File>>>> {
    static HELD: std::sync::OnceLock<Mutex<HashMap<PathBuf, Weak<Flock<File>>>>> =
        std::sync::OnceLock::new();
    HELD.get_or_init(|| Mutex::new(HashMap::new()))
}

/// Locks `dir` (which exists) for this process, or says who holds it.
pub fn lock(dir: &Path) -> Result<FolderLock> {
    let key = dir.canonicalize().unwrap_or_else(|_| dir.to_path_buf());
    let mut held = held()
        .lock()
        .map_err(|_| AppError::failed("the folder locks are poisoned"))?;
    if let Some(l) = held.get(&key).and_then(Weak::upgrade) {
        return Ok(FolderLock {
            _lock: l,
            dir: dir.to_path_buf(),
        });
    }
    let path = dir.join(LOCK_FILE);
    let file = std::fs::OpenOptions::new()
        .read(true)
        .write(true)
        .create(true)
        .truncate(false)
        .open(&path)
        .map_err(|e| {
            AppError::bad_input_at(format!("cannot lock the folder {}", dir.display()), e)
        })?;
    let mut lock = match Flock::lock(file, FlockArg::LockExclusiveNonblock) {
        Ok(l) => l,
        Err((mut file, nix::errno::Errno::EWOULDBLOCK)) => {
            let mut pid = String::new();
            let _ = file.read_to_string(&mut pid);
            let owner = match pid.trim() {
                "" => "another process".to_string(),
                p => format!("pid {p}"),
            };
            return Err(
                InputError(format!("run folder {} is in use by {owner}", dir.display())).into(),
            );
        }
        Err((_, e)) => {
            return Err(AppError::bad_input_at(
                format!("cannot lock the folder {}", dir.display()),
                e,
            ));
        }
    };
    // Who holds it, for the message a second run gets.
    let mut note = || -> std::io::Result<()> {
        lock.set_len(0)?;
        lock.rewind()?;
        writeln!(lock, "{}", std::process::id())
    };
    note().at("cannot write", &path)?;
    let lock = Arc::new(lock);
    held.insert(key, Arc::downgrade(&lock));
    Ok(FolderLock {
        _lock: lock,
        dir: dir.to_path_buf(),
    })
}

/// Forgets this process's lock of `dir` (its folder was moved away).
fn forget(dir: &Path) {
    if let Ok(mut held) = held().lock() {
        held.retain(|_, l| l.strong_count() > 0);
        held.remove(&dir.canonicalize().unwrap_or_else(|_| dir.to_path_buf()));
    }
}

/// Whether `dir` holds anything but its lock file.
pub fn holds_something(dir: &Path) -> bool {
    std::fs::read_dir(dir)
        .map(|mut entries| entries.any(|e| e.map_or(true, |e| e.file_name() != LOCK_FILE)))
        .unwrap_or(false)
}

/// With `force`, [`claim`]s `dir` for replacing (its old run set aside) and holds it;
/// without, leaves the claim to the run itself.
pub fn claim_if_forced(dir: &Path, force: bool) -> Result<Option<FolderLock>> {
    Ok(if force {
        Some(claim(dir, Reuse::Force)?)
    } else {
        None
    })
}

/// Claims `dir` for a command: creates it, locks it, and applies the rule of `reuse`
/// to what it holds.
pub fn claim(dir: &Path, reuse: Reuse) -> Result<FolderLock> {
    create_folder(dir)?;
    let mut lock = self::lock(dir)?;
    if holds_something(dir) {
        match reuse {
            Reuse::Resume => {}
            Reuse::New => {
                return Err(InputError(format!(
                    "{} holds a run already; --resume continues it, --force replaces it (the old one is kept as {}.old-<time>)",
                    dir.display(),
                    dir.display()
                ))
                .into());
            }
            Reuse::Force => {
                let old = set_aside(dir)?;
                tracing::info!("moved the old run to {}", old.display());
                eprintln!("moved the old run to {}", old.display());
                create_folder(dir)?;
                // The old lock moved with its folder; this one is new.
                drop(lock);
                forget(dir);
                lock = self::lock(dir)?;
            }
        }
    }
    Ok(lock)
}

/// Moves `path` (a folder or a file) to `<path>.old-<time>`; returns the new name.
pub fn set_aside(path: &Path) -> Result<PathBuf> {
    let stamp = utc_stamp(std::time::SystemTime::now());
    let mut name = path.as_os_str().to_owned();
    name.push(format!(".old-{stamp}"));
    let mut target = PathBuf::from(&name);
    let mut k = 1;
    while target.exists() {
        k += 1;
        target = PathBuf::from(format!("{}-{k}", name.to_string_lossy()));
    }
    std::fs::rename(path, &target).map_err(|e| {
        InputError(format!(
            "cannot move {} to {}: {e}",
            path.display(),
            target.display()
        ))
    })?;
    Ok(target)
}

/// `YYYY-MM-DD` in UTC.
pub(crate) fn utc_date(t: std::time::SystemTime) -> String {
    let s = utc_stamp(t);
    format!("{}-{}-{}", &s[..4], &s[4..6], &s[6..8])
}

/// `YYYYMMDD-HHMMSS` in UTC.
fn utc_stamp(t: std::time::SystemTime) -> String {
    let secs = t
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs());
    let (days, rest) = (secs / 86_400, secs % 86_400);
    // Howard Hinnant's civil-from-days.
    let z = days as i64 + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = doy - (153 * mp + 2) / 5 + 1;
    let month = if mp < 10 { mp + 3 } else { mp - 9 };
    let year = yoe + era * 400 + i64::from(month <= 2);
    format!(
        "{year:04}{month:02}{day:02}-{:02}{:02}{:02}",
        rest / 3600,
        rest / 60 % 60,
        rest % 60
    )
}

/// Creates an output folder the user named; failing is bad input (exit 2), naming it.
pub fn create_folder(dir: &Path) -> Result<()> {
    std::fs::create_dir_all(dir).map_err(|e| {
        InputError(format!(
            "cannot create the output folder {}: {e}",
            dir.display()
        ))
        .into()
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stamps_are_utc_calendar_times() {
        let t = |s: u64| std::time::UNIX_EPOCH + std::time::Duration::from_secs(s);
        assert_eq!(utc_stamp(t(0)), "19700101-000000");
        assert_eq!(utc_stamp(t(951_782_400)), "20000229-000000");
        assert_eq!(utc_stamp(t(1_797_301_845)), "20261215-023045");
    }

    #[test]
    fn a_folder_held_by_this_process_is_shared_and_another_lock_on_it_is_refused() {
        let dir = std::env::temp_dir().join(format!("marta-folder-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let a = claim(&dir, Reuse::New).unwrap();
        let b = lock(&dir).unwrap();
        drop((a, b));
        std::fs::write(dir.join("metrics.csv"), "x").unwrap();
        let e = claim(&dir, Reuse::New).unwrap_err().to_string();
        assert!(
            e.contains("holds a run already") && e.contains("--force"),
            "{e}"
        );
        assert!(claim(&dir, Reuse::Resume).is_ok());
        let kept = claim(&dir, Reuse::Force).unwrap();
        assert!(!holds_something(&dir));
        let olds: Vec<_> = std::fs::read_dir(dir.parent().unwrap())
            .unwrap()
            .flatten()
            .filter(|e| {
                e.file_name()
                    .to_string_lossy()
                    .starts_with(&format!("marta-folder-{}.old-", std::process::id()))
            })
            .collect();
        assert_eq!(olds.len(), 1);
        assert!(olds[0].path().join("metrics.csv").exists());
        drop(kept);
        let _ = std::fs::remove_dir_all(olds[0].path());
        let _ = std::fs::remove_dir_all(&dir);
    }
}

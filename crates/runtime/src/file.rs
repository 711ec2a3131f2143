//! Files written whole: the bytes go to a temporary file beside the target, which is
//! synced and then renamed over it, so a reader sees the old file or the whole new
//! one, never half of one, and a failed write leaves the old file as it was.

use std::fs::File;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

/// Numbers the temporary files of this process, so threads writing one path at once
/// never share one.
static TEMPORARY: AtomicU64 = AtomicU64::new(0);

/// Why a file could not be written whole.
#[derive(Debug, thiserror::Error)]
#[error("cannot write {}", path.display())]
pub struct AtomicWriteError {
    /// The file that was to be written.
    pub path: PathBuf,
    /// What the OS said.
    #[source]
    pub source: std::io::Error,
}

/// A file being written under a temporary name beside its target, renamed over the
/// target by [`PartFile::finish`].
#[derive(Debug)]
pub struct PartFile {
    path: PathBuf,
    part: PathBuf,
}

impl PartFile {
    /// Creates `part`, the temporary file for `path`; it belongs beside `path`, since a
    /// rename is atomic only within one file system.
    pub fn create(path: &Path, part: PathBuf) -> Result<(Self, File), AtomicWriteError> {
        let file = File::create(&part).map_err(|e| failed(path, e))?;
        let path = path.to_path_buf();
        Ok((Self { path, part }, file))
    }

    /// The temporary file.
    pub fn part(&self) -> &Path {
        &self.part
    }

    /// The target.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Syncs `file`, its bytes written, and renames it over the target; returns the
    /// target. On failure the temporary file stays, with what it holds.
    pub fn finish(self, file: File) -> Result<PathBuf, AtomicWriteError> {
        let done = file
            .sync_all()
            .and_then(|()| std::fs::rename(&self.part, &self.path));
        done.map_err(|e| failed(&self.path, e))?;
        Ok(self.path)
    }
}

/// Writes `bytes` to `path` whole (see the module docs) through a temporary file of
/// its own ([`temp_path`]), removed if the write fails.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), AtomicWriteError> {
    let temp = temp_path(path).map_err(|e| failed(path, e))?;
    let (part, mut file) = PartFile::create(path, temp.clone())?;
    let done = match file.write_all(bytes) {
        Ok(()) => part.finish(file).map(drop),
        Err(e) => Err(failed(path, e)),
    };
    if done.is_err() {
        let _ = std::fs::remove_file(&temp);
    }
    done
}

/// A temporary file beside `path` that no other write of this process uses:
/// `.<name>.tmp<pid>-<n>`.
pub fn temp_path(path: &Path) -> std::io::Result<PathBuf> {
    let name = path.file_name().ok_or_else(|| {
        std::io::Error::new(std::io::ErrorKind::InvalidInput, "the path names no file")
    })?;
    let n = TEMPORARY.fetch_add(1, Ordering::Relaxed);
    let name = format!(".{}.tmp{}-{n}", name.to_string_lossy(), std::process::id());
    Ok(path.with_file_name(name))
}

/// The error of writing `path`.
fn failed(path: &Path, source: std::io::Error) -> AtomicWriteError {
    AtomicWriteError {
        path: path.to_path_buf(),
        source,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dir(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("marta-file-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    #[test]
    fn threads_writing_one_path_at_once_never_share_a_temporary_file() {
        let dir = dir("threads");
        let path = dir.join("same.png");
        let bodies: Vec<Vec<u8>> = (0..8u8).map(|k| vec![k; 4096]).collect();
        std::thread::scope(|s| {
            for body in &bodies {
                let path = &path;
                s.spawn(move || {
                    for _ in 0..20 {
                        write_atomic(path, body).unwrap();
                    }
                });
            }
        });
        let last = std::fs::read(&path).unwrap();
        assert!(
            bodies.contains(&last),
            "the file is one writer's whole body"
        );
        let left: Vec<_> = std::fs::read_dir(&dir).unwrap().collect();
        assert_eq!(left.len(), 1, "no temporary file is left behind");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_failed_write_leaves_what_was_there_and_no_temporary_file() {
        let dir = dir("fails");
        // A folder with a file in it stands where the file would go: the rename fails.
        let path = dir.join("memory.qmem");
        std::fs::create_dir_all(&path).unwrap();
        std::fs::write(path.join("inside"), b"kept").unwrap();
        let err = write_atomic(&path, b"new bytes").unwrap_err();
        assert_eq!(err.path, path);
        assert_eq!(err.to_string(), format!("cannot write {}", path.display()));
        assert!(
            std::error::Error::source(&err).is_some(),
            "the OS's error is kept"
        );
        assert_eq!(std::fs::read(path.join("inside")).unwrap(), b"kept");
        let left: Vec<_> = std::fs::read_dir(&dir).unwrap().collect();
        assert_eq!(left.len(), 1, "no temporary file is left behind");
        let no_name = write_atomic(Path::new("/"), b"x").unwrap_err();
        assert_eq!(no_name.source.kind(), std::io::ErrorKind::InvalidInput);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_part_file_takes_the_targets_name_only_when_finished() {
        let dir = dir("part");
        let path = dir.join("stage1-ep1.mcap");
        std::fs::write(&path, b"old").unwrap();
        let (part, mut file) = PartFile::create(&path, path.with_extension("mcap.part")).unwrap();
        file.write_all(b"streamed").unwrap();
        assert_eq!(std::fs::read(part.part()).unwrap(), b"streamed");
        assert_eq!(std::fs::read(part.path()).unwrap(), b"old");
        assert_eq!(part.finish(file).unwrap(), path);
        assert_eq!(std::fs::read(&path).unwrap(), b"streamed");
        assert!(!path.with_extension("mcap.part").exists());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}

//! Files written whole: a reader sees the old file or the new one, never half of one.

use crate::store::{Context, IoContext, Result};
use std::io::Write;
use std::path::Path;

/// Writes `bytes` to `path` atomically: a temporary file in the same folder, then a
/// rename, so a reader never sees half a file.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    let dir = path
        .parent()
        .filter(|d| !d.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let name = path
        .file_name()
        .context("a file path has a name")?
        .to_string_lossy();
    let tmp = dir.join(format!(".{name}.tmp{}", std::process::id()));
    {
        let mut f = std::fs::File::create(&tmp).at("cannot create", &tmp)?;
        f.write_all(bytes).at("cannot write", &tmp)?;
        f.sync_all().at("cannot write", &tmp)?;
    }
    std::fs::rename(&tmp, path).at("cannot write", path)
}

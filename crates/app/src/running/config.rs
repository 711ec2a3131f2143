//! `marta config check`: any config file, checked by the loader of its kind.

use crate::store::config::{ConfigError, ConfigKind, StageConfig};
use std::path::Path;

/// `marta config check`: the file, checked by the loader of its kind (with the files
/// it names), then printed with every value resolved after a header line.
pub fn check(path: &Path) -> crate::store::Result<String> {
    let text = std::fs::read_to_string(path).map_err(|error| ConfigError::Io {
        path: path.to_path_buf(),
        error,
    })?;
    let table: toml::Table = toml::from_str(&text).map_err(|source| ConfigError::Toml {
        path: path.to_path_buf(),
        source,
    })?;
    let kind = ConfigKind::of(&table);
    let resolved = match kind {
        ConfigKind::Stage => toml::to_string_pretty(&StageConfig::load(path)?)?,
        ConfigKind::Curriculum => toml::to_string_pretty(
            &crate::running::curriculum::CurriculumConfig::load(path, &[])?.0,
        )?,
        ConfigKind::Scenario => {
            toml::to_string_pretty(&crate::running::validate::check_scenario(path)?)?
        }
        ConfigKind::Study => toml::to_string_pretty(&crate::running::study::load(path)?.0)?,
    };
    Ok(format!(
        "# {}: a valid {}\n{resolved}",
        path.display(),
        kind.name()
    ))
}

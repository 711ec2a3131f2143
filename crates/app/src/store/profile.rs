//! Profiles: a named set of stage-file overrides in one file (`configs/profiles/`),
//! applied to every stage before any `--set`. The repository's profiles are built in,
//! so that a name works from any folder; a path names any other file.

use crate::store::config::{Override, OverrideError};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// The profiles built in, by name, with their text.
const BUILTIN: [(&str, &str); 1] = [(
    "authors-mechanics",
    include_str!("../../../../configs/profiles/authors-mechanics.toml"),
)];

/// A profile that cannot be used; each names the profile.
#[derive(Debug, thiserror::Error)]
pub enum ProfileError {
    /// No built-in profile has the name, and no file has the path.
    #[error("profile `{name}`: no such profile (built in: {known}) and no such file")]
    Unknown {
        /// What was asked for.
        name: String,
        /// The built-in names.
        known: String,
    },
    /// The file could not be read.
    #[error("profile {}: cannot read the file", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// The file is not a profile (bad TOML or an unknown key), with its key and line.
    #[error("profile {}: {}", .path.display(), .source.to_string().trim_end())]
    Toml {
        /// The file.
        path: PathBuf,
        /// The TOML error.
        source: toml::de::Error,
    },
    /// An override in its `[set]` cannot be used.
    #[error("profile {}: set.{source}", path.display())]
    Override {
        /// The file.
        path: PathBuf,
        /// Which override, and why.
        source: OverrideError,
    },
}

/// A profile file as written.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ProfileFile {
    /// What it is, for tables.
    #[serde(default)]
    about: String,
    /// Dotted stage-file keys and their values.
    set: toml::Table,
}

/// A profile: its name (or path), what it is, and its checked overrides.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "String", into = "String")]
pub struct Profile {
    /// The name or path it was asked for by.
    pub name: String,
    /// What it is.
    pub about: String,
    /// Its overrides, in the file's order.
    pub overrides: Vec<Override>,
}

impl Profile {
    /// The profile `name`: a built-in name, or the path of a profile file.
    pub fn parse(name: &str) -> Result<Self, ProfileError> {
        let path = PathBuf::from(name);
        let text = match BUILTIN.iter().find(|(n, _)| *n == name) {
            Some((_, text)) => text.to_string(),
            None if path.is_file() => {
                std::fs::read_to_string(&path).map_err(|source| ProfileError::Io {
                    path: path.clone(),
                    source,
                })?
            }
            None => {
                return Err(ProfileError::Unknown {
                    name: name.into(),
                    known: BUILTIN.map(|(n, _)| n).join(", "),
                });
            }
        };
        Self::from_toml(name, &text, &path)
    }

    /// The profile of TOML `text`; `path` labels the errors.
    fn from_toml(name: &str, text: &str, path: &Path) -> Result<Self, ProfileError> {
        let file: ProfileFile = toml::from_str(text).map_err(|source| ProfileError::Toml {
            path: path.into(),
            source,
        })?;
        let overrides = file
            .set
            .into_iter()
            .map(|(k, v)| Override::new(&k, v))
            .collect::<Result<Vec<_>, _>>()
            .map_err(|source| ProfileError::Override {
                path: path.into(),
                source,
            })?;
        Ok(Self {
            name: name.into(),
            about: file.about,
            overrides,
        })
    }

    /// The overrides of `profile` (none without one) followed by `set`.
    pub fn then(profile: Option<&Profile>, set: &[Override]) -> Vec<Override> {
        let mut all = profile.map_or_else(Vec::new, |p| p.overrides.clone());
        all.extend_from_slice(set);
        all
    }
}

impl TryFrom<String> for Profile {
    type Error = ProfileError;
    fn try_from(name: String) -> Result<Self, ProfileError> {
        Self::parse(&name)
    }
}

impl From<Profile> for String {
    fn from(p: Profile) -> String {
        p.name
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::store::config::StageConfig;
    use marta_cognition::{LimitRule, TopDownReward};
    use marta_vocab::Stage;

    #[test]
    fn the_authors_mechanics_profile_sets_every_mechanic_of_their_code() {
        let p = Profile::parse("authors-mechanics").unwrap();
        let three = StageConfig::builtin(Stage::Three, &p.overrides).unwrap();
        let one = StageConfig::builtin(Stage::One, &p.overrides).unwrap();
        for c in [&one, &three] {
            assert_eq!(c.cognition.limits, LimitRule::Clamp);
            assert_eq!(c.world.marta.fall_pitch, 0.6);
            assert_eq!(
                (c.cognition.penalty, c.cognition.max_steps_penalty),
                (-100.0, -100.0)
            );
            assert_eq!(c.cognition.step_reward, 1.0);
            assert_eq!(c.cognition.neck_step, 0.1);
            assert_eq!((c.cognition.alpha, c.cognition.gamma), (0.5, 0.9));
            assert_eq!(c.cognition.top_down_reward, TopDownReward::Off);
        }
        assert_eq!(three.cognition.attentional_reward, 1.0);
        assert_eq!(one.cognition.attentional_reward, 0.0, "stage 3 only");
        // A later --set wins over the profile.
        let set = [Override::parse("cognition.alpha=0.7").unwrap()];
        let c = StageConfig::builtin(Stage::Two, &Profile::then(Some(&p), &set)).unwrap();
        assert_eq!(c.cognition.alpha, 0.7);
    }

    #[test]
    fn an_unknown_profile_or_a_bad_key_is_an_error_naming_it() {
        let e = Profile::parse("nonesuch").unwrap_err().to_string();
        assert!(
            e.contains("`nonesuch`") && e.contains("authors-mechanics"),
            "{e}"
        );
        let bad = "[set]\n\"cognition.alpah\" = 0.5\n";
        let e = Profile::from_toml("x", bad, Path::new("x.toml"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("x.toml") && e.contains("cognition.alpah"), "{e}");
        let e = Profile::from_toml("x", "sett = 1\n", Path::new("x.toml"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("x.toml") && e.contains("sett"), "{e}");
    }
}

//! What to record: which episodes, which channels, how files are chunked and
//! compressed, whether a slow writer makes the run wait, and where the live view
//! listens. The `[record]` section of a stage file; none of it changes a run's bits.

use crate::channels::CHANNELS;
use marta_sim::config::InvalidValue;
use serde::{Deserialize, Serialize};

/// A `[record]` value that names no setting.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum SettingsError {
    /// An episode selection that does not read.
    #[error("`{0}`: {EPISODES_HELP}")]
    Episodes(String),
    /// An episode list with episode 0 in it.
    #[error("episodes are numbered from 1; {EPISODES_HELP}")]
    EpisodeZero,
    /// A live-view address that is not `host:port`.
    #[error("`{0}`: use host:port, e.g. 127.0.0.1:8765")]
    Address(String),
}

/// Which episodes of a run are written to files.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(try_from = "EpisodesRepr", into = "EpisodesRepr")]
pub enum Episodes {
    /// None.
    None,
    /// Every episode.
    All,
    /// The last K of the stage.
    Last(u32),
    /// Every Nth: episodes N, 2N, 3N, …
    Every(u32),
    /// These episodes.
    List(Vec<u32>),
}

/// How [`Episodes`] reads in a file: a word or a list of numbers.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(untagged)]
enum EpisodesRepr {
    Text(String),
    List(Vec<u32>),
}

impl TryFrom<EpisodesRepr> for Episodes {
    type Error = SettingsError;
    fn try_from(r: EpisodesRepr) -> Result<Self, SettingsError> {
        match r {
            EpisodesRepr::Text(t) => Episodes::parse(&t),
            EpisodesRepr::List(l) => Episodes::parse_list(l),
        }
    }
}

impl From<Episodes> for EpisodesRepr {
    fn from(e: Episodes) -> Self {
        match e {
            Episodes::List(l) => EpisodesRepr::List(l),
            other => EpisodesRepr::Text(other.to_string()),
        }
    }
}

impl std::fmt::Display for Episodes {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Episodes::None => write!(f, "none"),
            Episodes::All => write!(f, "all"),
            Episodes::Last(1) => write!(f, "last"),
            Episodes::Last(k) => write!(f, "last:{k}"),
            Episodes::Every(n) => write!(f, "every:{n}"),
            Episodes::List(l) => {
                let s: Vec<String> = l.iter().map(u32::to_string).collect();
                write!(f, "{}", s.join(","))
            }
        }
    }
}

const EPISODES_HELP: &str = "use none, all, last, last:K, every:N or a list like 1,50,200";

impl Episodes {
    /// Reads `none`, `all`, `last`, `last:K`, `every:N` or `1,5,9`.
    pub fn parse(text: &str) -> Result<Self, SettingsError> {
        let bad = || SettingsError::Episodes(text.to_string());
        let count = |v: &str| match v.parse::<u32>() {
            Ok(n) if n > 0 => Ok(n),
            _ => Err(bad()),
        };
        match text.trim() {
            "none" => Ok(Episodes::None),
            "all" => Ok(Episodes::All),
            "last" => Ok(Episodes::Last(1)),
            t => {
                if let Some(k) = t.strip_prefix("last:") {
                    Ok(Episodes::Last(count(k)?))
                } else if let Some(n) = t.strip_prefix("every:") {
                    Ok(Episodes::Every(count(n)?))
                } else {
                    let list: Result<Vec<u32>, SettingsError> =
                        t.split(',').map(|v| count(v.trim())).collect();
                    Episodes::parse_list(list?)
                }
            }
        }
    }

    fn parse_list(mut list: Vec<u32>) -> Result<Self, SettingsError> {
        if list.contains(&0) {
            return Err(SettingsError::EpisodeZero);
        }
        list.sort_unstable();
        list.dedup();
        Ok(Episodes::List(list))
    }

    /// Whether `episode` of a stage of `total` episodes is recorded.
    pub fn contains(&self, episode: u32, total: u32) -> bool {
        match self {
            Episodes::None => false,
            Episodes::All => true,
            Episodes::Last(k) => episode + k > total,
            Episodes::Every(n) => episode.is_multiple_of(*n),
            Episodes::List(l) => l.binary_search(&episode).is_ok(),
        }
    }
}

/// How chunks are compressed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Compression {
    /// Not at all.
    None,
    /// LZ4: fast.
    Lz4,
    /// Zstandard: smaller.
    Zstd,
}

impl Compression {
    /// Every choice, for benchmarks and help texts.
    pub const ALL: [Compression; 3] = [Compression::None, Compression::Lz4, Compression::Zstd];

    /// Its name in files and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Compression::None => "none",
            Compression::Lz4 => "lz4",
            Compression::Zstd => "zstd",
        }
    }

    /// The MCAP writer's option.
    pub fn to_mcap(self) -> Option<mcap::Compression> {
        match self {
            Compression::None => None,
            Compression::Lz4 => Some(mcap::Compression::Lz4),
            Compression::Zstd => Some(mcap::Compression::Zstd),
        }
    }
}

/// The `[record]` section.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RecordSettings {
    /// Which episodes go to files, `<run>/recordings/stage<N>-ep<k>.mcap`.
    pub episodes: Episodes,
    /// Channels: topic names, or prefixes ending in `/*`; `*` for every channel.
    pub channels: Vec<String>,
    /// Bytes of messages per chunk; a killed recorder loses at most its open chunk.
    pub chunk_size: u64,
    /// Chunk compression: none, lz4 or zstd.
    pub compression: Compression,
    /// When the writer falls behind: wait (false, every step recorded) or drop steps
    /// and count them (true).
    pub lossy: bool,
    /// Serve the channels live over the Foxglove WebSocket protocol at `host:port`
    /// (empty: no live view).
    pub live: String,
}

impl Default for RecordSettings {
    fn default() -> Self {
        Self {
            episodes: Episodes::Last(1),
            channels: vec!["*".into()],
            chunk_size: 1 << 20,
            compression: Compression::Zstd,
            lossy: false,
            live: String::new(),
        }
    }
}

impl RecordSettings {
    /// Range-checks every value; errors name the key under `record.`.
    pub fn validate(&self) -> Result<(), InvalidValue> {
        if !(4096..=1 << 30).contains(&self.chunk_size) {
            return Err(InvalidValue::new(
                "record.chunk_size",
                format!("{} must lie in 4096..=1073741824 bytes", self.chunk_size),
            ));
        }
        if self.channels.is_empty() {
            return Err(InvalidValue::new(
                "record.channels",
                "name at least one channel, or `*` for all",
            ));
        }
        for c in &self.channels {
            if !CHANNELS.iter().any(|t| selects(c, t)) {
                return Err(InvalidValue::new(
                    "record.channels",
                    format!(
                        "`{c}` names no channel; the channels are {}",
                        CHANNELS.join(", ")
                    ),
                ));
            }
        }
        if !self.live.is_empty() {
            live_address(&self.live)
                .map_err(|e| InvalidValue::new("record.live", e.to_string()))?;
        }
        Ok(())
    }

    /// Whether `topic` is recorded.
    pub fn records(&self, topic: &str) -> bool {
        self.channels.iter().any(|c| selects(c, topic))
    }

    /// Whether anything at all is recorded or served.
    pub fn active(&self) -> bool {
        self.episodes != Episodes::None || !self.live.is_empty()
    }
}

/// Whether the selector `c` (a name, `prefix/*` or `*`) selects `topic`.
fn selects(c: &str, topic: &str) -> bool {
    match c.strip_suffix('*') {
        Some(prefix) => topic.starts_with(prefix),
        None => c == topic,
    }
}

/// Splits `host:port`, checking the port.
pub fn live_address(addr: &str) -> Result<(String, u16), SettingsError> {
    let bad = || SettingsError::Address(addr.to_string());
    let (host, port) = addr.rsplit_once(':').ok_or_else(bad)?;
    let port = port.parse::<u16>().map_err(|_| bad())?;
    if host.is_empty() {
        return Err(bad());
    }
    Ok((host.trim_matches(['[', ']']).to_string(), port))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn episode_selections_read_back_and_select() {
        for t in ["none", "all", "last", "last:3", "every:20", "1,50,200"] {
            assert_eq!(Episodes::parse(t).map(|e| e.to_string()), Ok(t.to_string()));
        }
        let last3 = Episodes::parse("last:3").unwrap();
        assert!(!last3.contains(197, 200) && last3.contains(198, 200));
        let every = Episodes::parse("every:20").unwrap();
        assert!(every.contains(40, 200) && !every.contains(41, 200));
        assert!(Episodes::parse("every:0").is_err());
        assert!(Episodes::parse("0,4").is_err());
        assert!(
            Episodes::parse("sometimes")
                .unwrap_err()
                .to_string()
                .contains("last:K")
        );
    }

    #[test]
    fn settings_are_checked_naming_the_key() {
        let mut s = RecordSettings::default();
        assert_eq!(s.validate(), Ok(()));
        s.channels = vec!["/camera/thermal".into()];
        assert_eq!(s.validate().unwrap_err().key, "record.channels");
        s.channels = vec!["/attention/*".into()];
        assert!(s.validate().is_ok() && s.records("/attention/winner") && !s.records("/tf"));
        s.chunk_size = 10;
        assert_eq!(s.validate().unwrap_err().key, "record.chunk_size");
        s.chunk_size = 1 << 20;
        s.live = "8765".into();
        assert_eq!(s.validate().unwrap_err().key, "record.live");
    }
}

//! `metrics.csv`: one typed row per episode, written with `csv` and read with it and
//! serde, the reward's columns following `marta_vocab::Part`; and the statistics the
//! summaries use. Every transport writes its rows through [`MetricsWriter`], so the
//! files compare byte for byte.

use crate::store::InputError;
use marta_runtime::{EpisodeSummary, EpisodeTerms};
use marta_vocab::{ActionId, Emphasis, EpisodeEnd, JointLimit, Part, Stage};
use serde::{Deserialize, Deserializer};
use std::io::Write;
use std::path::{Path, PathBuf};

/// The columns before the reward's.
const HEAD: [&str; 11] = [
    "stage",
    "episode",
    "steps",
    "reward",
    "new_rows",
    "epsilon",
    "end",
    "rows_total",
    "explore",
    "exploit",
    "curious",
];

/// The columns after the first terms': the joint-limit endings, then `actions`.
const MIDDLE: [&str; 5] = ["limit", "last_action", "emphasis", "goal", "actions"];

/// The terms whose columns follow `curious`. The layout is historical: the terms
/// added since (`bonus` on) have theirs at the end, after `actions`, so that a file
/// written before a column still reads, its header a prefix of today's.
const TERMS_IN_PLACE: usize = 5;

/// The columns after the terms', in the files of the stages with a trace (stage 4):
/// the reappearances from behind a screen.
const TAIL: [&str; 1] = ["reappeared"];

/// Cells in the columns' order for a file of `stage`: `head`, the first terms' parts,
/// `middle`, the later terms' parts that the stage can pay (`part` gives a part's
/// cell), then `tail` in the stages with a trace. A stage's columns are a prefix of a
/// later stage's, so every file reads with today's header.
fn in_order<T>(
    stage: Stage,
    head: [T; 11],
    middle: [T; 5],
    part: impl Fn(Part) -> T,
    tail: [T; 1],
) -> Vec<T> {
    let (first, later): (Vec<Part>, Vec<Part>) = Part::ALL
        .into_iter()
        .filter(|p| p.term().paid_in(stage))
        .partition(|p| p.term().index() < TERMS_IN_PLACE);
    let first = first.into_iter().map(&part);
    let later = later.into_iter().map(&part);
    let tail = tail.into_iter().filter(|_| stage.has_trace());
    head.into_iter()
        .chain(first)
        .chain(middle)
        .chain(later)
        .chain(tail)
        .collect()
}

/// The columns of a `metrics.csv` of `stage`.
pub fn columns_of(stage: Stage) -> Vec<&'static str> {
    in_order(stage, HEAD, MIDDLE, Part::column, TAIL)
}

/// Every column `metrics.csv` can have (the last stage's file's).
pub fn columns() -> Vec<&'static str> {
    columns_of(Stage::LAST)
}

/// The header of the last stage's `metrics.csv`; earlier stages' are prefixes of it.
pub fn header() -> String {
    columns().join(",")
}

/// Whether `header` is today's, or that of a file written before the columns after
/// `goal` (`actions`, the later terms'): then it is a prefix of today's.
fn known_header(header: &[&str]) -> bool {
    let all = columns();
    let oldest = all
        .iter()
        .position(|c| *c == "actions")
        .unwrap_or(all.len());
    (oldest..=all.len()).contains(&header.len()) && all[..header.len()] == *header
}

/// Actions counted per episode, by id − 1.
pub const ACTIONS: usize = marta_vocab::ActionId::MAX as usize;
/// The counts an `actions` cell holds when stage 4's actions were not taken: the 17 of
/// the paper's figure (so that the files of stages 1–3 keep their bytes).
const PAPER_ACTIONS: usize = 17;

/// One episode's row.
#[derive(Debug, Clone, PartialEq, Deserialize)]
pub struct MetricsRow {
    /// The stage.
    pub stage: Stage,
    /// Episode, 1-based.
    pub episode: u32,
    /// Actions taken.
    pub steps: u32,
    /// Sum of the rewards (written in the shortest form that reads back exactly).
    pub reward: f32,
    /// New procedural-memory rows.
    pub new_rows: u32,
    /// ε of the episode (written with 4 decimals).
    pub epsilon: f32,
    /// How it ended.
    #[serde(deserialize_with = "end_from_name")]
    pub end: EpisodeEnd,
    /// Rows in the procedural memory after the episode.
    pub rows_total: usize,
    /// Share of the choices that explored (4 decimals).
    pub explore: f32,
    /// Share that exploited.
    pub exploit: f32,
    /// Share that curiosity picked.
    pub curious: f32,
    /// An episode that ended on a joint limit: the joint and side (`yaw-high`, …).
    #[serde(deserialize_with = "limit_from_name")]
    pub limit: Option<JointLimit>,
    /// The same: the last action's id.
    pub last_action: Option<u8>,
    /// The same: the emphasis in force (`none`, `color`, `distance`, `region`).
    pub emphasis: String,
    /// The same: the emphasised map's goal (`color=r/g/b`, `distance=d`, `region=r`).
    pub goal: String,
    /// Actions taken, by id − 1, as 17 counts joined by `/` (19 once stage 4's were
    /// taken); `None` in a file written before the column.
    #[serde(default, deserialize_with = "counts_from_text")]
    pub actions: Option<[u32; ACTIONS]>,
    /// The reward by part, each in its column `r_…` (shortest form); 0 in a file
    /// written before the column. Read by [`parse`], not by serde.
    #[serde(skip)]
    pub terms: EpisodeTerms,
    /// Times the Pioneer came out from behind a screen (stage 4's files; 0 before).
    #[serde(default)]
    pub reappeared: u32,
}

fn counts_text(c: &Option<[u32; ACTIONS]>) -> String {
    c.map_or(String::new(), |c| {
        let n = if c[PAPER_ACTIONS..].iter().all(|&k| k == 0) {
            PAPER_ACTIONS
        } else {
            ACTIONS
        };
        c[..n]
            .iter()
            .map(u32::to_string)
            .collect::<Vec<_>>()
            .join("/")
    })
}

fn counts_from_text<'de, D: Deserializer<'de>>(d: D) -> Result<Option<[u32; ACTIONS]>, D::Error> {
    let text = String::deserialize(d)?;
    if text.is_empty() {
        return Ok(None);
    }
    let bad = || {
        serde::de::Error::custom(format!(
            "`{text}` is not {PAPER_ACTIONS} or {ACTIONS} counts joined by /"
        ))
    };
    let counts: Vec<u32> = text
        .split('/')
        .map(str::parse)
        .collect::<Result<_, _>>()
        .map_err(|_| bad())?;
    if counts.len() != PAPER_ACTIONS && counts.len() != ACTIONS {
        return Err(bad());
    }
    let mut out = [0; ACTIONS];
    out[..counts.len()].copy_from_slice(&counts);
    Ok(Some(out))
}

fn limit_from_name<'de, D: Deserializer<'de>>(d: D) -> Result<Option<JointLimit>, D::Error> {
    let name = String::deserialize(d)?;
    if name.is_empty() {
        return Ok(None);
    }
    JointLimit::from_name(&name)
        .map(Some)
        .ok_or_else(|| serde::de::Error::custom(format!("no joint limit named `{name}`")))
}

/// The goal of the emphasised map, as written in the `goal` column.
fn goal_text(s: &EpisodeSummary) -> String {
    let marta_vocab::Goals {
        color: [r, g, b],
        distance,
        region,
    } = s.goals;
    match s.emphasis {
        None => String::new(),
        Some(Emphasis::Color) => format!("color={r:.1}/{g:.1}/{b:.1}"),
        Some(Emphasis::Distance) => format!("distance={distance:.3}"),
        Some(Emphasis::Region) => format!("region={}", region.name()),
    }
}

fn end_from_name<'de, D: Deserializer<'de>>(d: D) -> Result<EpisodeEnd, D::Error> {
    let name = String::deserialize(d)?;
    EpisodeEnd::from_name(&name)
        .ok_or_else(|| serde::de::Error::custom(format!("no episode end named `{name}`")))
}

impl MetricsRow {
    /// The row of a finished episode.
    pub fn new(stage: Stage, s: &EpisodeSummary, rows_total: usize) -> Result<Self, InputError> {
        let end = s.end.ok_or_else(|| {
            InputError(format!(
                "episode {} has not ended; it has no row",
                s.episode
            ))
        })?;
        let share = |n: u32| n as f32 / s.steps.max(1) as f32;
        let on_limit = end == EpisodeEnd::JointLimit;
        Ok(Self {
            stage,
            episode: s.episode,
            steps: s.steps,
            reward: s.reward,
            new_rows: s.new_rows,
            epsilon: s.epsilon,
            end,
            rows_total,
            explore: share(s.choices[0]),
            exploit: share(s.choices[1]),
            curious: share(s.choices[2]),
            limit: if on_limit { s.limit } else { None },
            last_action: if on_limit {
                s.last_action.map(ActionId::get)
            } else {
                None
            },
            emphasis: if on_limit {
                s.emphasis.map_or("none", Emphasis::name).into()
            } else {
                String::new()
            },
            goal: if on_limit {
                goal_text(s)
            } else {
                String::new()
            },
            actions: Some(s.actions),
            terms: s.terms,
            reappeared: s.reappeared,
        })
    }

    /// Its cells, in the columns' order: floats in the shortest form that reads back
    /// exactly, ε and the shares with 4 decimals.
    fn cells(&self) -> Vec<String> {
        let four = |v: f32| format!("{v:.4}");
        let head = [
            self.stage.number().to_string(),
            self.episode.to_string(),
            self.steps.to_string(),
            self.reward.to_string(),
            self.new_rows.to_string(),
            four(self.epsilon),
            self.end.name().to_string(),
            self.rows_total.to_string(),
            four(self.explore),
            four(self.exploit),
            four(self.curious),
        ];
        let middle = [
            self.limit.map_or("", JointLimit::name).to_string(),
            self.last_action.map_or(String::new(), |a| a.to_string()),
            self.emphasis.clone(),
            self.goal.clone(),
            counts_text(&self.actions),
        ];
        let tail = [self.reappeared.to_string()];
        in_order(
            self.stage,
            head,
            middle,
            |p| self.terms[p].to_string(),
            tail,
        )
    }

    /// The episode summary it records (the end-of-episode goal is not in the row;
    /// unknown action counts read as zero).
    pub fn summary(&self) -> EpisodeSummary {
        let count = |share: f32| (share * self.steps as f32).round() as u32;
        EpisodeSummary {
            episode: self.episode,
            steps: self.steps,
            reward: self.reward,
            new_rows: self.new_rows,
            epsilon: self.epsilon,
            end: Some(self.end),
            choices: [
                count(self.explore),
                count(self.exploit),
                count(self.curious),
            ],
            terms: self.terms,
            actions: self.actions.unwrap_or_default(),
            last_action: self.last_action.and_then(ActionId::new),
            limit: self.limit,
            reappeared: self.reappeared,
            ..EpisodeSummary::new(self.episode)
        }
    }
}

/// Appends rows to a `metrics.csv`, one flushed line per episode.
pub struct MetricsWriter<W: Write> {
    csv: csv::Writer<W>,
}

impl<W: Write> MetricsWriter<W> {
    /// A writer that appends to `out` (whose header is already there, or written with
    /// [`write_header`](Self::write_header)).
    pub fn new(out: W) -> Self {
        Self {
            csv: csv::WriterBuilder::new()
                .has_headers(false)
                .terminator(csv::Terminator::Any(b'\n'))
                .from_writer(out),
        }
    }

    /// Writes the header line of a file of `stage`.
    pub fn write_header(&mut self, stage: Stage) -> Result<(), csv::Error> {
        self.csv.write_record(columns_of(stage))?;
        Ok(self.csv.flush()?)
    }

    /// Appends one row and flushes it.
    pub fn write(&mut self, row: &MetricsRow) -> Result<(), csv::Error> {
        self.csv.write_record(row.cells())?;
        self.csv.flush()?;
        tracing::info!(
            stage = row.stage.number(),
            episode = row.episode,
            steps = row.steps,
            reward = row.reward,
            end = row.end.name(),
            "episode"
        );
        Ok(())
    }

    /// The underlying writer.
    pub fn get_ref(&self) -> &W {
        self.csv.get_ref()
    }
}

/// Why a `metrics.csv` cannot be read; each names the file, and keeps its cause.
#[derive(Debug, thiserror::Error)]
pub enum MetricsError {
    /// The file cannot be opened.
    #[error("{}", path.display())]
    Open {
        /// The file.
        path: PathBuf,
        /// What the OS said.
        source: std::io::Error,
    },
    /// Its header cannot be read.
    #[error("{}", path.display())]
    Header {
        /// The file.
        path: PathBuf,
        /// What `csv` said.
        source: csv::Error,
    },
    /// Its header is not a metrics file's.
    #[error("{}: not a marta metrics file (its header is not `{}`)", path.display(), header())]
    NotMetrics {
        /// The file.
        path: PathBuf,
    },
    /// A line is not a row.
    #[error("{}: line {line} is malformed", path.display())]
    Malformed {
        /// The file.
        path: PathBuf,
        /// Its line, from 1 (the header).
        line: usize,
        /// What is wrong with it.
        source: RowError,
    },
}

/// What is wrong with a line of a `metrics.csv`.
#[derive(Debug, thiserror::Error)]
pub enum RowError {
    /// It is not a record of the header's columns.
    #[error(transparent)]
    Csv(#[from] csv::Error),
    /// A reward part's column holds no number.
    #[error("column {column}: `{text}`")]
    Term {
        /// The column.
        column: &'static str,
        /// What it holds.
        text: String,
        /// Why it is no number.
        source: std::num::ParseFloatError,
    },
}

/// Reads every row of a `metrics.csv`; a wrong header or a malformed line is an
/// error naming the file and the line.
pub fn read(path: &Path) -> Result<Vec<MetricsRow>, MetricsError> {
    let file = std::fs::File::open(path).map_err(|source| MetricsError::Open {
        path: path.to_path_buf(),
        source,
    })?;
    parse(file, path)
}

/// Reads the rows of a `metrics.csv` from `input`; `path` only labels the errors.
pub fn parse(input: impl std::io::Read, path: &Path) -> Result<Vec<MetricsRow>, MetricsError> {
    let mut r = csv::ReaderBuilder::new()
        .has_headers(true)
        .from_reader(input);
    let headers = r
        .headers()
        .map_err(|source| MetricsError::Header {
            path: path.to_path_buf(),
            source,
        })?
        .clone();
    if !known_header(&headers.iter().collect::<Vec<_>>()) {
        return Err(MetricsError::NotMetrics {
            path: path.to_path_buf(),
        });
    }
    let at: Vec<(Part, Option<usize>)> = Part::ALL
        .into_iter()
        .map(|p| (p, headers.iter().position(|h| h == p.column())))
        .collect();
    r.records()
        .enumerate()
        .map(|(i, record)| {
            let malformed = |source: RowError| MetricsError::Malformed {
                path: path.to_path_buf(),
                line: i + 2,
                source,
            };
            let record = record.map_err(|e| malformed(e.into()))?;
            let mut row: MetricsRow = record
                .deserialize(Some(&headers))
                .map_err(|e| malformed(e.into()))?;
            row.terms = terms(&record, &at).map_err(malformed)?;
            Ok(row)
        })
        .collect()
}

/// The reward's parts of a record, each from its column (`None`: a file written
/// before it, 0).
fn terms(
    record: &csv::StringRecord,
    at: &[(Part, Option<usize>)],
) -> Result<EpisodeTerms, RowError> {
    let mut terms = EpisodeTerms::default();
    for &(p, column) in at {
        let Some(text) = column.and_then(|c| record.get(c)) else {
            continue;
        };
        terms[p] = text.parse().map_err(|source| RowError::Term {
            column: p.column(),
            text: text.to_string(),
            source,
        })?;
    }
    Ok(terms)
}

/// Mean and sample standard deviation (0 for fewer than two values).
pub fn mean_sd(v: &[f64]) -> (f64, f64) {
    let n = v.len().max(1) as f64;
    let mean = v.iter().sum::<f64>() / n;
    let var = if v.len() > 1 {
        v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0)
    } else {
        0.0
    };
    (mean, var.sqrt())
}

/// One stage's per-episode reward and steps.
#[derive(Debug, Clone)]
pub struct Curve {
    /// The stage (none for an empty file).
    pub stage: Option<marta_vocab::Stage>,
    /// Reward per episode.
    pub reward: Vec<f64>,
    /// Steps per episode.
    pub steps: Vec<f64>,
}

impl Curve {
    /// Reads a stage's `metrics.csv`.
    pub fn read(path: &Path) -> crate::store::Result<Curve> {
        let rows = read(path)?;
        Ok(Curve {
            stage: rows.first().map(|r| r.stage),
            reward: rows.iter().map(|r| f64::from(r.reward)).collect(),
            steps: rows.iter().map(|r| f64::from(r.steps)).collect(),
        })
    }
}

#[cfg(test)]
#[path = "metrics_tests.rs"]
mod tests;

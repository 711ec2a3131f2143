//! `metrics.csv`: one typed row per episode, written and read with `csv` + serde, and
//! the statistics the summaries use. Every transport writes its rows through
//! [`MetricsWriter`], so the files compare byte for byte.

use crate::InputError;
use marta_runtime::EpisodeSummary;
use marta_vocab::{EpisodeEnd, Stage};
use serde::{Deserialize, Deserializer, Serialize, Serializer};
use std::io::Write;
use std::path::Path;

/// The header of `metrics.csv`.
pub const METRICS_HEADER: &str = "stage,episode,steps,reward,new_rows,epsilon,end,rows_total";

/// One episode's row.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MetricsRow {
    /// The stage.
    pub stage: Stage,
    /// Episode, 1-based.
    pub episode: u32,
    /// Actions taken.
    pub steps: u32,
    /// Sum of the rewards (written in the shortest form that reads back exactly).
    #[serde(serialize_with = "shortest")]
    pub reward: f32,
    /// New procedural-memory rows.
    pub new_rows: u32,
    /// ε of the episode (written with 4 decimals).
    #[serde(serialize_with = "four_decimals")]
    pub epsilon: f32,
    /// How it ended.
    #[serde(serialize_with = "end_name", deserialize_with = "end_from_name")]
    pub end: EpisodeEnd,
    /// Rows in the procedural memory after the episode.
    pub rows_total: usize,
}

fn shortest<S: Serializer>(v: &f32, s: S) -> Result<S::Ok, S::Error> {
    s.collect_str(v)
}

fn four_decimals<S: Serializer>(v: &f32, s: S) -> Result<S::Ok, S::Error> {
    s.collect_str(&format_args!("{v:.4}"))
}

fn end_name<S: Serializer>(e: &EpisodeEnd, s: S) -> Result<S::Ok, S::Error> {
    s.serialize_str(e.name())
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
        Ok(Self {
            stage,
            episode: s.episode,
            steps: s.steps,
            reward: s.reward,
            new_rows: s.new_rows,
            epsilon: s.epsilon,
            end,
            rows_total,
        })
    }

    /// The episode summary it records.
    pub fn summary(&self) -> EpisodeSummary {
        EpisodeSummary {
            episode: self.episode,
            steps: self.steps,
            reward: self.reward,
            new_rows: self.new_rows,
            epsilon: self.epsilon,
            end: Some(self.end),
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

    /// Writes the header line.
    pub fn write_header(&mut self) -> Result<(), csv::Error> {
        self.csv.write_record(METRICS_HEADER.split(','))?;
        Ok(self.csv.flush()?)
    }

    /// Appends one row and flushes it.
    pub fn write(&mut self, row: &MetricsRow) -> Result<(), csv::Error> {
        self.csv.serialize(row)?;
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

/// Reads every row of a `metrics.csv`; a wrong header or a malformed line is an
/// error naming the file and the line.
pub fn read(path: &Path) -> Result<Vec<MetricsRow>, InputError> {
    let file =
        std::fs::File::open(path).map_err(|e| InputError(format!("{}: {e}", path.display())))?;
    let mut r = csv::ReaderBuilder::new()
        .has_headers(true)
        .from_reader(file);
    let header = r
        .headers()
        .map_err(|e| InputError(format!("{}: {e}", path.display())))?;
    if header.iter().collect::<Vec<_>>().join(",") != METRICS_HEADER {
        return Err(InputError(format!(
            "{}: not a marta metrics file (its header is not `{METRICS_HEADER}`)",
            path.display()
        )));
    }
    r.deserialize()
        .enumerate()
        .map(|(i, row)| {
            row.map_err(|e| {
                InputError(format!(
                    "{}: line {} is malformed: {e}",
                    path.display(),
                    i + 2
                ))
            })
        })
        .collect()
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rows_are_written_as_before_and_read_back() {
        let row = MetricsRow {
            stage: Stage::Two,
            episode: 3,
            steps: 120,
            reward: 12.0,
            new_rows: 4,
            epsilon: 0.123456,
            end: EpisodeEnd::JointLimit,
            rows_total: 99,
        };
        let mut w = MetricsWriter::new(Vec::new());
        w.write_header().unwrap();
        w.write(&row).unwrap();
        let text = String::from_utf8(w.get_ref().clone()).unwrap();
        assert_eq!(
            text,
            format!("{METRICS_HEADER}\n2,3,120,12,4,0.1235,joint-limit,99\n")
        );
        let dir = std::env::temp_dir().join(format!("marta-metrics-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("metrics.csv");
        std::fs::write(&p, &text).unwrap();
        let back = read(&p).unwrap();
        assert_eq!(back[0].summary().end, Some(EpisodeEnd::JointLimit));
        assert_eq!(back[0].reward, 12.0);
        std::fs::write(&p, format!("{METRICS_HEADER}\n2,3,x,12,4,0.1,fell,9\n")).unwrap();
        let e = read(&p).unwrap_err().to_string();
        assert!(e.contains("line 2 is malformed"), "{e}");
        std::fs::write(&p, "a,b\n").unwrap();
        assert!(
            read(&p)
                .unwrap_err()
                .to_string()
                .contains("not a marta metrics file")
        );
        let _ = std::fs::remove_dir_all(&dir);
    }
}

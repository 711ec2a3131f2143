//! `marta report <run>`: the paper's results figure (reward and steps per episode for
//! each stage, reuse against scratch, with a moving average), the actions figure (per
//! stage, the share of each action and how episodes ended, over training) and a
//! paper-style panel of one step (camera view, salience map with the winner, top-down
//! view), each pane titled.

/// The step of the panel a curriculum's figures show, and `marta report`'s default.
pub const PANEL_STEP: u32 = 60;

mod actions;
mod charts;
mod panel;

pub use actions::*;
pub use charts::*;
pub use panel::*;

use crate::presenting::viz::{self, register_font};
use crate::store::InputError;
use crate::store::config::StageConfig;
use crate::store::metrics::Curve;
use crate::store::run::seed_runs;
use crate::store::{Context, IoContext, Result};
use marta_cognition::Memory;
use marta_cognition::Mode;
use marta_runtime::messages::{Frame, Message, Salience, salience_flags};
use marta_sim::math::{Pose, Rot3, Vec3};
use marta_sim::world::pioneer_half_extents;
use plotters::prelude::*;
use std::path::{Path, PathBuf};

/// The figures of a curriculum run: `plots/results.png`, `plots/actions.png` and the
/// panel of `stage` at `step`.
pub fn figures(run: &Path, stage: marta_vocab::Stage, step: u32) -> Result<Vec<PathBuf>> {
    let first = seed_runs(run).remove(0);
    let cfg = StageConfig::load(&panel_dir(&first, stage)?.join("config.toml"))?;
    Ok(vec![
        results_figure(run)?,
        actions_figure(run)?,
        panel(run, &cfg, step)?,
    ])
}

/// `marta report`: the results figure, the validation table (when the run has none)
/// and the panel of `stage` at `step`; returns the files written.
pub fn write_all(
    run: &Path,
    stage: marta_vocab::Stage,
    step: u32,
    scenarios: &Path,
    validation_episodes: Option<u32>,
) -> Result<Vec<PathBuf>> {
    let table = run.join("validation.md");
    let first = seed_runs(run).remove(0);
    if !table.exists() {
        let verdicts =
            crate::running::validate::run(&first, scenarios, "all", validation_episodes)?;
        crate::running::validate::write_table(&table, &verdicts)?;
    }
    let mut files = figures(run, stage, step)?;
    files.insert(1, table);
    Ok(files)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::store::metrics::{ACTIONS, MetricsRow};
    use marta_runtime::EpisodeSummary;
    use marta_vocab::{EpisodeEnd, Stage};

    /// `n` episodes of 10 steps: action 2 in the first half, action 12 after; every
    /// third ends on a joint limit.
    fn rows(n: u32) -> Vec<MetricsRow> {
        (1..=n)
            .map(|e| {
                let mut s = EpisodeSummary::new(e);
                s.steps = 10;
                s.actions[if e <= n / 2 { 1 } else { 11 }] = 10;
                s.end = Some(if e % 3 == 0 {
                    EpisodeEnd::JointLimit
                } else {
                    EpisodeEnd::MaxSteps
                });
                MetricsRow::new(Stage::Three, &s, 1).unwrap()
            })
            .collect()
    }

    #[test]
    fn episodes_are_binned_over_every_seed() {
        let b = bin(&[rows(60), rows(60)]);
        // 60 episodes in bins of 3 (about 25 bins, whole episodes each).
        assert_eq!(b.size, 3);
        assert_eq!(b.episodes.len(), 20);
        assert_eq!((b.episodes[0], b.episodes[19]), ((1, 3), (58, 60)));
        let actions = b.actions.unwrap();
        assert_eq!((actions[0][1], actions[0][11]), (60, 0));
        assert_eq!((actions[19][1], actions[19][11]), (0, 60));
        // One joint limit and two max-steps per bin, for each of the two seeds.
        assert_eq!(b.ends[0], [0, 2, 0, 4]);
        let short = bin(&[rows(7)]);
        assert_eq!((short.size, short.episodes.len()), (1, 7));
    }

    #[test]
    fn rows_without_action_counts_bin_with_the_actions_unknown() {
        let mut old = rows(10);
        old[4].actions = None;
        let b = bin(&[old]);
        assert!(b.actions.is_none());
        assert_eq!(
            b.ends.iter().map(|e| e.iter().sum::<u64>()).sum::<u64>(),
            10
        );
        assert_eq!(ACTION_COLORS.len(), ACTIONS);
    }

    #[test]
    fn the_actions_figure_is_drawn_with_and_without_action_counts() {
        let run = std::env::temp_dir().join(format!("marta-actions-{}", std::process::id()));
        // A curriculum without its scratch arm.
        let cur = crate::running::curriculum::CurriculumConfig {
            scratch: false,
            ..Default::default()
        };
        std::fs::create_dir_all(&run).unwrap();
        std::fs::write(run.join("curriculum.toml"), toml::to_string(&cur).unwrap()).unwrap();
        let write = |old: bool| {
            for dir in cur.reuse_chain() {
                let d = run.join(dir);
                std::fs::create_dir_all(&d).unwrap();
                let mut w = crate::store::metrics::MetricsWriter::new(
                    std::fs::File::create(d.join("metrics.csv")).unwrap(),
                );
                w.write_header(Stage::Three).unwrap();
                for mut r in rows(40) {
                    if old {
                        r.actions = None;
                    }
                    w.write(&r).unwrap();
                }
            }
        };
        write(false);
        let p = actions_figure(&run).unwrap();
        let size = |p: &Path| {
            let d = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(p).unwrap()));
            let info = d.read_info().unwrap();
            (info.info().width, info.info().height)
        };
        // No scratch arm: three rows of panes under the legend.
        assert_eq!(size(&p), (1600, 110 + 3 * 260));
        write(true);
        assert_eq!(size(&actions_figure(&run).unwrap()), (1600, 110 + 3 * 260));
        let _ = std::fs::remove_dir_all(&run);
    }
}

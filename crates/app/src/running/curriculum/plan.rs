//! A curriculum as data: its declared stages, and the stage jobs they make, each with
//! the job it waits for and whether it starts from that job's memory. The shared
//! stages run once; after them, the reuse arm carries each stage's memory into the
//! stage that declares it reuses it, and the scratch arm starts each stage with an
//! empty memory. The per-run executor (`stages.rs`) and the batched one
//! (`running::batch`) both run this plan.

use crate::store::InputError;
use serde::{Deserialize, Serialize};
use std::path::PathBuf;

/// Which arm of the curriculum a stage belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Arm {
    /// A stage both arms share, trained once.
    Both,
    /// Each stage starts from the memory of the stage it reuses.
    Reuse,
    /// Each stage starts with an empty memory (the ablation).
    Scratch,
}

impl Arm {
    /// Its name in folders, summaries and figures.
    pub fn name(self) -> &'static str {
        match self {
            Arm::Both => "both",
            Arm::Reuse => "reuse",
            Arm::Scratch => "scratch",
        }
    }
}

impl std::fmt::Display for Arm {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// One stage as the curriculum file declares it.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StageEntry {
    /// Its name: its folder when the arms share it, else `<arm>-<name>`.
    pub name: String,
    /// Its stage file, relative to the curriculum file.
    pub file: PathBuf,
    /// The stage whose memory it starts from in the reuse arm.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reuses: Option<String>,
    /// The arms it is trained in; none: the arms share it, and it is trained once.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub arms: Vec<Arm>,
}

impl StageEntry {
    /// Whether the arms share it.
    pub fn shared(&self) -> bool {
        self.arms.is_empty()
    }

    /// Its folder in `arm`, inside the curriculum's folder.
    pub fn dir(&self, arm: Arm) -> String {
        match arm {
            Arm::Both => self.name.clone(),
            arm => format!("{}-{}", arm.name(), self.name),
        }
    }
}

/// One stage folder of a run: its name, arm and stage.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct StageFolder {
    /// The folder's name inside the run.
    pub dir: String,
    /// Its arm.
    pub arm: Arm,
    /// The stage's name.
    pub stage: String,
}

/// The folders of `entries` in table order: the shared stages, then each arm's.
pub fn folders(entries: &[StageEntry], scratch: bool) -> Vec<StageFolder> {
    Plan::new(entries, scratch, Part::All)
        .jobs
        .iter()
        .map(|j| StageFolder {
            dir: entries[j.stage].dir(j.arm),
            arm: j.arm,
            stage: entries[j.stage].name.clone(),
        })
        .collect()
}

/// One stage of one arm.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct StageJob {
    /// Its arm.
    pub arm: Arm,
    /// Its stage: the index of its entry in the curriculum.
    pub stage: usize,
    /// The job that must finish first (its index in the plan).
    pub after: Option<usize>,
    /// Whether it starts from the memory of [`after`](Self::after) (else empty).
    pub reuses: bool,
}

/// Which part of a curriculum to run: all of it, or one task of it (the shared
/// stages, or one arm once they are in the folder), as a cluster runs it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Part {
    /// The shared stages, then both arms, then the summary.
    #[default]
    All,
    /// The shared stages only.
    First,
    /// The reuse arm, from the shared stages' memories.
    Reuse,
    /// The scratch arm.
    Scratch,
}

impl std::str::FromStr for Part {
    type Err = InputError;
    fn from_str(s: &str) -> Result<Self, InputError> {
        match s {
            "all" => Ok(Part::All),
            "first" => Ok(Part::First),
            "reuse" => Ok(Part::Reuse),
            "scratch" => Ok(Part::Scratch),
            _ => Err(InputError(format!(
                "part `{s}`: use all, first, reuse or scratch"
            ))),
        }
    }
}

/// The stage jobs of a curriculum, each after the jobs it waits for.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Plan {
    /// The jobs; the shared stages come first.
    pub jobs: Vec<StageJob>,
}

impl Plan {
    /// The plan of `part` of `entries`; `scratch` adds the ablation arm to the whole
    /// curriculum. The entries are checked (`CurriculumConfig::check`) before.
    pub fn new(entries: &[StageEntry], scratch: bool, part: Part) -> Self {
        let arms: &[Arm] = match part {
            Part::All if scratch => &[Arm::Reuse, Arm::Scratch],
            Part::All | Part::Reuse => &[Arm::Reuse],
            Part::Scratch => &[Arm::Scratch],
            Part::First => &[],
        };
        let mut jobs: Vec<StageJob> = Vec::new();
        let find = |jobs: &[StageJob], arm: Arm, name: &str| {
            jobs.iter().rposition(|j| {
                entries[j.stage].name == name && (j.arm == arm || j.arm == Arm::Both)
            })
        };
        for (k, e) in entries.iter().enumerate().filter(|(_, e)| e.shared()) {
            let after = e.reuses.as_deref().and_then(|n| find(&jobs, Arm::Both, n));
            jobs.push(StageJob {
                arm: Arm::Both,
                stage: k,
                after,
                reuses: after.is_some(),
            });
        }
        let shared = jobs.len();
        for &arm in arms {
            let mut before = shared.checked_sub(1);
            for (k, e) in entries
                .iter()
                .enumerate()
                .filter(|(_, e)| e.arms.contains(&arm))
            {
                let reused = match (arm, e.reuses.as_deref()) {
                    (Arm::Reuse, Some(n)) => find(&jobs, arm, n),
                    _ => None,
                };
                jobs.push(StageJob {
                    arm,
                    stage: k,
                    after: reused.or(before),
                    reuses: reused.is_some(),
                });
                before = Some(jobs.len() - 1);
            }
        }
        Self { jobs }
    }

    /// The arms after the shared stages, in order.
    pub fn arms(&self) -> Vec<Arm> {
        let mut arms: Vec<Arm> = self.jobs.iter().map(|j| j.arm).collect();
        arms.retain(|&a| a != Arm::Both);
        arms.dedup();
        arms
    }

    /// The jobs of `arm`, in the order they run.
    pub fn chain(&self, arm: Arm) -> Vec<usize> {
        (0..self.jobs.len())
            .filter(|&k| self.jobs[k].arm == arm)
            .collect()
    }

    /// The jobs in waves: each wave's jobs wait only for jobs of earlier waves, so
    /// the jobs of one wave can train together.
    pub fn waves(&self) -> Vec<Vec<usize>> {
        let mut depth = vec![0usize; self.jobs.len()];
        for (k, j) in self.jobs.iter().enumerate() {
            // A job comes after the one it waits for.
            depth[k] = j.after.map_or(0, |a| depth[a] + 1);
        }
        let deepest = depth.iter().copied().max().unwrap_or(0);
        (0..=deepest)
            .map(|d| (0..self.jobs.len()).filter(|&k| depth[k] == d).collect())
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn paper() -> Vec<StageEntry> {
        crate::running::curriculum::CurriculumConfig::default().stages
    }

    #[test]
    fn the_whole_plan_is_stage_1_then_both_arms() {
        let p = Plan::new(&paper(), true, Part::All);
        let got: Vec<(Arm, usize, Option<usize>, bool)> = p
            .jobs
            .iter()
            .map(|j| (j.arm, j.stage, j.after, j.reuses))
            .collect();
        assert_eq!(
            got,
            [
                (Arm::Both, 0, None, false),
                (Arm::Reuse, 1, Some(0), true),
                (Arm::Reuse, 2, Some(1), true),
                (Arm::Scratch, 1, Some(0), false),
                (Arm::Scratch, 2, Some(3), false),
            ]
        );
        assert_eq!(p.waves(), [vec![0], vec![1, 3], vec![2, 4]]);
        assert_eq!(p.arms(), [Arm::Reuse, Arm::Scratch]);
        assert_eq!(p.chain(Arm::Scratch), [3, 4]);
    }

    #[test]
    fn a_part_plans_only_its_arm() {
        let e = paper();
        assert_eq!(Plan::new(&e, true, Part::First).jobs.len(), 1);
        assert_eq!(Plan::new(&e, false, Part::All).arms(), [Arm::Reuse]);
        let scratch = Plan::new(&e, true, Part::Scratch);
        assert_eq!(scratch.arms(), [Arm::Scratch]);
        assert!(scratch.jobs.iter().all(|j| !j.reuses));
    }

    #[test]
    fn the_paper_s_folders_are_its_stage_names_by_arm() {
        let dirs: Vec<String> = folders(&paper(), true).into_iter().map(|f| f.dir).collect();
        assert_eq!(
            dirs,
            [
                "stage1",
                "reuse-stage2",
                "reuse-stage3",
                "scratch-stage2",
                "scratch-stage3"
            ]
        );
    }

    #[test]
    fn a_fourth_stage_reusing_the_third_follows_it_in_both_arms() {
        let mut e = paper();
        let mut four = e[2].clone();
        four.name = "stage4".into();
        four.reuses = Some("stage3".into());
        e.push(four);
        let p = Plan::new(&e, true, Part::All);
        let reuse4 = p
            .jobs
            .iter()
            .position(|j| j.arm == Arm::Reuse && j.stage == 3)
            .unwrap();
        assert_eq!(p.jobs[reuse4].after, Some(2));
        assert!(p.jobs[reuse4].reuses);
        let scratch4 = p
            .jobs
            .iter()
            .position(|j| j.arm == Arm::Scratch && j.stage == 3)
            .unwrap();
        assert!(!p.jobs[scratch4].reuses);
        assert_eq!(p.waves().len(), 4);
    }
}

//! A curriculum as data: its stage jobs, each with the job it waits for and whether
//! it starts from that job's memory. Stage 1 is shared; after it, the reuse arm
//! carries each stage's memory into the next, and the scratch arm starts each stage
//! with an empty memory. The per-run executor (`stages.rs`) and the batched one
//! (`running::batch`) both run this plan.

use crate::store::InputError;
use marta_vocab::Stage;

/// Which arm of the curriculum a stage belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Arm {
    /// Stage 1, which both arms share.
    Both,
    /// Each stage starts from the memory of the stage before.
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

    /// The folder of `stage` in this arm, inside the curriculum's folder.
    pub fn dir(self, stage: Stage) -> String {
        match self {
            Arm::Both => format!("stage{stage}"),
            arm => format!("{}-stage{stage}", arm.name()),
        }
    }
}

impl std::fmt::Display for Arm {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// One stage of one arm.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct StageJob {
    /// Its arm.
    pub arm: Arm,
    /// Its stage.
    pub stage: Stage,
    /// The job that must finish first (its index in the plan).
    pub after: Option<usize>,
    /// Whether it starts from the memory of [`after`](Self::after) (else empty).
    pub reuses: bool,
}

/// Which part of a curriculum to run: all of it, or one task of it (stage 1, or one
/// arm once stage 1 is in the folder), as a cluster runs it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Part {
    /// Stage 1, then both arms, then the summary.
    #[default]
    All,
    /// Stage 1 only.
    First,
    /// Stages 2 and 3 from stage 1's memory.
    Reuse,
    /// Stages 2 and 3 from scratch.
    Scratch,
}

impl std::str::FromStr for Part {
    type Err = InputError;
    fn from_str(s: &str) -> Result<Self, InputError> {
        match s {
            "all" => Ok(Part::All),
            "stage1" => Ok(Part::First),
            "reuse" => Ok(Part::Reuse),
            "scratch" => Ok(Part::Scratch),
            _ => Err(InputError(format!(
                "part `{s}`: use all, stage1, reuse or scratch"
            ))),
        }
    }
}

/// The stage jobs of a curriculum, each after the jobs it waits for.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Plan {
    /// The jobs; stage 1 is the first.
    pub jobs: Vec<StageJob>,
}

impl Plan {
    /// The plan of `part`; `scratch` adds the ablation arm to the whole curriculum.
    pub fn new(scratch: bool, part: Part) -> Self {
        let arms: &[Arm] = match part {
            Part::All if scratch => &[Arm::Reuse, Arm::Scratch],
            Part::All | Part::Reuse => &[Arm::Reuse],
            Part::Scratch => &[Arm::Scratch],
            Part::First => &[],
        };
        let mut jobs = vec![StageJob {
            arm: Arm::Both,
            stage: Stage::One,
            after: None,
            reuses: false,
        }];
        for &arm in arms {
            let mut before = 0;
            for stage in [Stage::Two, Stage::Three] {
                jobs.push(StageJob {
                    arm,
                    stage,
                    after: Some(before),
                    reuses: arm == Arm::Reuse,
                });
                before = jobs.len() - 1;
            }
        }
        Self { jobs }
    }

    /// The arms after stage 1, in order.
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

/// The stage folders of a curriculum run, in table order, with their arm and stage.
pub const STAGE_DIRS: [(&str, Arm, Stage); 5] = [
    ("stage1", Arm::Both, Stage::One),
    ("reuse-stage2", Arm::Reuse, Stage::Two),
    ("reuse-stage3", Arm::Reuse, Stage::Three),
    ("scratch-stage2", Arm::Scratch, Stage::Two),
    ("scratch-stage3", Arm::Scratch, Stage::Three),
];

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_whole_plan_is_stage_1_then_both_arms() {
        let p = Plan::new(true, Part::All);
        let got: Vec<(Arm, Stage, Option<usize>, bool)> = p
            .jobs
            .iter()
            .map(|j| (j.arm, j.stage, j.after, j.reuses))
            .collect();
        assert_eq!(
            got,
            [
                (Arm::Both, Stage::One, None, false),
                (Arm::Reuse, Stage::Two, Some(0), true),
                (Arm::Reuse, Stage::Three, Some(1), true),
                (Arm::Scratch, Stage::Two, Some(0), false),
                (Arm::Scratch, Stage::Three, Some(3), false),
            ]
        );
        assert_eq!(p.waves(), [vec![0], vec![1, 3], vec![2, 4]]);
        assert_eq!(p.arms(), [Arm::Reuse, Arm::Scratch]);
        assert_eq!(p.chain(Arm::Scratch), [3, 4]);
    }

    #[test]
    fn a_part_plans_only_its_arm() {
        assert_eq!(Plan::new(true, Part::First).jobs.len(), 1);
        assert_eq!(Plan::new(false, Part::All).arms(), [Arm::Reuse]);
        let scratch = Plan::new(true, Part::Scratch);
        assert_eq!(scratch.arms(), [Arm::Scratch]);
        assert!(scratch.jobs.iter().all(|j| !j.reuses));
    }

    #[test]
    fn every_job_has_the_folder_the_table_names() {
        let p = Plan::new(true, Part::All);
        for (j, (dir, arm, stage)) in p.jobs.iter().zip(STAGE_DIRS) {
            assert_eq!((j.arm, j.stage), (arm, stage));
            assert_eq!(j.arm.dir(j.stage), dir);
        }
    }
}

//! The curriculum's wall time with each learner, side by side.

use super::{bench_dir, median, spread, spread_to, steps_of};
use crate::store::Result;

/// Wall time of the default curriculum (`configs/curriculum.toml`, both arms, in this
/// process) with each learner of the registry, `episodes` per stage, the learners in
/// turn within each of `rounds` rounds; prints the medians and their ratio to the
/// default's (the table's).
pub fn learners(rounds: usize, episodes: u32) -> Result<()> {
    let file = std::path::Path::new("configs/curriculum.toml");
    println!(
        "learners: the curriculum of {} with {episodes} episodes per stage, inproc, median of {rounds}",
        file.display()
    );
    let names: Vec<&str> = marta_cognition::LearnerKind::all()
        .map(marta_cognition::LearnerKind::name)
        .collect();
    let mut walls: Vec<Vec<f64>> = vec![Vec::new(); names.len()];
    let mut steps: Vec<Vec<f64>> = vec![Vec::new(); names.len()];
    for round in 0..rounds {
        for (k, learner) in names.iter().enumerate() {
            let set = [crate::store::config::Override::parse(&format!(
                "cognition.learner=\"{learner}\""
            ))?];
            let (mut cfg, mut stages) =
                crate::running::curriculum::CurriculumConfig::load(file, &set)?;
            for s in &mut stages {
                s.training.episodes = episodes;
            }
            cfg.out = bench_dir(&format!("learners-{learner}-{round}"));
            cfg.transport = crate::hosting::agent::Transport::Inproc;
            let t = std::time::Instant::now();
            let (results, _) = crate::running::curriculum::run(&cfg, &stages, false)?;
            walls[k].push(t.elapsed().as_secs_f64());
            steps[k].push(steps_of(results.iter().map(|r| &r.outcome)) as f64);
            let _ = std::fs::remove_dir_all(&cfg.out);
        }
    }
    let med: Vec<f64> = walls.iter_mut().map(|w| median(w)).collect();
    for (k, learner) in names.iter().enumerate() {
        // The learners' episodes end at different steps, so the steps are shown too.
        let mut per_step: Vec<f64> = walls[k]
            .iter()
            .zip(&steps[k])
            .map(|(w, n)| 1e6 * w / n.max(1.0))
            .collect();
        println!(
            "learners  {learner:<8} {:>7.1} s per curriculum  ({:.2}× the {})  runs {} s  steps {}  {:.0} µs of wall time a step (median)",
            med[k],
            med[k] / med[0],
            names[0],
            spread_to(&walls[k], 1),
            spread(&steps[k]),
            median(&mut per_step)
        );
    }
    Ok(())
}

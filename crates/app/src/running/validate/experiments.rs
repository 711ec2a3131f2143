//! Running the experiments: the memory to test, each policy's episodes, and the verdicts of a scenario folder.

use super::*;

/// The memory to test for `stage`, from a run folder (a curriculum's or a stage's) or
/// a memory file.
pub fn memory_for(source: &Path, stage: Stage) -> Result<Option<PathBuf>> {
    if source.is_file() {
        let m = Memory::load(source).map_err(crate::store::AppError::bad_input)?;
        return Ok((m.stage() == stage).then(|| source.to_path_buf()));
    }
    if !source.is_dir() {
        return Err(InputError(format!(
            "{}: neither a run folder nor a memory file",
            source.display()
        ))
        .into());
    }
    // A curriculum's: the first stage of its reuse chain that trained one of `stage`.
    let chain = crate::running::curriculum::CurriculumConfig::of_run(source)
        .map(|c| c.reuse_chain())
        .unwrap_or_default();
    Ok(chain
        .iter()
        .map(|d| source.join(d))
        .chain([source.to_path_buf()])
        .map(|d| crate::store::run::memory_path(&d, stage))
        .find(|p| p.exists()))
}

/// The stage's configuration as validation runs it: the seed of the run, mixed, so that
/// the episodes are not the training episodes, and the same for every policy.
pub(super) fn validation_config(stage: &StageConfig) -> StageConfig {
    let mut cfg = stage.clone();
    cfg.training.seed ^= 0xA11D;
    cfg
}

/// Half the field of view of `cfg`'s camera, radians (the smaller of the two axes).
pub fn half_fov(cfg: &StageConfig) -> f64 {
    let vertical = f64::from(cfg.camera.fov_deg).to_radians();
    let aspect = f64::from(cfg.camera.width) / f64::from(cfg.camera.height);
    let horizontal = 2.0 * ((vertical / 2.0).tan() * aspect).atan();
    vertical.min(horizontal) / 2.0
}

/// Runs `scenario`'s episodes with `policy` (`memory` for the learned and earlier
/// memories, in test mode).
pub fn run_policy(
    scenario: &Scenario,
    stage: &StageConfig,
    policy: Policy,
    memory: Option<&Path>,
) -> Result<Sample> {
    let cfg = validation_config(stage);
    if policy == Policy::Still || policy.aim().is_some() {
        return run_scripted(scenario, &cfg, policy);
    }
    let half = half_fov(&cfg);
    let mut episodes = Vec::with_capacity(scenario.episodes as usize);
    let (m, mode) = match (policy, memory) {
        (Policy::Random, _) => (crate::hosting::agent::empty_memory(&cfg), Mode::Random),
        (_, Some(p)) => (
            Memory::load_for_stage(p, cfg.stage).map_err(crate::store::AppError::bad_input)?,
            Mode::Test,
        ),
        (_, None) => {
            return Err(InputError(format!("{}: no memory to test", policy.label())).into());
        }
    };
    // The memory under test decides the learner, whatever the stage file says.
    let mut cfg = cfg;
    cfg.cognition.learner = m.kind();
    let mut lockstep = crate::hosting::agent::inproc_agent(&cfg, m, mode)?;
    for episode in 1..=scenario.episodes {
        let mut t = Tracker::new(half);
        let mut bad = None;
        let seed = crate::hosting::agent::world_seed(&cfg, episode);
        lockstep.run_episode(episode, seed, |log, frame, sal| {
            if bad.is_some() {
                return;
            }
            let r = log.terms();
            let seen = Seen {
                reappeared: log.reappeared(),
                hidden: log.hidden(),
            };
            t.judged(log.header.step, &r, seen);
            if let Some(a) = u8::try_from(log.action).ok().and_then(ActionId::new) {
                t.took(a);
            }
            if log.end != 0 {
                t.ended(log.end().ok().flatten());
            }
            if log.end == 0
                && let Err(e) = t.act(frame, sal, Some(log.new_row != 0))
            {
                bad = Some(e);
            }
        })?;
        if let Some(e) = bad {
            return Err(e.into());
        }
        episodes.push(t.finish());
    }
    Ok(Sample { policy, episodes })
}

/// Runs `scenario`'s episodes with a scripted policy (the still reference or a
/// control) through the environment, on `cfg` (already the validation's).
fn run_scripted(scenario: &Scenario, cfg: &StageConfig, policy: Policy) -> Result<Sample> {
    let half = half_fov(cfg);
    let mut control = policy.aim().map(|aim| Control::new(aim, cfg));
    let mut env = crate::running::env::Env::new(cfg)?;
    let mut episodes = Vec::with_capacity(scenario.episodes as usize);
    for episode in 1..=scenario.episodes {
        let mut t = Tracker::new(half);
        if let Some(c) = control.as_mut() {
            c.begin();
        }
        let mut j = env.reset(Some(episode))?;
        loop {
            let seen = Seen {
                reappeared: j.reappeared,
                hidden: j.sighting.hidden,
            };
            t.judged(j.step, &j.terms, seen);
            if j.end.is_some() {
                t.ended(j.end);
                break;
            }
            t.act(env.frame(), env.salience(), None)?;
            let view = View::of(env.frame());
            let action = control
                .as_mut()
                .map_or(ActionId::STAY, |c| c.decide(&view, env.task().fovea()));
            t.took(action);
            j = env.step(action)?;
            if control.is_some() && env.body().limit != 0 {
                return Err(crate::store::AppError::Failed(format!(
                    "the {} asked for a joint target beyond a limit at step {} of episode {episode}",
                    policy.name(),
                    j.step
                )));
            }
        }
        episodes.push(t.finish());
    }
    Ok(Sample { policy, episodes })
}

/// Runs one experiment: the learned memory, the random policy, the still reference,
/// the two controls and the earlier memories its criteria name (found in `source`, a
/// run folder).
pub fn run_experiment(
    scenario: Scenario,
    stage: &StageConfig,
    memory: &Path,
    source: &Path,
) -> Result<Verdict> {
    let learned = run_policy(&scenario, stage, Policy::Learned, Some(memory))?;
    let mut others = vec![
        run_policy(&scenario, stage, Policy::Random, None)?,
        run_policy(&scenario, stage, Policy::Still, None)?,
        run_policy(&scenario, stage, Policy::Tracker, None)?,
        run_policy(&scenario, stage, Policy::Averter, None)?,
    ];
    let mut earlier: Vec<Stage> = scenario
        .judge
        .iter()
        .flat_map(|c| &c.against)
        .filter_map(|b| match b.policy() {
            Policy::Earlier(s) => Some(s),
            _ => None,
        })
        .collect();
    earlier.sort();
    earlier.dedup();
    for s in earlier {
        match memory_for(source, s)? {
            Some(p) => others.push(run_policy(&scenario, stage, Policy::Earlier(s), Some(&p))?),
            None => tracing::warn!(
                experiment = %scenario.experiment,
                stage = s.number(),
                "no memory of this earlier stage to compare with; its comparison fails"
            ),
        }
    }
    Ok(Verdict::judge(scenario, learned, others))
}

/// Runs the experiments in `dir` whose names match `which` (`all`, one name such as
/// `1A`, or names joined by commas, `4A,4B`).
pub fn run(source: &Path, dir: &Path, which: &str, episodes: Option<u32>) -> Result<Vec<Verdict>> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .at("cannot read the scenario folder", dir)?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    files.sort();
    if episodes == Some(0) {
        return Err(InputError("--episodes 0: use at least 1".into()).into());
    }
    let mut verdicts = Vec::new();
    let mut matched = false;
    for f in files {
        let (scenario, named) = load_scenario(&f, None)?;
        let named_here = which
            .split(',')
            .any(|w| scenario.experiment.eq_ignore_ascii_case(w.trim()));
        if which != "all" && !named_here {
            continue;
        }
        matched = true;
        let Some(memory) = memory_for(source, named.stage)? else {
            tracing::warn!(experiment = %scenario.experiment, stage = named.stage.number(), "no memory for this stage; skipped");
            continue;
        };
        // A run folder's memory is tested under the settings it was trained with.
        let own = memory
            .parent()
            .map(|d| d.join("config.toml"))
            .filter(|p| source.is_dir() && p.exists());
        let (mut scenario, mut stage) = load_scenario(&f, own.as_deref())?;
        // Rendered on the backend that trained the memory (refused for another).
        if let Some(run) = memory.parent() {
            crate::store::run::pin_to_stored(&mut stage, run)?;
        }
        if let Some(e) = episodes {
            scenario.episodes = e;
            stage.training.episodes = e;
        }
        let v = run_experiment(scenario, &stage, &memory, source)?;
        tracing::info!(experiment = %v.scenario.experiment, pass = v.pass, "validated");
        verdicts.push(v);
    }
    if !matched {
        return Err(InputError(format!("no experiment `{which}` in {}", dir.display())).into());
    }
    Ok(verdicts)
}

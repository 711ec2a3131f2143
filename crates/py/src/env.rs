//! The environment and the learner from Python: `marta._core.StageWorld` steps the
//! simulator, attention and the task in process (the GIL released while it steps);
//! `marta._core.Learner` is the paper's learner. `marta.Env` (a Gymnasium environment)
//! and `marta.Agent` wrap them.

use crate::entry::{SetArg, exception, settings};
use marta_app::running::env::Env as World;
use marta_app::store::config::StageConfig;
use marta_cognition::Memory;
use marta_cognition::episode_seed;
use marta_cognition::{Act, ActionId, Agent as CognitionAgent, EpisodeEnd, Mode, RewardTerms};
use marta_runtime::messages::salience_flags;
use marta_vocab::{Emphasis, JointLimit, Judge, Stage, Term};
use numpy::{PyArray1, PyArrayMethods, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::exceptions::{PyFileNotFoundError, PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::path::PathBuf;

/// A stage configuration from a stage number (the built-in file) or a path, with
/// overrides.
pub fn stage_config(
    source: &Bound<'_, PyAny>,
    set: &[marta_app::store::config::Override],
) -> PyResult<StageConfig> {
    if source.is_instance_of::<pyo3::types::PyBool>() {
        return Err(PyTypeError::new_err(
            "the stage must be 1, 2 or 3, or a path to a stage file",
        ));
    }
    if let Ok(n) = source.extract::<i64>() {
        let stage = u8::try_from(n)
            .ok()
            .and_then(|n| Stage::try_from(n).ok())
            .ok_or_else(|| PyValueError::new_err(format!("stage {n}: use 1, 2 or 3")))?;
        return StageConfig::builtin(stage, set).map_err(|e| PyValueError::new_err(e.to_string()));
    }
    let path: PathBuf = source.extract().map_err(|_| {
        PyTypeError::new_err("the stage must be 1, 2 or 3, or a path to a stage file")
    })?;
    if !path.exists() {
        return Err(PyFileNotFoundError::new_err(format!(
            "{}: no such file",
            path.display()
        )));
    }
    StageConfig::load_with(&path, set).map_err(|e| PyValueError::new_err(e.to_string()))
}

/// An action of `stage` from a Python integer (0-based).
fn action_of(stage: Stage, action: &Bound<'_, PyAny>) -> PyResult<ActionId> {
    let k: i64 = action
        .extract()
        .map_err(|_| PyTypeError::new_err("the action must be an integer"))?;
    action_id(stage, k).map_err(|e| PyValueError::new_err(e.to_string()))
}

/// An action index that is not one of its stage's actions.
#[derive(Debug, thiserror::Error)]
#[error("action {index} is out of range: stage {stage} has actions 0..{}", stage.actions() - 1)]
pub struct ActionOutOfRange {
    /// The index asked for.
    pub index: i64,
    /// The stage.
    pub stage: Stage,
}

/// An action of `stage` from a 0-based index (action k is the paper's id k + 1).
pub fn action_id(stage: Stage, k: i64) -> Result<ActionId, ActionOutOfRange> {
    let out_of_range = || ActionOutOfRange { index: k, stage };
    if !(0..stage.actions() as i64).contains(&k) {
        return Err(out_of_range());
    }
    ActionId::from_index(k as usize).ok_or_else(out_of_range)
}

/// The simulator, attention and the task of one stage, stepped in process.
#[pyclass(module = "marta._core")]
pub struct StageWorld {
    world: World,
    far: f32,
    images: bool,
}

#[pymethods]
impl StageWorld {
    /// `stage`: 1–3 (the built-in configuration) or a stage file; `set`: overrides;
    /// `far`: the depth that stands for "nothing hit"; `images`: whether observations
    /// carry `rgb` and `depth`.
    #[new]
    #[pyo3(signature = (stage, *, seed = None, set = None, far = None, images = true, profile = None))]
    fn new(
        stage: &Bound<'_, PyAny>,
        seed: Option<u64>,
        set: Option<SetArg<'_>>,
        far: Option<f32>,
        images: bool,
        profile: Option<&str>,
    ) -> PyResult<Self> {
        let mut cfg = stage_config(stage, &settings(set, profile, None)?)?;
        if let Some(s) = seed {
            cfg.training.seed = s;
        }
        let far = far.unwrap_or(cfg.camera.far);
        if !(far.is_finite() && far > 0.0) {
            return Err(PyValueError::new_err(format!(
                "far = {far}: must be a positive number of metres"
            )));
        }
        let world = World::new(&cfg).map_err(|e| exception(&e))?;
        Ok(Self { world, far, images })
    }

    /// The stage, 1–3.
    #[getter]
    fn stage(&self) -> u8 {
        self.world.config().stage.number()
    }

    /// Actions in this stage.
    #[getter]
    fn actions(&self) -> usize {
        self.world.config().stage.actions()
    }

    /// Image height and width, pixels.
    #[getter]
    fn shape(&self) -> (u32, u32) {
        let c = &self.world.config().camera;
        (c.height, c.width)
    }

    /// The renderer's backend (`gl` or `vulkan`).
    #[getter]
    fn backend(&self) -> String {
        self.world.backend()
    }

    /// The depth that stands for "nothing hit", metres.
    #[getter]
    fn far(&self) -> f32 {
        self.far
    }

    /// The largest value of the salience map (the attentional map's `m_max`).
    #[getter]
    fn salience_max(&self) -> f32 {
        self.world.config().attention.ior.m_max
    }

    /// Steps after which an episode is truncated.
    #[getter]
    fn max_steps(&self) -> u32 {
        self.world.config().cognition.max_steps
    }

    /// The run's seed.
    #[getter]
    fn seed(&self) -> u64 {
        self.world.config().training.seed
    }

    /// Episodes of a run of this configuration (the learner's ε schedule).
    #[getter]
    fn episodes(&self) -> u32 {
        self.world.config().training.episodes
    }

    /// The resolved configuration, as TOML.
    fn config_toml(&self) -> PyResult<String> {
        toml::to_string_pretty(self.world.config())
            .map_err(|e| PyValueError::new_err(e.to_string()))
    }

    /// Begins `episode` (the next when `None`) of the run with `seed` (kept when
    /// `None`); returns `(observation, info)`.
    #[pyo3(signature = (*, seed = None, episode = None))]
    fn reset<'py>(
        &mut self,
        py: Python<'py>,
        seed: Option<u64>,
        episode: Option<u32>,
    ) -> PyResult<(Bound<'py, PyDict>, Bound<'py, PyDict>)> {
        if let Some(s) = seed {
            self.world.set_seed(s);
        }
        let episode = match (seed, episode) {
            (Some(_), None) => Some(1),
            (_, e) => e,
        };
        let world = &mut self.world;
        py.detach(|| world.reset(episode))
            .map_err(|e| exception(&e))?;
        Ok((self.observation(py)?, self.info(py)?))
    }

    /// Takes action `action` (0-based); returns `(observation, reward, terminated,
    /// truncated, info)`.
    #[allow(clippy::type_complexity)]
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        action: &Bound<'py, PyAny>,
    ) -> PyResult<(Bound<'py, PyDict>, f32, bool, bool, Bound<'py, PyDict>)> {
        let a = action_of(self.world.config().stage, action)?;
        let world = &mut self.world;
        let j = py.detach(|| world.step(a)).map_err(|e| exception(&e))?;
        Ok((
            self.observation(py)?,
            j.reward(),
            j.terminated(),
            j.truncated(),
            self.info(py)?,
        ))
    }

    /// The camera image, uint8 (H, W, 3).
    fn render<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let f = self.world.frame();
        let (h, w) = (f.height as usize, f.width as usize);
        Ok(PyArray1::from_slice(py, &f.rgb[..3 * h * w])
            .reshape([h, w, 3])?
            .into_any())
    }
}

impl StageWorld {
    /// The observation dict: `rgb`, `depth` (with `images`), `salience` and `state`.
    fn observation<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        if self.images {
            let f = self.world.frame();
            let (h, w) = (f.height as usize, f.width as usize);
            d.set_item("rgb", self.render(py)?)?;
            let far = self.far;
            let depth: Vec<f32> = f.depth[..h * w].iter().map(|&z| z.min(far)).collect();
            d.set_item("depth", PyArray1::from_vec(py, depth).reshape([h, w])?)?;
        }
        let s = self.world.salience();
        d.set_item("salience", crate::map16(py, &s.salience)?)?;
        d.set_item("state", self.world.state())?;
        Ok(d)
    }

    /// The info dict: the step, the world's reward terms, the winner, the end and
    /// the ground truth.
    fn info<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let j = self.world.judgement();
        let s = self.world.salience();
        let d = PyDict::new(py);
        d.set_item("episode", self.world.episode())?;
        d.set_item("step", j.step)?;
        d.set_item(
            "reward_terms",
            terms_dict(py, &j.terms, Judge::World.terms())?,
        )?;
        let winner = s.flags & salience_flags::WINNER != 0;
        // -1 for no salience, as StageWorlds: an int that is sometimes None cannot be
        // batched by Gymnasium's vector wrappers.
        d.set_item("winner", if winner { i64::from(s.winner_cell) } else { -1 })?;
        d.set_item(
            "winner_top_down",
            winner && s.flags & salience_flags::WINNER_TOP_DOWN != 0,
        )?;
        d.set_item("end", j.end.map(EpisodeEnd::name))?;
        let (in_view, on_target) = self.world.on_target().map_err(|e| exception(&e))?;
        d.set_item("on_target", on_target)?;
        d.set_item("in_view", in_view)?;
        let f = self.world.frame();
        d.set_item("yaw", f.yaw)?;
        d.set_item("pitch", f.pitch)?;
        let task = self.world.task();
        d.set_item("fovea", task.fovea().name())?;
        d.set_item("emphasis", task.emphasis().map(Emphasis::name))?;
        let goals = task.goals();
        let goal = PyDict::new(py);
        goal.set_item("color", goals.color.to_vec())?;
        goal.set_item("distance", goals.distance)?;
        goal.set_item("region", goals.region.name())?;
        d.set_item("goal", goal)?;
        let limit = marta_runtime::messages::optional::<JointLimit>(
            "Body",
            "limit",
            self.world.body().limit,
        )
        .map_err(|e| PyValueError::new_err(e.to_string()))?;
        d.set_item("limit", limit.map(JointLimit::name))?;
        Ok(d)
    }
}

/// The paper's learner: state, recall, decision with curiosity, and Q-learning.
#[pyclass(name = "Learner", module = "marta._core")]
pub struct PyLearner {
    learner: CognitionAgent,
    stage: Stage,
    seed: u64,
    episodes: u32,
}

#[pymethods]
impl PyLearner {
    /// `stage`: 1–3 or a stage file (its cognition settings, seed and episodes);
    /// `memory`: a memory file to start from (a table or a network); `mode`: train,
    /// test or random; `learner`: `table` or `network` (`cognition.learner`).
    #[new]
    #[pyo3(signature = (stage, *, memory = None, seed = None, episodes = None, mode = "train", set = None, learner = None, profile = None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        stage: &Bound<'_, PyAny>,
        memory: Option<PathBuf>,
        seed: Option<u64>,
        episodes: Option<u32>,
        mode: &str,
        set: Option<SetArg<'_>>,
        learner: Option<&str>,
        profile: Option<&str>,
    ) -> PyResult<Self> {
        let mut cfg = stage_config(stage, &settings(set, profile, learner)?)?;
        // The run's seed, as `marta train --seed` sets it: a network's weights come from it.
        cfg.training.seed = seed.unwrap_or(cfg.training.seed);
        let mode = match mode {
            "train" => Mode::Train,
            "test" => Mode::Test,
            "random" => Mode::Random,
            other => {
                return Err(PyValueError::new_err(format!(
                    "mode `{other}`: use train, test or random"
                )));
            }
        };
        let memory = match memory {
            Some(p) if !p.exists() => {
                return Err(PyFileNotFoundError::new_err(format!(
                    "{}: no such file",
                    p.display()
                )));
            }
            Some(p) => Memory::load_for_stage(&p, cfg.stage)
                .map_err(|e| PyValueError::new_err(e.to_string()))?,
            None => marta_app::hosting::agent::empty_memory(&cfg),
        };
        if learner.is_none() {
            // The file says which learner it is; only an explicit `learner` can disagree.
            cfg.cognition.learner = memory.kind();
        }
        let episodes = episodes.unwrap_or(cfg.training.episodes);
        if episodes == 0 {
            return Err(PyValueError::new_err("episodes must be at least 1"));
        }
        let learner = CognitionAgent::new(&cfg.cognition, cfg.stage, memory, mode)
            .map_err(|e| PyValueError::new_err(e.to_string()))?;
        Ok(Self {
            learner,
            stage: cfg.stage,
            seed: seed.unwrap_or(cfg.training.seed),
            episodes,
        })
    }

    /// Actions in this stage.
    #[getter]
    fn actions(&self) -> usize {
        self.learner.actions()
    }

    /// Starts `episode` (1-based), seeded from the run's seed as in a run.
    fn begin_episode(&mut self, episode: u32) -> PyResult<()> {
        if episode == 0 {
            return Err(PyValueError::new_err("episodes count from 1"));
        }
        let seed = episode_seed(self.seed, self.stage, episode);
        self.learner.begin_episode(episode, self.episodes, seed);
        Ok(())
    }

    /// One step on the salience map, crediting the last action with the world's
    /// reward terms (`actuator`, `top_down`, `penalty`); `end` names the episode's end.
    /// Returns what the learner did, with `action` 0-based (`None` once ended).
    /// `emphasis` is the one in force (`Env`'s `info["emphasis"]`): part of a
    /// network's input, ignored by the table. `trace` is stage 4's trace bits of the
    /// state (`Env`'s `obs["state"]` above its 16 view bits; 0 before stage 4).
    #[pyo3(signature = (salience, terms, end = None, emphasis = None, trace = 0))]
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        salience: PyReadonlyArray2<'py, f32>,
        terms: &Bound<'py, PyDict>,
        end: Option<&str>,
        emphasis: Option<&str>,
        trace: u32,
    ) -> PyResult<Bound<'py, PyDict>> {
        if trace & 0xFFFF != 0 || trace >> 18 != 0 {
            return Err(PyValueError::new_err(format!(
                "trace {trace:#x}: only the state's bits 16 and 17 are the trace's"
            )));
        }
        let map = salience_map(&salience)?;
        let emphasis = crate::parse_emphasis(emphasis)?;
        let world = world_terms(terms)?;
        let end = end
            .map(|n| {
                EpisodeEnd::from_name(n)
                    .ok_or_else(|| PyValueError::new_err(format!("no episode end named `{n}`")))
            })
            .transpose()?;
        let act = self.learner.step_in(&map, trace, emphasis, world, end);
        act_dict(py, &act)
    }

    /// The procedural memory: `(states uint16[n], q float32[n, actions])`.
    fn memory<'py>(&self, py: Python<'py>) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyAny>)> {
        let table = self.learner.memory().as_table();
        let table = table.ok_or_else(|| {
            PyValueError::new_err("a network memory has no Q-rows: read them with q_values")
        })?;
        crate::readers::memory_arrays(py, table)
    }

    /// The memory's Q-values for a salience map and emphasis: a network's output, or
    /// the table's row of the map's state (zeros for a state it never saw).
    #[pyo3(signature = (salience, emphasis = None))]
    fn q_values(
        &self,
        salience: PyReadonlyArray2<'_, f32>,
        emphasis: Option<&str>,
    ) -> PyResult<Vec<f32>> {
        let map = salience_map(&salience)?;
        let emphasis = crate::parse_emphasis(emphasis)?;
        Ok(self.learner.memory().q_values(&map, emphasis))
    }

    /// Which learner the memory is, by its registry name: `table` or `network`.
    #[getter]
    fn learner(&self) -> &'static str {
        self.learner.memory().kind().name()
    }

    /// Saves the procedural memory to `path` (atomically).
    fn save(&self, path: PathBuf) -> PyResult<()> {
        self.learner.memory().save(&path).map_err(|e| {
            // The report, so that the OS's reason follows the file's name.
            let e = marta_app::store::AppError::from(e);
            PyValueError::new_err(e.report().to_string())
        })
    }
}

/// A float32 (16, 16) salience map, row-major.
fn salience_map(salience: &PyReadonlyArray2<'_, f32>) -> PyResult<[f32; 256]> {
    if salience.shape() != [16, 16] {
        return Err(PyValueError::new_err(format!(
            "salience must be float32 (16, 16); got {:?}",
            salience.shape()
        )));
    }
    let mut map = [0.0f32; 256];
    map.copy_from_slice(
        salience
            .as_slice()
            .map_err(|e| PyValueError::new_err(format!("salience: {e}")))?,
    );
    Ok(map)
}

/// The world's terms from a dict; unknown keys are refused.
fn world_terms(d: &Bound<'_, PyDict>) -> PyResult<RewardTerms> {
    let mut t = RewardTerms::default();
    for (k, v) in d.iter() {
        let key: String = k.extract()?;
        let value: f32 = v
            .extract()
            .map_err(|_| PyTypeError::new_err(format!("reward term `{key}` must be a number")))?;
        match Term::from_name(&key).filter(|t| t.judge() == Judge::World) {
            Some(term) => t[term] = value,
            None => {
                let names: Vec<&str> = Judge::World.terms().map(Term::name).collect();
                return Err(PyValueError::new_err(format!(
                    "reward term `{key}`: the world's terms are {}",
                    names.join(", ")
                )));
            }
        }
    }
    Ok(t)
}

/// `terms`, each under its name.
fn terms_dict<'py>(
    py: Python<'py>,
    r: &RewardTerms,
    terms: impl Iterator<Item = Term>,
) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    for t in terms {
        d.set_item(t.name(), r[t])?;
    }
    Ok(d)
}

/// What the learner did, as a dict.
fn act_dict<'py>(py: Python<'py>, a: &Act) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("state", a.state)?;
    d.set_item("new_row", a.new_row)?;
    d.set_item(
        "reward_terms",
        terms_dict(py, &a.reward, Term::ALL.into_iter())?,
    )?;
    d.set_item("reward", a.reward.total())?;
    d.set_item("epsilon", a.epsilon)?;
    d.set_item("curiosity", a.curiosity)?;
    d.set_item("q_values", PyArray1::from_slice(py, &a.q_values))?;
    d.set_item("action", a.choice.map(|(id, _)| id.index()))?;
    d.set_item("choice", a.choice.map(|(_, c)| c.name()))?;
    Ok(d)
}

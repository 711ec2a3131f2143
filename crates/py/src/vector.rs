//! Many worlds at once from Python: `marta._core.StageWorlds` steps N independent
//! environments of one stage as one batch of worlds (physics and attention over the
//! cores, every frame in one render submission) with the GIL released, and hands back
//! their observations stacked into one numpy array per key. Autoreset is
//! Gymnasium's "next step" rule: the step after an episode ends resets that world.

use crate::entry::exception;
use crate::env::{action_id, stage_config};
use marta_app::running::env::{EnvBatch, EnvLane as World, Move};
use marta_cognition::EpisodeEnd;
use marta_runtime::messages::salience_flags;
use marta_vocab::Judge;
use numpy::{PyArray1, PyArrayMethods, PyReadonlyArray1, PyUntypedArrayMethods};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

/// The most worlds one batch holds.
const MAX_ENVS: usize = 1024;

/// What one world did in a batched step.
#[derive(Debug, Clone, Copy)]
struct Outcome {
    reward: f32,
    terminated: bool,
    truncated: bool,
}

/// N independent worlds of one stage.
#[pyclass(module = "marta._core")]
pub struct StageWorlds {
    batch: EnvBatch,
    autoreset: Vec<bool>,
    far: f32,
    images: bool,
}

#[pymethods]
impl StageWorlds {
    /// `num_envs` worlds of `stage` (1–3 or a stage file), with `set` overrides.
    #[new]
    #[pyo3(signature = (stage, num_envs, *, set = None, far = None, images = true, profile = None))]
    fn new(
        stage: &Bound<'_, PyAny>,
        num_envs: usize,
        set: Option<crate::entry::SetArg<'_>>,
        far: Option<f32>,
        images: bool,
        profile: Option<&str>,
    ) -> PyResult<Self> {
        if !(1..=MAX_ENVS).contains(&num_envs) {
            return Err(PyValueError::new_err(format!(
                "num_envs = {num_envs}: use 1 to {MAX_ENVS}"
            )));
        }
        let cfg = stage_config(stage, &crate::entry::settings(set, profile, None)?)?;
        let far = far.unwrap_or(cfg.camera.far);
        if !(far.is_finite() && far > 0.0) {
            return Err(PyValueError::new_err(format!(
                "far = {far}: must be a positive number of metres"
            )));
        }
        let batch = EnvBatch::new(&vec![cfg; num_envs]).map_err(|e| exception(&e))?;
        Ok(Self {
            autoreset: vec![false; num_envs],
            batch,
            far,
            images,
        })
    }

    /// Worlds in the batch.
    #[getter]
    fn num_envs(&self) -> usize {
        self.autoreset.len()
    }

    /// The stage number (1–4).
    #[getter]
    fn stage(&self) -> u8 {
        self.batch.lanes()[0].config().stage.number()
    }

    /// Actions in this stage.
    #[getter]
    fn actions(&self) -> usize {
        self.batch.lanes()[0].config().stage.actions()
    }

    /// Image height and width, pixels.
    #[getter(shape)]
    fn image_shape(&self) -> (usize, usize) {
        self.shape()
    }

    /// The depth that stands for "nothing hit", metres.
    #[getter]
    fn far(&self) -> f32 {
        self.far
    }

    /// The largest value of the salience map.
    #[getter]
    fn salience_max(&self) -> f32 {
        self.batch.lanes()[0].config().attention.ior.m_max
    }

    /// Begins every world's next episode; with `seed`, world i begins episode 1 of
    /// the run with seed `seed + i`. Returns `(observations, infos)`.
    #[pyo3(signature = (*, seed = None))]
    fn reset<'py>(
        &mut self,
        py: Python<'py>,
        seed: Option<u64>,
    ) -> PyResult<(Bound<'py, PyDict>, Bound<'py, PyDict>)> {
        if let Some(s) = seed {
            for (i, w) in self.batch.lanes_mut().iter_mut().enumerate() {
                w.set_seed(s.wrapping_add(i as u64));
            }
        }
        let moves = vec![Move::Reset(seed.map(|_| 1)); self.autoreset.len()];
        let batch = &mut self.batch;
        py.detach(|| batch.step(&moves))
            .map_err(|e| exception(&e))?;
        self.autoreset.fill(false);
        Ok((self.observations(py)?, self.infos(py)?))
    }

    /// Takes one action per world (int64, 0-based); a world whose episode ended at the
    /// last step is reset instead (reward 0, neither terminated nor truncated).
    /// Returns `(observations, rewards, terminations, truncations, infos)`.
    #[allow(clippy::type_complexity)]
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        actions: PyReadonlyArray1<'py, i64>,
    ) -> PyResult<(
        Bound<'py, PyDict>,
        Bound<'py, PyAny>,
        Bound<'py, PyAny>,
        Bound<'py, PyAny>,
        Bound<'py, PyDict>,
    )> {
        let n = self.autoreset.len();
        if actions.len() != n {
            return Err(PyValueError::new_err(format!(
                "actions has {} entries for {n} worlds",
                actions.len()
            )));
        }
        let stage = self.batch.lanes()[0].config().stage;
        let ids = actions
            .as_array()
            .iter()
            .enumerate()
            .map(|(i, &a)| {
                action_id(stage, a).map_err(|e| PyValueError::new_err(format!("world {i}: {e}")))
            })
            .collect::<PyResult<Vec<_>>>()?;
        let moves: Vec<Move> = ids
            .iter()
            .zip(&self.autoreset)
            .map(|(&a, &reset)| {
                if reset {
                    Move::Reset(None)
                } else {
                    Move::Act(a)
                }
            })
            .collect();
        let batch = &mut self.batch;
        let judgements = py
            .detach(|| batch.step(&moves))
            .map_err(|e| exception(&e))?;
        let outcomes: Vec<Outcome> = judgements
            .iter()
            .zip(&moves)
            .map(|(j, m)| match m {
                Move::Reset(_) => Outcome {
                    reward: 0.0,
                    terminated: false,
                    truncated: false,
                },
                Move::Act(_) => Outcome {
                    reward: j.reward(),
                    terminated: j.terminated(),
                    truncated: j.truncated(),
                },
            })
            .collect();
        for (flag, o) in self.autoreset.iter_mut().zip(&outcomes) {
            *flag = o.terminated || o.truncated;
        }
        let rewards: Vec<f32> = outcomes.iter().map(|o| o.reward).collect();
        let terminated: Vec<bool> = outcomes.iter().map(|o| o.terminated).collect();
        let truncated: Vec<bool> = outcomes.iter().map(|o| o.truncated).collect();
        Ok((
            self.observations(py)?,
            PyArray1::from_vec(py, rewards).into_any(),
            PyArray1::from_vec(py, terminated).into_any(),
            PyArray1::from_vec(py, truncated).into_any(),
            self.infos(py)?,
        ))
    }

    /// Every world's camera image, stacked: uint8 (N, H, W, 3).
    fn render<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let (h, w) = self.shape();
        let mut rgb = Vec::with_capacity(self.autoreset.len() * h * w * 3);
        for world in self.batch.lanes() {
            rgb.extend_from_slice(&world.frame().rgb[..h * w * 3]);
        }
        Ok(PyArray1::from_vec(py, rgb)
            .reshape([self.autoreset.len(), h, w, 3])?
            .into_any())
    }
}

impl StageWorlds {
    fn shape(&self) -> (usize, usize) {
        let c = &self.batch.lanes()[0].config().camera;
        (c.height as usize, c.width as usize)
    }

    /// The observations stacked, one array per key, each world copied once into it.
    fn observations<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let n = self.autoreset.len();
        let (h, w) = self.shape();
        let d = PyDict::new(py);
        if self.images {
            d.set_item("rgb", self.render(py)?)?;
            let mut depth = Vec::with_capacity(n * h * w);
            for world in self.batch.lanes() {
                depth.extend(
                    world.frame().depth[..h * w]
                        .iter()
                        .map(|&z| z.min(self.far)),
                );
            }
            d.set_item("depth", PyArray1::from_vec(py, depth).reshape([n, h, w])?)?;
        }
        let mut salience = Vec::with_capacity(n * 256);
        let mut state = Vec::with_capacity(n);
        for world in self.batch.lanes() {
            let s = &world.salience().salience;
            salience.extend_from_slice(s);
            state.push(i64::from(world.state()));
        }
        d.set_item(
            "salience",
            PyArray1::from_vec(py, salience).reshape([n, 16, 16])?,
        )?;
        d.set_item("state", PyArray1::from_vec(py, state))?;
        Ok(d)
    }

    /// The infos, one array per key: `episode`, `step`, the world's reward terms,
    /// `winner` (-1 for none), `end` (a list of names or None), `on_target`, `in_view`.
    fn infos<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        let col =
            |f: &dyn Fn(&World) -> f32| -> Vec<f32> { self.batch.lanes().iter().map(f).collect() };
        d.set_item(
            "episode",
            PyArray1::from_vec(py, self.batch.lanes().iter().map(World::episode).collect()),
        )?;
        d.set_item(
            "step",
            PyArray1::from_vec(
                py,
                self.batch
                    .lanes()
                    .iter()
                    .map(|w| w.judgement().step)
                    .collect(),
            ),
        )?;
        for t in Judge::World.terms() {
            d.set_item(
                t.name(),
                PyArray1::from_vec(py, col(&|w| w.judgement().terms[t])),
            )?;
        }
        let winners: Vec<i32> = self
            .batch
            .lanes()
            .iter()
            .map(|w| {
                let s = w.salience();
                if s.flags & salience_flags::WINNER != 0 {
                    s.winner_cell as i32
                } else {
                    -1
                }
            })
            .collect();
        d.set_item("winner", PyArray1::from_vec(py, winners))?;
        let ends = PyList::new(
            py,
            self.batch
                .lanes()
                .iter()
                .map(|w| w.judgement().end.map(EpisodeEnd::name)),
        )?;
        d.set_item("end", ends)?;
        let truth = self
            .batch
            .lanes()
            .iter()
            .map(World::on_target)
            .collect::<marta_app::store::Result<Vec<_>>>()
            .map_err(|e| exception(&e))?;
        d.set_item(
            "in_view",
            PyArray1::from_vec(py, truth.iter().map(|t| t.0).collect()),
        )?;
        d.set_item(
            "on_target",
            PyArray1::from_vec(py, truth.iter().map(|t| t.1).collect()),
        )?;
        Ok(d)
    }
}

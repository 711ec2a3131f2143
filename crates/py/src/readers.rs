//! Readers of what a run leaves: its metrics (checked here, read by pandas), its
//! procedural memory as numpy arrays, and the steps of a recording as dicts of numpy
//! arrays.

use marta_cognition::Memory;
use marta_cognition::memory::ProceduralMemory;
use marta_record::Recording;
use marta_record::channels;
use marta_vocab::Stage;
use numpy::{PyArray1, PyArrayMethods};
use pyo3::exceptions::{PyFileNotFoundError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use std::path::{Path, PathBuf};

/// A missing file is `FileNotFoundError`, anything else wrong with it `ValueError`.
fn file_error(path: &Path, e: impl std::fmt::Display) -> PyErr {
    if path.exists() {
        PyValueError::new_err(e.to_string())
    } else {
        PyFileNotFoundError::new_err(format!("{}: no such file", path.display()))
    }
}

/// Checks a `metrics.csv` row by row; returns its number of episodes.
#[pyfunction]
pub fn check_metrics(path: PathBuf) -> PyResult<usize> {
    marta_app::store::metrics::read(&path)
        .map(|rows| rows.len())
        .map_err(|e| file_error(&path, marta_app::store::Report(&e)))
}

/// A table's memory file as `(states uint16[n], q float32[n, actions])`; with `stage`,
/// a file of another stage is an error. A network's file has no rows: its Q-values
/// are read through `Agent.q_values`.
#[pyfunction]
#[pyo3(signature = (path, stage = None))]
pub fn load_memory<'py>(
    py: Python<'py>,
    path: PathBuf,
    stage: Option<u8>,
) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyAny>)> {
    let memory = match stage {
        Some(n) => {
            let stage = Stage::try_from(n)
                .map_err(|_| PyValueError::new_err(format!("unknown stage {n}: 1, 2 or 3")))?;
            Memory::load_for_stage(&path, stage)
        }
        None => Memory::load(&path),
    }
    .map_err(|e| file_error(&path, e))?;
    let table = memory.as_table().ok_or_else(|| {
        PyValueError::new_err(format!(
            "{}: a network memory has no Q-rows; read its Q-values with \
             marta.Agent(memory=path, learner=\"network\").q_values(salience)",
            path.display()
        ))
    })?;
    memory_arrays(py, table)
}

/// A memory as `(states uint16[n], q float32[n, actions])`; a stage-4 memory's
/// states, with the trace's bits above the view's 16, are uint32.
pub fn memory_arrays<'py>(
    py: Python<'py>,
    memory: &ProceduralMemory,
) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyAny>)> {
    let states = memory.states();
    let mut q = Vec::with_capacity(states.len() * memory.actions());
    for &s in states {
        q.extend_from_slice(memory.row(s).unwrap_or_default());
    }
    let q = PyArray1::from_vec(py, q).reshape([states.len(), memory.actions()])?;
    let states = if memory.stage().has_trace() {
        PyArray1::from_slice(py, states).into_any()
    } else {
        let short: Vec<u16> = states.iter().map(|&s| s as u16).collect();
        PyArray1::from_vec(py, short).into_any()
    };
    Ok((states, q.into_any()))
}

/// The image channels a step dict can hold, by topic, with their keys.
const IMAGES: [(&str, &str); 6] = [
    (channels::CAMERA_RGB, "rgb"),
    (channels::CAMERA_DEPTH, "depth"),
    (channels::CAMERA_IDS, "ids"),
    (channels::SALIENCE, "salience"),
    (channels::COMBINED, "combined"),
    (channels::ATTENTIONAL, "attentional"),
];

/// The steps of a recording, each a dict: `episode`, `step`, `action`, `state`,
/// `reward`, `end`, `winner` (a cell, or None), the head's `yaw` and `pitch` (radians,
/// from `/tf`) when the frame was recorded, and the image channels that were
/// recorded (`rgb` (H, W, 3) uint8, `depth` (H, W) float32, `ids` (H, W) uint16,
/// `salience`, `combined`, `attentional` (16, 16) float32), kept to `channels`
/// (topics such as `/camera/rgb`) when given.
#[pyfunction]
#[pyo3(signature = (path, channels = None))]
pub fn read_frames<'py>(
    py: Python<'py>,
    path: PathBuf,
    channels: Option<Vec<String>>,
) -> PyResult<Bound<'py, PyList>> {
    if let Some(wanted) = &channels
        && let Some(bad) = wanted.iter().find(|c| !IMAGES.iter().any(|(t, _)| t == c))
    {
        let known: Vec<&str> = IMAGES.iter().map(|(t, _)| *t).collect();
        return Err(PyValueError::new_err(format!(
            "unknown channel {bad:?}: one of {known:?}"
        )));
    }
    let keep = |topic: &str| {
        channels
            .as_ref()
            .is_none_or(|w| w.iter().any(|c| c == topic))
    };
    let steps = py
        .detach(|| Recording::open(&path).and_then(|r| r.steps()))
        .map_err(|e| file_error(&path, e))?;
    let out = PyList::empty(py);
    for s in &steps {
        let d = PyDict::new(py);
        d.set_item("episode", s.step.episode)?;
        d.set_item("step", s.step.step)?;
        d.set_item("action", s.step.action)?;
        d.set_item("state", s.step.state)?;
        d.set_item("reward", s.step.reward_total)?;
        d.set_item("end", &s.step.end)?;
        d.set_item("winner", s.salience.as_ref().and_then(|m| winner(m)))?;
        if let Some(f) = &s.frame {
            let (h, w) = (f.height as usize, f.width as usize);
            d.set_item("yaw", f.yaw)?;
            d.set_item("pitch", f.pitch)?;
            if keep(channels::CAMERA_RGB) && !f.rgb.is_empty() {
                d.set_item("rgb", PyArray1::from_slice(py, &f.rgb).reshape([h, w, 3])?)?;
            }
            if keep(channels::CAMERA_DEPTH) && !f.depth.is_empty() {
                d.set_item("depth", PyArray1::from_slice(py, &f.depth).reshape([h, w])?)?;
            }
            if keep(channels::CAMERA_IDS) && !f.ids.is_empty() {
                d.set_item("ids", PyArray1::from_slice(py, &f.ids).reshape([h, w])?)?;
            }
        }
        if let Some(m) = &s.salience {
            for (topic, key, map) in [
                (channels::SALIENCE, "salience", &m.salience),
                (channels::COMBINED, "combined", &m.combined),
                (channels::ATTENTIONAL, "attentional", &m.attentional),
            ] {
                if keep(topic) {
                    d.set_item(key, crate::map16(py, map)?)?;
                }
            }
        }
        out.append(d)?;
    }
    Ok(out)
}

/// The winning cell of recorded maps, or None for no salience.
fn winner(m: &marta_runtime::Salience) -> Option<u32> {
    (m.flags & marta_runtime::messages::salience_flags::WINNER != 0).then_some(m.winner_cell)
}

/// The study table of study folder `path`, a dict per variant: `variant`,
/// `settings`, `claims_held`, then for each claim k (1–8) `claim_k` (whether it
/// holds), `claim_k_greater` and `claim_k_smaller` (the two means compared), and
/// `validation_passed` and `validation_total` over the validated seeds.
#[pyfunction]
pub fn study_table<'py>(py: Python<'py>, path: PathBuf) -> PyResult<Bound<'py, PyList>> {
    if !path.is_dir() {
        return Err(PyFileNotFoundError::new_err(format!(
            "{}: no such folder",
            path.display()
        )));
    }
    let rows = py
        .detach(|| {
            let (cfg, variants) = marta_app::running::study::open(&path)?;
            marta_app::presenting::study::table(&cfg, &variants)
        })
        .map_err(|e| PyValueError::new_err(e.report().to_string()))?;
    let out = PyList::empty(py);
    for r in rows {
        let d = PyDict::new(py);
        d.set_item("variant", &r.variant)?;
        d.set_item("settings", r.settings.join(", "))?;
        d.set_item("claims_held", r.claims.iter().filter(|o| o.holds()).count())?;
        for (k, o) in r.claims.iter().enumerate() {
            let (greater, smaller) = o.means();
            d.set_item(format!("claim_{}", k + 1), o.holds())?;
            d.set_item(format!("claim_{}_greater", k + 1), greater)?;
            d.set_item(format!("claim_{}_smaller", k + 1), smaller)?;
        }
        let all: Vec<_> = r.validation.iter().flatten().collect();
        d.set_item("validation_passed", all.iter().filter(|v| v.pass).count())?;
        d.set_item("validation_total", all.len())?;
        out.append(d)?;
    }
    Ok(out)
}

//! The entry points: the same library calls as the command line's, with its errors
//! as Python exceptions.

use marta_experiments::config::Override;
use marta_experiments::train::{TrainRequest, Transport};
use pyo3::exceptions::{PyFileNotFoundError, PyKeyboardInterrupt, PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use std::path::PathBuf;

/// A library error as the exception its exit code stands for: bad input is
/// `ValueError`, a stop by Ctrl-C `KeyboardInterrupt`, anything else `RuntimeError`.
pub fn exception(e: &anyhow::Error) -> PyErr {
    let text = format!("{e:#}");
    match marta_experiments::exit_code(e) {
        2 => PyValueError::new_err(text),
        130 => PyKeyboardInterrupt::new_err(text),
        _ => PyRuntimeError::new_err(text),
    }
}

/// Trains one stage into `out`, as `marta train` does (the transport `inproc` by
/// default); Ctrl-C stops it on a whole episode, resumable with `resume=True`.
#[pyfunction]
#[pyo3(signature = (config, out, *, episodes = None, seed = None, transport = "inproc", set = None, start_from = None, resume = false, force = false))]
#[allow(clippy::too_many_arguments)]
pub fn train(
    py: Python<'_>,
    config: PathBuf,
    out: PathBuf,
    episodes: Option<u32>,
    seed: Option<u64>,
    transport: &str,
    set: Option<Vec<String>>,
    start_from: Option<PathBuf>,
    resume: bool,
    force: bool,
) -> PyResult<()> {
    for p in std::iter::once(&config).chain(start_from.as_ref()) {
        if !p.exists() {
            return Err(PyFileNotFoundError::new_err(format!(
                "{}: no such file",
                p.display()
            )));
        }
    }
    let transport: Transport = transport
        .parse()
        .map_err(|e: marta_experiments::InputError| PyValueError::new_err(e.0))?;
    let set = set
        .unwrap_or_default()
        .iter()
        .map(|s| Override::parse(s))
        .collect::<Result<Vec<_>, _>>()
        .map_err(PyValueError::new_err)?;
    let request = TrainRequest {
        config,
        set,
        seed,
        episodes,
        from: start_from,
        out,
        transport,
        resume,
        force,
    };
    marta_experiments::interrupt::clear();
    let done = py.detach(|| request.run().map(|_| ()));
    // Python's own handler saw the Ctrl-C too: run it now, so that its
    // KeyboardInterrupt is this one, not a second one later.
    let pending = py.check_signals();
    done.map_err(|e| exception(&e))?;
    pending
}

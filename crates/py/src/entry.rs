//! The entry points: the same library calls as the command line's, with its errors
//! as Python exceptions.

use marta_app::hosting::agent::Transport;
use marta_app::running::train::TrainRequest;
use marta_app::store::config::Override;
use marta_app::store::profile::Profile;
use pyo3::exceptions::{
    PyFileNotFoundError, PyKeyboardInterrupt, PyRuntimeError, PyTypeError, PyValueError,
};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::path::PathBuf;

/// A library error as the exception its exit code stands for: bad input is
/// `ValueError`, a stop by Ctrl-C `KeyboardInterrupt`, anything else `RuntimeError`.
pub fn exception(e: &marta_app::store::AppError) -> PyErr {
    let text = e.report().to_string();
    match e.exit_code() {
        2 => PyValueError::new_err(text),
        130 => PyKeyboardInterrupt::new_err(text),
        _ => PyRuntimeError::new_err(text),
    }
}

/// Trains one stage into `out`, as `marta train` does (the transport `inproc` by
/// default); Ctrl-C stops it on a whole episode, resumable with `resume=True`.
#[pyfunction]
#[pyo3(signature = (config, out, *, episodes = None, seed = None, transport = "inproc", set = None, profile = None, learner = None, start_from = None, resume = false, force = false))]
#[allow(clippy::too_many_arguments)]
pub fn train(
    py: Python<'_>,
    config: PathBuf,
    out: PathBuf,
    episodes: Option<u32>,
    seed: Option<u64>,
    transport: &str,
    set: Option<SetArg<'_>>,
    profile: Option<&str>,
    learner: Option<&str>,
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
        .map_err(|e: marta_app::store::InputError| PyValueError::new_err(e.0))?;
    let request = TrainRequest {
        config,
        set: settings(set, profile, learner)?,
        profile: None,
        seed,
        episodes,
        from: start_from,
        out,
        transport,
        resume,
        force,
        record: Default::default(),
    };
    detached(py, || request.run().map(|_| ()))
}

/// Runs `work` with the GIL released and Ctrl-C caught by the library, then raises
/// Python's own pending signal (so one Ctrl-C is one KeyboardInterrupt).
fn detached<T: Send>(
    py: Python<'_>,
    work: impl FnOnce() -> marta_app::store::Result<T> + Send,
) -> PyResult<T> {
    marta_app::store::interrupt::clear();
    let done = py.detach(work);
    let pending = py.check_signals();
    let value = done.map_err(|e| exception(&e))?;
    pending?;
    Ok(value)
}

/// Overrides as Python gives them, as `--set` takes them: `"key=value"` strings, or a
/// dict of dotted keys and values.
#[derive(FromPyObject)]
pub enum SetArg<'py> {
    /// `{"cognition.learner": "network", "stage1.camera.fov_deg": 60}`.
    Map(Bound<'py, PyDict>),
    /// `["cognition.learner=network"]`.
    List(Vec<String>),
}

/// A profile's overrides (a built-in name or a profile file), then `set`'s and, with
/// `learner`, `cognition.learner`; each checked, a bad one a `ValueError` naming it.
pub fn settings(
    set: Option<SetArg<'_>>,
    profile: Option<&str>,
    learner: Option<&str>,
) -> PyResult<Vec<Override>> {
    let bad = |e: &dyn std::fmt::Display| PyValueError::new_err(e.to_string());
    let mut all = match profile {
        Some(p) => Profile::parse(p).map_err(|e| bad(&e))?.overrides,
        None => Vec::new(),
    };
    match set {
        None => {}
        Some(SetArg::List(texts)) => {
            for t in texts {
                all.push(Override::parse(&t).map_err(|e| bad(&e))?);
            }
        }
        Some(SetArg::Map(map)) => {
            for (k, v) in map.iter() {
                let key: String = k
                    .extract()
                    .map_err(|_| PyTypeError::new_err("a setting's key must be a string"))?;
                let value = toml_value(&key, &v)?;
                all.push(Override::new(&key, value).map_err(|e| bad(&e))?);
            }
        }
    }
    if let Some(l) = learner {
        let value = toml::Value::String(l.into());
        all.push(Override::new("cognition.learner", value).map_err(|e| bad(&e))?);
    }
    Ok(all)
}

/// A Python value as TOML: a bool, int, float, str, or a list of them.
fn toml_value(key: &str, v: &Bound<'_, PyAny>) -> PyResult<toml::Value> {
    if let Ok(b) = v.cast::<pyo3::types::PyBool>() {
        return Ok(toml::Value::Boolean(b.is_true()));
    }
    if let Ok(i) = v.extract::<i64>() {
        return Ok(toml::Value::Integer(i));
    }
    if let Ok(f) = v.extract::<f64>() {
        return Ok(toml::Value::Float(f));
    }
    if let Ok(s) = v.extract::<String>() {
        return Ok(toml::Value::String(s));
    }
    if let Ok(items) = v.extract::<Vec<Bound<'_, PyAny>>>() {
        let values = items.iter().map(|x| toml_value(key, x));
        return Ok(toml::Value::Array(values.collect::<PyResult<_>>()?));
    }
    Err(PyTypeError::new_err(format!(
        "`{key}`: a setting's value must be a bool, int, float, str or a list of them"
    )))
}

fn existing(p: &std::path::Path) -> PyResult<()> {
    if p.exists() {
        Ok(())
    } else {
        Err(PyFileNotFoundError::new_err(format!(
            "{}: no such file or folder",
            p.display()
        )))
    }
}

fn parsed<T: std::str::FromStr<Err = marta_app::store::InputError>>(s: &str) -> PyResult<T> {
    s.parse()
        .map_err(|e: marta_app::store::InputError| PyValueError::new_err(e.0))
}

/// Runs the command line (`argv` with the program name first); returns its exit code.
#[pyfunction]
pub fn cli(py: Python<'_>, argv: Vec<String>) -> u8 {
    py.detach(|| marta_cli::main_with(argv))
}

/// Sets how child runs and actors start the command line (`python -m marta`).
#[pyfunction]
pub fn set_marta_command(program: PathBuf, args: Vec<String>) {
    marta_app::hosting::set_marta_command(program, args.into_iter().map(Into::into).collect());
}

/// Runs a curriculum as `marta curriculum` does; returns the run folder.
#[pyfunction]
#[pyo3(signature = (config, out = None, *, episodes = None, seed = None, seeds = 1, transport = None, set = None, profile = None, learner = None, part = "all", resume = false, force = false, batch = 1))]
#[allow(clippy::too_many_arguments)]
pub fn curriculum(
    py: Python<'_>,
    config: PathBuf,
    out: Option<PathBuf>,
    episodes: Option<u32>,
    seed: Option<u64>,
    seeds: u32,
    transport: Option<&str>,
    set: Option<SetArg<'_>>,
    profile: Option<&str>,
    learner: Option<&str>,
    part: &str,
    resume: bool,
    force: bool,
    batch: u32,
) -> PyResult<PathBuf> {
    existing(&config)?;
    let request = marta_app::commands::curriculum::CurriculumRequest {
        config,
        set: settings(set, profile, learner)?,
        profile: None,
        episodes,
        seed,
        seeds,
        out,
        transport: transport.map(parsed::<Transport>).transpose()?,
        resume,
        force,
        part: parsed(part)?,
        batch,
        record: Default::default(),
    };
    Ok(detached(py, || request.run())?.out)
}

/// Runs a study locally as `marta study` does; returns the study folder.
#[pyfunction]
#[pyo3(signature = (config, out = None, *, seeds = None, episodes = None, scenarios = PathBuf::from(marta_app::running::validate::SCENARIOS), resume = false, force = false, batch = 1, profile = None))]
#[allow(clippy::too_many_arguments)]
pub fn study(
    py: Python<'_>,
    config: PathBuf,
    out: Option<PathBuf>,
    seeds: Option<u32>,
    episodes: Option<u32>,
    scenarios: PathBuf,
    resume: bool,
    force: bool,
    batch: u32,
    profile: Option<&str>,
) -> PyResult<PathBuf> {
    let profile = profile
        .map(Profile::parse)
        .transpose()
        .map_err(|e| PyValueError::new_err(e.to_string()))?;
    existing(&config)?;
    existing(&scenarios)?;
    let request = marta_app::commands::study::StudyRequest {
        config,
        seeds,
        episodes,
        out,
        scenarios,
        resume,
        force,
        batch,
        profile,
    };
    Ok(detached(py, || request.run())?.out)
}

/// Validates a run folder or memory file as `marta validate` does; returns the table
/// file written.
#[pyfunction]
#[pyo3(signature = (source, *, experiment = "all".to_string(), scenarios = PathBuf::from(marta_app::running::validate::SCENARIOS), episodes = None, force = false))]
pub fn validate(
    py: Python<'_>,
    source: PathBuf,
    experiment: String,
    scenarios: PathBuf,
    episodes: Option<u32>,
    force: bool,
) -> PyResult<PathBuf> {
    existing(&source)?;
    existing(&scenarios)?;
    let request = marta_app::running::validate::ValidateRequest {
        source,
        experiment,
        scenarios,
        episodes,
        force,
    };
    Ok(detached(py, || request.run())?.0)
}

/// The paper's claims measured on curriculum folders (one per seed, or a folder of
/// `seed-*` runs): one dict per claim.
#[pyfunction]
pub fn claims<'py>(py: Python<'py>, runs: Vec<PathBuf>) -> PyResult<Vec<Bound<'py, PyDict>>> {
    for r in &runs {
        existing(r)?;
    }
    use marta_app::running::claims;
    let outcomes = detached(py, || claims::measure(&claims::seed_folders(&runs)?))?;
    outcomes
        .iter()
        .map(|o| {
            let d = PyDict::new(py);
            let (greater, smaller) = o.means();
            d.set_item("claim", o.claim.number)?;
            d.set_item("greater", o.claim.greater.clone())?;
            d.set_item("smaller", o.claim.smaller.clone())?;
            d.set_item("measure", o.claim.measure.name())?;
            d.set_item("greater_mean", greater)?;
            d.set_item("smaller_mean", smaller)?;
            d.set_item("seeds_agreeing", o.agreeing())?;
            d.set_item("seeds", o.per_seed.len())?;
            d.set_item("holds", o.holds())?;
            d.set_item("verdict", o.verdict.show().trim_matches('*'))?;
            let (difference, low, high) = o
                .difference
                .map_or((f64::NAN, f64::NAN, f64::NAN), |i| (i.mean, i.low, i.high));
            d.set_item("difference", difference)?;
            d.set_item("difference_low", low)?;
            d.set_item("difference_high", high)?;
            Ok(d)
        })
        .collect()
}

/// A study held open for an outside scheduler (Ray): its folder claimed, its runs
/// planned, and `study.md` written from what the scheduler gathered.
#[pyclass(module = "marta._core")]
pub struct StudyPlan {
    cfg: marta_app::running::study::StudyConfig,
    variants: Vec<marta_app::running::study::Checked>,
    curriculum: PathBuf,
    _locks: (
        Option<marta_app::store::folder::FolderLock>,
        marta_app::store::folder::FolderLock,
    ),
}

#[pymethods]
impl StudyPlan {
    /// Claims the study folder of `config` (with the overrides) and plans its runs.
    #[new]
    #[pyo3(signature = (config, out = None, *, seeds = None, episodes = None, resume = false, force = false))]
    fn new(
        config: PathBuf,
        out: Option<PathBuf>,
        seeds: Option<u32>,
        episodes: Option<u32>,
        resume: bool,
        force: bool,
    ) -> PyResult<Self> {
        existing(&config)?;
        let request = marta_app::commands::study::StudyRequest {
            config,
            seeds,
            episodes,
            out,
            scenarios: PathBuf::new(),
            resume,
            force,
            batch: 1,
            profile: None,
        };
        let open = || -> marta_app::store::Result<StudyPlan> {
            let (cfg, variants, curriculum) = request.resolve()?;
            let forced = marta_app::store::folder::claim_if_forced(&cfg.out, force)?;
            let lock = marta_app::running::study::schedule::claim_folder(&cfg, resume)?;
            Ok(StudyPlan {
                cfg,
                variants,
                curriculum,
                _locks: (forced, lock),
            })
        };
        open().map_err(|e| exception(&e))
    }

    /// The study folder.
    #[getter]
    fn out(&self) -> PathBuf {
        self.cfg.out.clone()
    }

    /// The curriculum file.
    #[getter]
    fn curriculum(&self) -> PathBuf {
        self.curriculum.clone()
    }

    /// Episodes per stage, when the study sets them.
    #[getter]
    fn episodes(&self) -> Option<u32> {
        self.cfg.episodes
    }

    /// The transport of every curriculum.
    #[getter]
    fn transport(&self) -> &'static str {
        self.cfg.transport.name()
    }

    /// Episodes per validation experiment.
    #[getter]
    fn validation_episodes(&self) -> u32 {
        self.cfg.validation_episodes
    }

    /// The runs: dicts of `variant`, `seed`, `out`, `set` and `validate`.
    fn runs<'py>(&self, py: Python<'py>) -> PyResult<Vec<Bound<'py, PyDict>>> {
        marta_app::running::study::plan(&self.cfg, &self.variants)
            .into_iter()
            .map(|r| {
                let d = PyDict::new(py);
                d.set_item("variant", r.variant)?;
                d.set_item("seed", r.seed)?;
                d.set_item("out", r.out)?;
                let set: Vec<String> = r.overrides.iter().map(Override::to_arg).collect();
                d.set_item("set", set)?;
                d.set_item("validate", r.validate)?;
                Ok(d)
            })
            .collect()
    }

    /// Writes `study.md` and `study.png` from the gathered runs; returns the page.
    fn write(&self, seconds: f64) -> PyResult<String> {
        marta_app::presenting::study::write(&self.cfg, &self.variants, seconds)
            .map_err(|e| exception(&e))
    }
}

//! The native part of the Python package `marta` (`marta._core`): render Marta's
//! camera view, run the attention pipeline on numpy arrays, and read what a run
//! leaves (metrics, memory, recordings).

mod attend;
mod entry;
mod env;
mod readers;
mod vector;

use marta_app::store::config::StageConfig;
use marta_attention::{Attention, AttentionConfig, Emphasis, Region, TopDown};
use marta_sim::{JointTargets, Renderer, World};
use numpy::{PyArray1, PyArrayMethods, PyReadonlyArray2, PyReadonlyArray3};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::path::Path;

/// The 16×16 map as a (16, 16) float32 array.
pub(crate) fn map16<'py>(py: Python<'py>, m: &[f32; 256]) -> PyResult<Bound<'py, PyAny>> {
    Ok(PyArray1::from_slice(py, m).reshape([16, 16])?.into_any())
}

/// Renders the camera view of a stage configuration after `steps` agent steps with the
/// head held at its start pose. Returns a dict with `rgb` (H, W, 3) uint8, `depth`
/// (H, W) float32 metres (inf where nothing is hit), `ids` (H, W) uint16 and `backend`.
#[pyfunction]
#[pyo3(signature = (config, seed = 1, steps = 0))]
fn render<'py>(
    py: Python<'py>,
    config: &str,
    seed: u64,
    steps: u32,
) -> PyResult<Bound<'py, PyDict>> {
    let cfg =
        StageConfig::load(Path::new(config)).map_err(|e| PyValueError::new_err(e.to_string()))?;
    let sim = cfg.sim();
    let mut world = World::new(&sim, seed);
    let hold = JointTargets {
        yaw: world.info().yaw,
        pitch: world.info().pitch,
    };
    for _ in 0..steps {
        world.step(hold);
    }
    let mut renderer = Renderer::new(&sim.camera, &sim.render)
        .map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
    let mut scene = Vec::new();
    world.scene(&mut scene);
    let f = renderer
        .render(&scene, &world.info().camera)
        .map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
    let (h, w) = (f.height as usize, f.width as usize);
    let d = PyDict::new(py);
    d.set_item("rgb", PyArray1::from_slice(py, &f.rgb).reshape([h, w, 3])?)?;
    d.set_item("depth", PyArray1::from_slice(py, &f.depth).reshape([h, w])?)?;
    d.set_item("ids", PyArray1::from_slice(py, &f.ids).reshape([h, w])?)?;
    d.set_item("backend", renderer.backend_name())?;
    Ok(d)
}

pub(crate) fn parse_emphasis(s: Option<&str>) -> PyResult<Option<Emphasis>> {
    match s {
        None => Ok(None),
        Some("color" | "colour") => Ok(Some(Emphasis::Color)),
        Some("distance") => Ok(Some(Emphasis::Distance)),
        Some("region") => Ok(Some(Emphasis::Region)),
        Some(other) => Err(PyValueError::new_err(format!(
            "emphasis `{other}` is not one of color, distance, region"
        ))),
    }
}

pub(crate) fn parse_region(s: &str) -> PyResult<Region> {
    match s {
        "top-left" => Ok(Region::TopLeft),
        "top-right" => Ok(Region::TopRight),
        "bottom-left" => Ok(Region::BottomLeft),
        "bottom-right" => Ok(Region::BottomRight),
        "centre" | "center" => Ok(Region::Centre),
        other => Err(PyValueError::new_err(format!(
            "region `{other}` is not one of top-left, top-right, bottom-left, bottom-right, centre"
        ))),
    }
}

/// One attention step (docs/design.md, default parameters, no earlier winners) on an
/// (H, W, 3) uint8 image and an (H, W) float32 depth map, H and W multiples of 16.
/// Returns a dict with `bottom_up` (4, 16, 16: F_R, F_G, F_B, F_D), `top_down`,
/// `combined`, `attentional`, `salience` (16, 16 each), `winner` (cell index or
/// None), `winner_top_down` and `winner_moving`.
#[pyfunction]
#[pyo3(signature = (rgb, depth, emphasis = None, goal_color = (139.0, 15.0, 12.0), goal_distance = 1.5, goal_region = "centre"))]
fn attention<'py>(
    py: Python<'py>,
    rgb: PyReadonlyArray3<'py, u8>,
    depth: PyReadonlyArray2<'py, f32>,
    emphasis: Option<&str>,
    goal_color: (f32, f32, f32),
    goal_distance: f32,
    goal_region: &str,
) -> PyResult<Bound<'py, PyDict>> {
    let control = TopDown {
        emphasis: parse_emphasis(emphasis)?,
        goals: marta_attention::Goals {
            color: [goal_color.0, goal_color.1, goal_color.2],
            distance: goal_distance,
            region: parse_region(goal_region)?,
        },
    };
    let mut a = Attention::new(&AttentionConfig::default())
        .map_err(|e| PyValueError::new_err(e.to_string()))?;
    attend::step(py, &mut a, &rgb, &depth, &control, None)
}

/// The marta version.
#[pyfunction]
fn version() -> &'static str {
    env!("CARGO_PKG_VERSION")
}

/// The native module `marta._core`; the package `marta` wraps it.
#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    // At import, before the module can start a renderer in any thread.
    marta_sim::prepare_headless_process();
    m.add_function(wrap_pyfunction!(version, m)?)?;
    m.add_function(wrap_pyfunction!(render, m)?)?;
    m.add_function(wrap_pyfunction!(attention, m)?)?;
    m.add_class::<attend::PyAttention>()?;
    m.add_class::<env::StageWorld>()?;
    m.add_class::<env::PyLearner>()?;
    m.add_class::<vector::StageWorlds>()?;
    m.add_function(wrap_pyfunction!(entry::train, m)?)?;
    m.add_function(wrap_pyfunction!(entry::curriculum, m)?)?;
    m.add_function(wrap_pyfunction!(entry::study, m)?)?;
    m.add_function(wrap_pyfunction!(entry::validate, m)?)?;
    m.add_function(wrap_pyfunction!(entry::claims, m)?)?;
    m.add_function(wrap_pyfunction!(entry::cli, m)?)?;
    m.add_function(wrap_pyfunction!(entry::set_marta_command, m)?)?;
    m.add_class::<entry::StudyPlan>()?;
    m.add_function(wrap_pyfunction!(readers::check_metrics, m)?)?;
    m.add_function(wrap_pyfunction!(readers::load_memory, m)?)?;
    m.add_function(wrap_pyfunction!(readers::read_frames, m)?)?;
    m.add_function(wrap_pyfunction!(readers::study_table, m)?)?;
    Ok(())
}

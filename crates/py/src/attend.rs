//! The attentional system from Python: one step on numpy arrays, and the stateful
//! `Attention`, whose inhibition of return carries over its steps as in the actor.

use marta_app::store::config::StageConfig;
use marta_attention::{Attention, AttentionConfig, FrameView, Output, TopDown};
use numpy::{PyArray1, PyArrayMethods, PyReadonlyArray2, PyReadonlyArray3, PyUntypedArrayMethods};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::path::PathBuf;

/// One step of `a` on the arrays; the output as a dict of numpy arrays.
pub fn step<'py>(
    py: Python<'py>,
    a: &mut Attention,
    rgb: &PyReadonlyArray3<'py, u8>,
    depth: &PyReadonlyArray2<'py, f32>,
    control: &TopDown,
    head: Option<[f32; 2]>,
) -> PyResult<Bound<'py, PyDict>> {
    let shape = rgb.shape();
    if shape[2] != 3 || depth.shape() != [shape[0], shape[1]] {
        return Err(PyValueError::new_err(format!(
            "rgb must be (H, W, 3) and depth (H, W); got {:?} and {:?}",
            shape,
            depth.shape()
        )));
    }
    let (h, w) = (shape[0] as u32, shape[1] as u32);
    let rgb_s = rgb
        .as_slice()
        .map_err(|e| PyValueError::new_err(format!("rgb: {e}")))?;
    let depth_s = depth
        .as_slice()
        .map_err(|e| PyValueError::new_err(format!("depth: {e}")))?;
    let view = FrameView {
        head,
        ..FrameView::new(w, h, rgb_s, depth_s)
    };
    let out = a
        .step(view, control)
        .map_err(|e| PyValueError::new_err(e.to_string()))?;
    output(py, out)
}

/// An attention output as a dict of numpy arrays.
fn output<'py>(py: Python<'py>, out: &Output) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    let bu: Vec<f32> = out.bottom_up.iter().flat_map(|m| m.0).collect();
    d.set_item(
        "bottom_up",
        PyArray1::from_vec(py, bu).reshape([4, 16, 16])?,
    )?;
    d.set_item("top_down", crate::map16(py, &out.top_down_map.0)?)?;
    d.set_item("combined", crate::map16(py, &out.combined.0)?)?;
    d.set_item("attentional", crate::map16(py, &out.attentional.0)?)?;
    d.set_item("salience", crate::map16(py, &out.salience.0)?)?;
    d.set_item("winner", out.winner.map(|w| w.cell))?;
    d.set_item("winner_top_down", out.winner.is_some_and(|w| w.top_down))?;
    d.set_item("winner_moving", out.winner.is_some_and(|w| w.moving))?;
    Ok(d)
}

/// The goals of a `control` dict (`emphasis`, `goal_color`, `goal_distance`,
/// `goal_region`), each optional; no dict is no emphasis.
fn control_of(control: Option<&Bound<'_, PyDict>>) -> PyResult<TopDown> {
    let mut c = TopDown {
        emphasis: None,
        goals: marta_attention::Goals {
            color: [139.0, 15.0, 12.0],
            distance: 1.5,
            region: marta_attention::Region::Centre,
        },
    };
    let Some(d) = control else {
        return Ok(c);
    };
    for (k, v) in d.iter() {
        let key: String = k.extract()?;
        match key.as_str() {
            "emphasis" => {
                c.emphasis = crate::parse_emphasis(v.extract::<Option<String>>()?.as_deref())?
            }
            "goal_color" => {
                let (r, g, b): (f32, f32, f32) = v.extract()?;
                c.goals.color = [r, g, b];
            }
            "goal_distance" => c.goals.distance = v.extract()?,
            "goal_region" => c.goals.region = crate::parse_region(&v.extract::<String>()?)?,
            other => {
                return Err(PyValueError::new_err(format!(
                    "control key `{other}` is not one of emphasis, goal_color, goal_distance, goal_region"
                )));
            }
        }
    }
    Ok(c)
}

/// The attentional system with its state: inhibition of return and motion detection
/// carry over from step to step, as in the attention actor.
#[pyclass(name = "Attention", module = "marta")]
pub struct PyAttention {
    inner: Attention,
}

#[pymethods]
impl PyAttention {
    /// The attentional system of a stage file's `[attention]` section, or the
    /// defaults without one.
    #[new]
    #[pyo3(signature = (config = None))]
    fn new(config: Option<PathBuf>) -> PyResult<Self> {
        let cfg = match config {
            Some(p) => {
                if !p.exists() {
                    return Err(pyo3::exceptions::PyFileNotFoundError::new_err(format!(
                        "{}: no such file",
                        p.display()
                    )));
                }
                StageConfig::load(&p)
                    .map_err(|e| PyValueError::new_err(e.to_string()))?
                    .attention
            }
            None => AttentionConfig::default(),
        };
        let inner = Attention::new(&cfg).map_err(|e| PyValueError::new_err(e.to_string()))?;
        Ok(Self { inner })
    }

    /// One step on an (H, W, 3) uint8 image and an (H, W) float32 depth map; `control`
    /// is a dict of goals (see `marta.attention`), `head` the measured (yaw, pitch)
    /// for motion detection. Returns the maps and the winner as `marta.attention`.
    #[pyo3(signature = (rgb, depth, control = None, head = None))]
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        rgb: PyReadonlyArray3<'py, u8>,
        depth: PyReadonlyArray2<'py, f32>,
        control: Option<&Bound<'py, PyDict>>,
        head: Option<(f32, f32)>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let control = control_of(control)?;
        step(
            py,
            &mut self.inner,
            &rgb,
            &depth,
            &control,
            head.map(|(y, p)| [y, p]),
        )
    }

    /// Forgets earlier winners and the last frame, as at an episode's start.
    fn reset(&mut self) {
        self.inner.reset();
    }
}

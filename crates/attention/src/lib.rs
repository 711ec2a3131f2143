//! CONAIM attention, as docs/design.md describes it: bottom-up feature maps (colour and
//! depth contrast), top-down feature maps (goal colour, distance and region), their
//! weighted mean, an attentional map with inhibition of return, and the salience map
//! with its winner.
//!
//! A pure library: it needs only an `rgb8` buffer and an `f32` depth buffer of any
//! resolution divisible by 16. [`Attention::step`] allocates nothing.
//!
//! One stage of the step a module: `pool` (16×16 block means), `bottom_up` (the
//! contrast maps), `top_down` (the goal maps), `combine` (their weighted mean C),
//! `inhibition` (the attentional map M of the winners' traces) and `winner` (the
//! salience map L and its winner).

mod bottom_up;
pub mod codelet;
mod combine;
pub mod config;
mod inhibition;
pub mod map;
mod pool;
mod top_down;
mod winner;

pub use config::{AttentionConfig, AttentionConfigError, IorConfig};
pub use inhibition::trace_shape;
pub use map::{AttentionalMap, CELLS, CombinedMap, FeatureMap, Map16, SIDE, SalienceMap};
pub use marta_vocab::{Emphasis, Goals, Region};
pub use winner::{HEAD_STILL, MOTION_THRESHOLD, Winner};

use inhibition::Trace;
use pool::{Columns, Pooled};
use std::collections::VecDeque;

/// What one frame looks like to attention.
#[derive(Debug, Clone, Copy)]
pub struct FrameView<'a> {
    /// Width, pixels (a multiple of 16).
    pub width: u32,
    /// Height, pixels (a multiple of 16).
    pub height: u32,
    /// Colour, 3 bytes per pixel, row-major.
    pub rgb: &'a [u8],
    /// Linear depth in metres, row-major; non-finite where nothing was hit.
    pub depth: &'a [f32],
    /// The measured head pose (yaw, pitch) in radians, for motion detection; `None`
    /// when unknown (nothing then counts as moving).
    pub head: Option<[f32; 2]>,
}

impl<'a> FrameView<'a> {
    /// A frame without a head pose (nothing counts as moving).
    pub fn new(width: u32, height: u32, rgb: &'a [u8], depth: &'a [f32]) -> Self {
        Self {
            width,
            height,
            rgb,
            depth,
            head: None,
        }
    }
}

/// What cognition asks of attention this step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TopDown {
    /// The emphasised top-down map, if any.
    pub emphasis: Option<Emphasis>,
    /// Volition's goals.
    pub goals: Goals,
}

impl Default for TopDown {
    fn default() -> Self {
        Self {
            emphasis: None,
            goals: Goals {
                color: [139.0, 15.0, 12.0],
                distance: 1.0,
                region: Region::Centre,
            },
        }
    }
}

/// Why a step could not run.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum AttentionError {
    /// The frame's size is not usable.
    #[error("frame {width}×{height}: {reason}")]
    Frame {
        /// Width given.
        width: u32,
        /// Height given.
        height: u32,
        /// What is wrong.
        reason: String,
    },
    /// The control holds an unusable goal.
    #[error("attention control: {0}")]
    Control(String),
    /// The configuration is invalid.
    #[error(transparent)]
    Config(#[from] AttentionConfigError),
}

/// Every map of one step, for the winner and for logging.
#[derive(Debug, Clone, PartialEq)]
pub struct Output {
    /// The step index since the last reset (0 for the first step).
    pub step: u64,
    /// Bottom-up maps F_R, F_G, F_B, F_D.
    pub bottom_up: [FeatureMap; 4],
    /// The emphasised top-down map, if one was enabled this step.
    pub top_down: Option<Emphasis>,
    /// Its values (all 0 when none is enabled).
    pub top_down_map: FeatureMap,
    /// The combined feature map C.
    pub combined: CombinedMap,
    /// The attentional map M.
    pub attentional: AttentionalMap,
    /// The salience map L = M ⊙ C.
    pub salience: SalienceMap,
    /// The winner, or `None` when no cell passes the threshold ("no salience").
    pub winner: Option<Winner>,
}

impl Output {
    /// No cell of L passed the threshold.
    pub fn no_salience(&self) -> bool {
        self.winner.is_none()
    }
}

/// The attentional system's state: the winners' traces and the reusable buffers.
pub struct Attention {
    config: AttentionConfig,
    /// Excitation (+) or inhibition (−) by Δ; index Δ < forget.
    effect: Vec<f32>,
    /// exp(−(i − 15)²/2σ²) for i = 0..31: the 2-D Gaussian is separable, and the 16
    /// values around a cell are the contiguous slice starting at 15 − cell.
    gauss: [f32; 2 * SIDE - 1],
    /// F_reg for each goal region.
    region_maps: [FeatureMap; 5],
    traces: VecDeque<Trace>,
    previous_winner: Option<usize>,
    previous_proximity: [f32; CELLS],
    previous_head: Option<[f32; 2]>,
    step: u64,
    pooled: Box<Pooled>,
    columns: Columns,
    out: Output,
}

impl Attention {
    /// Builds the system from a validated configuration.
    pub fn new(config: &AttentionConfig) -> Result<Self, AttentionConfigError> {
        config.validate()?;
        let ior = &config.ior;
        let effect = (0..ior.forget)
            .map(|d| {
                if d < ior.excite_start {
                    0.0
                } else if d < ior.inhibit_start {
                    trace_shape((d - ior.excite_start) as f32, ior.tau_slow, ior.tau_fast)
                } else {
                    -trace_shape((d - ior.inhibit_start) as f32, ior.tau_slow, ior.tau_fast)
                }
            })
            .collect();
        let mut gauss = [0.0; 2 * SIDE - 1];
        for (i, g) in gauss.iter_mut().enumerate() {
            let k = i as f32 - (SIDE - 1) as f32;
            *g = (-(k * k) / (2.0 * ior.sigma * ior.sigma)).exp();
        }
        let mut region_maps = [FeatureMap::default(); 5];
        for (region, map) in Region::ALL.iter().zip(region_maps.iter_mut()) {
            for row in 0..SIDE {
                for col in 0..SIDE {
                    map.0[row * SIDE + col] = match region.distance(row, col) {
                        0 => 1.0,
                        d @ 1..=3 => config.region_falloff[d - 1],
                        _ => 0.0,
                    };
                }
            }
        }
        let blank = FeatureMap::default();
        Ok(Self {
            config: config.clone(),
            effect,
            gauss,
            region_maps,
            traces: VecDeque::with_capacity(ior.forget as usize + 1),
            previous_winner: None,
            previous_proximity: [0.0; CELLS],
            previous_head: None,
            step: 0,
            pooled: Box::new(Pooled {
                rgb: [[0.0; 3]; CELLS],
                proximity: [0.0; CELLS],
                depth: [0.0; CELLS],
                image_rgb: [0.0; 3],
                image_proximity: 0.0,
            }),
            columns: Columns::default(),
            out: Output {
                step: 0,
                bottom_up: [blank; 4],
                top_down: None,
                top_down_map: blank,
                combined: blank,
                attentional: blank,
                salience: blank,
                winner: None,
            },
        })
    }

    /// The configuration in use.
    pub fn config(&self) -> &AttentionConfig {
        &self.config
    }

    /// Forgets every trace and restarts the step count (a new episode).
    pub fn reset(&mut self) {
        self.traces.clear();
        self.previous_winner = None;
        self.previous_head = None;
        self.step = 0;
    }

    /// The last step's output.
    pub fn output(&self) -> &Output {
        &self.out
    }

    /// Mean colour (0–255) of every 16×16 block of the last frame.
    pub fn block_rgb(&self) -> &[[f32; 3]; CELLS] {
        &self.pooled.rgb
    }

    /// Mean proximity max(0, d_max − d) of every block of the last frame.
    pub fn block_proximity(&self) -> &[f32; CELLS] {
        &self.pooled.proximity
    }

    /// One attention step on `frame` under `control`.
    pub fn step(
        &mut self,
        frame: FrameView<'_>,
        control: &TopDown,
    ) -> Result<&Output, AttentionError> {
        check_frame(&frame)?;
        if control.emphasis == Some(Emphasis::Distance)
            && !(control.goals.distance.is_finite() && control.goals.distance > 0.0)
        {
            return Err(AttentionError::Control(format!(
                "the goal distance {} must be a finite number > 0",
                control.goals.distance
            )));
        }
        self.pool(&frame, control.emphasis == Some(Emphasis::Distance));
        self.bottom_up();
        self.top_down(control);
        self.combine();
        self.attentional_map();
        self.salience_and_winner();
        self.describe_winner(&frame);
        self.out.step = self.step;
        self.step += 1;
        Ok(&self.out)
    }
}

fn check_frame(f: &FrameView<'_>) -> Result<(), AttentionError> {
    let bad = |reason: String| AttentionError::Frame {
        width: f.width,
        height: f.height,
        reason,
    };
    if f.width == 0 || f.height == 0 || !f.width.is_multiple_of(16) || !f.height.is_multiple_of(16)
    {
        return Err(bad("both sides must be positive multiples of 16".into()));
    }
    let n = (f.width * f.height) as usize;
    if f.rgb.len() != 3 * n {
        return Err(bad(format!(
            "rgb holds {} bytes, expected {}",
            f.rgb.len(),
            3 * n
        )));
    }
    if f.depth.len() != n {
        return Err(bad(format!(
            "depth holds {} values, expected {n}",
            f.depth.len()
        )));
    }
    Ok(())
}

//! CONAIM attention, as docs/design.md describes it: bottom-up feature maps (colour and
//! depth contrast), top-down feature maps (goal colour, distance and region), their
//! weighted mean, an attentional map with inhibition of return, and the salience map
//! with its winner.
//!
//! A pure library: it needs only an `rgb8` buffer and an `f32` depth buffer of any
//! resolution divisible by 16. [`Attention::step`] allocates nothing.

pub mod codelet;
pub mod config;
pub mod map;

pub use config::{AttentionConfig, AttentionConfigError, IorConfig};
pub use map::{AttentionalMap, CELLS, CombinedMap, FeatureMap, Map16, SIDE, SalienceMap};
pub use marta_vocab::{Emphasis, Goals, Region};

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

/// A winner's block counts as moving when its mean proximity changed by more than
/// this (metres) between two frames taken with the head still.
pub const MOTION_THRESHOLD: f32 = 0.05;
/// The head counts as still when |Δyaw| + |Δpitch| stays below this (radians).
pub const HEAD_STILL: f32 = 1e-4;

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

/// The winning cell of the salience map.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Winner {
    /// Cell index, `row * 16 + col`.
    pub cell: usize,
    /// Its salience L.
    pub salience: f32,
    /// Whether its top-down term exceeds its bottom-up term.
    pub top_down: bool,
    /// Mean colour (0–255) of its block.
    pub color: [f32; 3],
    /// Mean depth of its block, metres, counting no hit as `d_max`.
    pub depth: f32,
    /// Whether its block's proximity changed while the head stood still: a moving
    /// stimulus.
    pub moving: bool,
}

impl Winner {
    /// Row of the winning cell (0 at the top).
    pub fn row(&self) -> usize {
        self.cell / SIDE
    }
    /// Column of the winning cell (0 at the left).
    pub fn col(&self) -> usize {
        self.cell % SIDE
    }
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

/// A winner's trace for inhibition of return.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Trace {
    cell: usize,
    step: u64,
    top_down: bool,
}

/// Per-block sums of one frame.
struct Pooled {
    rgb: [[f32; 3]; CELLS],
    proximity: [f32; CELLS],
    depth: [f32; CELLS],
    image_rgb: [f32; 3],
    image_proximity: f32,
}

/// Column sums over one block row, reused between steps.
#[derive(Default)]
struct Columns {
    /// At most 16 rows of 255 are summed, so u16 holds them (and vectorises wider).
    rgb: Vec<u16>,
    proximity: Vec<f32>,
    depth: Vec<f32>,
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

/// f(x) = e^(−x/τs) − e^(−x/τf), the shape of a trace's effect.
pub fn trace_shape(x: f32, tau_slow: f32, tau_fast: f32) -> f32 {
    (-x / tau_slow).exp() - (-x / tau_fast).exp()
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

    /// Average-pools every channel to 16×16 (kernel = stride = size/16). Rows are
    /// first summed column-wise over a block row (vectorisable), then across blocks.
    /// The mean depth is pooled only when the distance map needs it.
    fn pool(&mut self, f: &FrameView<'_>, with_distance: bool) {
        let (w, h) = (f.width as usize, f.height as usize);
        let (kw, kh) = (w / SIDE, h / SIDE);
        let d_max = self.config.d_max;
        let cols = &mut self.columns;
        // Grows only when a wider frame arrives; steady state allocates nothing.
        cols.rgb.resize(3 * w, 0);
        cols.proximity.resize(w, 0.0);
        cols.depth.resize(w, 0.0);
        let p = &mut *self.pooled;
        let n_block = (kw * kh) as f32;
        let mut total = [0u64; 3];
        let mut total_prox = 0.0f64;
        for br in 0..SIDE {
            cols.rgb.fill(0);
            cols.proximity.fill(0.0);
            cols.depth.fill(0.0);
            for y in br * kh..(br + 1) * kh {
                for (acc, &v) in cols.rgb.iter_mut().zip(&f.rgb[y * w * 3..(y + 1) * w * 3]) {
                    *acc += u16::from(v);
                }
                let depth_row = &f.depth[y * w..(y + 1) * w];
                for (prox, &d) in cols.proximity.iter_mut().zip(depth_row) {
                    // Proximity is 0 for no hit, a non-finite depth or d ≥ d_max.
                    *prox += if d.is_finite() && d < d_max {
                        d_max - d
                    } else {
                        0.0
                    };
                }
                if with_distance {
                    for (dist, &d) in cols.depth.iter_mut().zip(depth_row) {
                        // Top-down distance counts no hit as d_max.
                        *dist += if d.is_finite() { d } else { d_max };
                    }
                }
            }
            for bc in 0..SIDE {
                let cell = br * SIDE + bc;
                let mut sum = [0u32; 3];
                for px in cols.rgb[3 * bc * kw..3 * (bc + 1) * kw].chunks_exact(3) {
                    sum[0] += u32::from(px[0]);
                    sum[1] += u32::from(px[1]);
                    sum[2] += u32::from(px[2]);
                }
                let prox: f32 = cols.proximity[bc * kw..(bc + 1) * kw].iter().sum();
                let dist: f32 = cols.depth[bc * kw..(bc + 1) * kw].iter().sum();
                for k in 0..3 {
                    total[k] += u64::from(sum[k]);
                    p.rgb[cell][k] = sum[k] as f32 / n_block;
                }
                total_prox += f64::from(prox);
                p.proximity[cell] = prox / n_block;
                p.depth[cell] = dist / n_block;
            }
        }
        let n = (w * h) as f64;
        p.image_rgb = total.map(|t| (t as f64 / n) as f32);
        p.image_proximity = (total_prox / n) as f32;
    }

    fn bottom_up(&mut self) {
        let p = &*self.pooled;
        let min = self.config.min_value;
        let d_max = self.config.d_max;
        let cut = |v: f32| if v < min { 0.0 } else { v };
        let [fr, fg, fb, fd] = &mut self.out.bottom_up;
        for c in 0..CELLS {
            fr.0[c] = cut((p.rgb[c][0] - p.image_rgb[0]).abs() / 255.0);
            fg.0[c] = cut((p.rgb[c][1] - p.image_rgb[1]).abs() / 255.0);
            fb.0[c] = cut((p.rgb[c][2] - p.image_rgb[2]).abs() / 255.0);
            fd.0[c] = cut(((p.proximity[c] - p.image_proximity) / d_max).clamp(0.0, 1.0));
        }
    }

    /// The band value of a relative error e.
    fn band(&self, e: f32) -> f32 {
        for (edge, value) in self.config.bands.iter().zip(&self.config.band_values) {
            if e < *edge {
                return *value;
            }
        }
        0.0
    }

    fn top_down(&mut self, control: &TopDown) {
        self.out.top_down = control.emphasis;
        let min = self.config.min_value;
        let map = match control.emphasis {
            None => FeatureMap::default(),
            Some(Emphasis::Region) => self.region_maps[control.goals.region.index()],
            Some(Emphasis::Color) => {
                let mut m = FeatureMap::default();
                for c in 0..CELLS {
                    let rgb = self.pooled.rgb[c];
                    let e = (0..3)
                        .map(|k| (rgb[k] - control.goals.color[k]).abs() / 255.0)
                        .fold(0.0, f32::max);
                    m.0[c] = self.band(e);
                }
                m
            }
            Some(Emphasis::Distance) => {
                let mut m = FeatureMap::default();
                let goal = control.goals.distance;
                for c in 0..CELLS {
                    let e = (self.pooled.depth[c] - goal).abs() / goal;
                    m.0[c] = self.band(e);
                }
                m
            }
        };
        self.out.top_down_map = map;
        for v in &mut self.out.top_down_map.0 {
            if *v < min {
                *v = 0.0;
            }
        }
    }

    /// The sum of the enabled weights.
    fn weight_sum(&self) -> f32 {
        let bu: f32 = self.config.bottom_up_weights.iter().sum();
        bu + if self.out.top_down.is_some() {
            self.config.top_down_gain
        } else {
            0.0
        }
    }

    fn combine(&mut self) {
        let w = self.config.bottom_up_weights;
        let td_w = if self.out.top_down.is_some() {
            self.config.top_down_gain
        } else {
            0.0
        };
        let inv = 1.0 / self.weight_sum();
        let [fr, fg, fb, fd] = &self.out.bottom_up;
        let td = &self.out.top_down_map;
        for c in 0..CELLS {
            let s =
                w[0] * fr.0[c] + w[1] * fg.0[c] + w[2] * fb.0[c] + w[3] * fd.0[c] + td_w * td.0[c];
            self.out.combined.0[c] = (s * inv).clamp(0.0, 1.0);
        }
    }

    fn attentional_map(&mut self) {
        let t = self.step;
        let forget = u64::from(self.config.ior.forget);
        while self.traces.front().is_some_and(|tr| t - tr.step >= forget) {
            self.traces.pop_front();
        }
        let m = &mut self.out.attentional.0;
        *m = [0.0; CELLS];
        for tr in &self.traces {
            let mut e = self.effect[(t - tr.step) as usize];
            if e < 0.0 && tr.top_down {
                // Top-down winners excite but never inhibit.
                e = 0.0;
            }
            if e == 0.0 {
                continue;
            }
            let (tr_row, tr_col) = (tr.cell / SIDE, tr.cell % SIDE);
            let rows = &self.gauss[SIDE - 1 - tr_row..2 * SIDE - 1 - tr_row];
            let cols = &self.gauss[SIDE - 1 - tr_col..2 * SIDE - 1 - tr_col];
            for (m_row, g) in m.chunks_exact_mut(SIDE).zip(rows) {
                let g_row = e * g;
                for (v, gc) in m_row.iter_mut().zip(cols) {
                    *v += g_row * gc;
                }
            }
        }
        let m_max = self.config.ior.m_max;
        for v in m.iter_mut() {
            *v = (1.0 + *v).clamp(0.0, m_max);
        }
    }

    fn salience_and_winner(&mut self) {
        let out = &mut self.out;
        for c in 0..CELLS {
            out.salience.0[c] = out.attentional.0[c] * out.combined.0[c];
        }
        let (cell, value) = out.salience.argmax();
        out.winner = if value > self.config.winner_threshold {
            let w = self.config.bottom_up_weights;
            let bu: f32 = (0..4).map(|k| w[k] * out.bottom_up[k].0[cell]).sum();
            let td = if out.top_down.is_some() {
                self.config.top_down_gain * out.top_down_map.0[cell]
            } else {
                0.0
            };
            // Both terms share the denominator Σw, so comparing numerators suffices.
            Some(Winner {
                cell,
                salience: value,
                top_down: td > bu,
                color: [0.0; 3],
                depth: 0.0,
                moving: false,
            })
        } else {
            None
        };
        match out.winner {
            Some(win) => {
                if self.previous_winner != Some(win.cell) {
                    self.traces.push_back(Trace {
                        cell: win.cell,
                        step: self.step,
                        top_down: win.top_down,
                    });
                }
                self.previous_winner = Some(win.cell);
            }
            None => self.previous_winner = None,
        }
    }
}

impl Attention {
    /// What the winner looks like (its block's colour and depth) and whether it moves;
    /// then remembers this frame's proximity and head pose for the next step.
    fn describe_winner(&mut self, frame: &FrameView<'_>) {
        let prox = self.pooled.proximity;
        if let Some(w) = self.out.winner.as_mut() {
            let still = match (self.previous_head, frame.head) {
                (Some([y0, p0]), Some([y, p])) => (y0 - y).abs() + (p0 - p).abs() < HEAD_STILL,
                _ => false,
            };
            w.moving =
                still && (prox[w.cell] - self.previous_proximity[w.cell]).abs() > MOTION_THRESHOLD;
            w.color = self.pooled.rgb[w.cell];
            w.depth = block_depth(frame, w.cell, self.config.d_max);
        }
        self.previous_proximity = prox;
        self.previous_head = frame.head;
    }
}

/// Mean depth of one block, counting no hit as `d_max` (summed row by row).
fn block_depth(frame: &FrameView<'_>, cell: usize, d_max: f32) -> f32 {
    let (w, h) = (frame.width as usize, frame.height as usize);
    let (kw, kh) = (w / SIDE, h / SIDE);
    let (r0, c0) = ((cell / SIDE) * kh, (cell % SIDE) * kw);
    let mut sum = 0.0;
    for y in r0..r0 + kh {
        for &d in &frame.depth[y * w + c0..y * w + c0 + kw] {
            sum += if d.is_finite() { d } else { d_max };
        }
    }
    sum / (kw * kh) as f32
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

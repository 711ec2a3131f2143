//! Pooling: the mean colour, proximity and depth of every 16×16 block of a frame.

use crate::{Attention, CELLS, FrameView, SIDE};

/// Per-block sums of one frame.
pub(crate) struct Pooled {
    pub(crate) rgb: [[f32; 3]; CELLS],
    pub(crate) proximity: [f32; CELLS],
    pub(crate) depth: [f32; CELLS],
    pub(crate) image_rgb: [f32; 3],
    pub(crate) image_proximity: f32,
}

/// Column sums over one block row, reused between steps.
#[derive(Default)]
pub(crate) struct Columns {
    /// At most 16 rows of 255 are summed, so u16 holds them (and vectorises wider).
    rgb: Vec<u16>,
    proximity: Vec<f32>,
    depth: Vec<f32>,
}

impl Attention {
    /// Average-pools every channel to 16×16 (kernel = stride = size/16). Rows are
    /// first summed column-wise over a block row (vectorisable), then across blocks.
    /// The mean depth is pooled only when the distance map needs it.
    pub(crate) fn pool(&mut self, f: &FrameView<'_>, with_distance: bool) {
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
}

/// Mean depth of one block, counting no hit as `d_max` (summed row by row).
pub(crate) fn block_depth(frame: &FrameView<'_>, cell: usize, d_max: f32) -> f32 {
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

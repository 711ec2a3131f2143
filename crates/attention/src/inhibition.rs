//! Inhibition of return: the winners' traces, and the attentional map M they excite
//! and inhibit.

use crate::{Attention, CELLS, SIDE};

/// A winner's trace for inhibition of return.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Trace {
    pub(crate) cell: usize,
    pub(crate) step: u64,
    pub(crate) top_down: bool,
}

/// f(x) = e^(−x/τs) − e^(−x/τf), the shape of a trace's effect.
pub fn trace_shape(x: f32, tau_slow: f32, tau_fast: f32) -> f32 {
    (-x / tau_slow).exp() - (-x / tau_fast).exp()
}

impl Attention {
    pub(crate) fn attentional_map(&mut self) {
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
}

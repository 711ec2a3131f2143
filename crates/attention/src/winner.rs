//! The salience map L = M ⊙ C and its winner: the cell, what it looks like and
//! whether it moves.

use crate::inhibition::Trace;
use crate::pool::block_depth;
use crate::{Attention, CELLS, FrameView, SIDE};

/// A winner's block counts as moving when its mean proximity changed by more than
/// this (metres) between two frames taken with the head still.
pub const MOTION_THRESHOLD: f32 = 0.05;
/// The head counts as still when |Δyaw| + |Δpitch| stays below this (radians).
pub const HEAD_STILL: f32 = 1e-4;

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

impl Attention {
    pub(crate) fn salience_and_winner(&mut self) {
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
    pub(crate) fn describe_winner(&mut self, frame: &FrameView<'_>) {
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

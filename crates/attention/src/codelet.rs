//! The attention actor's adapter: a [`Frame`] and the [`AttentionControl`] in,
//! [`Salience`] out. It also tells cognition what the winner looks like (its block's
//! mean colour and depth) and whether it moves.

use crate::{
    Attention, AttentionConfig, AttentionControl, ConfigError, FrameView, Region, SIDE, TopDown,
};
use marta_runtime::messages::{self as msg, Frame, Message, Salience, frame_flags, salience_flags};
use marta_runtime::{Codelet, CodeletError};

/// A winner's block counts as moving when its mean proximity changed by more than
/// this (metres) while the head stood still.
pub const MOTION_THRESHOLD: f32 = 0.05;

/// The attentional system plus what it remembers of the previous frame.
pub struct AttentionCodelet {
    attention: Attention,
    previous_proximity: [f32; crate::CELLS],
    previous_head: Option<(f32, f32)>,
}

impl AttentionCodelet {
    /// Builds the attentional system.
    pub fn new(config: &AttentionConfig) -> Result<Self, ConfigError> {
        Ok(Self {
            attention: Attention::new(config)?,
            previous_proximity: [0.0; crate::CELLS],
            previous_head: None,
        })
    }
}

/// The domain control from the message.
pub fn control_from_message(c: &msg::AttentionControl) -> AttentionControl {
    AttentionControl {
        emphasis: match c.emphasis {
            1 => Some(TopDown::Color),
            2 => Some(TopDown::Distance),
            3 => Some(TopDown::Region),
            _ => None,
        },
        goal_color: c.goal_color,
        goal_distance: c.goal_distance,
        goal_region: Region::from_index(c.goal_region as usize).unwrap_or(Region::Centre),
    }
}

/// Mean depth of one block, counting no hit as `d_max`.
fn block_depth(frame: &Frame, cell: usize, d_max: f32) -> f32 {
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

impl Codelet for AttentionCodelet {
    const NAME: &'static str = "attention";
    type Input<'a> = (&'a Frame, &'a msg::AttentionControl);
    type Output<'a> = &'a mut Salience;

    fn process(
        &mut self,
        (frame, control): (&Frame, &msg::AttentionControl),
        out: &mut Salience,
    ) -> Result<(), CodeletError> {
        frame.check()?;
        control.check()?;
        if frame.header.step == 0 {
            self.attention.reset();
            self.previous_head = None;
        }
        let n = frame.pixels();
        let view = FrameView {
            width: frame.width,
            height: frame.height,
            rgb: &frame.rgb[..3 * n],
            depth: &frame.depth[..n],
        };
        let ctl = control_from_message(control);
        let o = self
            .attention
            .step(view, &ctl)
            .map_err(|e| CodeletError::failed(Self::NAME, e))?;
        for k in 0..4 {
            out.bottom_up[k] = o.bottom_up[k].0;
        }
        out.top_down = o.top_down_map.0;
        out.combined = o.combined.0;
        out.attentional = o.attentional.0;
        out.salience = o.salience.0;
        out.emphasis = control.emphasis;
        let mut flags = 0;
        if frame.flags & frame_flags::FELL != 0 {
            flags |= salience_flags::FELL;
        }
        if frame.flags & frame_flags::LIMIT_EXCEEDED != 0 {
            flags |= salience_flags::LIMIT_EXCEEDED;
        }
        let winner = o.winner;
        let prox = *self.attention.block_proximity();
        if let Some(w) = winner {
            flags |= salience_flags::WINNER;
            if w.top_down {
                flags |= salience_flags::WINNER_TOP_DOWN;
            }
            let still = self
                .previous_head
                .is_some_and(|(y, p)| (y - frame.yaw).abs() + (p - frame.pitch).abs() < 1e-4);
            if still && (prox[w.cell] - self.previous_proximity[w.cell]).abs() > MOTION_THRESHOLD {
                flags |= salience_flags::WINNER_MOVING;
            }
            out.winner_cell = w.cell as u32;
            out.winner_salience = w.salience;
            out.top_down_at_winner = out.top_down[w.cell];
            out.winner_color = self.attention.block_rgb()[w.cell];
            out.winner_depth = block_depth(frame, w.cell, self.attention.config().d_max);
        } else {
            out.winner_cell = 0;
            out.winner_salience = 0.0;
            out.top_down_at_winner = 0.0;
            out.winner_color = [0.0; 3];
            out.winner_depth = 0.0;
        }
        out.flags = flags;
        self.previous_proximity = prox;
        self.previous_head = Some((frame.yaw, frame.pitch));
        out.stamp(frame.header.episode, frame.header.step);
        Ok(())
    }
}

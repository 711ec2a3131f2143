//! The attention actor's adapter: a [`Frame`] and the [`AttentionControl`](msg::AttentionControl) in,
//! [`Salience`] out. A frame that begins an episode resets inhibition of return.

use crate::{Attention, AttentionConfig, AttentionConfigError, Emphasis, FrameView, TopDown};
use marta_runtime::messages::{
    self as msg, Frame, Message, Phase, Salience, optional, salience_flags,
};
use marta_runtime::{Codelet, CodeletError, MessageError};

/// The attentional system as an actor.
pub struct AttentionCodelet {
    attention: Attention,
}

impl AttentionCodelet {
    /// Builds the attentional system.
    pub fn new(config: &AttentionConfig) -> Result<Self, AttentionConfigError> {
        Ok(Self {
            attention: Attention::new(config)?,
        })
    }
}

/// The domain control from the message; a bad emphasis or region code is an error.
pub fn control_from_message(c: &msg::AttentionControl) -> Result<TopDown, MessageError> {
    const NAME: &str = "marta::AttentionControl";
    Ok(TopDown {
        emphasis: optional::<Emphasis>(NAME, "emphasis", c.emphasis)?,
        goals: c.goals()?,
    })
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
        frame.check_all()?;
        control.check()?;
        let ctl = control_from_message(control)?;
        if frame.header.begins_episode() {
            self.attention.reset();
        }
        let n = frame.pixels();
        let view = FrameView {
            width: frame.width,
            height: frame.height,
            rgb: &frame.rgb[..3 * n],
            depth: &frame.depth[..n],
            head: Some([frame.yaw, frame.pitch]),
        };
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
        let w = o.winner;
        let bit = |on: bool, b: u32| if on { b } else { 0 };
        out.flags = w.map_or(0, |w| {
            salience_flags::WINNER
                | bit(w.top_down, salience_flags::WINNER_TOP_DOWN)
                | bit(w.moving, salience_flags::WINNER_MOVING)
        });
        out.winner_cell = w.map_or(0, |w| w.cell as u32);
        out.winner_salience = w.map_or(0.0, |w| w.salience);
        out.top_down_at_winner = w.map_or(0.0, |w| out.top_down[w.cell]);
        out.winner_color = w.map_or([0.0; 3], |w| w.color);
        out.winner_depth = w.map_or(0.0, |w| w.depth);
        let phase = if frame.header.begins_episode() {
            Phase::Begin
        } else {
            Phase::Step
        };
        out.stamp_phase(frame.header.episode, frame.header.step, phase);
        Ok(())
    }
}

//! The combined feature map C: the weighted mean of the enabled feature maps.

use crate::{Attention, CELLS};

impl Attention {
    /// The sum of the enabled weights.
    fn weight_sum(&self) -> f32 {
        let bu: f32 = self.config.bottom_up_weights.iter().sum();
        bu + if self.out.top_down.is_some() {
            self.config.top_down_gain
        } else {
            0.0
        }
    }

    pub(crate) fn combine(&mut self) {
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
}

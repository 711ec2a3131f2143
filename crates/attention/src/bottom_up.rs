//! The bottom-up feature maps: each block's contrast with the whole image in red,
//! green, blue and proximity.

use crate::{Attention, CELLS};

impl Attention {
    pub(crate) fn bottom_up(&mut self) {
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
}

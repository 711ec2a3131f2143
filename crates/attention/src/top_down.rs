//! The top-down feature maps: how near each block is to volition's goal colour,
//! distance or region, for the emphasised one.

use crate::{Attention, CELLS, Emphasis, FeatureMap, TopDown};

impl Attention {
    /// The band value of a relative error e.
    fn band(&self, e: f32) -> f32 {
        for (edge, value) in self.config.bands.iter().zip(&self.config.band_values) {
            if e < *edge {
                return *value;
            }
        }
        0.0
    }

    pub(crate) fn top_down(&mut self, control: &TopDown) {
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
}

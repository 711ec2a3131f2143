//! Property tests on random frames: ranges, the winner, determinism.

#![allow(clippy::unwrap_used)]

use marta_attention::*;
use proptest::prelude::*;

fn frame(side: u32) -> impl Strategy<Value = (Vec<u8>, Vec<f32>)> {
    let n = (side * side) as usize;
    (
        prop::collection::vec(any::<u8>(), 3 * n),
        prop::collection::vec(
            prop_oneof![8 => 0.0f32..15.0, 1 => Just(f32::INFINITY), 1 => Just(f32::NAN)],
            n,
        ),
    )
}

fn control() -> impl Strategy<Value = TopDown> {
    (0usize..4, any::<[u8; 3]>(), 0.1f32..12.0, 0usize..5).prop_map(|(e, c, d, r)| TopDown {
        emphasis: [
            None,
            Some(Emphasis::Color),
            Some(Emphasis::Distance),
            Some(Emphasis::Region),
        ][e],
        goals: Goals {
            color: c.map(f32::from),
            distance: d,
            region: Region::from_index(r).unwrap(),
        },
    })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn maps_stay_in_range_and_the_winner_is_the_argmax(
        frames in prop::collection::vec(frame(64), 1..4),
        controls in prop::collection::vec(control(), 12),
    ) {
        let mut a = Attention::new(&AttentionConfig::default()).unwrap();
        for k in 0..12 {
            let (rgb, depth) = &frames[k % frames.len()];
            let out = a.step(FrameView::new(64, 64, rgb, depth), &controls[k]).unwrap();
            for m in out.bottom_up.iter().chain([&out.top_down_map, &out.combined]) {
                prop_assert!(m.0.iter().all(|v| (0.0..=1.0).contains(v)));
            }
            prop_assert!(out.attentional.0.iter().all(|v| (0.0..=2.0).contains(v)));
            let (best, value) = out.salience.argmax();
            match out.winner {
                Some(w) => {
                    prop_assert_eq!(w.cell, best);
                    prop_assert!(value > 0.001);
                    // Lowest index among the maxima.
                    prop_assert!(out.salience.0[..best].iter().all(|&v| v < value));
                    prop_assert!(out.salience.0.iter().all(|&v| v <= value));
                }
                None => prop_assert!(value <= 0.001),
            }
        }
    }

    #[test]
    fn the_output_is_deterministic(
        frames in prop::collection::vec(frame(32), 1..3),
        controls in prop::collection::vec(control(), 8),
    ) {
        let run = || {
            let mut a = Attention::new(&AttentionConfig::default()).unwrap();
            (0..8).map(|k| {
                let (rgb, depth) = &frames[k % frames.len()];
                a.step(FrameView::new(32, 32, rgb, depth), &controls[k]).unwrap().clone()
            }).collect::<Vec<_>>()
        };
        let (x, y) = (run(), run());
        for (a, b) in x.iter().zip(&y) {
            prop_assert_eq!(format!("{a:?}"), format!("{b:?}"));
        }
    }
}

//! Hand-computed checks of every attention formula (docs/attention.md).

#![allow(clippy::unwrap_used)]

use marta_attention::*;

/// A test image: uniform colour and depth, with blocks painted in.
struct Img {
    w: u32,
    rgb: Vec<u8>,
    depth: Vec<f32>,
}

impl Img {
    fn new(w: u32, color: [u8; 3], depth: f32) -> Self {
        let n = (w * w) as usize;
        Self {
            w,
            rgb: color.repeat(n),
            depth: vec![depth; n],
        }
    }
    /// Paints the 16×16 cell (row, col) with a colour and a depth.
    fn cell(&mut self, row: usize, col: usize, color: [u8; 3], depth: f32) -> &mut Self {
        let k = self.w as usize / SIDE;
        for y in row * k..(row + 1) * k {
            for x in col * k..(col + 1) * k {
                let i = y * self.w as usize + x;
                self.rgb[3 * i..3 * i + 3].copy_from_slice(&color);
                self.depth[i] = depth;
            }
        }
        self
    }
    fn view(&self) -> FrameView<'_> {
        FrameView::new(self.w, self.w, &self.rgb, &self.depth)
    }
}

fn attention() -> Attention {
    Attention::new(&AttentionConfig::default()).unwrap()
}

const GREY: [u8; 3] = [128, 128, 128];

#[test]
fn a_red_square_on_grey_peaks_f_r_at_exactly_its_blocks() {
    let mut img = Img::new(64, GREY, 5.0);
    let square = [(4, 6), (4, 7), (5, 6), (5, 7)];
    for (r, c) in square {
        img.cell(r, c, [255, 0, 0], 5.0);
    }
    let mut a = attention();
    let out = a.step(img.view(), &TopDown::default()).unwrap();
    let fr = &out.bottom_up[0];
    // Image mean of R: 4 of 256 cells are 255, the rest 128.
    let mean = (252.0 * 128.0 + 4.0 * 255.0) / 256.0;
    let peak = (255.0 - mean) / 255.0;
    let rest = (mean - 128.0) / 255.0;
    for c in 0..CELLS {
        let expected = if square.contains(&(c / 16, c % 16)) {
            peak
        } else {
            rest
        };
        assert!(
            (fr.0[c] - expected).abs() < 1e-6,
            "cell {c}: {} vs {expected}",
            fr.0[c]
        );
    }
    assert!(peak > 10.0 * rest);
    // The winner is the first cell of the square (ties go to the lowest index).
    assert_eq!(out.winner.unwrap().cell, 4 * 16 + 6);
}

#[test]
fn a_near_box_peaks_f_d_and_far_things_are_zero() {
    let mut img = Img::new(64, GREY, 5.0);
    img.cell(10, 3, GREY, 1.0);
    let mut a = attention();
    let out = a.step(img.view(), &TopDown::default()).unwrap();
    let fd = &out.bottom_up[3];
    // Proximity p = 10 − d: 5 everywhere, 9 in the box.
    let mean = (255.0 * 5.0 + 9.0) / 256.0;
    assert!((fd.0[10 * 16 + 3] - (9.0 - mean) / 10.0).abs() < 1e-6);
    assert!(fd.0.iter().enumerate().all(|(c, &v)| c == 163 || v == 0.0));
    assert_eq!(fd.argmax().0, 163);
}

#[test]
fn no_hit_and_far_pixels_have_zero_proximity() {
    let mut img = Img::new(64, GREY, f32::INFINITY);
    img.cell(0, 0, GREY, 12.0)
        .cell(0, 1, GREY, f32::NAN)
        .cell(0, 2, GREY, 9.0);
    let mut a = attention();
    let out = a.step(img.view(), &TopDown::default()).unwrap();
    let fd = &out.bottom_up[3];
    let mean = 1.0 / 256.0; // only cell 2 has p = 1
    assert!((fd.0[2] - (1.0 - mean) / 10.0).abs() < 1e-6);
    assert_eq!(fd.0[0], 0.0);
    assert_eq!(fd.0[1], 0.0);
}

#[test]
fn values_below_0_001_are_set_to_zero() {
    // One cell one grey level brighter: |129 − mean| / 255 ≈ 0.0039 there, ≈ 0.000015 elsewhere.
    let mut img = Img::new(64, GREY, 5.0);
    img.cell(7, 7, [129, 129, 129], 5.0);
    let mut a = attention();
    let out = a.step(img.view(), &TopDown::default()).unwrap();
    let fr = &out.bottom_up[0];
    assert!(fr.0[7 * 16 + 7] > 0.003);
    assert_eq!(fr.0.iter().filter(|&&v| v > 0.0).count(), 1);
}

/// The top-down map of a frame whose cell 0 holds `color` and `depth`.
fn top_down_at_cell0(color: [u8; 3], depth: f32, control: TopDown) -> f32 {
    let mut img = Img::new(64, GREY, 5.0);
    img.cell(0, 0, color, depth);
    let mut a = attention();
    a.step(img.view(), &control).unwrap().top_down_map.0[0]
}

#[test]
fn colour_bands_switch_exactly_at_0_2_0_4_0_6_0_8() {
    // e = |mean − goal| / 255 with goal 0: k/255 for k = 51, 102, 153, 204 is exactly the edge.
    let control = TopDown {
        emphasis: Some(Emphasis::Color),
        goals: Goals {
            color: [0.0, 0.0, 0.0],
            ..TopDown::default().goals
        },
    };
    let cases = [
        (50, 1.0),
        (51, 0.75),
        (101, 0.75),
        (102, 0.5),
        (152, 0.5),
        (153, 0.25),
        (203, 0.25),
        (204, 0.0),
        (255, 0.0),
        (0, 1.0),
    ];
    for (level, expected) in cases {
        // The largest channel difference decides.
        let v = top_down_at_cell0([level, 0, level / 2], 5.0, control);
        assert_eq!(v, expected, "level {level}");
    }
}

#[test]
fn distance_bands_switch_exactly_at_0_2_0_4_0_6_0_8() {
    let control = TopDown {
        emphasis: Some(Emphasis::Distance),
        goals: Goals {
            distance: 5.0,
            ..TopDown::default().goals
        },
    };
    let cases = [
        (5.0, 1.0),
        (5.99, 1.0),
        (6.0, 0.75),
        (4.0, 0.75),
        (7.0, 0.5),
        (8.0, 0.25),
        (9.0, 0.0),
        (3.0, 0.5),
        (2.0, 0.25),
        (1.0, 0.0),
    ];
    for (d, expected) in cases {
        assert_eq!(top_down_at_cell0(GREY, d, control), expected, "depth {d}");
    }
    // No hit counts as d_max = 10 m: e = 1.
    assert_eq!(top_down_at_cell0(GREY, f32::INFINITY, control), 0.0);
}

#[test]
fn region_rings_have_the_right_values() {
    let mut a = attention();
    let img = Img::new(64, GREY, 5.0);
    let mut map = |region| {
        let control = TopDown {
            emphasis: Some(Emphasis::Region),
            goals: Goals {
                region,
                ..TopDown::default().goals
            },
        };
        a.step(img.view(), &control).unwrap().top_down_map
    };
    let tl = map(Region::TopLeft);
    for (row, col, v) in [
        (0, 0, 1.0),
        (7, 7, 1.0),
        (0, 8, 0.75),
        (8, 8, 0.75),
        (0, 9, 0.5),
        (10, 3, 0.25),
        (0, 11, 0.0),
        (15, 15, 0.0),
    ] {
        assert_eq!(tl.at(row, col), v, "top-left ({row}, {col})");
    }
    let br = map(Region::BottomRight);
    assert_eq!(
        (br.at(15, 15), br.at(7, 8), br.at(5, 8), br.at(4, 8)),
        (1.0, 0.75, 0.25, 0.0)
    );
    let centre = map(Region::Centre);
    for (row, col, v) in [
        (4, 4, 1.0),
        (11, 11, 1.0),
        (3, 4, 0.75),
        (2, 2, 0.5),
        (1, 6, 0.25),
        (0, 0, 0.0),
        (15, 8, 0.0),
    ] {
        assert_eq!(centre.at(row, col), v, "centre ({row}, {col})");
    }
    let tr = map(Region::TopRight);
    assert_eq!((tr.at(0, 15), tr.at(0, 7), tr.at(8, 15)), (1.0, 0.75, 0.75));
    let bl = map(Region::BottomLeft);
    assert_eq!((bl.at(15, 0), bl.at(15, 8), bl.at(7, 0)), (1.0, 0.75, 0.75));
}

#[test]
fn the_combined_map_is_the_weighted_mean_of_the_enabled_maps() {
    let cfg = AttentionConfig {
        bottom_up_weights: [1.0, 2.0, 0.5, 3.0],
        top_down_gain: 4.0,
        ..Default::default()
    };
    let mut a = Attention::new(&cfg).unwrap();
    let mut img = Img::new(64, GREY, 5.0);
    img.cell(3, 3, [200, 40, 90], 2.0)
        .cell(9, 12, [20, 200, 90], 8.0);
    for emphasis in [None, Some(Emphasis::Color), Some(Emphasis::Region)] {
        let control = TopDown {
            emphasis,
            goals: Goals {
                color: [200.0, 40.0, 90.0],
                region: Region::BottomRight,
                ..TopDown::default().goals
            },
        };
        let out = a.step(img.view(), &control).unwrap().clone();
        let w = cfg.bottom_up_weights;
        let td_w = if emphasis.is_some() { 4.0 } else { 0.0 };
        for c in 0..CELLS {
            let num: f32 = (0..4).map(|k| w[k] * out.bottom_up[k].0[c]).sum::<f32>()
                + td_w * out.top_down_map.0[c];
            let expected = num / (w.iter().sum::<f32>() + td_w);
            assert!(
                (out.combined.0[c] - expected).abs() < 1e-6,
                "{emphasis:?} cell {c}"
            );
        }
    }
}

#[test]
fn a_uniform_frame_has_no_salience() {
    let img = Img::new(128, GREY, 3.0);
    let mut a = attention();
    let out = a.step(img.view(), &TopDown::default()).unwrap();
    assert!(out.no_salience());
    assert!(out.combined.0.iter().all(|&v| v == 0.0));
}

#[test]
fn the_winner_is_top_down_when_the_emphasised_map_dominates() {
    let mut img = Img::new(64, GREY, 5.0);
    img.cell(2, 2, [255, 255, 255], 5.0)
        .cell(12, 12, [140, 120, 128], 5.0);
    let mut a = attention();
    let bottom_up = a
        .step(img.view(), &TopDown::default())
        .unwrap()
        .winner
        .unwrap();
    assert_eq!(bottom_up.cell, 2 * 16 + 2);
    assert!(!bottom_up.top_down);
    a.reset();
    let control = TopDown {
        emphasis: Some(Emphasis::Color),
        goals: Goals {
            color: [140.0, 120.0, 128.0],
            ..TopDown::default().goals
        },
    };
    let out = a.step(img.view(), &control).unwrap();
    let w = out.winner.unwrap();
    assert!(w.top_down, "{w:?}");
    // Every grey cell is also within band 1 of that goal, so ties go to cell 0.
    assert_eq!(out.top_down_map.0[12 * 16 + 12], 1.0);
}

fn f(x: f32) -> f32 {
    trace_shape(x, 5.0, 0.5)
}

#[test]
fn each_ior_phase_happens_at_its_step() {
    // One salient cell: it wins at step 0 and stays the winner, so it leaves one trace.
    let mut img = Img::new(64, GREY, 5.0);
    img.cell(8, 8, [255, 0, 0], 5.0);
    let mut a = attention();
    let spot = 8 * 16 + 8;
    let neighbour = 8 * 16 + 9;
    for t in 0..60u32 {
        let out = a.step(img.view(), &TopDown::default()).unwrap();
        assert_eq!(out.winner.unwrap().cell, spot);
        let m = out.attentional.0[spot];
        let mn = out.attentional.0[neighbour];
        let g1 = (-0.5f32).exp();
        match t {
            0..=10 => assert_eq!(m, 1.0, "step {t}: no effect before 10 (f(0) = 0 at 10)"),
            11..=19 => {
                assert!(m > 1.0, "step {t}: excitation");
                assert!((m - (1.0 + f((t - 10) as f32))).abs() < 1e-6);
                assert!(
                    (mn - (1.0 + g1 * f((t - 10) as f32))).abs() < 1e-6,
                    "spread to the neighbour"
                );
            }
            20 => assert_eq!(m, 1.0, "f(0) = 0 at the switch"),
            21..=39 => {
                assert!(m < 1.0, "step {t}: inhibition");
                assert!((m - (1.0 - f((t - 20) as f32))).abs() < 1e-6);
            }
            _ => assert_eq!(
                m, 1.0,
                "step {t}: back to baseline once the trace is dropped"
            ),
        }
        // Far away the map stays at 1 up to the tail of the Gaussian.
        assert!((out.attentional.0[0] - 1.0).abs() < 1e-9);
    }
}

#[test]
fn top_down_winners_excite_but_do_not_inhibit() {
    let mut img = Img::new(64, GREY, 5.0);
    img.cell(8, 8, [200, 30, 30], 5.0);
    let mut a = attention();
    let control = TopDown {
        emphasis: Some(Emphasis::Color),
        goals: Goals {
            color: [200.0, 30.0, 30.0],
            ..TopDown::default().goals
        },
    };
    let mut ms = Vec::new();
    for _ in 0..40 {
        let out = a.step(img.view(), &control).unwrap();
        let w = out.winner.unwrap();
        assert!(w.top_down && w.cell == 136);
        ms.push(out.attentional.0[136]);
    }
    assert!(ms[15] > 1.0);
    assert!(ms[21..40].iter().all(|&m| m == 1.0), "{ms:?}");
}

#[test]
fn in_a_static_scene_with_two_spots_the_winner_alternates_because_of_ior() {
    let mut img = Img::new(64, GREY, 5.0);
    img.cell(3, 3, [255, 0, 0], 5.0)
        .cell(12, 12, [235, 15, 15], 5.0);
    let (a_cell, b_cell) = (3 * 16 + 3, 12 * 16 + 12);
    let mut a = attention();
    let winners: Vec<usize> = (0..200)
        .map(|_| {
            a.step(img.view(), &TopDown::default())
                .unwrap()
                .winner
                .unwrap()
                .cell
        })
        .collect();
    assert_eq!(winners[0], a_cell);
    assert!(winners.iter().all(|&w| w == a_cell || w == b_cell));
    let switches = winners.windows(2).filter(|p| p[0] != p[1]).count();
    assert!(switches >= 4, "only {switches} switches: {winners:?}");
    // Without IOR (traces dropped before they act) the stronger spot would always win.
    let cfg = AttentionConfig {
        ior: IorConfig {
            excite_start: 997,
            inhibit_start: 998,
            forget: 999,
            ..Default::default()
        },
        ..Default::default()
    };
    let mut no_ior = Attention::new(&cfg).unwrap();
    assert!((0..200).all(|_| {
        no_ior
            .step(img.view(), &TopDown::default())
            .unwrap()
            .winner
            .unwrap()
            .cell
            == a_cell
    }));
}

#[test]
fn pooling_and_thresholds_agree_at_64_128_and_256() {
    let mut outs = Vec::new();
    for w in [64u32, 128, 256] {
        let mut img = Img::new(w, GREY, 4.0);
        img.cell(1, 2, [250, 10, 10], 1.5)
            .cell(6, 14, [10, 200, 30], 2.5)
            .cell(13, 5, [20, 20, 240], f32::INFINITY)
            .cell(9, 9, [129, 128, 128], 4.0);
        let mut a = attention();
        let control = TopDown {
            emphasis: Some(Emphasis::Distance),
            goals: Goals {
                distance: 2.0,
                ..TopDown::default().goals
            },
        };
        outs.push(a.step(img.view(), &control).unwrap().clone());
    }
    for o in &outs[1..] {
        for k in 0..4 {
            for c in 0..CELLS {
                assert!((o.bottom_up[k].0[c] - outs[0].bottom_up[k].0[c]).abs() < 1e-5);
            }
        }
        assert_eq!(o.top_down_map, outs[0].top_down_map);
        assert_eq!(o.winner.map(|w| w.cell), outs[0].winner.map(|w| w.cell));
    }
}

#[test]
fn bad_frames_and_goals_are_errors_not_panics() {
    let img = Img::new(64, GREY, 5.0);
    let mut a = attention();
    let short = FrameView::new(64, 64, &img.rgb[..100], &img.depth);
    assert!(matches!(
        a.step(short, &TopDown::default()),
        Err(AttentionError::Frame { .. })
    ));
    let odd = FrameView::new(60, 64, &img.rgb, &img.depth);
    assert!(a.step(odd, &TopDown::default()).is_err());
    let control = TopDown {
        emphasis: Some(Emphasis::Distance),
        goals: Goals {
            distance: 0.0,
            ..TopDown::default().goals
        },
    };
    assert!(matches!(
        a.step(img.view(), &control),
        Err(AttentionError::Control(_))
    ));
}

#[test]
fn non_square_frames_work() {
    let (w, h) = (128u32, 64u32);
    let mut rgb = GREY.repeat((w * h) as usize);
    let depth = vec![5.0; (w * h) as usize];
    // Paint cell (row 0, col 15): pixels x 120..128, y 0..4.
    for y in 0..4 {
        for x in 120..128 {
            let i = (y * w + x) as usize;
            rgb[3 * i..3 * i + 3].copy_from_slice(&[255, 0, 0]);
        }
    }
    let mut a = attention();
    let out = a
        .step(FrameView::new(w, h, &rgb, &depth), &TopDown::default())
        .unwrap();
    assert_eq!(out.winner.unwrap().cell, 15);
}

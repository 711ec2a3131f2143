//! One full attention step at 64², 128² and 256² on a rendered-like frame.

use criterion::{Criterion, criterion_group, criterion_main};
use marta_attention::{Attention, AttentionConfig, Emphasis, FrameView, TopDown};
use std::hint::black_box;

fn frame(side: u32) -> (Vec<u8>, Vec<f32>) {
    let n = (side * side) as usize;
    let mut rgb = Vec::with_capacity(3 * n);
    let mut depth = Vec::with_capacity(n);
    for i in 0..n {
        let (x, y) = (
            (i as u32 % side) as f32 / side as f32,
            (i as u32 / side) as f32 / side as f32,
        );
        rgb.extend_from_slice(&[(255.0 * x) as u8, (255.0 * y) as u8, 128]);
        depth.push(if y < 0.3 {
            f32::INFINITY
        } else {
            0.5 + 6.0 * (1.0 - y) + x
        });
    }
    (rgb, depth)
}

fn bench(c: &mut Criterion) {
    for side in [64u32, 128, 256] {
        let (rgb, depth) = frame(side);
        let mut a = Attention::new(&AttentionConfig::default()).expect("defaults are valid");
        let view = FrameView::new(side, side, &rgb, &depth);
        let bottom_up = TopDown::default();
        c.bench_function(&format!("attention step {side}x{side} bottom-up"), |b| {
            b.iter(|| black_box(a.step(black_box(view), &bottom_up).map(|o| o.winner)))
        });
        let color = TopDown {
            emphasis: Some(Emphasis::Color),
            ..Default::default()
        };
        c.bench_function(
            &format!("attention step {side}x{side} top-down colour"),
            |b| b.iter(|| black_box(a.step(black_box(view), &color).map(|o| o.winner))),
        );
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);

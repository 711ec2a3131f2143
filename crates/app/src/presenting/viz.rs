//! Pictures for people: PNG files of the camera colour, false-colour depth, the id
//! mask, and a top-down overview of the arena.

use crate::store::Result;
use crate::store::write_atomic;
use marta_sim::math::{Pose, Vec3};
use marta_sim::{BlockInfo, Image, Intrinsics, object_id};
use plotters::prelude::*;
use std::path::Path;

/// Encodes an RGB image as PNG, scaled up by `scale` (nearest neighbour), and writes it
/// atomically.
pub fn write_png(path: &Path, width: u32, height: u32, rgb: &[u8], scale: u32) -> Result<()> {
    let (sw, sh) = (width * scale, height * scale);
    let mut big = Vec::with_capacity((sw * sh * 3) as usize);
    for y in 0..sh {
        for x in 0..sw {
            let i = (((y / scale) * width + x / scale) * 3) as usize;
            big.extend_from_slice(&rgb[i..i + 3]);
        }
    }
    let mut out = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut out, sw, sh);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        let mut w = enc.write_header()?;
        w.write_image_data(&big)?;
    }
    Ok(write_atomic(path, &out)?)
}

/// A scale that makes small camera images at least 256 pixels wide.
pub fn display_scale(width: u32) -> u32 {
    (256 / width.max(1)).max(1)
}

/// Depth in false colour (viridis, near is dark), black where nothing was hit.
pub fn depth_rgb(frame: &Image, max_depth: f32) -> Vec<u8> {
    let mut out = Vec::with_capacity(frame.depth.len() * 3);
    for &d in &frame.depth {
        if d.is_finite() {
            let t = (d / max_depth).clamp(0.0, 1.0);
            let c = ViridisRGB::get_color(t);
            out.extend_from_slice(&[c.0, c.1, c.2]);
        } else {
            out.extend_from_slice(&[0, 0, 0]);
        }
    }
    out
}

/// A fixed colour for each object id.
pub fn id_color(id: u16) -> [u8; 3] {
    match id {
        object_id::NONE => [0, 0, 0],
        object_id::FLOOR => [110, 110, 110],
        object_id::WALL => [200, 190, 170],
        object_id::PIONEER => [230, 30, 30],
        object_id::MARTA_BODY => [250, 200, 60],
        k if object_id::is_screen(k) => [90, 70, 50],
        k if k < object_id::BLOCK_BASE => [255, 0, 255],
        k => {
            // Blocks: distinct hues by index.
            let h = ((k - object_id::BLOCK_BASE) as f64 * 0.618_034).fract();
            let c = HSLColor(h, 0.7, 0.5).to_rgba();
            [c.0, c.1, c.2]
        }
    }
}

/// The id mask in fixed colours.
pub fn ids_rgb(frame: &Image) -> Vec<u8> {
    frame.ids.iter().flat_map(|&i| id_color(i)).collect()
}

/// What the overview draws.
pub struct Overview<'a> {
    /// Arena side, metres.
    pub arena_size: f32,
    /// Arena centre.
    pub arena_center: [f32; 2],
    /// The blocks.
    pub blocks: &'a [BlockInfo],
    /// The screens (stage 4's world).
    pub screens: &'a [marta_sim::config::ScreenConfig],
    /// The Pioneer's path, (x, y) per step.
    pub pioneer_path: &'a [(f32, f32)],
    /// The Pioneer's last pose.
    pub pioneer: Pose,
    /// The Pioneer's half extents.
    pub pioneer_half: Vec3,
    /// Marta's camera.
    pub camera: Pose,
    /// The camera's intrinsics (for the view cone).
    pub intrinsics: Intrinsics,
}

fn footprint(pose: &Pose, half: Vec3) -> Vec<(f32, f32)> {
    [(1.0, 1.0), (1.0, -1.0), (-1.0, -1.0), (-1.0, 1.0)]
        .iter()
        .map(|(sx, sy)| {
            let p = pose.transform_point(Vec3::new(sx * half.x, sy * half.y, 0.0));
            (p.x, p.y)
        })
        .collect()
}

/// Draws the top-down overview into a PNG file (see [`overview_rgb`]).
pub fn draw_overview(path: &Path, o: &Overview<'_>, size: u32) -> Result<()> {
    write_png(path, size, size, &overview_rgb(o, size)?, 1)
}

/// The top-down overview as `size`×`size` RGB bytes, with Marta's forward (+x) pointing
/// up and +y to the left.
pub fn overview_rgb(o: &Overview<'_>, size: u32) -> Result<Vec<u8>> {
    let mut buf = vec![0u8; (size * size * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (size, size)).into_drawing_area();
        root.fill(&RGBColor(245, 245, 245))?;
        let half = o.arena_size / 2.0 + 0.2;
        let [cx, cy] = o.arena_center;
        // Screen x is world −y and screen y is world x, so Marta's forward points up.
        let mut chart = ChartBuilder::on(&root)
            .margin(4)
            .build_cartesian_2d(-(cy + half)..-(cy - half), (cx - half)..(cx + half))?;
        let map = |pts: &[(f32, f32)]| pts.iter().map(|&(x, y)| (-y, x)).collect::<Vec<_>>();
        let a = o.arena_size / 2.0;
        chart.draw_series(std::iter::once(Polygon::new(
            map(&[
                (cx - a, cy - a),
                (cx + a, cy - a),
                (cx + a, cy + a),
                (cx - a, cy + a),
            ]),
            RGBColor(160, 160, 160).filled(),
        )))?;
        // The view cone, 4 m long.
        let fwd = o.camera.rotation * Vec3::X;
        let yaw = fwd.y.atan2(fwd.x);
        let hfov = (o.intrinsics.width as f32 / 2.0 / o.intrinsics.focal).atan();
        let c = o.camera.translation;
        let tip = |ang: f32| (c.x + 4.0 * ang.cos(), c.y + 4.0 * ang.sin());
        chart.draw_series(std::iter::once(Polygon::new(
            map(&[(c.x, c.y), tip(yaw + hfov), tip(yaw - hfov)]),
            RGBColor(255, 230, 120).mix(0.55).filled(),
        )))?;
        for b in o.blocks {
            let col = RGBColor(
                (b.color[0] * 255.0) as u8,
                (b.color[1] * 255.0) as u8,
                (b.color[2] * 255.0) as u8,
            );
            chart.draw_series(std::iter::once(Polygon::new(
                map(&footprint(&b.pose, b.half_extents)),
                col.filled(),
            )))?;
        }
        for s in o.screens {
            let pose = Pose::from_parts(
                Vec3::new(s.center[0], s.center[1], 0.0),
                marta_sim::math::Rot3::from_rotation_z(s.yaw),
            );
            let half = Vec3::new(s.size[0].max(0.04), s.size[1], 0.0) / 2.0;
            chart.draw_series(std::iter::once(Polygon::new(
                map(&footprint(&pose, half)),
                RGBColor(70, 60, 50).filled(),
            )))?;
        }
        chart.draw_series(std::iter::once(PathElement::new(
            map(o.pioneer_path),
            RGBColor(200, 40, 40).stroke_width(2),
        )))?;
        chart.draw_series(std::iter::once(Polygon::new(
            map(&footprint(&o.pioneer, o.pioneer_half)),
            RGBColor(220, 20, 20).filled(),
        )))?;
        // Marta: her seat at the origin.
        chart.draw_series(std::iter::once(Polygon::new(
            map(&[(-0.21, -0.16), (0.11, -0.16), (0.11, 0.16), (-0.21, 0.16)]),
            RGBColor(250, 200, 60).filled(),
        )))?;
        root.present()?;
    }
    Ok(buf)
}

/// A 16×16 map in viridis, values scaled by 1/`max`, as 16×16 RGB bytes.
pub fn map_rgb(map: &[f32; 256], max: f32) -> Vec<u8> {
    map.iter()
        .flat_map(|&v| {
            let c = ViridisRGB::get_color((v / max).clamp(0.0, 1.0));
            [c.0, c.1, c.2]
        })
        .collect()
}

/// Nearest-neighbour resize of an RGB image to `side`×`side`.
pub fn resize(rgb: &[u8], width: u32, height: u32, side: u32) -> Vec<u8> {
    let mut out = Vec::with_capacity((side * side * 3) as usize);
    for y in 0..side {
        for x in 0..side {
            let (sx, sy) = (x * width / side, y * height / side);
            let i = ((sy * width + sx) * 3) as usize;
            out.extend_from_slice(&rgb[i..i + 3]);
        }
    }
    out
}

/// Draws a `thickness`-pixel rectangle outline of 16×16 cell `cell` on a square image.
pub fn outline_cell(rgb: &mut [u8], side: u32, cell: usize, color: [u8; 3], thickness: u32) {
    let k = side / 16;
    let (r0, c0) = ((cell / 16) as u32 * k, (cell % 16) as u32 * k);
    for y in r0..r0 + k {
        for x in c0..c0 + k {
            let edge = y < r0 + thickness
                || y >= r0 + k - thickness
                || x < c0 + thickness
                || x >= c0 + k - thickness;
            if edge {
                let i = ((y * side + x) * 3) as usize;
                rgb[i..i + 3].copy_from_slice(&color);
            }
        }
    }
}

/// The camera image with the salience map blended over it (red, by salience).
pub fn salience_overlay(frame_rgb: &[u8], side: u32, salience: &[f32; 256]) -> Vec<u8> {
    let (_, hi) = salience
        .iter()
        .fold((0.0f32, 0.0f32), |(lo, hi), &v| (lo.min(v), hi.max(v)));
    let mut out = frame_rgb.to_vec();
    let k = side / 16;
    for y in 0..side {
        for x in 0..side {
            let cell = ((y / k) * 16 + x / k) as usize;
            let a = if hi > 0.0 {
                0.7 * salience[cell] / hi
            } else {
                0.0
            };
            let i = ((y * side + x) * 3) as usize;
            let heat = [255.0, 40.0, 0.0];
            for c in 0..3 {
                out[i + c] = (f32::from(out[i + c]) * (1.0 - a) + heat[c] * a) as u8;
            }
        }
    }
    out
}

/// The gap between tiles, pixels.
const GAP: u32 = 6;

/// Tiles square RGB images of side `side` into a grid `cols` wide, with a gap.
pub fn tile(images: &[Vec<u8>], side: u32, cols: u32) -> (u32, u32, Vec<u8>) {
    tile_rect(images, side, side, cols)
}

/// Tiles RGB images `side` wide and `tall` high into a grid `cols` wide, with a gap.
fn tile_rect(images: &[Vec<u8>], side: u32, tall: u32, cols: u32) -> (u32, u32, Vec<u8>) {
    let rows = (images.len() as u32).div_ceil(cols);
    let (w, h) = (
        cols * side + (cols + 1) * GAP,
        rows * tall + (rows + 1) * GAP,
    );
    let mut out = vec![255u8; (w * h * 3) as usize];
    for (k, img) in images.iter().enumerate() {
        let (tx, ty) = (k as u32 % cols, k as u32 / cols);
        let (x0, y0) = (GAP + tx * (side + GAP), GAP + ty * (tall + GAP));
        for y in 0..tall {
            let dst = (((y0 + y) * w + x0) * 3) as usize;
            let src = (y * side * 3) as usize;
            out[dst..dst + (side * 3) as usize]
                .copy_from_slice(&img[src..src + (side * 3) as usize]);
        }
    }
    (w, h, out)
}

/// Height of the title band over each row of [`tile_titled`].
pub const TITLE_BAND: u32 = 30;

/// Tiles square RGB images like [`tile`], with `titles[k]` centred in a band over
/// image `k`.
pub fn tile_titled(
    images: &[Vec<u8>],
    titles: &[&str],
    side: u32,
    cols: u32,
) -> Result<(u32, u32, Vec<u8>)> {
    register_font();
    // Each tile grows by the band on top; the images go in below it.
    let tall = side + TITLE_BAND;
    let framed: Vec<Vec<u8>> = images
        .iter()
        .map(|img| {
            let mut out = vec![255u8; (side * tall * 3) as usize];
            out[(side * TITLE_BAND * 3) as usize..].copy_from_slice(img);
            out
        })
        .collect();
    let (w, h, mut out) = tile_rect(&framed, side, tall, cols);
    {
        let root = BitMapBackend::with_buffer(&mut out, (w, h)).into_drawing_area();
        let style = TextStyle::from(("sans-serif", 20).into_font())
            .color(&BLACK)
            .pos(plotters::style::text_anchor::Pos::new(
                plotters::style::text_anchor::HPos::Center,
                plotters::style::text_anchor::VPos::Center,
            ));
        for (k, title) in titles.iter().enumerate().take(framed.len()) {
            let (tx, ty) = (k as u32 % cols, k as u32 / cols);
            let x = GAP + tx * (side + GAP) + side / 2;
            let y = GAP + ty * (tall + GAP) + TITLE_BAND / 2;
            root.draw(&Text::new(*title, (x as i32, y as i32), &style))?;
        }
        root.present()?;
    }
    Ok((w, h, out))
}

/// Makes the sans-serif font available to the charts.
pub fn register_font() {
    let _ = plotters::style::register_font(
        "sans-serif",
        FontStyle::Normal,
        epaint_default_fonts::UBUNTU_LIGHT,
    );
}

//! Pictures of a recording's step: the paper-style panel, and `marta replay --png`'s
//! frames, maps and panel.

use crate::presenting::viz;
use crate::running::replay::{bad, config};
use crate::store::InputError;
use crate::store::Result;
use crate::store::config::StageConfig;
use marta_record::channels;
use marta_record::{RecordedStep, Recording};
use marta_sim::Image;
use std::path::{Path, PathBuf};

/// The step of a recording to show: `step`, or the last one.
fn pick(steps: &[RecordedStep], step: Option<u32>) -> Result<&RecordedStep> {
    let found = match step {
        Some(k) => steps.iter().find(|s| s.step.step == k),
        None => steps.last(),
    };
    found.ok_or_else(|| {
        let last = steps.last().map_or(0, |s| s.step.step);
        InputError(match step {
            Some(k) => format!("--step {k}: the recording holds steps 0 to {last}"),
            None => "the recording holds no step".into(),
        })
        .into()
    })
}

/// The paper-style panel of a recorded step (the camera, the salience over it, the
/// salience map with the winner, and the top-down view), as RGB.
pub fn panel(rec: &Recording, step: Option<u32>) -> Result<(u32, u32, Vec<u8>)> {
    let steps = rec.steps().map_err(bad)?;
    panel_of(rec, &config(rec)?, &steps, pick(&steps, step)?)
}

/// The panel of `s`, one of the recording's `steps`.
fn panel_of(
    rec: &Recording,
    cfg: &StageConfig,
    steps: &[RecordedStep],
    s: &RecordedStep,
) -> Result<(u32, u32, Vec<u8>)> {
    let (Some(frame), Some(salience)) = (&s.frame, &s.salience) else {
        return Err(InputError(format!(
            "{}: the panel needs /camera/rgb and /attention/salience, which were not recorded",
            rec.path().display()
        ))
        .into());
    };
    let path: Vec<(f32, f32)> = steps
        .iter()
        .take_while(|t| t.step.step <= s.step.step)
        .filter_map(|t| t.frame.as_ref().map(|f| (f.pioneer[0], f.pioneer[1])))
        .collect();
    crate::presenting::report::panel_image(cfg, &frame.to_frame(), salience, &path)
}

/// `--png`: the camera, depth and id images, every map, and the panel of one step.
pub fn export_png(rec: &Recording, dir: &Path, step: Option<u32>) -> Result<Vec<PathBuf>> {
    crate::store::folder::create_folder(dir)?;
    let cfg = config(rec)?;
    let steps = rec.steps().map_err(bad)?;
    let s = pick(&steps, step)?;
    let k = s.step.step;
    let mut files = Vec::new();
    if let Some(f) = &s.frame {
        let image = Image {
            width: f.width,
            height: f.height,
            rgb: f.rgb.clone(),
            depth: f.depth.clone(),
            ids: f.ids.clone(),
        };
        let scale = viz::display_scale(f.width);
        let far = cfg.attention.d_max;
        let mut pictures = vec![("rgb", f.rgb.clone())];
        if image.depth.len() == f.rgb.len() / 3 {
            pictures.push(("depth", viz::depth_rgb(&image, far)));
        }
        if image.ids.len() == f.rgb.len() / 3 {
            pictures.push(("ids", viz::ids_rgb(&image)));
        }
        for (name, rgb) in pictures {
            let p = dir.join(format!("step{k}-{name}.png"));
            viz::write_png(&p, f.width, f.height, &rgb, scale)?;
            files.push(p);
        }
    }
    if let Some(sal) = &s.salience {
        for (topic, map) in channels::maps(sal) {
            let name = topic.trim_start_matches("/attention/").replace('/', "-");
            let max = map.iter().copied().fold(1e-6, f32::max);
            let p = dir.join(format!("step{k}-{name}.png"));
            viz::write_png(&p, 16, 16, &viz::map_rgb(map, max), 16)?;
            files.push(p);
        }
    }
    let (w, h, rgb) = panel_of(rec, &cfg, &steps, s)?;
    let p = dir.join(format!("step{k}-panel.png"));
    viz::write_png(&p, w, h, &rgb, 1)?;
    files.push(p);
    Ok(files)
}

//! The scripted controls: the tracker turns the gaze onto the Pioneer and the averter
//! turns it away. Both read the world's ground truth (the camera and Pioneer poses),
//! which no learner sees: they show what a judged measure gives for a policy that
//! does, or plainly does not, do what the experiment expects.

use super::*;
use crate::running::truth::{gaze_error_after, image_cell};
use marta_vocab::Region;

/// The least change of the gaze error, as a share of a neck step, that a head step
/// must make to be taken.
const MARGIN: f64 = 0.25;

/// Which way a control turns the gaze.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Aim {
    /// Onto the Pioneer: the tracker.
    Toward,
    /// Away from it: the averter.
    Away,
}

/// The ground truth of one step as the controls and the measures read it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct View {
    /// The camera pose `[x, y, z, qx, qy, qz, qw]`.
    pub camera: [f32; 7],
    /// The Pioneer `[x, y, heading]`.
    pub pioneer: [f32; 3],
    /// The measured neck yaw, radians (positive turns left).
    pub yaw: f32,
    /// The measured head pitch, radians (positive looks down).
    pub pitch: f32,
}

impl View {
    /// The view of a Frame.
    pub fn of(frame: &marta_runtime::Frame) -> Self {
        Self {
            camera: frame.camera,
            pioneer: frame.pioneer,
            yaw: frame.yaw,
            pitch: frame.pitch,
        }
    }
}

/// A scripted control over one episode at a time: its aim, the stage's neck step,
/// joint limits and camera, and the joint targets it has commanded.
#[derive(Debug, Clone)]
pub struct Control {
    aim: Aim,
    step: f32,
    yaw_limits: [f32; 2],
    pitch_limits: [f32; 2],
    fov_y: f64,
    aspect: f64,
    /// The commanded (yaw, pitch) targets; `None` before the episode's first step.
    target: Option<(f32, f32)>,
}

impl Control {
    /// The control of `aim` for the stage `cfg`.
    pub fn new(aim: Aim, cfg: &StageConfig) -> Self {
        Self {
            aim,
            step: cfg.cognition.neck_step,
            yaw_limits: cfg.world.marta.yaw_limits,
            // A head pitched down past `fall_pitch` falls: the control keeps above it.
            pitch_limits: [
                cfg.world.marta.pitch_limits[0],
                cfg.world.marta.pitch_limits[1].min(cfg.world.marta.fall_pitch),
            ],
            fov_y: f64::from(cfg.camera.fov_deg).to_radians(),
            aspect: f64::from(cfg.camera.width) / f64::from(cfg.camera.height),
            target: None,
        }
    }

    /// Forgets the last episode's targets: the next view begins an episode.
    pub fn begin(&mut self) {
        self.target = None;
    }

    /// The action for `view`, with the fovea at `fovea`: the head step that changes
    /// the gaze error most the control's way, if by a clear margin and within the
    /// joint limits; else the fovea onto (or away from) the Pioneer's region of the
    /// image; else stay.
    pub fn decide(&mut self, view: &View, fovea: Region) -> ActionId {
        // The world's start targets are the measured start angles.
        let target = *self.target.get_or_insert((view.yaw, view.pitch));
        if let Some((action, next)) = self.head_step(view, target) {
            self.target = Some(next);
            return action;
        }
        self.fovea_action(view, fovea).unwrap_or(ActionId::STAY)
    }

    /// The best head step from `target` and the target it commands, if it changes the
    /// gaze error by more than the margin.
    fn head_step(&self, view: &View, target: (f32, f32)) -> Option<(ActionId, (f32, f32))> {
        let centre = pioneer_centre(&view.pioneer);
        // The error once the motors reach `t` (they may lag the command a little).
        let error = |t: (f32, f32)| {
            let (yaw, pitch) = (t.0 - view.yaw, t.1 - view.pitch);
            gaze_error_after(&view.camera, centre, f64::from(yaw), f64::from(pitch))
        };
        let now = error(target);
        let s = self.step;
        let margin = MARGIN * f64::from(s);
        [(3, s, 0.0), (2, -s, 0.0), (5, 0.0, s), (4, 0.0, -s)]
            .into_iter()
            .map(|(id, dy, dp)| (id, (target.0 + dy, target.1 + dp)))
            .filter(|(_, t)| self.within(*t))
            .map(|(id, t)| (id, t, self.gain(now, error(t))))
            .filter(|&(.., g)| g > margin)
            .max_by(|a, b| a.2.total_cmp(&b.2))
            .and_then(|(id, t, _)| ActionId::new(id).map(|a| (a, t)))
    }

    /// How much going from error `now` to `next` serves the aim.
    fn gain(&self, now: f64, next: f64) -> f64 {
        match self.aim {
            Aim::Toward => now - next,
            Aim::Away => next - now,
        }
    }

    /// Whether the targets lie within the joint limits (a target on a limit is
    /// within).
    fn within(&self, (yaw, pitch): (f32, f32)) -> bool {
        let inside = |v: f32, [lo, hi]: [f32; 2]| lo <= v && v <= hi;
        inside(yaw, self.yaw_limits) && inside(pitch, self.pitch_limits)
    }

    /// The fovea action (6–10) onto the region where the Pioneer's centre lies in the
    /// image (the tracker), or off it to the opposite quadrant (the averter); `None`
    /// when the fovea is already right or the Pioneer's centre is not in the image.
    fn fovea_action(&self, view: &View, fovea: Region) -> Option<ActionId> {
        let centre = pioneer_centre(&view.pioneer);
        let (row, col) = image_cell(&view.camera, centre, self.fov_y, self.aspect)?;
        let wanted = match self.aim {
            Aim::Toward => Some(Region::of(row, col)).filter(|&r| r != fovea),
            Aim::Away => fovea
                .contains(row, col)
                .then(|| opposite(Region::quadrant_of(row, col))),
        }?;
        let id = u8::try_from(6 + wanted.index()).ok()?;
        ActionId::new(id)
    }
}

/// The quadrant diagonally across from `q` (the centre has none: itself).
fn opposite(q: Region) -> Region {
    match q {
        Region::TopLeft => Region::BottomRight,
        Region::TopRight => Region::BottomLeft,
        Region::BottomLeft => Region::TopRight,
        Region::BottomRight => Region::TopLeft,
        Region::Centre => Region::Centre,
    }
}

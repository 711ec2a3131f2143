//! The ground truth of a step, which the agent never sees: the camera's axis, the
//! gaze error, the Pioneer's bearing, and what the winner's cell holds in the id mask.

use marta_runtime::messages::salience_flags;
use marta_sim::object_id;

/// The direction of the camera's axis (its local +x) in the world, from a Frame's
/// camera pose `[x, y, z, qx, qy, qz, qw]`.
pub fn camera_axis(camera: &[f32; 7]) -> [f64; 3] {
    let [_, _, _, x, y, z, w] = camera.map(f64::from);
    let n = (x * x + y * y + z * z + w * w).sqrt().max(1e-12);
    let (x, y, z, w) = (x / n, y / n, z / n, w / n);
    [
        1.0 - 2.0 * (y * y + z * z),
        2.0 * (x * y + w * z),
        2.0 * (x * z - w * y),
    ]
}

/// A point of the world in the camera's frame (x forward along the axis, y left, z
/// up), from a Frame's camera pose `[x, y, z, qx, qy, qz, qw]`.
pub fn to_camera(camera: &[f32; 7], point: [f64; 3]) -> [f64; 3] {
    let [px, py, pz, x, y, z, w] = camera.map(f64::from);
    let n = (x * x + y * y + z * z + w * w).sqrt().max(1e-12);
    // The inverse rotation: the conjugate quaternion.
    let (x, y, z, w) = (-x / n, -y / n, -z / n, w / n);
    let v = [point[0] - px, point[1] - py, point[2] - pz];
    // v + 2w(q × v) + 2 q × (q × v), with q the vector part.
    let c = [
        y * v[2] - z * v[1],
        z * v[0] - x * v[2],
        x * v[1] - y * v[0],
    ];
    let cc = [
        y * c[2] - z * c[1],
        z * c[0] - x * c[2],
        x * c[1] - y * c[0],
    ];
    [0, 1, 2].map(|i| v[i] + 2.0 * (w * c[i] + cc[i]))
}

/// The 16×16 cell `(row, column)` of the image where `point` projects (row 0 at the
/// top, column 0 on the left), for a pinhole camera of vertical field of view
/// `fov_y` (radians) and `aspect` (width over height); `None` behind the camera or
/// outside the image.
pub fn image_cell(
    camera: &[f32; 7],
    point: [f64; 3],
    fov_y: f64,
    aspect: f64,
) -> Option<(usize, usize)> {
    let [x, y, z] = to_camera(camera, point);
    if x <= 0.0 {
        return None;
    }
    let t = (fov_y / 2.0).tan();
    // In [0, 1) across the image: right is −y, down is −z.
    let u = 0.5 - y / x / (2.0 * t * aspect);
    let v = 0.5 - z / x / (2.0 * t);
    let inside = |a: f64| (0.0..1.0).contains(&a);
    (inside(u) && inside(v)).then_some(((v * 16.0) as usize, (u * 16.0) as usize))
}

/// The heading (about z, positive to the left) and the depression (positive down) of
/// the camera's axis, radians.
pub fn axis_angles(camera: &[f32; 7]) -> (f64, f64) {
    let [ax, ay, az] = camera_axis(camera);
    (ay.atan2(ax), (-az).atan2(ax.hypot(ay)))
}

/// The gaze error to `target`, radians, once the axis has turned `yaw` to the left
/// and `pitch` down from where it points in `camera` (the camera's small shift with
/// the head is left out).
pub fn gaze_error_after(camera: &[f32; 7], target: [f64; 3], yaw: f64, pitch: f64) -> f64 {
    let (heading, depression) = axis_angles(camera);
    let (h, d) = (heading + yaw, depression + pitch);
    let axis = [d.cos() * h.cos(), d.cos() * h.sin(), -d.sin()];
    let v = [
        target[0] - f64::from(camera[0]),
        target[1] - f64::from(camera[1]),
        target[2] - f64::from(camera[2]),
    ];
    angle(axis, v)
}

/// The angle between two vectors, radians.
fn angle(a: [f64; 3], d: [f64; 3]) -> f64 {
    let dot = a[0] * d[0] + a[1] * d[1] + a[2] * d[2];
    let cross = [
        a[1] * d[2] - a[2] * d[1],
        a[2] * d[0] - a[0] * d[2],
        a[0] * d[1] - a[1] * d[0],
    ];
    let sin = (cross[0] * cross[0] + cross[1] * cross[1] + cross[2] * cross[2]).sqrt();
    sin.atan2(dot)
}

/// The Pioneer's centre in the world, from a Frame's `[x, y, heading]`.
pub fn pioneer_centre(pioneer: &[f32; 3]) -> [f64; 3] {
    [
        f64::from(pioneer[0]),
        f64::from(pioneer[1]),
        f64::from(marta_sim::world::pioneer_half_extents().z),
    ]
}

/// The gaze error, radians: the angle between the camera's axis and the direction
/// from the camera to `target`.
pub fn gaze_error(camera: &[f32; 7], target: [f64; 3]) -> f64 {
    let d = [
        target[0] - f64::from(camera[0]),
        target[1] - f64::from(camera[1]),
        target[2] - f64::from(camera[2]),
    ];
    angle(camera_axis(camera), d)
}

/// The Pioneer's bearing from the camera, radians (0 straight ahead of the start
/// pose, positive to the left), and its distance on the floor, metres.
pub fn bearing(camera: &[f32; 7], pioneer: &[f32; 3]) -> (f64, f64) {
    let dx = f64::from(pioneer[0] - camera[0]);
    let dy = f64::from(pioneer[1] - camera[1]);
    (dy.atan2(dx), dx.hypot(dy))
}

/// What the winner's cell holds in the id mask: the Pioneer, Marta's body (checked
/// in that order), or neither; `None` without a winner.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Cell {
    /// The Pioneer.
    Pioneer,
    /// Marta's body.
    Body,
    /// A screen (stage 4's world).
    Screen,
    /// None of them.
    Other,
}

/// What the winner's cell holds (the Pioneer, her body, a screen, checked in that
/// order), after checking that the frame and the winner fit
/// their buffers.
pub(crate) fn winner_cell(
    frame: &marta_runtime::Frame,
    sal: &marta_runtime::Salience,
) -> Result<Option<Cell>, marta_runtime::MessageError> {
    frame.check_all()?;
    sal.check_all()?;
    if sal.flags & salience_flags::WINNER == 0 {
        return Ok(None);
    }
    let (w, h) = (frame.width as usize, frame.height as usize);
    let (kw, kh) = (w / 16, h / 16);
    let cell = sal.winner_cell as usize;
    let (r0, c0) = ((cell / 16) * kh, (cell % 16) * kw);
    let holds =
        |id: u16| (r0..r0 + kh).any(|y| frame.ids[y * w + c0..y * w + c0 + kw].contains(&id));
    Ok(Some(if holds(object_id::PIONEER) {
        Cell::Pioneer
    } else if holds(object_id::MARTA_BODY) {
        Cell::Body
    } else if (0..marta_sim::config::MAX_SCREENS).any(|k| holds(object_id::screen(k))) {
        Cell::Screen
    } else {
        Cell::Other
    }))
}

/// Whether the Pioneer is in view, and whether it is under the winner's cell: the
/// ground truth of a step, from the id mask. A frame or winner that does not fit its
/// buffers is an error, not a slice out of range.
pub fn ground_truth(
    frame: &marta_runtime::Frame,
    sal: &marta_runtime::Salience,
) -> Result<(bool, bool), marta_runtime::MessageError> {
    let cell = winner_cell(frame, sal)?;
    let seen = frame.ids[..frame.pixels()].contains(&object_id::PIONEER);
    Ok((seen, cell == Some(Cell::Pioneer)))
}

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
    let a = camera_axis(camera);
    let d = [
        target[0] - f64::from(camera[0]),
        target[1] - f64::from(camera[1]),
        target[2] - f64::from(camera[2]),
    ];
    let dot = a[0] * d[0] + a[1] * d[1] + a[2] * d[2];
    let cross = [
        a[1] * d[2] - a[2] * d[1],
        a[2] * d[0] - a[0] * d[2],
        a[0] * d[1] - a[1] * d[0],
    ];
    let sin = (cross[0] * cross[0] + cross[1] * cross[1] + cross[2] * cross[2]).sqrt();
    sin.atan2(dot)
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
    /// Neither.
    Other,
}

/// What the winner's cell holds, after checking that the frame and the winner fit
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

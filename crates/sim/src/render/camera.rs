//! The pinhole camera: the view matrix from a camera pose, the projection, and the
//! mapping between pixels and rays.

use crate::config::CameraConfig;
use rapier3d::glamx::{Mat4, Vec4};
use rapier3d::math::{Pose, Vec3};

/// The view matrix of a camera whose pose looks along local +x with local +z up.
pub fn view_matrix(camera: &Pose) -> Mat4 {
    // Camera frame (x forward, y left, z up) to view space (x right, y up, z back).
    let axes = Mat4::from_cols(
        Vec4::new(0.0, 0.0, -1.0, 0.0),
        Vec4::new(-1.0, 0.0, 0.0, 0.0),
        Vec4::new(0.0, 1.0, 0.0, 0.0),
        Vec4::W,
    );
    axes * camera.inverse().to_mat4()
}

/// The clip planes of wgpu's clip space, each as the linear form that is ≥ 0 inside
/// it: −w ≤ x ≤ w, −w ≤ y ≤ w, 0 ≤ z ≤ w.
const CLIP_PLANES: [Vec4; 6] = [
    Vec4::new(1.0, 0.0, 0.0, 1.0),
    Vec4::new(-1.0, 0.0, 0.0, 1.0),
    Vec4::new(0.0, 1.0, 0.0, 1.0),
    Vec4::new(0.0, -1.0, 0.0, 1.0),
    Vec4::new(0.0, 0.0, 1.0, 0.0),
    Vec4::new(0.0, 0.0, -1.0, 1.0),
];

/// Whether the cube [−1, 1]³ under `clip_from_cube` (view-projection × model) lies
/// wholly outside one clip plane, by a margin far wider than the rounding of the
/// GPU's own transform, so that the GPU would clip all of it away.
pub(crate) fn outside_frustum(clip_from_cube: &Mat4) -> bool {
    let centre = clip_from_cube.col(3);
    let axes = [0, 1, 2].map(|i| clip_from_cube.col(i));
    CLIP_PLANES.iter().any(|plane| {
        // Over the corners centre ± a0 ± a1 ± a2, the form peaks at this sum.
        let reach: f32 = axes.iter().map(|a| plane.dot(*a).abs()).sum();
        let at_centre = plane.dot(centre);
        at_centre + reach < -1e-4 * (at_centre.abs() + reach)
    })
}

/// Resolution and focal length of the pinhole camera.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Intrinsics {
    /// Width, pixels.
    pub width: u32,
    /// Height, pixels.
    pub height: u32,
    /// Vertical field of view, radians.
    pub fov_y: f32,
    /// Focal length, pixels.
    pub focal: f32,
    /// Near plane, metres.
    pub near: f32,
    /// Far plane, metres.
    pub far: f32,
}

impl Intrinsics {
    /// From the camera configuration.
    pub fn new(c: &CameraConfig) -> Self {
        let fov_y = c.fov_deg.to_radians();
        Self {
            width: c.width,
            height: c.height,
            fov_y,
            focal: c.height as f32 / 2.0 / (fov_y / 2.0).tan(),
            near: c.near,
            far: c.far,
        }
    }

    /// The projection matrix (wgpu depth range 0..1).
    pub fn projection(&self) -> Mat4 {
        // wgpu's NDC: depth in [0, 1], y up (the "directx" convention).
        rapier3d::glamx::camera::rh::proj::directx::perspective(
            self.fov_y,
            self.width as f32 / self.height as f32,
            self.near,
            self.far,
        )
    }

    /// Projects a world point: `(column, row, depth)` in continuous pixel coordinates
    /// (pixel (c, r) spans [c, c+1) × [r, r+1)), or `None` behind the camera.
    pub fn project(&self, camera: &Pose, world: Vec3) -> Option<(f32, f32, f32)> {
        let p = camera.inverse_transform_point(world);
        if p.x <= 0.0 {
            return None;
        }
        let col = self.width as f32 / 2.0 - self.focal * p.y / p.x;
        let row = self.height as f32 / 2.0 - self.focal * p.z / p.x;
        Some((col, row, p.x))
    }

    /// The ray through the centre of pixel (column, row), in the camera frame, with
    /// unit forward component (so a depth d is the point `d · ray`).
    pub fn pixel_ray(&self, col: u32, row: u32) -> Vec3 {
        let u = (col as f32 + 0.5 - self.width as f32 / 2.0) / self.focal;
        let v = (self.height as f32 / 2.0 - (row as f32 + 0.5)) / self.focal;
        Vec3::new(1.0, -u, v)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rapier3d::math::Pose;

    /// The clip transform of a cube of half extent 0.1 at `centre`, seen by the
    /// default camera at the origin looking along +x.
    fn cube_at(centre: Vec3) -> Mat4 {
        let intr = Intrinsics::new(&CameraConfig::default());
        intr.projection()
            * view_matrix(&Pose::IDENTITY)
            * Mat4::from_translation(centre)
            * Mat4::from_scale(Vec3::splat(0.1))
    }

    #[test]
    fn a_box_in_front_is_kept_and_one_behind_is_left_out() {
        assert!(!outside_frustum(&cube_at(Vec3::new(2.0, 0.0, 0.0))));
        assert!(outside_frustum(&cube_at(Vec3::new(-2.0, 0.0, 0.0))));
        // Beyond the 50 m far plane.
        assert!(outside_frustum(&cube_at(Vec3::new(60.0, 0.0, 0.0))));
    }

    #[test]
    fn a_box_around_the_camera_or_across_the_near_plane_is_kept() {
        assert!(!outside_frustum(&cube_at(Vec3::ZERO)));
        assert!(!outside_frustum(&cube_at(Vec3::new(0.05, 0.0, 0.0))));
    }

    #[test]
    fn a_box_is_left_out_only_when_no_corner_reaches_into_the_view() {
        // 22.5° half-angle: at x = 2.1 the right edge is at y = -0.870, so the cube's
        // left side (y + 0.1) enters the view for a centre above y = -0.970.
        assert!(!outside_frustum(&cube_at(Vec3::new(2.0, -0.95, 0.0))));
        assert!(outside_frustum(&cube_at(Vec3::new(2.0, -0.99, 0.0))));
        assert!(!outside_frustum(&cube_at(Vec3::new(2.0, 0.0, 0.95))));
        assert!(outside_frustum(&cube_at(Vec3::new(2.0, 0.0, -0.99))));
    }
}

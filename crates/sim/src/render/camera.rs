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

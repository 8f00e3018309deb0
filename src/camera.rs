//! The `.scn` camera: an eye, an orientation and the tangent of half the vertical
//! field of view.
#![forbid(unsafe_code)]

use crate::math::{Quat, Ray, Vec3};

/// The course framework's pinhole camera.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    pub eye: Vec3,
    pub orientation: Quat,
    /// Tangent of half the vertical field of view.
    pub ry: f32,
}

impl Camera {
    /// The primary ray through image point `(x + u, y + v)` of a `width × height` image,
    /// where row `y = 0` is the bottom row of the picture and `(u, v) ∈ [0,1)²` is the jitter.
    pub fn ray(&self, width: u32, height: u32, x: u32, y: u32, u: f32, v: f32) -> Ray {
        let rx = self.ry * width as f32 / height as f32;
        let cam_x = rx * (self.orientation * Vec3::X);
        let cam_y = self.ry * (self.orientation * Vec3::Y);
        let cam_z = -(self.orientation * Vec3::Z);
        let dx = 2.0 * (x as f32 + u) / width as f32 - 1.0;
        let dy = 2.0 * (y as f32 + v) / height as f32 - 1.0;
        Ray::new(self.eye, (dx * cam_x + dy * cam_y + cam_z).normalize())
    }
}

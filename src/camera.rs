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
        self.raster(width, height).ray(x, y, u, v)
    }

    /// The camera's basis for a `width × height` image, computed once for all its rays.
    pub fn raster(&self, width: u32, height: u32) -> RasterCamera {
        let rx = self.ry * width as f32 / height as f32;
        RasterCamera {
            eye: self.eye,
            cam_x: rx * (self.orientation * Vec3::X),
            cam_y: self.ry * (self.orientation * Vec3::Y),
            cam_z: -(self.orientation * Vec3::Z),
            width: width as f32,
            height: height as f32,
        }
    }
}

/// A [`Camera`] with its basis scaled to one image size: [`RasterCamera::ray`] gives the
/// same rays as [`Camera::ray`] without recomputing the basis.
#[derive(Clone, Copy, Debug)]
pub struct RasterCamera {
    eye: Vec3,
    cam_x: Vec3,
    cam_y: Vec3,
    cam_z: Vec3,
    width: f32,
    height: f32,
}

impl RasterCamera {
    /// The primary ray through image point `(x + u, y + v)`.
    #[inline]
    pub fn ray(&self, x: u32, y: u32, u: f32, v: f32) -> Ray {
        let dx = 2.0 * (x as f32 + u) / self.width - 1.0;
        let dy = 2.0 * (y as f32 + v) / self.height - 1.0;
        Ray::new(
            self.eye,
            (dx * self.cam_x + dy * self.cam_y + self.cam_z).normalize(),
        )
    }
}

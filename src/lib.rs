//! pathlight: a physically based offline path tracer.
//!
//! Data flows one way: a [`scene::Scene`] is built into a ray-query backend
//! ([`accel::Accel`]: Embree or obvhs), an [`integrator`] estimates radiance along camera
//! rays through it, [`render`] accumulates passes into a [`film::Film`], and the film is
//! written to a file.
//!
//! Unsafe code is denied crate-wide and allowed only in [`accel::embree`], the FFI
//! layer; every other top-level module also forbids it (which no inner `allow` can
//! undo), so a new module is covered by the deny and an existing one cannot opt out.

#![deny(unsafe_code)]

pub mod accel;
pub mod bench;
pub mod camera;
pub mod cli;
pub mod converge;
#[cfg(feature = "denoise")]
pub mod denoise;
pub mod film;
/// Entry points for the fuzz targets and their regression test (not a stable API).
#[doc(hidden)]
pub mod fuzzing;
pub mod integrator;
pub mod lanes;
pub mod light;
pub mod material;
pub mod math;
pub mod procstat;
pub mod render;
pub mod sampler;
pub mod scene;

#[cfg(test)]
mod chi2;

//! pathlight: a physically based offline path tracer.
//!
//! Data flows one way: a [`scene::Scene`] is built into a ray-query backend
//! ([`accel::Accel`]: Embree or obvhs), an [`integrator`] estimates radiance along camera
//! rays through it, [`render`] accumulates passes into a [`film::Film`], and the film is
//! written to a file.

pub mod accel;
pub mod bench;
pub mod camera;
pub mod cli;
pub mod converge;
pub mod film;
pub mod integrator;
pub mod light;
pub mod material;
pub mod math;
pub mod render;
pub mod sampler;
pub mod scene;

#[cfg(test)]
mod chi2;

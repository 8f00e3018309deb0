//! pathlight: a physically based offline path tracer.
//!
//! Data flows one way: a [`scene::Scene`] is built into a ray-query backend
//! ([`accel::Accel`]: Embree or obvhs), an [`integrator`] estimates radiance along camera
//! rays through it, the renderer accumulates passes into a [`film::Film`], and the film is
//! written to a file.

pub mod accel;
pub mod camera;
pub mod film;
pub mod material;
pub mod math;
pub mod scene;

//! The Embree backend: triangle meshes as Embree triangle geometries, spheres and capped
//! cylinders as user geometries that call the shared exact routines.
//!
//! * Geometry id = index in `scene.shapes` (`rtcAttachGeometryByID`); empty meshes get no
//!   Embree geometry, their id stays unused.
//! * Triangle hits report Embree's `u, v`, which use the convention documented on
//!   [`Hit`](super::Hit): hit point = `(1−u−v)·v0 + u·v1 + v·v2` (checked by a test).
//! * Interval: Embree accepts `t` in the closed `[tnear, tfar]`; [`Accel`](super::Accel) promises
//!   `[tmin, tmax)`. Closest-hit queries drop a result with `t == tmax` (it is the
//!   closest, so nothing in `[tmin, tmax)` was hit); occlusion queries trace with
//!   `tfar = next_down(tmax)`, which is exactly `[tmin, tmax)` in floats.
//! * Version differences (Embree 3 vs 4) are confined to `compat.rs`.
//! * The handle wrappers (`Device`, `Geometry`, `SceneBuilder`, `Scene`) are private to
//!   the crate, and each object keeps its device alive (see `device.rs`), so no order of
//!   drops can leave Embree calling back into a freed device:
//!
//! ```compile_fail,E0603
//! use pathlight::accel::embree::Device;
//! ```

#![deny(unsafe_op_in_unsafe_fn)]

mod callbacks;
mod compat;
mod device;
mod isa;
mod queries;
#[cfg(test)]
mod tests;

use device::{Device, Geometry, Scene, SceneBuilder};

use super::AccelError;
use super::shapes::PreparedCylinder;
use crate::scene::{Mesh, Shape};
use callbacks::UserShape;
use embree_sys as sys;
pub use isa::Isa;

/// The build quality of the scene BVH: MEDIUM.
///
/// Measured with `build_quality_timing` (`cargo test --release -- --ignored
/// build_quality --nocapture`): 1.18 M triangles (a wavy height field and a soup of
/// small random triangles) plus 20 spheres/cylinders, 1 M incoherent closest-hit and
/// occlusion rays on one thread: no measurable trace speed-up for HIGH. (Embree 3
/// ignores HIGH on a scene with `RTC_SCENE_FLAG_ROBUST`, see [`SCENE_FLAGS`], so that
/// measurement compared MEDIUM with itself; without the flag, HIGH made the bundled
/// scene's render execute the same instructions to 0.01 %, callgrind, while the build
/// took 38 M instructions more.)
const BUILD_QUALITY: sys::RTCBuildQuality = sys::RTC_BUILD_QUALITY_MEDIUM;

/// The scene flags: `RTC_SCENE_FLAG_ROBUST`, which makes Embree avoid optimisations that
/// reduce arithmetic accuracy. Without it the bundled scene's render executes 5.2 %
/// fewer instructions (callgrind, 80×60, 4 passes, one thread: 239.5 M → 226.9 M) and
/// takes about 10 % less CPU time, and the backend agreement test passes, but
/// `interval_is_half_open` fails: the occlusion and closest-hit kernels then round `t`
/// differently, so a segment ending one ULP past the `t` the closest hit reports for a
/// triangle is not occluded by it, and the two queries disagree about `[tmin, tmax)`.
const SCENE_FLAGS: sys::RTCSceneFlags = sys::RTCSceneFlags::RTC_SCENE_FLAG_ROBUST;

/// [`EmbreeAccel::build`](crate::accel::Accel::build) on a device pinned to `isa` (`None`: Embree's choice).
pub fn build_pinned(
    scene: &crate::scene::Scene,
    isa: Option<Isa>,
) -> Result<EmbreeAccel, AccelError> {
    let config = match isa {
        None => None,
        Some(i) if !i.supported() => {
            return Err(AccelError::Unsupported(format!(
                "this CPU cannot run Embree's {i} kernels (it has: {})",
                cpu_features()
            )));
        }
        Some(i) => Some(i.config()),
    };
    EmbreeAccel::with_config(
        &scene.shapes,
        &light_shapes(scene),
        config.as_deref(),
        BUILD_QUALITY,
    )
}

/// The shapes of the scene's lights: what shadow rays may skip.
fn light_shapes(scene: &crate::scene::Scene) -> Vec<u32> {
    scene.lights.iter().map(|l| l.shape).collect()
}

/// Geometry mask bit of every shape that has no bit of its own.
const COMMON_MASK: u32 = 1 << 31;
/// Shapes [`Accel::occluded_except`](crate::accel::Accel::occluded_except) can skip
/// through a mask bit of their own: bits 0–30.
const MAX_SKIPPABLE: usize = 31;

/// The Embree version this build is linked against (`MAJOR.MINOR.PATCH`).
pub fn version() -> String {
    format!(
        "{}.{}.{}",
        sys::RTC_VERSION_MAJOR,
        sys::RTC_VERSION_MINOR,
        sys::RTC_VERSION_PATCH
    )
}

/// The CPU's instruction-set extensions among those Embree has kernels for (what an
/// unpinned device chooses from), space-separated.
pub fn cpu_features() -> String {
    let mut f: Vec<&str> = Vec::new();
    #[cfg(target_arch = "x86_64")]
    {
        macro_rules! probe {
            ($($name:tt),*) => {
                $(if std::arch::is_x86_feature_detected!($name) { f.push($name); })*
            };
        }
        probe!(
            "sse2", "sse4.2", "avx", "avx2", "fma", "avx512f", "avx512dq", "avx512cd", "avx512bw",
            "avx512vl"
        );
    }
    if f.is_empty() {
        f.push(std::env::consts::ARCH);
    }
    f.join(" ")
}

/// Embree-backed ray queries over a committed scene.
///
/// The value owns everything a query reads: the committed Embree scene, which owns its
/// device, and the user-geometry data the callbacks point into. Queries take `&self`,
/// so the borrow checker rules out a query that outlives the backend. Sharing across
/// threads goes through scoped borrows or an `Arc`, which keeps it alive until the last
/// clone drops:
///
/// ```
/// use pathlight::accel::{Accel, embree::EmbreeAccel};
/// use pathlight::math::{Ray, Vec3};
/// let scene = pathlight::scene::bundled_test_scene().scene;
/// let accel = EmbreeAccel::build(&scene).expect("builds");
/// let ray = Ray::new(scene.camera.eye, Vec3::NEG_Z);
/// let hit = std::thread::scope(|s| s.spawn(|| accel.intersect(&ray)).join());
/// assert!(hit.is_ok());
/// drop(accel);
/// ```
///
/// Whereas a thread that could still be querying when the backend is dropped does not
/// compile (`accel` does not live long enough for a `'static` thread):
///
/// ```compile_fail,E0597
/// use pathlight::accel::{Accel, embree::EmbreeAccel};
/// use pathlight::math::{Ray, Vec3};
/// let scene = pathlight::scene::bundled_test_scene().scene;
/// let accel = EmbreeAccel::build(&scene).expect("builds");
/// let ray = Ray::new(scene.camera.eye, Vec3::NEG_Z);
/// let borrowed = &accel;
/// let query = std::thread::spawn(move || borrowed.intersect(&ray));
/// drop(accel);
/// let _ = query.join();
/// ```
pub struct EmbreeAccel {
    // Field order is drop order: the Embree scene (and with it the device and every
    // geometry whose callbacks point into `user`) is released before `user`.
    scene: Scene,
    /// For each geometry id, its own mask bit (0: it has none and is never skipped).
    own_mask: Box<[u32]>,
    /// Whether [`Accel::intersect_coherent`](crate::accel::Accel::intersect_coherent)
    /// traces packets (the library has native 8-wide kernels for the device's
    /// instruction set).
    packets: bool,
    /// The user geometries' data; Embree holds pointers into this boxed slice, whose
    /// elements never move. Never read from Rust, only kept alive.
    #[allow(dead_code)]
    user: Box<[UserShape]>,
}

impl EmbreeAccel {
    /// Builds over `shapes` on a device created with `config` (Embree's configuration
    /// string, `None` for defaults) and the given build quality.
    ///
    /// The first 31 shapes of `skippable` (the scene's lights) get a geometry mask bit
    /// of their own, so that [`Accel::occluded_except`](crate::accel::Accel::occluded_except) skips them without calling
    /// their intersection routine; every other geometry has the common bit 31. (Where
    /// the library was built without ray masks, nothing is skipped.)
    pub fn with_config(
        shapes: &[Shape],
        skippable: &[u32],
        config: Option<&str>,
        quality: sys::RTCBuildQuality,
    ) -> Result<Self, AccelError> {
        if u32::try_from(shapes.len()).is_err() {
            return Err(AccelError::Unsupported("too many shapes for Embree".into()));
        }
        let user: Box<[UserShape]> = shapes
            .iter()
            .filter_map(|s| match s {
                Shape::Sphere(s) => Some(UserShape::Sphere(*s)),
                Shape::Cylinder(c) => Some(UserShape::Cylinder(*c, PreparedCylinder::new(c))),
                Shape::Mesh(_) => None,
            })
            .collect();
        let device = Device::new(config)?;
        let packets = device.native_ray8();
        let mut own_mask = vec![0u32; shapes.len()].into_boxed_slice();
        if device.ray_masks() {
            for (bit, &g) in skippable
                .iter()
                .filter(|&&g| (g as usize) < shapes.len())
                .take(MAX_SKIPPABLE)
                .enumerate()
            {
                own_mask[g as usize] = 1 << bit;
            }
        }
        let mut builder = SceneBuilder::new(&device, SCENE_FLAGS, quality)?;
        let mut next_user = user.iter();
        for (id, shape) in shapes.iter().enumerate() {
            let id = id as u32; // fits: checked above
            let mask = match own_mask[id as usize] {
                0 => COMMON_MASK,
                bit => bit,
            };
            let geometry = match shape {
                Shape::Mesh(m) if m.triangles.is_empty() => continue,
                Shape::Mesh(m) => triangle_geometry(builder.device(), m, id, mask)?,
                Shape::Sphere(_) | Shape::Cylinder(_) => {
                    let data = next_user.next().ok_or_else(|| {
                        AccelError::Unsupported("user shape bookkeeping mismatch".into())
                    })?;
                    user_geometry(builder.device(), data, mask)?
                }
            };
            builder.attach(&geometry, id)?;
            // `geometry` drops here: the scene keeps its own reference.
        }
        let scene = builder.commit()?;
        Ok(EmbreeAccel {
            scene,
            own_mask,
            packets,
            user,
        })
    }
}

/// The Embree major version of the headers this binary was built with (3 or 4).
pub const HEADERS_MAJOR: u32 = sys::EMBREE_MAJOR;

/// The version of the Embree library this process runs, `(major, minor, patch)`, as
/// its device reports it (it differs from [`HEADERS_MAJOR`] only if a wrong library is
/// found at run time).
pub fn library_version() -> Result<(u32, u32, u32), AccelError> {
    Ok(Device::new(None)?.version())
}

/// A committed triangle geometry with a copy of the mesh's vertices and indices.
fn triangle_geometry(
    device: &Device,
    mesh: &Mesh,
    id: u32,
    mask: u32,
) -> Result<Geometry, AccelError> {
    let nv = mesh.positions.len();
    if let Some(bad) = mesh.triangles.iter().flatten().find(|&&k| k as usize >= nv) {
        return Err(AccelError::Unsupported(format!(
            "mesh {id}: vertex index {bad} out of range ({nv} vertices)"
        )));
    }
    let geometry = Geometry::new(device, sys::RTC_GEOMETRY_TYPE_TRIANGLE)?;
    // SAFETY: the geometry is live; Embree allocates (and pads) buffers of `nv` Float3
    // and `triangles.len()` UInt3 items, returning pointers valid for that many
    // 12-byte writes (or null on error, checked before use).
    unsafe {
        let vertices = sys::rtcSetNewGeometryBuffer(
            geometry.raw(),
            sys::RTC_BUFFER_TYPE_VERTEX,
            0,
            sys::RTC_FORMAT_FLOAT3,
            12,
            nv,
        ) as *mut [f32; 3];
        let indices = sys::rtcSetNewGeometryBuffer(
            geometry.raw(),
            sys::RTC_BUFFER_TYPE_INDEX,
            0,
            sys::RTC_FORMAT_UINT3,
            12,
            mesh.triangles.len(),
        ) as *mut [u32; 3];
        device.check("mesh buffer allocation")?;
        if vertices.is_null() || indices.is_null() {
            return Err(AccelError::Embree("mesh buffer allocation failed".into()));
        }
        for (i, p) in mesh.positions.iter().enumerate() {
            vertices.add(i).write(p.to_array());
        }
        for (i, tri) in mesh.triangles.iter().enumerate() {
            indices.add(i).write(*tri);
        }
        sys::rtcSetGeometryMask(geometry.raw(), mask);
    }
    geometry.commit()?;
    Ok(geometry)
}

/// A committed one-primitive user geometry whose callbacks read `data`.
fn user_geometry(device: &Device, data: &UserShape, mask: u32) -> Result<Geometry, AccelError> {
    let geometry = Geometry::new(device, sys::RTC_GEOMETRY_TYPE_USER)?;
    let ptr = callbacks::user_ptr(data);
    // SAFETY: the geometry is live; `ptr` points into the boxed slice owned by the
    // `EmbreeAccel`, which outlives the scene (field drop order); the callbacks match
    // the signatures Embree expects.
    unsafe {
        sys::rtcSetGeometryUserPrimitiveCount(geometry.raw(), 1);
        sys::rtcSetGeometryUserData(geometry.raw(), ptr);
        sys::rtcSetGeometryBoundsFunction(geometry.raw(), Some(callbacks::bounds), ptr);
        sys::rtcSetGeometryIntersectFunction(geometry.raw(), Some(callbacks::intersect));
        sys::rtcSetGeometryOccludedFunction(geometry.raw(), Some(callbacks::occluded));
        sys::rtcSetGeometryMask(geometry.raw(), mask);
    }
    device.check("user geometry set-up")?;
    geometry.commit()?;
    Ok(geometry)
}

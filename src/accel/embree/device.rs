//! RAII wrappers over Embree's handles: [`Device`] (with an error callback feeding
//! [`AccelError`]), [`Geometry`], [`SceneBuilder`] and the committed [`Scene`].
//!
//! A scene can only be queried once committed: [`SceneBuilder::commit`] consumes the
//! builder and is the only way to obtain a [`Scene`].
//!
//! Lifetimes: a [`Device`] is a shared handle (an `Arc`) to the Embree device and the
//! error sink its callback writes to. Every geometry, builder and scene holds a clone,
//! and checks errors on that device only, so the sink outlives every Embree object that
//! can report to it, whatever order the values are dropped in. A handle Embree returns
//! is wrapped before anything can fail, so a failed check releases it. The types are
//! crate-private: the backend's public face is `EmbreeAccel`.

use super::compat;
use crate::accel::AccelError;
use embree_sys as sys;
use std::ffi::{CStr, CString, c_char, c_void};
use std::ptr::NonNull;
use std::sync::{Arc, Mutex};

/// Errors Embree reported through the device error callback, oldest first.
#[derive(Default)]
struct ErrorSink {
    errors: Mutex<Vec<String>>,
}

impl ErrorSink {
    fn push(&self, msg: String) {
        // A poisoned lock only means another thread panicked while pushing; the list of
        // strings is still usable.
        let mut errors = self.errors.lock().unwrap_or_else(|e| e.into_inner());
        errors.push(msg);
    }

    fn take(&self) -> Vec<String> {
        let mut errors = self.errors.lock().unwrap_or_else(|e| e.into_inner());
        std::mem::take(&mut *errors)
    }
}

/// The name of an Embree error code.
fn error_name(code: sys::RTCError) -> &'static str {
    match code {
        sys::RTC_ERROR_NONE => "no error",
        sys::RTC_ERROR_INVALID_ARGUMENT => "invalid argument",
        sys::RTC_ERROR_INVALID_OPERATION => "invalid operation",
        sys::RTC_ERROR_OUT_OF_MEMORY => "out of memory",
        sys::RTC_ERROR_UNSUPPORTED_CPU => "unsupported CPU",
        sys::RTC_ERROR_CANCELLED => "cancelled",
        _ => "unknown error",
    }
}

/// The device error callback: records `code` and `message` in the device's [`ErrorSink`].
///
/// Embree may call it from any thread (including its build threads), hence the mutex.
unsafe extern "C" fn on_error(user: *mut c_void, code: sys::RTCError, message: *const c_char) {
    if user.is_null() {
        return;
    }
    // SAFETY: `user` is the `ErrorSink` boxed in the `DeviceInner`, which every wrapper
    // of an object created on the device keeps alive (a `Device` clone each).
    let sink = unsafe { &*(user as *const ErrorSink) };
    let text = if message.is_null() {
        String::new()
    } else {
        // SAFETY: Embree passes a NUL-terminated string valid for the call.
        unsafe { CStr::from_ptr(message) }
            .to_string_lossy()
            .into_owned()
    };
    sink.push(format!("{} ({text})", error_name(code)));
}

/// The device handle and its error sink, released when the last [`Device`] clone drops.
struct DeviceInner {
    raw: NonNull<sys::RTCDeviceTy>,
    /// Pointed to by the error callback's user pointer: must outlive `raw` (it is
    /// dropped after `Drop::drop` released `raw`).
    sink: Box<ErrorSink>,
}

// SAFETY: an Embree device may be used from any thread (Embree's API is thread-safe for
// device calls; its error code is per thread and its error callback runs on any thread,
// which the sink's mutex allows); the handle is released once, by the last owner.
unsafe impl Send for DeviceInner {}
// SAFETY: as above; `&DeviceInner` only gives the handle and the mutex-guarded sink.
unsafe impl Sync for DeviceInner {}

/// An Embree device. Errors reported on it are collected and surfaced by [`Device::check`].
/// Cloning shares the device (see the module doc).
#[derive(Clone)]
pub(crate) struct Device {
    inner: Arc<DeviceInner>,
}

impl Device {
    /// Creates a device with an Embree configuration string (`None`: defaults).
    pub(crate) fn new(config: Option<&str>) -> Result<Device, AccelError> {
        let config = config
            .map(CString::new)
            .transpose()
            .map_err(|_| AccelError::Embree("device configuration contains NUL".into()))?;
        let config_ptr = config.as_ref().map_or(std::ptr::null(), |c| c.as_ptr());
        // SAFETY: `config_ptr` is null or a NUL-terminated string alive for the call.
        let raw = unsafe { sys::rtcNewDevice(config_ptr) };
        let Some(raw) = NonNull::new(raw) else {
            // SAFETY: with a null device, rtcGetDeviceError returns the thread's last
            // device-creation error.
            let code = unsafe { sys::rtcGetDeviceError(std::ptr::null_mut()) };
            return Err(AccelError::Embree(format!(
                "cannot create the device: {}",
                error_name(code)
            )));
        };
        let device = Device {
            inner: Arc::new(DeviceInner {
                raw,
                sink: Box::default(),
            }),
        };
        let user = &*device.inner.sink as *const ErrorSink as *mut c_void;
        // SAFETY: `raw` is a live device; `user` stays valid until after the device is
        // released (see `DeviceInner`).
        unsafe { sys::rtcSetDeviceErrorFunction(device.raw(), Some(on_error), user) };
        device.check("device creation")?;
        Ok(device)
    }

    /// The raw handle, for calls into Embree.
    pub(crate) fn raw(&self) -> sys::RTCDevice {
        self.inner.raw.as_ptr()
    }

    /// Whether `self` and `other` are the same Embree device.
    fn same(&self, other: &Device) -> bool {
        Arc::ptr_eq(&self.inner, &other.inner)
    }

    /// The version of the Embree library this process runs (not the headers it was
    /// built with), from the device's properties: `(major, minor, patch)`.
    pub(crate) fn version(&self) -> (u32, u32, u32) {
        let get = |p| {
            // SAFETY: `raw` is a live device; the version properties are plain integers.
            let v = unsafe { sys::rtcGetDeviceProperty(self.raw(), p) };
            u32::try_from(v).unwrap_or(0)
        };
        (
            get(sys::RTC_DEVICE_PROPERTY_VERSION_MAJOR),
            get(sys::RTC_DEVICE_PROPERTY_VERSION_MINOR),
            get(sys::RTC_DEVICE_PROPERTY_VERSION_PATCH),
        )
    }

    /// Whether the library traces packets of 8 rays with native 8-wide kernels (on a
    /// device pinned to SSE it would emulate them).
    pub(crate) fn native_ray8(&self) -> bool {
        // SAFETY: `raw` is a live device; the property is a plain integer.
        unsafe {
            sys::rtcGetDeviceProperty(self.raw(), sys::RTC_DEVICE_PROPERTY_NATIVE_RAY8_SUPPORTED)
                != 0
        }
    }

    /// Whether the library was built with ray masks (`EMBREE_RAY_MASK`): without them
    /// Embree ignores geometry masks.
    pub(crate) fn ray_masks(&self) -> bool {
        // SAFETY: `raw` is a live device; the property is a plain integer.
        unsafe {
            sys::rtcGetDeviceProperty(self.raw(), sys::RTC_DEVICE_PROPERTY_RAY_MASK_SUPPORTED) != 0
        }
    }

    /// Returns every error reported since the last check (and the device's sticky
    /// error code) as one [`AccelError::Embree`], naming the step that was checked.
    pub(crate) fn check(&self, step: &str) -> Result<(), AccelError> {
        // SAFETY: `raw` is a live device. Reading the error code also clears it.
        let code = unsafe { sys::rtcGetDeviceError(self.raw()) };
        let mut errors = self.inner.sink.take();
        if code != sys::RTC_ERROR_NONE && errors.is_empty() {
            errors.push(error_name(code).to_string());
        }
        if errors.is_empty() {
            Ok(())
        } else {
            Err(AccelError::Embree(format!("{step}: {}", errors.join("; "))))
        }
    }
}

impl Drop for DeviceInner {
    fn drop(&mut self) {
        // SAFETY: we own one reference to the device, and every wrapper of an object
        // created on it holds a `Device` clone, so none of ours is left. Embree keeps
        // the device itself alive for objects it still references internally.
        unsafe { sys::rtcReleaseDevice(self.raw.as_ptr()) };
    }
}

/// One Embree geometry (our reference; a scene it is attached to holds another).
pub(crate) struct Geometry {
    raw: NonNull<sys::RTCGeometryTy>,
    // Declared after `raw`: the device (and its error sink) is released after it.
    device: Device,
}

impl Geometry {
    /// Creates a geometry of `kind` on `device`.
    pub(crate) fn new(device: &Device, kind: sys::RTCGeometryType) -> Result<Geometry, AccelError> {
        // SAFETY: `device` is live; `kind` is one of the header's geometry types.
        let raw = unsafe { sys::rtcNewGeometry(device.raw(), kind) };
        // Wrapped before the check, so a failed check releases the handle.
        let geometry = NonNull::new(raw).map(|raw| Geometry {
            raw,
            device: device.clone(),
        });
        device.check("geometry creation")?;
        geometry.ok_or_else(|| AccelError::Embree("geometry creation returned null".into()))
    }

    /// The raw handle, for calls into Embree.
    pub(crate) fn raw(&self) -> sys::RTCGeometry {
        self.raw.as_ptr()
    }

    /// The device the geometry was created on.
    pub(crate) fn device(&self) -> &Device {
        &self.device
    }

    /// Commits the geometry, checking its device for errors.
    pub(crate) fn commit(&self) -> Result<(), AccelError> {
        // SAFETY: the geometry is live.
        unsafe { sys::rtcCommitGeometry(self.raw()) };
        self.device.check("geometry commit")
    }
}

impl Drop for Geometry {
    fn drop(&mut self) {
        // SAFETY: we own one reference to the geometry.
        unsafe { sys::rtcReleaseGeometry(self.raw()) };
    }
}

/// A scene being filled with geometries; [`SceneBuilder::commit`] turns it into a
/// queryable [`Scene`].
pub(crate) struct SceneBuilder {
    raw: NonNull<sys::RTCSceneTy>,
    // Declared after `raw`; the builder's `Drop` releases `raw` first.
    device: Device,
}

impl SceneBuilder {
    /// A new empty scene on `device` with the given flags and build quality.
    pub(crate) fn new(
        device: &Device,
        flags: sys::RTCSceneFlags,
        quality: sys::RTCBuildQuality,
    ) -> Result<SceneBuilder, AccelError> {
        // SAFETY: `device` is live.
        let raw = unsafe { sys::rtcNewScene(device.raw()) };
        // Wrapped before the check, so a failed check releases the handle.
        let builder = NonNull::new(raw).map(|raw| SceneBuilder {
            raw,
            device: device.clone(),
        });
        device.check("scene creation")?;
        let builder =
            builder.ok_or_else(|| AccelError::Embree("scene creation returned null".into()))?;
        // SAFETY: the scene is live; flags and quality come from the header.
        unsafe {
            sys::rtcSetSceneFlags(builder.raw.as_ptr(), flags);
            sys::rtcSetSceneBuildQuality(builder.raw.as_ptr(), quality);
        }
        builder.device.check("scene configuration")?;
        Ok(builder)
    }

    /// The device the scene lives on.
    pub(crate) fn device(&self) -> &Device {
        &self.device
    }

    /// Attaches a committed geometry under the id `id`. It must have been created on
    /// the scene's device.
    pub(crate) fn attach(&mut self, geometry: &Geometry, id: u32) -> Result<(), AccelError> {
        if !geometry.device().same(&self.device) {
            return Err(AccelError::Embree(
                "geometry attach: the geometry belongs to another device".into(),
            ));
        }
        // SAFETY: scene and geometry are live and belong to the same device (above).
        unsafe { sys::rtcAttachGeometryByID(self.raw.as_ptr(), geometry.raw(), id) };
        self.device.check("geometry attach")
    }

    /// Builds the acceleration structure. Only a committed scene can be queried.
    pub(crate) fn commit(self) -> Result<Scene, AccelError> {
        // SAFETY: the scene is live; committing is allowed once all geometries are
        // committed and attached.
        unsafe { sys::rtcCommitScene(self.raw.as_ptr()) };
        self.device.check("scene commit")?;
        let me = std::mem::ManuallyDrop::new(self);
        // SAFETY: `me` is never used or dropped again, so moving the device out of it
        // transfers ownership exactly once; the scene reference moves into `Scene`.
        let device = unsafe { std::ptr::read(&me.device) };
        Ok(Scene {
            raw: me.raw,
            device,
        })
    }
}

impl Drop for SceneBuilder {
    fn drop(&mut self) {
        // SAFETY: we own one reference to the scene.
        unsafe { sys::rtcReleaseScene(self.raw.as_ptr()) };
    }
}

/// A committed Embree scene: immutable, queryable from any thread.
pub(crate) struct Scene {
    raw: NonNull<sys::RTCSceneTy>,
    /// Declared after `raw`: released after the scene (see `Drop`). Only kept alive: the
    /// scene's queries report no errors.
    #[allow(dead_code)]
    device: Device,
}

// SAFETY: a committed scene is never modified again; Embree documents that ray queries
// (rtcIntersect*/rtcOccluded*) on a committed scene may be issued concurrently from any
// number of threads. The device's error sink is behind a mutex. The user-geometry
// callbacks only read immutable shape data (see `callbacks.rs`).
unsafe impl Send for Scene {}
// SAFETY: as above; `&Scene` only gives access to thread-safe queries.
unsafe impl Sync for Scene {}

impl Scene {
    /// Closest hit of `rayhit.ray`; the result is written to `rayhit.hit`.
    pub(crate) fn intersect1(&self, rayhit: &mut sys::RTCRayHit) {
        // SAFETY: the scene is committed and live; `rayhit` is a valid, aligned ray/hit.
        unsafe { compat::intersect1(self.raw.as_ptr(), rayhit) }
    }

    /// Closest hits of the lanes of `rayhit` marked -1 in `valid`, traced as a coherent
    /// packet when `coherent`.
    pub(crate) fn intersect8(
        &self,
        valid: &compat::Valid8,
        rayhit: &mut sys::RTCRayHit8,
        coherent: bool,
    ) {
        // SAFETY: the scene is committed and live; `rayhit` is a valid, aligned packet.
        unsafe { compat::intersect8(self.raw.as_ptr(), valid, rayhit, coherent) }
    }

    /// Any hits of the lanes of `ray` marked -1 in `valid`: `tfar == -inf` where hit.
    pub(crate) fn occluded8(&self, valid: &compat::Valid8, ray: &mut sys::RTCRay8) {
        // SAFETY: the scene is committed and live; `ray` is a valid, aligned packet.
        unsafe { compat::occluded8(self.raw.as_ptr(), valid, ray) }
    }

    /// Any hit of `ray`: on return `ray.tfar == -inf` when something was hit.
    pub(crate) fn occluded1(&self, ray: &mut sys::RTCRay) {
        // SAFETY: as in `intersect1`.
        unsafe { compat::occluded1(self.raw.as_ptr(), ray) }
    }
}

impl Drop for Scene {
    fn drop(&mut self) {
        // SAFETY: we own one reference to the scene; releasing it also releases the
        // attached geometries (the scene held the last references to them).
        unsafe { sys::rtcReleaseScene(self.raw.as_ptr()) };
    }
}

//! The calls into Embree: the only unsafe code in raylab.
#![allow(unsafe_code)]

use crate::{EmbreeError, Quality};
use embree::sys::{
    RTCBufferType, RTCBuildQuality, RTCDevice, RTCError, RTCFormat, RTCGeometryType,
    RTCIntersectContext, RTCIntersectContextFlags, RTCRay, RTCRayHit, RTCScene, RTCSceneFlags,
    rtcAttachGeometryByID, rtcCommitGeometry, rtcCommitScene, rtcGetDeviceError, rtcIntersect1,
    rtcNewDevice, rtcNewGeometry, rtcNewScene, rtcOccluded1, rtcReleaseDevice, rtcReleaseGeometry,
    rtcReleaseScene, rtcSetNewGeometryBuffer, rtcSetSceneBuildQuality, rtcSetSceneFlags,
};
use std::ffi::CString;

/// Embree's "no geometry" id, `RTC_INVALID_GEOMETRY_ID`.
const INVALID_ID: u32 = u32::MAX;

/// A device and one committed scene on it, both released on drop.
pub struct RawScene {
    device: RTCDevice,
    scene: RTCScene,
}

// SAFETY: Embree's API documents a committed scene as safe to query from any number of
// threads at once (rtcIntersect1/rtcOccluded1), and nothing here mutates it after
// `new` returns; the handles are released once, in `drop`.
unsafe impl Send for RawScene {}
unsafe impl Sync for RawScene {}

/// The device's pending error, as a `Result`.
fn check(device: RTCDevice, stage: &'static str) -> Result<(), EmbreeError> {
    // SAFETY: `device` is a live device handle.
    match unsafe { rtcGetDeviceError(device) } {
        RTCError::NONE => Ok(()),
        code => Err(EmbreeError::Build {
            stage,
            code: code as u32,
        }),
    }
}

impl RawScene {
    /// A device made with `config`, and a scene of the triangles (geometry 0) and point
    /// spheres (geometry 1) built at `quality`, in robust mode when `robust`, and
    /// committed.
    pub fn new(
        config: &str,
        triangles: &[[[f32; 3]; 3]],
        spheres: &[([f32; 3], f32)],
        quality: Quality,
        robust: bool,
    ) -> Result<Self, EmbreeError> {
        let c = CString::new(config).map_err(|_| EmbreeError::Device(config.into()))?;
        // SAFETY: `c` is a NUL-terminated string that outlives the call.
        let device = unsafe { rtcNewDevice(c.as_ptr()) };
        if device.is_null() {
            return Err(EmbreeError::Device(config.into()));
        }
        // From here on `raw` owns the device (and the scene once made), so every early
        // return below releases them.
        let mut raw = Self {
            device,
            scene: std::ptr::null_mut(),
        };
        // SAFETY: `device` is live.
        raw.scene = unsafe { rtcNewScene(device) };
        check(device, "rtcNewScene")?;
        let quality = match quality {
            Quality::Low => RTCBuildQuality::LOW,
            Quality::Medium => RTCBuildQuality::MEDIUM,
            Quality::High => RTCBuildQuality::HIGH,
        };
        // SAFETY: `raw.scene` is a live scene.
        unsafe { rtcSetSceneBuildQuality(raw.scene, quality) };
        if robust {
            // SAFETY: `raw.scene` is a live scene, not yet committed.
            unsafe { rtcSetSceneFlags(raw.scene, RTCSceneFlags::ROBUST) };
        }
        if !triangles.is_empty() {
            let vertices: Vec<f32> = triangles.iter().flatten().flatten().copied().collect();
            let indices: Vec<u32> = (0..3 * triangles.len() as u32).collect();
            raw.attach(RTCGeometryType::TRIANGLE, 0, &vertices, 3, &indices)?;
        }
        if !spheres.is_empty() {
            let vertices: Vec<f32> = spheres
                .iter()
                .flat_map(|&(c, r)| [c[0], c[1], c[2], r])
                .collect();
            raw.attach(RTCGeometryType::SPHERE_POINT, 1, &vertices, 4, &[])?;
        }
        // SAFETY: `raw.scene` is live and every attached geometry is committed.
        unsafe { rtcCommitScene(raw.scene) };
        check(device, "rtcCommitScene")?;
        Ok(raw)
    }

    /// Makes a geometry of `kind` from `vertices` (`stride` floats each) and, for
    /// triangles, `indices` (three per triangle), commits it and attaches it as `id`.
    fn attach(
        &mut self,
        kind: RTCGeometryType,
        id: u32,
        vertices: &[f32],
        stride: usize,
        indices: &[u32],
    ) -> Result<(), EmbreeError> {
        let format = if stride == 3 {
            RTCFormat::FLOAT3
        } else {
            RTCFormat::FLOAT4
        };
        // SAFETY: the device is live; the geometry is released below after attaching
        // (the scene keeps its own reference), or on the error path.
        let geometry = unsafe { rtcNewGeometry(self.device, kind) };
        check(self.device, "rtcNewGeometry")?;
        let result = (|| {
            let items = vertices.len() / stride;
            // SAFETY: Embree allocates `items · stride` floats (plus its own padding)
            // and returns a pointer to them, or null with a device error.
            let buffer = unsafe {
                rtcSetNewGeometryBuffer(
                    geometry,
                    RTCBufferType::VERTEX,
                    0,
                    format,
                    stride * 4,
                    items,
                )
            } as *mut f32;
            check(self.device, "rtcSetNewGeometryBuffer (vertices)")?;
            // SAFETY: `buffer` holds `vertices.len()` floats and does not overlap ours.
            unsafe { std::ptr::copy_nonoverlapping(vertices.as_ptr(), buffer, vertices.len()) };
            if !indices.is_empty() {
                // SAFETY: as above, `indices.len() / 3` items of three u32s.
                let buffer = unsafe {
                    rtcSetNewGeometryBuffer(
                        geometry,
                        RTCBufferType::INDEX,
                        0,
                        RTCFormat::UINT3,
                        12,
                        indices.len() / 3,
                    )
                } as *mut u32;
                check(self.device, "rtcSetNewGeometryBuffer (indices)")?;
                // SAFETY: `buffer` holds `indices.len()` u32s and does not overlap ours.
                unsafe { std::ptr::copy_nonoverlapping(indices.as_ptr(), buffer, indices.len()) };
            }
            // SAFETY: the geometry is live and its buffers are filled.
            unsafe {
                rtcCommitGeometry(geometry);
                rtcAttachGeometryByID(self.scene, geometry, id);
            }
            check(self.device, "rtcAttachGeometryByID")
        })();
        // SAFETY: our reference to the geometry is no longer needed.
        unsafe { rtcReleaseGeometry(geometry) };
        result
    }

    /// `rtcIntersect1`: `(geometry, primitive, t, u, v)` of the nearest hit.
    pub fn intersect(
        &self,
        o: [f32; 3],
        d: [f32; 3],
        tnear: f32,
        tfar: f32,
    ) -> Option<(u32, u32, f32, f32, f32)> {
        let mut rh = RTCRayHit {
            ray: ray(o, d, tnear, tfar),
            hit: embree::Hit::new(),
        };
        let mut ctx = context();
        // SAFETY: the scene is committed; `ctx` and `rh` are valid for the call.
        unsafe { rtcIntersect1(self.scene, &mut ctx, &mut rh) };
        (rh.hit.geomID != INVALID_ID).then_some((
            rh.hit.geomID,
            rh.hit.primID,
            rh.ray.tfar,
            rh.hit.u,
            rh.hit.v,
        ))
    }

    /// `rtcOccluded1`: whether anything is hit.
    pub fn occluded(&self, o: [f32; 3], d: [f32; 3], tnear: f32, tfar: f32) -> bool {
        let mut r = ray(o, d, tnear, tfar);
        let mut ctx = context();
        // SAFETY: the scene is committed; `ctx` and `r` are valid for the call.
        unsafe { rtcOccluded1(self.scene, &mut ctx, &mut r) };
        // Embree marks an occluded ray by setting its tfar to -inf.
        r.tfar == f32::NEG_INFINITY
    }
}

/// A ray with every mask bit set, so every geometry is tested.
fn ray(o: [f32; 3], d: [f32; 3], tnear: f32, tfar: f32) -> RTCRay {
    RTCRay {
        org_x: o[0],
        org_y: o[1],
        org_z: o[2],
        tnear,
        dir_x: d[0],
        dir_y: d[1],
        dir_z: d[2],
        time: 0.0,
        tfar,
        mask: u32::MAX,
        id: 0,
        flags: 0,
    }
}

/// `rtcInitIntersectContext`'s result: incoherent single rays, no filter, no instance.
fn context() -> RTCIntersectContext {
    RTCIntersectContext {
        flags: RTCIntersectContextFlags::INCOHERENT,
        filter: None,
        instID: [INVALID_ID],
    }
}

impl Drop for RawScene {
    fn drop(&mut self) {
        // SAFETY: both handles are live (the scene may be null if creating it failed,
        // which Embree's release functions accept) and released exactly once.
        unsafe {
            if !self.scene.is_null() {
                rtcReleaseScene(self.scene);
            }
            rtcReleaseDevice(self.device);
        }
    }
}

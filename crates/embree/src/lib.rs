//! A minimal safe wrapper over Embree 3 for raylab's optional `embree` baseline: one
//! device, one committed scene of triangles and point spheres, and the two single-ray
//! queries (`rtcIntersect1`, `rtcOccluded1`).
//!
//! Triangles are geometry 0 and spheres geometry 1, so a hit's id is the caller's
//! primitive id: triangles first, spheres after. Every triangle gets its own three
//! vertices, so Embree sees exactly the caller's coordinates.
//!
//! The unsafe code is confined to the `ffi` module; everything it touches is owned by
//! an [`EmbreeScene`] and released when it drops.

mod ffi;

/// Build quality of the scene's BVH (`rtcSetSceneBuildQuality`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Quality {
    /// Embree's fast build (`RTC_BUILD_QUALITY_LOW`).
    Low,
    /// Embree's default, a binned SAH build (`RTC_BUILD_QUALITY_MEDIUM`).
    Medium,
    /// SAH with spatial splits (`RTC_BUILD_QUALITY_HIGH`).
    High,
}

/// Why a scene could not be built.
#[derive(Debug, thiserror::Error)]
pub enum EmbreeError {
    /// `rtcNewDevice` returned no device.
    #[error("embree: could not create a device with config '{0}'")]
    Device(String),
    /// The device reported an error code after building.
    #[error("embree: {stage} failed with error {code}")]
    Build {
        /// What was being done.
        stage: &'static str,
        /// Embree's `RTCError`, as its number.
        code: u32,
    },
    /// More primitives than Embree's 32-bit ids can name.
    #[error("embree: {0} primitives is more than 32-bit ids can name")]
    TooMany(usize),
}

/// One hit: the caller's primitive id, `t` in units of the ray direction, and Embree's
/// barycentrics (`p = (1-u-v)·v0 + u·v1 + v·v2` for a triangle).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EmbreeHit {
    /// Triangles first, then spheres.
    pub prim: u32,
    /// Distance along the ray.
    pub t: f32,
    /// First barycentric.
    pub u: f32,
    /// Second barycentric.
    pub v: f32,
}

/// A committed Embree scene and the device it lives on.
pub struct EmbreeScene {
    raw: ffi::RawScene,
    triangles: u32,
}

impl std::fmt::Debug for EmbreeScene {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("EmbreeScene")
            .field("triangles", &self.triangles)
            .finish_non_exhaustive()
    }
}

impl EmbreeScene {
    /// Builds a scene over `triangles` (three corners each) and `spheres` (centre,
    /// radius) on a device with `threads` build threads (0: Embree's default, all);
    /// `robust` sets `RTC_SCENE_FLAG_ROBUST` (traversal and kernels that avoid
    /// optimisations which can miss hits at edges, at some speed).
    pub fn new(
        triangles: &[[[f32; 3]; 3]],
        spheres: &[([f32; 3], f32)],
        threads: u32,
        quality: Quality,
        robust: bool,
    ) -> Result<Self, EmbreeError> {
        let total = triangles.len() + spheres.len();
        let count = u32::try_from(total).map_err(|_| EmbreeError::TooMany(total))?;
        let config = if threads == 0 {
            String::new()
        } else {
            format!("threads={threads}")
        };
        let raw = ffi::RawScene::new(&config, triangles, spheres, quality, robust)?;
        Ok(Self {
            raw,
            triangles: count - spheres.len() as u32,
        })
    }

    /// The nearest hit in `(tnear, tfar)`, as `rtcIntersect1` finds it.
    pub fn intersect(
        &self,
        origin: [f32; 3],
        dir: [f32; 3],
        tnear: f32,
        tfar: f32,
    ) -> Option<EmbreeHit> {
        let (geom, prim, t, u, v) = self.raw.intersect(origin, dir, tnear, tfar)?;
        let base = if geom == 0 { 0 } else { self.triangles };
        Some(EmbreeHit {
            prim: base + prim,
            t,
            u,
            v,
        })
    }

    /// True when anything lies in `(tnear, tfar)`, as `rtcOccluded1` finds it.
    pub fn occluded(&self, origin: [f32; 3], dir: [f32; 3], tnear: f32, tfar: f32) -> bool {
        self.raw.occluded(origin, dir, tnear, tfar)
    }
}

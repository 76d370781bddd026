//! The shared Whitted renderer (Whitted 1980, "An Improved Illumination Model for Shaded
//! Display"): the harness's second workload, in which one accelerator answers primary,
//! shadow, reflection and refraction rays.
//!
//! [`Tracer::trace`] is Whitted's recursion `trace(ray, depth, strength)`: the closest
//! hit (accelerator and planes, through [`Scene::intersect`](raylab_scene::Scene)), local
//! colour with shadow rays ([`shade`], [`shadow`]), plus the reflected and refracted rays
//! ([`optics`]) weighted by the material's coefficients. [`render`] runs it over image
//! tiles in parallel; the image is the same whatever the thread count and whatever the
//! structure, and [`RenderStats`] counts rays by kind and the rays each skip rule saved.

pub mod heatmap;
pub mod image;
pub mod options;
pub mod shade;
pub mod shadow;
pub mod stats;
pub mod tiles;
pub mod trace;

pub use heatmap::{HeatMap, HeatMetric, colour_scale, heat_map, scaled_map};
pub use image::{Image, ImageFormat, encode_png};
pub use options::{OriginOffset, RenderError, RenderOptions, SkipRules};
/// Reflection, refraction and Fresnel weights live in geom, where the ray sets use them too.
pub use raylab_geom::optics;
pub use stats::RenderStats;
pub use tiles::{Render, render};
pub use trace::{TraceContext, Tracer};

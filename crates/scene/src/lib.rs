//! Scenes and ray sets.
//!
//! A [`Scene`] is one flat [`PrimitiveSet`](raylab_geom::PrimitiveSet) plus what the
//! renderer needs around it: materials, unbounded planes (tested outside the
//! accelerators), point lights and a pinhole camera. Ray sets ([`rays`]) are made once per
//! scene from a seed and traced identically by every structure. Scene files (OBJ, glTF,
//! PLY, TOML) are read by [`load`].

pub mod camera;
pub mod load;
pub mod material;
pub mod mesh;
pub mod rays;
pub mod scene;

pub use camera::Camera;
pub use load::{LoadError, load_file};
pub use material::{Material, PointLight};
pub use rays::{RayKind, generate_rays};
pub use scene::{INHERIT, ObjectMaterials, Scene, SceneError, ScenePlane, SurfaceHit};

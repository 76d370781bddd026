//! Scenes made by hand for the analytic tests, and rendering through every registered
//! structure.

use glam::Vec3;
use raylab_accel::{AccelConfig, AnyAccel, Built, NoStats, PrimitiveSet};
use raylab_geom::{Plane, Ray, Triangle};
use raylab_render::{Render, RenderOptions, RenderStats, TraceContext, Tracer, render};
use raylab_scene::{Camera, Material, PointLight, Scene, ScenePlane};

/// A material that only emits `e`: no ambient, diffuse or specular term, no secondary rays.
pub fn emitter(e: Vec3) -> Material {
    Material {
        color: Vec3::ZERO,
        ambient: 0.0,
        diffuse: 0.0,
        specular: 0.0,
        incandescence: e,
        ..Material::default()
    }
}

/// A surface with no local colour at all that reflects `kr` and transmits `kt`.
pub fn clear(kr: f32, kt: f32, ior: f32) -> Material {
    Material {
        reflectance: kr,
        transmission: kt,
        ior,
        ..emitter(Vec3::ZERO)
    }
}

/// A white Lambertian surface with no ambient term: its colour is `n·l` times the light.
pub fn lambert() -> Material {
    Material {
        color: Vec3::ONE,
        ambient: 0.0,
        diffuse: 1.0,
        specular: 0.0,
        ..Material::default()
    }
}

/// Two triangles covering the parallelogram `corner + [0,1]·a + [0,1]·b`, wound so the
/// normal is `a × b`.
pub fn quad(corner: Vec3, a: Vec3, b: Vec3) -> [Triangle; 2] {
    [
        Triangle::new(corner, corner + a, corner + a + b),
        Triangle::new(corner, corner + a + b, corner + b),
    ]
}

/// A scene from triangles with their material indices, planes, lights and a background.
pub struct Builder {
    triangles: Vec<Triangle>,
    tri_materials: Vec<u32>,
    materials: Vec<Material>,
    planes: Vec<ScenePlane>,
    lights: Vec<PointLight>,
    background: Vec3,
}

impl Builder {
    /// An empty scene with `background`.
    pub fn new(background: Vec3) -> Self {
        Self {
            triangles: vec![],
            tri_materials: vec![],
            materials: vec![],
            planes: vec![],
            lights: vec![],
            background,
        }
    }

    /// Adds a material; returns its index.
    pub fn material(&mut self, m: Material) -> u32 {
        self.materials.push(m);
        self.materials.len() as u32 - 1
    }

    /// Adds a quad (see [`quad`]) of material `m`.
    pub fn quad(&mut self, corner: Vec3, a: Vec3, b: Vec3, m: u32) -> &mut Self {
        for t in quad(corner, a, b) {
            self.triangles.push(t);
            self.tri_materials.push(m);
        }
        self
    }

    /// Adds an unbounded plane of material `m`.
    pub fn plane(&mut self, point: Vec3, normal: Vec3, m: u32) -> &mut Self {
        self.planes.push(ScenePlane {
            plane: Plane::through(point, normal),
            material: m,
        });
        self
    }

    pub fn light(&mut self, position: Vec3, intensity: Vec3) -> &mut Self {
        self.lights.push(PointLight {
            position,
            intensity,
        });
        self
    }

    pub fn build(&self) -> Scene {
        let scene = Scene {
            name: "test".into(),
            prims: PrimitiveSet::new(self.triangles.clone(), vec![]).unwrap(),
            prim_materials: self.tri_materials.clone(),
            object_materials: Vec::new(),
            planes: self.planes.clone(),
            materials: self.materials.clone(),
            lights: self.lights.clone(),
            camera: Camera {
                eye: Vec3::new(0.0, 0.0, 10.0),
                target: Vec3::ZERO,
                up: Vec3::Y,
                vfov_deg: 45.0,
            },
            background: self.background,
            closed: false,
            notes: Vec::new(),
        };
        scene.validate().unwrap();
        scene
    }
}

/// Renders `scene` with every registered structure; returns (label, render) pairs.
pub fn render_all(scene: &Scene, options: &RenderOptions) -> Vec<(String, Render)> {
    AccelConfig::all()
        .iter()
        .map(|config| {
            let built = AnyAccel::build(config, &scene.prims).expect("builds");
            let r = render(scene, &built.accel, options, &|_| {}).unwrap();
            (config.label(), r)
        })
        .collect()
}

/// Renders `scene` with the reference structure.
pub fn render_naive(scene: &Scene, options: &RenderOptions) -> Render {
    let built = Built::naive(&scene.prims);
    render(scene, &built.accel, options, &|_| {}).unwrap()
}

/// Traces `ray` as a primary ray with every registered structure, checks that they
/// agree to the bit, and returns the colour and the counts.
pub fn trace_one(scene: &Scene, options: &RenderOptions, ray: &Ray) -> (Vec3, RenderStats) {
    let mut first: Option<(String, Vec3, RenderStats)> = None;
    for config in AccelConfig::all() {
        let built = AnyAccel::build(&config, &scene.prims).expect("builds");
        let tracer = Tracer::new(scene, &built.accel, *options).unwrap();
        let mut ctx = TraceContext::<NoStats>::new();
        let c = tracer.trace_primary(ray, &mut ctx);
        match &first {
            None => first = Some((config.label(), c, ctx.stats)),
            Some((label, c0, _)) => assert_eq!(
                c.to_array().map(f32::to_bits),
                c0.to_array().map(f32::to_bits),
                "{} and {label} disagree",
                config.label()
            ),
        }
    }
    let (_, c, stats) = first.expect("at least one structure is registered");
    (c, stats)
}

/// The built-in scene `name`.
pub fn builtin(name: &str) -> Scene {
    raylab_datasets::resolve(name).unwrap()
}

//! The primitive set every structure is built over: triangles, spheres, analytic shapes
//! and instances of other primitive sets, which may combine two solids by a set
//! operation (CSG).

use crate::aabb::RayBoxTest;
use crate::clip::{clip_triangle_bounds, split_triangle_bounds};
use crate::shape::Shape;
use crate::stats::{Counters, NoStats, Stats};
use crate::transform::{Transform, TransformError};
use crate::triangle::WatertightRay;
use crate::{Aabb, Hit, Ray, Sphere, Triangle, TriangleKernel, Vec3};
use std::fmt;
use std::ops::ControlFlow;
use std::sync::Arc;

/// Triangles, spheres and instances in one id space, which structures store and call
/// back into for bounds and kernels, so all of them test primitives with identical
/// arithmetic.
///
/// **Structure ids** (what a structure stores): the triangles `0..T` in order, the
/// spheres `T..T+S`, the shapes (cones, disks, blobs) `T+S..T+S+Q`, then one id per
/// instance. An instance is an object (a primitive
/// set of its own, in its own frame, which may hold instances in turn) placed by a
/// [`Transform`]; its kernel carries the ray into the object's frame and asks the
/// object's own structure (its *bottom level*, see [`PrimitiveSet::bind`]).
///
/// **Hit ids** (what a [`Hit`] names) number the primitives of the flattened scene: the
/// triangles and spheres keep their structure ids, and instance `i`'s primitives follow
/// those of instance `i - 1`, from `T + S + Q` on, each numbered as its object numbers them.
/// So a scene of instances and the same scene flattened into one mesh per instance, in
/// instance order, name the same faces with the same ids.
#[derive(Clone, Debug)]
pub struct PrimitiveSet {
    triangles: Vec<Triangle>,
    spheres: Vec<Sphere>,
    shapes: Vec<Shape>,
    objects: Vec<Arc<PrimitiveSet>>,
    /// The structure that answers for each object, one per object.
    bottoms: Vec<Arc<dyn Object>>,
    instances: Vec<Placed>,
    /// Set for a CSG node: the set holds exactly two instances, the operands, and is
    /// hit where the combined solid's boundary is rather than wherever either is.
    csg: Option<CsgOp>,
    /// Hit ids in use: `T + S + Q` plus every instance's primitives.
    flat_len: u32,
    kernel: TriangleKernel,
    bounds: Aabb,
}

/// An object placed in the scene: which one, and how.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Instance {
    /// Index into the set's objects.
    pub object: u32,
    pub transform: Transform,
}

/// An instance with what its kernel needs precomputed.
#[derive(Clone, Copy, Debug)]
struct Placed {
    object: u32,
    transform: Transform,
    /// World bounds, grown so that every hit the object reports lies inside.
    bounds: Aabb,
    /// Hit id of the instance's first primitive.
    first: u32,
    mirrors: bool,
}

/// The set operation of a CSG node (Roth 1982, section 3): which parts of its operands'
/// solids the combined solid keeps.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CsgOp {
    /// Inside either.
    Union,
    /// Inside both.
    Intersection,
    /// Inside the first and outside the second.
    Difference,
}

impl CsgOp {
    /// Whether a point inside `a` and/or `b` is inside the combination.
    #[inline]
    pub fn combine(self, a: bool, b: bool) -> bool {
        match self {
            CsgOp::Union => a || b,
            CsgOp::Intersection => a && b,
            CsgOp::Difference => a && !b,
        }
    }

    /// The name scene files use.
    pub fn name(self) -> &'static str {
        match self {
            CsgOp::Union => "union",
            CsgOp::Intersection => "intersection",
            CsgOp::Difference => "difference",
        }
    }
}

/// A crossing of a CSG operand's boundary along a ray.
#[derive(Clone, Copy, Debug)]
struct Crossing {
    /// In the CSG set's hit ids.
    hit: Hit,
    /// Into the operand's solid (the ray runs against its outward normal).
    entering: bool,
}

/// The structure over one object's primitives, as an instance asks it: in the object's
/// frame, with hit ids the object's own. raylab-accel implements it for every built
/// structure; [`Exhaustive`] is the one a set starts with.
///
/// Counting goes through `Option<&mut Counters>`, as for structures held behind trait
/// objects: `None` runs the object's uncounted traversal, so a timed query over
/// instances pays one virtual call per instance tested and nothing per counter.
pub trait Object: Send + Sync + fmt::Debug {
    /// The closest hit under the tie rule.
    fn closest(&self, ray: &Ray, counters: Option<&mut Counters>) -> Option<Hit>;
    /// Every hit once, in no particular order, until `f` breaks.
    fn each_hit(
        &self,
        ray: &Ray,
        counters: Option<&mut Counters>,
        f: &mut dyn FnMut(Hit) -> ControlFlow<()>,
    ) -> ControlFlow<()>;
    /// Whether anything is hit.
    fn any(&self, ray: &Ray, counters: Option<&mut Counters>) -> bool;
    /// Memory the structure owns beyond the primitives, in bytes.
    fn bytes(&self) -> u64;
}

/// Every primitive of an object tested in id order: the bottom level an instanced set
/// has until a structure is bound, and the naive structure's query.
#[derive(Debug)]
pub struct Exhaustive(pub Arc<PrimitiveSet>);

impl Object for Exhaustive {
    fn closest(&self, ray: &Ray, counters: Option<&mut Counters>) -> Option<Hit> {
        let pr = PreparedRay::new(ray);
        match counters {
            Some(c) => self.0.closest_exhaustive(&pr, c),
            None => self.0.closest_exhaustive(&pr, &mut NoStats),
        }
    }

    fn each_hit(
        &self,
        ray: &Ray,
        counters: Option<&mut Counters>,
        f: &mut dyn FnMut(Hit) -> ControlFlow<()>,
    ) -> ControlFlow<()> {
        let pr = PreparedRay::new(ray);
        match counters {
            Some(c) => self.0.each_exhaustive(&pr, c, f),
            None => self.0.each_exhaustive(&pr, &mut NoStats, f),
        }
    }

    fn any(&self, ray: &Ray, counters: Option<&mut Counters>) -> bool {
        self.each_hit(ray, counters, &mut |_| ControlFlow::Break(()))
            .is_break()
    }

    fn bytes(&self) -> u64 {
        0
    }
}

/// A primitive looked up by structure id.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum PrimRef<'a> {
    Triangle(&'a Triangle),
    Sphere(&'a Sphere),
    Shape(&'a Shape),
    /// An instance, by its index among the instances.
    Instance(u32),
}

/// Where a hit id lies: a primitive of the set itself, or one inside an instance.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Located {
    /// A triangle, sphere or shape of the set; the hit id is its structure id.
    Direct(u32),
    /// Primitive `local` (the object's own hit id) of instance `instance`.
    Instance {
        /// Index among the instances; its structure id is `T + S + Q + instance`.
        instance: u32,
        local: u32,
    },
}

/// A flattened copy of an instanced set: every instance's primitives moved into the
/// world, and where each hit id of the instanced set went.
#[derive(Clone, Debug)]
pub struct Flattened {
    pub prims: PrimitiveSet,
    /// `ids[h]` is the id in `prims` of the instanced set's hit id `h` (spheres follow
    /// all triangles in a flat set, so ids move when a set or an object holds spheres).
    pub ids: Vec<u32>,
}

/// A flat set being gathered: its primitives, and the kind of each hit id in order
/// (0 triangle, 1 sphere, 2 shape).
#[derive(Default)]
struct Flat {
    triangles: Vec<Triangle>,
    spheres: Vec<Sphere>,
    shapes: Vec<Shape>,
    kinds: Vec<u8>,
}

/// Why a primitive set could not be made.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum PrimitiveError {
    /// A triangle vertex has a NaN or infinite coordinate.
    #[error("triangle {index} has a NaN or infinite vertex coordinate")]
    NonFiniteTriangle {
        /// Index of the triangle among the triangles.
        index: usize,
    },
    /// A sphere has a NaN or infinite centre, or a radius that is not finite and >= 0.
    #[error("sphere {index} has a non-finite centre or a radius that is not finite and >= 0")]
    BadSphere {
        /// Index of the sphere among the spheres.
        index: usize,
    },
    /// More primitives than a `u32` id can name.
    #[error("{0} primitives exceed the u32 id space")]
    TooMany(usize),
    /// An instance names an object that is not in the set.
    #[error("instance {index} names object {object}, but there are {count} objects")]
    NoSuchObject {
        index: usize,
        object: u32,
        /// Objects in the set.
        count: usize,
    },
    /// An instance scales an object that holds spheres non-uniformly, and a flat set has
    /// no ellipsoids.
    #[error("instance {index} scales spheres non-uniformly: an ellipsoid has no flat form")]
    Ellipsoid {
        /// Index among the instances.
        index: usize,
    },
    /// A shape with a non-finite coordinate, a negative radius, a disk normal not of unit
    /// length, or a blob without balls or with a strength or threshold not `> 0`.
    #[error("shape {index} has a non-finite or out-of-range parameter")]
    BadShape {
        /// Index among the shapes.
        index: usize,
    },
    /// A CSG operand that bounds no solid.
    #[error("{0}")]
    Csg(String),
    /// A CSG node, or a shape under a non-uniform scale, asked for a flat form.
    #[error("{0} has no flat form")]
    NoFlatForm(String),
    /// Nested transforms whose product is not invertible in f32.
    #[error("instance {index}: {source}")]
    Transform {
        index: usize,
        source: TransformError,
    },
}

/// A ray with everything the kernels precompute once: the slab-test reciprocals and the
/// watertight shear.
#[derive(Clone, Copy, Debug)]
pub struct PreparedRay {
    pub ray: Ray,
    /// Reciprocal direction and signs for box tests.
    pub boxes: RayBoxTest,
    /// Permutation and shear for the watertight triangle test.
    pub watertight: WatertightRay,
}

impl PreparedRay {
    /// Prepares `ray` for traversal.
    #[inline]
    pub fn new(ray: &Ray) -> Self {
        Self {
            ray: *ray,
            boxes: RayBoxTest::new(ray),
            watertight: WatertightRay::new(ray),
        }
    }
}

impl PrimitiveSet {
    /// Checks the input and makes the set; triangles get ids first, then spheres.
    /// Degenerate triangles are kept: the kernels guarantee they never hit.
    pub fn new(triangles: Vec<Triangle>, spheres: Vec<Sphere>) -> Result<Self, PrimitiveError> {
        Self::instanced(triangles, spheres, Vec::new(), Vec::new())
    }

    /// A set with instances of `objects` beside its own triangles and spheres. Each
    /// object is answered by [`Exhaustive`] until [`PrimitiveSet::bind`] gives it a
    /// structure.
    pub fn instanced(
        triangles: Vec<Triangle>,
        spheres: Vec<Sphere>,
        objects: Vec<Arc<PrimitiveSet>>,
        instances: Vec<Instance>,
    ) -> Result<Self, PrimitiveError> {
        Self::compose(triangles, spheres, Vec::new(), objects, instances)
    }

    /// A set of every kind of primitive: triangles, spheres, shapes, and instances of
    /// `objects`; ids in that order.
    pub fn compose(
        triangles: Vec<Triangle>,
        spheres: Vec<Sphere>,
        shapes: Vec<Shape>,
        objects: Vec<Arc<PrimitiveSet>>,
        instances: Vec<Instance>,
    ) -> Result<Self, PrimitiveError> {
        let total = triangles.len() + spheres.len() + shapes.len() + instances.len();
        if total >= u32::MAX as usize {
            return Err(PrimitiveError::TooMany(total));
        }
        let mut flat = (triangles.len() + spheres.len() + shapes.len()) as u64;
        let mut placed = Vec::with_capacity(instances.len());
        for (index, inst) in instances.iter().enumerate() {
            let Some(object) = objects.get(inst.object as usize) else {
                return Err(PrimitiveError::NoSuchObject {
                    index,
                    object: inst.object,
                    count: objects.len(),
                });
            };
            placed.push(Placed {
                object: inst.object,
                transform: inst.transform,
                bounds: inst.transform.bounds_to_world(&object.bounds),
                first: flat as u32,
                mirrors: inst.transform.mirrors(),
            });
            flat += object.flat_len as u64;
            if flat >= u32::MAX as u64 {
                return Err(PrimitiveError::TooMany(flat as usize));
            }
        }
        if let Some(index) = triangles
            .iter()
            .position(|t| !t.v.iter().all(|p| p.is_finite()))
        {
            return Err(PrimitiveError::NonFiniteTriangle { index });
        }
        if let Some(index) = spheres
            .iter()
            .position(|s| !(s.center.is_finite() && s.radius.is_finite() && s.radius >= 0.0))
        {
            return Err(PrimitiveError::BadSphere { index });
        }
        if let Some(index) = shapes.iter().position(|s| !s.is_valid()) {
            return Err(PrimitiveError::BadShape { index });
        }
        let bounds = triangles
            .iter()
            .map(Triangle::bounds)
            .chain(spheres.iter().map(Sphere::bounds))
            .chain(shapes.iter().map(Shape::bounds))
            .chain(placed.iter().map(|p| p.bounds))
            .fold(Aabb::EMPTY, Aabb::union);
        let bottoms = objects
            .iter()
            .map(|o| Arc::new(Exhaustive(o.clone())) as Arc<dyn Object>)
            .collect();
        Ok(Self {
            triangles,
            spheres,
            shapes,
            objects,
            bottoms,
            instances: placed,
            csg: None,
            flat_len: flat as u32,
            kernel: TriangleKernel::default(),
            bounds,
        })
    }

    /// A CSG node: `op` of the solids `a` and `b` (each in this set's frame), as a set
    /// holding the two as instances. Its hits are the combined solid's boundary, each
    /// naming the operand primitive whose surface it is (hit ids: `a`'s, then `b`'s);
    /// its box is the part of the operands' boxes the combination can occupy.
    pub fn csg(
        op: CsgOp,
        a: Arc<PrimitiveSet>,
        b: Arc<PrimitiveSet>,
    ) -> Result<Self, PrimitiveError> {
        for (name, o) in [("first", &a), ("second", &b)] {
            o.closed_solid().map_err(|why| {
                PrimitiveError::Csg(format!("{} operand of the {}: {why}", name, op.name()))
            })?;
        }
        let kernel = a.kernel;
        let placed = |object| Instance {
            object,
            transform: Transform::IDENTITY,
        };
        let mut set = Self::instanced(
            Vec::new(),
            Vec::new(),
            vec![a, b],
            vec![placed(0), placed(1)],
        )?;
        let (ba, bb) = (set.instances[0].bounds, set.instances[1].bounds);
        set.bounds = match op {
            CsgOp::Union => ba.union(bb),
            CsgOp::Intersection => ba.intersection(bb),
            CsgOp::Difference => ba,
        };
        set.csg = Some(op);
        Ok(set.with_kernel(kernel))
    }

    /// The set operation when the set is a CSG node.
    pub fn csg_op(&self) -> Option<CsgOp> {
        self.csg
    }

    /// Whether the set is or holds a CSG node, however deep: then its closest hit is not
    /// the nearest of its primitives' hits.
    pub fn has_csg(&self) -> bool {
        self.csg.is_some() || self.objects.iter().any(|o| o.has_csg())
    }

    /// Why the set does not bound a solid, if it does not: empty; triangles that are not
    /// a closed, consistently wound surface (every edge met once in each direction); an
    /// open shape (a disk, an uncapped cylinder); an instance of an object that is not a
    /// solid. What a CSG operand must be, because inside and outside are what its walk
    /// tracks.
    pub fn closed_solid(&self) -> Result<(), String> {
        if self.is_empty() {
            return Err("empty".into());
        }
        let key = |p: Vec3| p.to_array().map(f32::to_bits);
        let mut edges = std::collections::HashMap::new();
        for t in &self.triangles {
            for i in 0..3 {
                let (a, b) = (key(t.v[i]), key(t.v[(i + 1) % 3]));
                *edges.entry((a, b)).or_insert(0i32) += 1;
            }
        }
        if let Some(((a, b), n)) = edges
            .iter()
            .find(|&(&(a, b), &n)| n != 1 || edges.get(&(b, a)) != Some(&1))
        {
            let p = |k: &[u32; 3]| Vec3::from_array(k.map(f32::from_bits));
            return Err(format!(
                "its triangles are not a closed, consistently wound surface (the edge {} to {} is met {n} time(s) that way and {} the other)",
                p(a),
                p(b),
                edges.get(&(*b, *a)).copied().unwrap_or(0)
            ));
        }
        let volume: f64 = self
            .triangles
            .iter()
            .map(|t| {
                let [a, b, c] = t.v.map(Vec3::as_dvec3);
                a.dot(b.cross(c))
            })
            .sum();
        if volume < 0.0 {
            return Err(
                "its triangles are wound inwards (their normals face into the solid)".into(),
            );
        }
        if let Some(i) = self.spheres.iter().position(|s| !(s.radius > 0.0)) {
            return Err(format!("sphere {i} has radius 0"));
        }
        if let Some(i) = self.shapes.iter().position(|s| !s.is_closed()) {
            return Err(format!(
                "shape {i} (a disk or an open cone) bounds no solid"
            ));
        }
        for (i, p) in self.instances.iter().enumerate() {
            self.objects[p.object as usize]
                .closed_solid()
                .map_err(|why| format!("instance {i}: {why}"))?;
        }
        Ok(())
    }

    /// The same set tested with another triangle kernel, in its objects too (whose
    /// bottom levels start over as [`Exhaustive`]).
    pub fn with_kernel(mut self, kernel: TriangleKernel) -> Self {
        if kernel == self.kernel {
            return self;
        }
        self.kernel = kernel;
        if !self.objects.is_empty() {
            self.objects = self
                .objects
                .iter()
                .map(|o| Arc::new((**o).clone().with_kernel(kernel)))
                .collect();
            self.bottoms = self
                .objects
                .iter()
                .map(|o| Arc::new(Exhaustive(o.clone())) as Arc<dyn Object>)
                .collect();
        }
        self
    }

    /// The same triangles, spheres and objects with `instances` in place of this set's
    /// (an animation's next frame), each object answered by [`Exhaustive`] again.
    pub fn placed_anew(&self, instances: Vec<Instance>) -> Result<PrimitiveSet, PrimitiveError> {
        Ok(PrimitiveSet::compose(
            self.triangles.clone(),
            self.spheres.clone(),
            self.shapes.clone(),
            self.objects.clone(),
            instances,
        )?
        .with_kernel(self.kernel))
    }

    /// The same set with `bottoms[k]` answering for object `k`: how a two-level structure
    /// puts its bottom levels under its top level. Panics unless there is one per object.
    pub fn bind(&self, bottoms: Vec<Arc<dyn Object>>) -> PrimitiveSet {
        assert_eq!(
            bottoms.len(),
            self.objects.len(),
            "one bottom level per object"
        );
        PrimitiveSet {
            bottoms,
            ..self.clone()
        }
    }

    /// The objects that instances place, in their own frames.
    pub fn objects(&self) -> &[Arc<PrimitiveSet>] {
        &self.objects
    }

    /// The instances, in id order.
    pub fn instances(&self) -> impl ExactSizeIterator<Item = Instance> + '_ {
        self.instances.iter().map(|p| Instance {
            object: p.object,
            transform: p.transform,
        })
    }

    /// Instance `k`.
    pub fn instance(&self, k: u32) -> Instance {
        let p = &self.instances[k as usize];
        Instance {
            object: p.object,
            transform: p.transform,
        }
    }

    /// Whether the set holds instances.
    #[inline]
    pub fn has_instances(&self) -> bool {
        !self.instances.is_empty()
    }

    /// Primitives of the flattened scene: how many hit ids there are.
    #[inline]
    pub fn flat_len(&self) -> usize {
        self.flat_len as usize
    }

    /// Primitives with structure ids of their own that are not instances: triangles,
    /// spheres and shapes, whose hit ids are their structure ids.
    #[inline]
    pub fn direct_len(&self) -> usize {
        self.triangles.len() + self.spheres.len() + self.shapes.len()
    }

    /// Triangles of the flattened scene, counting each instance's.
    pub fn flat_triangles(&self) -> u64 {
        self.triangles.len() as u64
            + self
                .instances
                .iter()
                .map(|p| self.objects[p.object as usize].flat_triangles())
                .sum::<u64>()
    }

    /// Memory of the primitives, the instances and every distinct object (each counted
    /// once however often it is placed), in bytes; the bottom levels' structures are
    /// the structure's to report.
    pub fn bytes(&self) -> u64 {
        let own = std::mem::size_of_val(self.triangles.as_slice())
            + std::mem::size_of_val(self.spheres.as_slice())
            + std::mem::size_of_val(self.shapes.as_slice())
            + std::mem::size_of_val(self.instances.as_slice());
        own as u64
            + self.shapes.iter().map(Shape::heap_bytes).sum::<u64>()
            + self.objects.iter().map(|o| o.bytes()).sum::<u64>()
    }

    /// Where hit id `prim` lies.
    pub fn locate(&self, prim: u32) -> Located {
        let direct = self.direct_len() as u32;
        if prim < direct {
            return Located::Direct(prim);
        }
        let k = self.instances.partition_point(|p| p.first <= prim) - 1;
        Located::Instance {
            instance: k as u32,
            local: prim - self.instances[k].first,
        }
    }

    /// The structure id that hit id `prim` belongs to: its own, or its instance's.
    pub fn owner(&self, prim: u32) -> u32 {
        match self.locate(prim) {
            Located::Direct(id) => id,
            Located::Instance { instance, .. } => self.direct_len() as u32 + instance,
        }
    }

    /// Whether hit id `prim` is a triangle, however deep its instance.
    pub fn is_triangle(&self, prim: u32) -> bool {
        match self.locate(prim) {
            Located::Direct(id) => (id as usize) < self.triangles.len(),
            Located::Instance { instance, local } => {
                self.objects[self.instances[instance as usize].object as usize].is_triangle(local)
            }
        }
    }

    /// The scene flattened: each instance's primitives mapped into the world with the
    /// arithmetic a scene file's `[[mesh]]` placement uses (a mirrored triangle's
    /// winding swapped back), so that both give the same triangles. Spheres and shapes
    /// under a non-uniform scale have no flat form and are an error, and so is CSG.
    pub fn flatten(&self) -> Result<Flattened, PrimitiveError> {
        let mut flat = Flat::default();
        self.flatten_into(&Transform::IDENTITY, &mut flat)?;
        let (t, s) = (flat.triangles.len() as u32, flat.spheres.len() as u32);
        let mut next = [0u32, t, t + s];
        let ids = flat
            .kinds
            .iter()
            .map(|&kind| {
                let id = next[kind as usize];
                next[kind as usize] += 1;
                id
            })
            .collect();
        Ok(Flattened {
            prims: PrimitiveSet::compose(
                flat.triangles,
                flat.spheres,
                flat.shapes,
                Vec::new(),
                Vec::new(),
            )?
            .with_kernel(self.kernel),
            ids,
        })
    }

    /// Appends this set's primitives under `xf`.
    fn flatten_into(&self, xf: &Transform, flat: &mut Flat) -> Result<(), PrimitiveError> {
        if let Some(op) = self.csg {
            return Err(PrimitiveError::NoFlatForm(format!("a CSG {}", op.name())));
        }
        let Flat {
            triangles,
            spheres,
            shapes,
            kinds,
        } = flat;
        let flip = xf.mirrors();
        triangles.extend(self.triangles.iter().map(|t| {
            let [a, b, c] = t.v.map(|p| xf.point_to_world(p));
            if flip {
                Triangle::new(a, c, b)
            } else {
                Triangle::new(a, b, c)
            }
        }));
        kinds.extend(std::iter::repeat_n(0, self.triangles.len()));
        if !self.spheres.is_empty() {
            let scale = xf
                .uniform_scale()
                .ok_or(PrimitiveError::Ellipsoid { index: 0 })?;
            spheres.extend(
                self.spheres
                    .iter()
                    .map(|s| Sphere::new(xf.point_to_world(s.center), s.radius * scale)),
            );
            kinds.extend(std::iter::repeat_n(1, self.spheres.len()));
        }
        if !self.shapes.is_empty() {
            let scale = xf.uniform_scale().ok_or_else(|| {
                PrimitiveError::NoFlatForm("a shape under a non-uniform scale".into())
            })?;
            shapes.extend(
                self.shapes
                    .iter()
                    .map(|s| s.mapped(|p| xf.point_to_world(p), |n| xf.normal_to_world(n), scale)),
            );
            kinds.extend(std::iter::repeat_n(2, self.shapes.len()));
        }
        for (index, p) in self.instances.iter().enumerate() {
            let inner = xf
                .then(&p.transform)
                .map_err(|source| PrimitiveError::Transform { index, source })?;
            self.objects[p.object as usize]
                .flatten_into(&inner, flat)
                .map_err(|e| match e {
                    PrimitiveError::Ellipsoid { .. } => PrimitiveError::Ellipsoid { index },
                    e => e,
                })?;
        }
        Ok(())
    }

    /// The triangle kernel in use.
    pub fn kernel(&self) -> TriangleKernel {
        self.kernel
    }

    /// Structure ids: triangles, spheres, shapes and instances.
    #[inline]
    pub fn len(&self) -> usize {
        self.direct_len() + self.instances.len()
    }

    /// True when there are no primitives.
    #[inline]
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Bounds of everything.
    #[inline]
    pub fn bounds(&self) -> Aabb {
        self.bounds
    }

    /// The triangles, ids `0..triangles().len()`.
    pub fn triangles(&self) -> &[Triangle] {
        &self.triangles
    }

    /// The spheres, ids from `triangles().len()` on.
    pub fn spheres(&self) -> &[Sphere] {
        &self.spheres
    }

    /// The shapes, ids after the spheres'.
    pub fn shapes(&self) -> &[Shape] {
        &self.shapes
    }

    /// Looks up a primitive by structure id. Panics on an id out of range: ids come
    /// from the structure.
    #[inline]
    pub fn get(&self, id: u32) -> PrimRef<'_> {
        let i = id as usize;
        match self.triangles.get(i) {
            Some(t) => PrimRef::Triangle(t),
            None => match self.spheres.get(i - self.triangles.len()) {
                Some(s) => PrimRef::Sphere(s),
                None => match self
                    .shapes
                    .get(i - self.triangles.len() - self.spheres.len())
                {
                    Some(s) => PrimRef::Shape(s),
                    None => {
                        let k = i - self.direct_len();
                        assert!(k < self.instances.len(), "structure id {id} out of range");
                        PrimRef::Instance(k as u32)
                    }
                },
            },
        }
    }

    /// Bounding box of one primitive (an instance's: its object's, in the world).
    #[inline]
    pub fn prim_bounds(&self, id: u32) -> Aabb {
        match self.get(id) {
            PrimRef::Triangle(t) => t.bounds(),
            PrimRef::Sphere(s) => s.bounds(),
            PrimRef::Shape(s) => s.bounds(),
            PrimRef::Instance(k) => self.instances[k as usize].bounds,
        }
    }

    /// Centre of one primitive's bounds (what median and binned splits sort by).
    #[inline]
    pub fn centroid(&self, id: u32) -> Vec3 {
        self.prim_bounds(id).center()
    }

    /// Bounds of the part of the primitive inside `clip`: exact for triangles (the
    /// triangle clipped to the box, Sutherland–Hodgman, in f64 and rounded outwards),
    /// the box overlap for every other kind. Empty when the primitive misses the box.
    /// This is what the k-d tree's perfect splits are made from.
    pub fn clipped_bounds(&self, id: u32, clip: &Aabb) -> Aabb {
        match self.get(id) {
            PrimRef::Triangle(t) => clip_triangle_bounds(t, clip),
            _ => self.prim_bounds(id).intersection(*clip),
        }
    }

    /// [`PrimitiveSet::clipped_bounds`] for the two halves of `cell` at or below and at
    /// or above the plane `axis = pos`, computed together: a triangle is clipped to the
    /// cell once and its polygon split at the plane.
    pub fn split_clipped_bounds(&self, id: u32, cell: &Aabb, axis: usize, pos: f32) -> [Aabb; 2] {
        match self.get(id) {
            PrimRef::Triangle(t) => split_triangle_bounds(t, cell, axis, pos),
            _ => {
                let b = self.prim_bounds(id).intersection(*cell);
                let (below, above) = cell.split_at(axis, pos);
                [b.intersection(below), b.intersection(above)]
            }
        }
    }

    /// Runs the kernel of primitive `id` (a structure id) on the prepared ray; an
    /// instance's is its object's closest hit, whose work goes into `stats`.
    ///
    /// Only the triangle kernel is inlined into the caller's leaf loop; every other kind
    /// is one call away, so that a structure's loop over a mesh stays as small as it was
    /// before there were other kinds.
    #[inline(always)]
    pub fn intersect<S: Stats>(&self, id: u32, ray: &PreparedRay, stats: &mut S) -> Option<Hit> {
        match self.triangles.get(id as usize) {
            Some(t) => t
                .intersect(self.kernel, &ray.ray, &ray.watertight)
                .map(|h| Hit {
                    t: h.t,
                    prim: id,
                    u: h.u,
                    v: h.v,
                }),
            None => self.intersect_other(id, ray, stats),
        }
    }

    /// [`PrimitiveSet::intersect`] for everything but triangles.
    #[inline(never)]
    fn intersect_other<S: Stats>(&self, id: u32, ray: &PreparedRay, stats: &mut S) -> Option<Hit> {
        let i = id as usize - self.triangles.len();
        let t = match self.spheres.get(i) {
            Some(s) => s.intersect(&ray.ray),
            None => match self.shapes.get(i - self.spheres.len()) {
                Some(s) => s.intersect(&ray.ray),
                None => {
                    return self.instance_closest(
                        i - self.spheres.len() - self.shapes.len(),
                        ray,
                        stats,
                    );
                }
            },
        };
        t.map(|t| Hit {
            t,
            prim: id,
            u: 0.0,
            v: 0.0,
        })
    }

    /// Calls `f` with every hit of primitive `id` (one for a triangle or sphere, each of
    /// its object's for an instance) until `f` breaks.
    #[inline]
    pub fn each_hit<S: Stats>(
        &self,
        id: u32,
        ray: &PreparedRay,
        stats: &mut S,
        mut f: impl FnMut(Hit) -> ControlFlow<()>,
    ) -> ControlFlow<()> {
        let k = (id as usize).wrapping_sub(self.direct_len());
        if k < self.instances.len() {
            return self.instance_each(k, ray, stats, &mut f);
        }
        match self.intersect(id, ray, &mut NoStats) {
            Some(h) => f(h),
            None => ControlFlow::Continue(()),
        }
    }

    /// Whether primitive `id` is hit at all; for an instance, stops at its first hit.
    #[inline]
    pub fn hits_any<S: Stats>(&self, id: u32, ray: &PreparedRay, stats: &mut S) -> bool {
        let k = (id as usize).wrapping_sub(self.direct_len());
        if k < self.instances.len() {
            let (p, local) = match self.instance_ray(k, ray) {
                Some(x) => x,
                None => return false,
            };
            return self.bottoms[p.object as usize].any(&local, stats.counters());
        }
        self.intersect(id, ray, &mut NoStats).is_some()
    }

    /// The closest hit over every primitive in id order, as the naive structure
    /// answers; for a CSG node, the first boundary of the combined solid.
    pub fn closest_exhaustive<S: Stats>(&self, pr: &PreparedRay, stats: &mut S) -> Option<Hit> {
        if let Some(op) = self.csg {
            let mut first = None;
            let _ = self.csg_walk(op, pr, stats, &mut |h| {
                first = Some(h);
                ControlFlow::Break(())
            });
            return first;
        }
        let mut best = None;
        for id in 0..self.len() as u32 {
            stats.prim_tested();
            if let Some(h) = self.intersect(id, pr, stats) {
                Hit::keep_closest(&mut best, h);
            }
        }
        best
    }

    /// Every hit over every primitive in id order, until `f` breaks; for a CSG node,
    /// every boundary of the combined solid, nearest first.
    pub fn each_exhaustive<S: Stats>(
        &self,
        pr: &PreparedRay,
        stats: &mut S,
        f: &mut dyn FnMut(Hit) -> ControlFlow<()>,
    ) -> ControlFlow<()> {
        if let Some(op) = self.csg {
            return self.csg_walk(op, pr, stats, f);
        }
        for id in 0..self.len() as u32 {
            stats.prim_tested();
            self.each_hit(id, pr, stats, &mut *f)?;
        }
        ControlFlow::Continue(())
    }

    /// Walks the boundary crossings of a CSG node's two operands in order along the ray
    /// and calls `f` with each where the combined solid's inside changes (Roth 1982,
    /// section 3), until `f` breaks.
    ///
    /// Each operand's crossings come one at a time from its own structure's closest hit,
    /// asked again from the last crossing on (the interval is open, so a query from `t`
    /// finds the next crossing after it), which is all a structure needs to answer, finds
    /// both of a sphere's crossings, and stops as soon as the first boundary is known.
    /// Whether a crossing enters comes from the operand's outward normal; an operand's
    /// state before its first crossing is the opposite of that crossing's (outside if it
    /// has none: a closed solid is left before its box is). Operands are asked past the
    /// ray's `tmax`, up to their boxes, for that first crossing. Crossings of both
    /// operands at the same `t` (coincident faces) are taken together, so that the
    /// union of two boxes sharing a face has no boundary there; the hit reported is the
    /// crossing whose operand changed state, the first operand's on a tie.
    fn csg_walk<S: Stats>(
        &self,
        op: CsgOp,
        pr: &PreparedRay,
        stats: &mut S,
        f: &mut dyn FnMut(Hit) -> ControlFlow<()>,
    ) -> ControlFlow<()> {
        let tmax = pr.ray.tmax;
        let mut next = [0, 1].map(|k| self.crossing(k, pr.ray.tmin, pr, stats));
        let mut inside = next.map(|c| c.is_some_and(|c| !c.entering));
        loop {
            let t = match (next[0], next[1]) {
                (None, None) => break,
                (Some(a), None) => a.hit.t,
                (None, Some(b)) => b.hit.t,
                (Some(a), Some(b)) => a.hit.t.min(b.hit.t),
            };
            if !(t < tmax) {
                break;
            }
            let before = op.combine(inside[0], inside[1]);
            let mut cause = None;
            for k in 0..2 {
                if let Some(c) = next[k].filter(|c| c.hit.t == t) {
                    if inside[k] != c.entering && cause.is_none() {
                        cause = Some(c.hit);
                    }
                    inside[k] = c.entering;
                    next[k] = self.crossing(k, t, pr, stats);
                }
            }
            if let Some(hit) = cause.filter(|_| op.combine(inside[0], inside[1]) != before) {
                f(hit)?;
            }
        }
        ControlFlow::Continue(())
    }

    /// Operand `k`'s first crossing after `t`, looked for up to its box.
    fn crossing<S: Stats>(
        &self,
        k: usize,
        t: f32,
        pr: &PreparedRay,
        stats: &mut S,
    ) -> Option<Crossing> {
        let mut from = *pr;
        from.ray.tmin = t;
        from.ray.tmax = f32::INFINITY;
        // A structure with kernels of its own might not keep the interval open.
        let hit = self.instance_closest(k, &from, stats).filter(|h| h.t > t)?;
        let point = self.hit_point(&from.ray, &hit);
        let n = self.operand_normal(k as u32, &from.ray, &hit, point);
        Some(Crossing {
            hit,
            entering: n.dot(pr.ray.dir) < 0.0,
        })
    }

    /// Instance `k` and the ray in its object's frame, clipped to the instance's world
    /// box, or `None` when the ray misses the box. Clipping keeps every hit an instance
    /// reports inside its box, as every other primitive's hits are inside its own, which
    /// is what the structures' culling relies on.
    #[inline]
    fn instance_ray(&self, k: usize, ray: &PreparedRay) -> Option<(&Placed, Ray)> {
        let p = &self.instances[k];
        let (t0, t1) = p.bounds.intersect(&ray.boxes, ray.ray.tmin, ray.ray.tmax)?;
        let mut local = p.transform.ray_to_local(&ray.ray);
        local.tmin = t0;
        local.tmax = t1;
        Some((p, local))
    }

    /// A hit of instance `k`'s object renamed into this set's hit ids; under a mirror, a
    /// triangle's `(u, v)` are swapped as its flattened copy's winding is.
    #[inline]
    fn instance_hit(&self, p: &Placed, h: Hit) -> Hit {
        let (u, v) = self.mirrored_uv(p, &h, h.prim);
        Hit {
            t: h.t,
            prim: p.first + h.prim,
            u,
            v,
        }
    }

    /// A hit's `(u, v)` between an instance's object and this set, for the object's
    /// primitive `local`: swapped when the instance mirrors a triangle, both ways.
    #[inline]
    fn mirrored_uv(&self, p: &Placed, h: &Hit, local: u32) -> (f32, f32) {
        if p.mirrors && self.objects[p.object as usize].is_triangle(local) {
            (h.v, h.u)
        } else {
            (h.u, h.v)
        }
    }

    #[inline(never)]
    fn instance_closest<S: Stats>(
        &self,
        k: usize,
        ray: &PreparedRay,
        stats: &mut S,
    ) -> Option<Hit> {
        let (p, local) = self.instance_ray(k, ray)?;
        let h = self.bottoms[p.object as usize].closest(&local, stats.counters())?;
        Some(self.instance_hit(p, h))
    }

    #[inline(never)]
    fn instance_each<S: Stats>(
        &self,
        k: usize,
        ray: &PreparedRay,
        stats: &mut S,
        f: &mut dyn FnMut(Hit) -> ControlFlow<()>,
    ) -> ControlFlow<()> {
        let Some((p, local)) = self.instance_ray(k, ray) else {
            return ControlFlow::Continue(());
        };
        self.bottoms[p.object as usize].each_hit(&local, stats.counters(), &mut |h| {
            f(self.instance_hit(p, h))
        })
    }

    /// `hit` (primitive `local` of instance `instance`) and `ray`, as the instance's object
    /// sees them: in its frame, with its own id and barycentrics.
    fn to_object(&self, instance: u32, local: u32, ray: &Ray, hit: &Hit) -> (&Placed, Ray, Hit) {
        let p = &self.instances[instance as usize];
        let (u, v) = self.mirrored_uv(p, hit, local);
        let h = Hit {
            t: hit.t,
            prim: local,
            u,
            v,
        };
        (p, p.transform.ray_to_local(ray), h)
    }

    /// Geometric unit normal at a hit, facing whichever way the primitive defines
    /// (triangle winding, sphere and closed shapes outward); inside an instance, the
    /// object's normal carried to the world by the inverse transpose; on a CSG node's
    /// boundary, out of the combined solid (a subtracted operand's turned round).
    pub fn normal(&self, ray: &Ray, hit: &Hit, point: Vec3) -> Vec3 {
        match self.locate(hit.prim) {
            Located::Direct(id) => match self.get(id) {
                PrimRef::Triangle(t) => t.normal().normalize_or_zero(),
                PrimRef::Sphere(s) => s.normal_at(point).normalize_or_zero(),
                PrimRef::Shape(s) => s.normal_at(point),
                PrimRef::Instance(_) => unreachable!("a direct hit id names no instance"),
            },
            Located::Instance { instance, .. } => {
                let n = self.operand_normal(instance, ray, hit, point);
                if self.csg == Some(CsgOp::Difference) && instance == 1 {
                    -n
                } else {
                    n
                }
            }
        }
    }

    /// The normal of instance `instance`'s object at a hit inside it, in this set's
    /// frame; for a CSG node, the operand's own, outward from its solid.
    fn operand_normal(&self, instance: u32, ray: &Ray, hit: &Hit, point: Vec3) -> Vec3 {
        let Located::Instance { local, .. } = self.locate(hit.prim) else {
            unreachable!("the hit lies in instance {instance}")
        };
        let (p, local_ray, h) = self.to_object(instance, local, ray, hit);
        let object = &self.objects[p.object as usize];
        let local_point = p.transform.point_to_local(point);
        let n = object.normal(&local_ray, &h, local_point);
        p.transform.normal_to_world(n).normalize_or_zero()
    }

    /// The hit point, computed the precise way for each primitive (barycentrics for
    /// triangles, reprojection for spheres) rather than `o + t·d`; inside an instance,
    /// in the object's frame and carried to the world.
    pub fn hit_point(&self, ray: &Ray, hit: &Hit) -> Vec3 {
        match self.locate(hit.prim) {
            Located::Direct(id) => match self.get(id) {
                PrimRef::Triangle(t) => t.point(hit.u, hit.v),
                PrimRef::Sphere(s) => s.reproject(ray.at(hit.t)),
                PrimRef::Shape(_) => ray.at(hit.t),
                PrimRef::Instance(_) => unreachable!("a direct hit id names no instance"),
            },
            Located::Instance { instance, local } => {
                let (p, local_ray, h) = self.to_object(instance, local, ray, hit);
                let object = &self.objects[p.object as usize];
                p.transform.point_to_world(object.hit_point(&local_ray, &h))
            }
        }
    }

    /// The primitive hit id `prim` names, in the frame of the object that holds it, with
    /// the transform from that frame to the world (`None` for the set's own).
    pub fn resolve(&self, prim: u32) -> (PrimRef<'_>, Option<Transform>) {
        match self.locate(prim) {
            Located::Direct(id) => (self.get(id), None),
            Located::Instance { instance, local } => {
                let p = &self.instances[instance as usize];
                let (r, inner) = self.objects[p.object as usize].resolve(local);
                let xf = match inner {
                    None => p.transform,
                    Some(i) => p.transform.then(&i).unwrap_or(p.transform),
                };
                (r, Some(xf))
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn set() -> PrimitiveSet {
        PrimitiveSet::new(
            vec![Triangle::new(Vec3::ZERO, Vec3::X, Vec3::Y)],
            vec![Sphere::new(Vec3::new(0.0, 0.0, 5.0), 1.0)],
        )
        .unwrap()
    }

    #[test]
    fn ids_run_triangles_then_spheres() {
        let s = set();
        assert_eq!(s.len(), 2);
        assert!(matches!(s.get(0), PrimRef::Triangle(_)));
        assert!(matches!(s.get(1), PrimRef::Sphere(_)));
        assert_eq!(
            s.bounds(),
            Aabb::new(Vec3::new(-1.0, -1.0, 0.0), Vec3::new(1.0, 1.0, 6.0))
        );
        let r = PreparedRay::new(&Ray::new(Vec3::new(0.1, 0.1, 10.0), -Vec3::Z));
        assert_eq!(s.intersect(1, &r, &mut NoStats).unwrap().prim, 1);
        assert_eq!(s.intersect(0, &r, &mut NoStats).unwrap().prim, 0);
    }

    #[test]
    fn rejects_non_finite_input() {
        let bad = Triangle::new(Vec3::ZERO, Vec3::new(f32::NAN, 0.0, 0.0), Vec3::Y);
        assert_eq!(
            PrimitiveSet::new(
                vec![Triangle::new(Vec3::ZERO, Vec3::X, Vec3::Y), bad],
                vec![]
            )
            .unwrap_err(),
            PrimitiveError::NonFiniteTriangle { index: 1 }
        );
        let neg = Sphere::new(Vec3::ZERO, -1.0);
        assert_eq!(
            PrimitiveSet::new(vec![], vec![neg]).unwrap_err(),
            PrimitiveError::BadSphere { index: 0 }
        );
        assert!(
            PrimitiveSet::new(vec![], vec![])
                .unwrap()
                .bounds()
                .is_empty()
        );
    }

    #[test]
    fn hit_points_lie_on_the_primitive() {
        let s = set();
        let ray = Ray::new(Vec3::new(0.2, 0.3, 10.0), -Vec3::Z);
        let pr = PreparedRay::new(&ray);
        let h = s.intersect(0, &pr, &mut NoStats).unwrap();
        assert!((s.hit_point(&ray, &h) - Vec3::new(0.2, 0.3, 0.0)).length() < 1e-6);
        assert_eq!(s.normal(&ray, &h, Vec3::ZERO), Vec3::Z);
        let h = s.intersect(1, &pr, &mut NoStats).unwrap();
        let p = s.hit_point(&ray, &h);
        assert!(((p - Vec3::new(0.0, 0.0, 5.0)).length() - 1.0).abs() < 1e-6);
    }

    /// A unit square of two triangles in z = 0 and a unit sphere, as one object.
    fn object() -> Arc<PrimitiveSet> {
        let (a, b, c, d) = (
            Vec3::new(-1.0, -1.0, 0.0),
            Vec3::new(1.0, -1.0, 0.0),
            Vec3::new(1.0, 1.0, 0.0),
            Vec3::new(-1.0, 1.0, 0.0),
        );
        Arc::new(
            PrimitiveSet::new(
                vec![Triangle::new(a, b, c), Triangle::new(a, c, d)],
                vec![Sphere::new(Vec3::new(0.0, 0.0, 3.0), 1.0)],
            )
            .unwrap(),
        )
    }

    fn placed(translate: Vec3, scale: Vec3) -> Instance {
        Instance {
            object: 0,
            transform: Transform::placement(translate, Vec3::ZERO, scale).unwrap(),
        }
    }

    fn turned(translate: Vec3, scale: Vec3) -> Instance {
        Instance {
            object: 0,
            transform: Transform::placement(translate, Vec3::new(10.0, 30.0, 0.0), scale).unwrap(),
        }
    }

    #[test]
    fn instances_number_their_primitives_after_the_sets_own_in_instance_order() {
        let set = PrimitiveSet::instanced(
            vec![Triangle::new(Vec3::ZERO, Vec3::X, Vec3::Y)],
            vec![],
            vec![object()],
            vec![
                placed(Vec3::new(0.0, 0.0, -10.0), Vec3::ONE),
                placed(Vec3::new(0.0, 0.0, -20.0), Vec3::new(2.0, 0.5, 1.0)),
            ],
        )
        .unwrap();
        assert_eq!((set.len(), set.flat_len(), set.flat_triangles()), (3, 7, 5));
        assert_eq!(set.locate(0), Located::Direct(0));
        assert_eq!(
            set.locate(1),
            Located::Instance {
                instance: 0,
                local: 0
            }
        );
        assert_eq!(
            set.locate(6),
            Located::Instance {
                instance: 1,
                local: 2
            }
        );
        assert_eq!(set.owner(5), 2);
        assert!(set.is_triangle(4) && !set.is_triangle(3) && !set.is_triangle(6));
        assert!(matches!(set.get(2), PrimRef::Instance(1)));

        // Down the z axis: the own triangle at z = 0 is behind the ray's start, the
        // first instance's sphere (z = -7 - 1) is met before its square (z = -10).
        let ray = Ray::new(Vec3::new(0.01, 0.02, -1.0), -Vec3::Z);
        let pr = PreparedRay::new(&ray);
        let mut c = Counters::default();
        let h = set.closest_exhaustive(&pr, &mut c).unwrap();
        assert_eq!(h.prim, 3, "{h:?}");
        assert!(c.prims_tested > 3, "the objects' tests are counted: {c:?}");
        let mut all = Vec::new();
        let _ = set.each_exhaustive(&pr, &mut NoStats, &mut |h| {
            all.push(h.prim);
            ControlFlow::Continue(())
        });
        all.sort();
        // Each instance: one of its two triangles and its sphere (twice: in and out is
        // one primitive, reported once).
        assert_eq!(all.len(), 4, "{all:?}");
        let p = set.hit_point(&ray, &h);
        assert!((p - ray.at(h.t)).length() < 1e-4, "{p} vs {}", ray.at(h.t));
        let n = set.normal(&ray, &h, p);
        assert!(
            (n.length() - 1.0).abs() < 1e-5 && n.dot(ray.dir) < 0.0,
            "{n}"
        );
    }

    #[test]
    fn a_flattened_set_gives_the_same_hits_up_to_rounding() {
        let set = PrimitiveSet::instanced(
            vec![],
            vec![],
            vec![object()],
            vec![
                turned(Vec3::new(0.3, 0.0, -10.0), Vec3::splat(1.5)),
                turned(Vec3::new(0.0, 0.2, -20.0), Vec3::new(-1.0, 1.0, 1.0)),
            ],
        )
        .unwrap();
        let flat = set.flatten().unwrap();
        assert_eq!(flat.prims.len(), set.flat_len());
        // Triangles keep their order; spheres move after every triangle.
        assert_eq!(flat.ids, vec![0, 1, 4, 2, 3, 5]);
        for i in 0..50 {
            let x = -0.9 + 0.037 * i as f32;
            let ray = Ray::new(Vec3::new(x, 0.1 * x, 5.0), Vec3::new(0.01, 0.0, -1.0));
            let pr = PreparedRay::new(&ray);
            let a = set.closest_exhaustive(&pr, &mut NoStats);
            let b = flat.prims.closest_exhaustive(&pr, &mut NoStats);
            match (a, b) {
                (Some(a), Some(b)) => {
                    assert_eq!(flat.ids[a.prim as usize], b.prim, "ray {i}");
                    assert!(
                        (a.t - b.t).abs() <= 1e-5 * a.t,
                        "ray {i}: {} vs {}",
                        a.t,
                        b.t
                    );
                }
                (a, b) => assert_eq!(a.is_some(), b.is_some(), "ray {i}"),
            }
        }
        let squashed = PrimitiveSet::instanced(
            vec![],
            vec![],
            vec![object()],
            vec![placed(Vec3::ZERO, Vec3::new(1.0, 2.0, 1.0))],
        )
        .unwrap();
        assert_eq!(
            squashed.flatten().unwrap_err(),
            PrimitiveError::Ellipsoid { index: 0 }
        );
    }

    #[test]
    fn an_instance_of_a_missing_object_is_refused() {
        let e =
            PrimitiveSet::instanced(vec![], vec![], vec![], vec![placed(Vec3::ZERO, Vec3::ONE)])
                .unwrap_err();
        assert_eq!(
            e.to_string(),
            "instance 0 names object 0, but there are 0 objects"
        );
    }
}

//! The counted and the uncounted path of every structure are one traversal.

use crate::stats::{Counters, NoStats};

/// The counted and the uncounted path are one traversal: the same query through
/// `Counters` and through `NoStats` gives the same answer, the counts it leaves are
/// the work that query does, and `NoStats` has no state for a call to leave behind.
#[test]
fn counted_path_counts_the_work_and_uncounted_path_carries_nothing() {
    use crate::Accelerator;
    use crate::PrimitiveSet;
    use crate::bvh::{Bvh, BvhConfig};
    use crate::naive::Naive;
    use raylab_geom::{Ray, Sphere, Triangle, Vec3};
    use std::ops::ControlFlow;

    assert_eq!(std::mem::size_of::<NoStats>(), 0, "NoStats carries nothing");

    // 64 unit triangles in the planes x = 0..63 and a sphere beyond them, all on the
    // line of one ray along +x.
    let tris: Vec<Triangle> = (0..64)
        .map(|i| {
            let x = i as f32;
            Triangle::new(
                Vec3::new(x, 0.0, 0.0),
                Vec3::new(x, 1.0, 0.0),
                Vec3::new(x, 0.0, 1.0),
            )
        })
        .collect();
    let sphere = Sphere::new(Vec3::new(80.0, 0.25, 0.25), 1.0);
    let prims = PrimitiveSet::new(tris, vec![sphere]).unwrap();
    let n = prims.len() as u64;
    let ray = Ray::new(Vec3::new(-1.0, 0.25, 0.25), Vec3::X);

    // Naive tests every primitive once per closest-hit query, and nothing else.
    let naive = Naive::build(&prims);
    let mut c = Counters::default();
    let counted = naive.closest_hit(&ray, &mut c);
    assert_eq!(counted, naive.closest_hit(&ray, &mut NoStats));
    assert_eq!((counted.unwrap().prim, counted.unwrap().t), (0, 1.0));
    assert_eq!(
        c,
        Counters {
            prims_tested: n,
            ..Counters::default()
        }
    );

    // The BVH visits nodes, tests boxes and enters leaves, and culls primitives
    // behind the first hit; every query answers the same through either path.
    let bvh = Bvh::build(&prims, BvhConfig::default());
    let mut c = Counters::default();
    assert_eq!(bvh.closest_hit(&ray, &mut c), counted);
    assert!(c.nodes_visited > 0 && c.boxes_tested > 0, "{c:?}");
    assert!(
        c.leaves_visited > 0 && c.prims_tested >= c.leaves_visited,
        "{c:?}"
    );
    assert!(c.prims_tested < n, "nothing culled: {c:?}");
    let mut each = Counters::default();
    let mut hits = 0;
    let _ = bvh.for_each_hit(&ray, &mut each, |_| {
        hits += 1;
        ControlFlow::Continue(())
    });
    let mut uncounted_hits = 0;
    let _ = bvh.for_each_hit(&ray, &mut NoStats, |_| {
        uncounted_hits += 1;
        ControlFlow::Continue(())
    });
    assert_eq!((hits, uncounted_hits), (n, n));
    assert_eq!(
        each.prims_tested, n,
        "every primitive is on the ray: {each:?}"
    );
    assert!(bvh.any_hit(&ray, &mut NoStats));
}

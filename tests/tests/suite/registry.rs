//! A structure registered outside raylab-accel joins the conformance suite by its
//! registry entry alone: here a naive structure that tests the primitives in reverse id
//! order (so the tie rule, not the order, must pick naive's hit), and a broken one that
//! the suite must catch.

use raylab_accel::{
    Accelerator, AnyAccel, BuildInfo, Entry, ParamKind, ParamSpec, ParamValue, PreparedRay,
    PrimitiveSet, Registry, Stats,
};
use raylab_geom::{Hit, Ray};
use raylab_tests::{check_structures, conformance_scenes};
use std::ops::ControlFlow;

/// Every primitive against every ray, last id first; `stop_at_first` makes it return
/// the first hit it meets instead of the closest (a wrong structure).
#[derive(Debug)]
struct ReverseNaive<'p> {
    prims: &'p PrimitiveSet,
    stop_at_first: bool,
}

impl Accelerator for ReverseNaive<'_> {
    fn prims(&self) -> &PrimitiveSet {
        self.prims
    }

    fn closest_hit<S: Stats>(&self, ray: &Ray, stats: &mut S) -> Option<Hit> {
        let pr = PreparedRay::new(ray);
        let mut best: Option<Hit> = None;
        for id in (0..self.prims.len() as u32).rev() {
            stats.prim_tested();
            if let Some(h) = self.prims.intersect(id, &pr, stats)
                && best.is_none_or(|b| h.is_closer_than(&b))
            {
                best = Some(h);
                if self.stop_at_first {
                    break;
                }
            }
        }
        best
    }

    fn for_each_hit<S: Stats, F: FnMut(Hit) -> ControlFlow<()>>(
        &self,
        ray: &Ray,
        stats: &mut S,
        mut f: F,
    ) -> ControlFlow<()> {
        let pr = PreparedRay::new(ray);
        for id in (0..self.prims.len() as u32).rev() {
            stats.prim_tested();
            self.prims.each_hit(id, &pr, stats, &mut f)?;
        }
        ControlFlow::Continue(())
    }

    fn info(&self) -> BuildInfo {
        BuildInfo::default()
    }
}

const REVERSE: Entry = Entry {
    name: "reverse-naive",
    summary: "naive, last primitive first (a test's own structure)",
    params: &[ParamSpec {
        key: "stop_at_first",
        default: ParamValue::Switch(false),
        kind: ParamKind::Switch,
        only_when: None,
    }],
    forms: &[],
    in_all: true,
    own_kernels: true,
    build: |c, prims| {
        Ok(AnyAccel::Dyn(Box::new(ReverseNaive {
            prims,
            stop_at_first: c.switch("stop_at_first"),
        })))
    },
};

fn registry() -> Registry {
    let mut r = Registry::builtin();
    r.register(REVERSE).unwrap();
    r
}

/// The conformance scenes of up to this many primitives. The structure under test is as
/// slow as naive, and on the larger scenes the suite's checks would then take most of
/// the suite's time while showing nothing the smaller ones do not.
const SMALL_SCENE: usize = 1000;

#[test]
fn a_structure_registered_in_a_test_passes_the_conformance_suite_on_its_small_scenes() {
    let r = registry();
    let configs = r.parse_list("reverse-naive").unwrap();
    assert_eq!(configs[0].label(), "reverse-naive:stop_at_first=off");
    assert!(r.all().iter().any(|c| c.name() == "reverse-naive"));
    let mut compared = 0;
    let mut scenes = 0;
    for name in conformance_scenes() {
        let scene = raylab_datasets::resolve(&name).unwrap();
        if scene.prims.flat_len() > SMALL_SCENE {
            continue;
        }
        scenes += 1;
        let (failures, n) = check_structures(&scene, &configs);
        assert!(failures.is_empty(), "{name}: {:?}", &failures[..1]);
        compared += n;
    }
    assert!(scenes >= 10, "{scenes} scenes checked");
    assert!(compared > 10_000, "{compared} rays compared");
}

#[test]
fn the_suite_catches_a_registered_structure_that_is_wrong() {
    let r = registry();
    let wrong = r.parse_list("reverse-naive:stop_at_first=on").unwrap();
    let scene = raylab_datasets::resolve("builtin:soup?n=300&seed=7&size=6").unwrap();
    let (failures, _) = check_structures(&scene, &wrong);
    assert!(
        failures
            .iter()
            .any(|f| f.accel == "reverse-naive:stop_at_first=on"),
        "the first hit in reverse order is not the closest on a soup of large triangles"
    );
}

#[test]
fn counts_of_a_registered_structure_reach_the_counters() {
    let scene = raylab_datasets::resolve("builtin:soup?n=300&seed=7&size=6").unwrap();
    let config = registry().parse("reverse-naive").unwrap();
    let built = AnyAccel::build(&config, &scene.prims).unwrap();
    let mut counters = raylab_accel::Counters::default();
    let ray = Ray::new(glam::Vec3::splat(-50.0), glam::Vec3::ONE);
    built.accel.closest_hit(&ray, &mut counters);
    assert_eq!(counters.prims_tested, scene.prims.len() as u64);
}

#[test]
fn a_structure_that_cannot_be_built_is_an_error_not_a_panic() {
    let mut r = Registry::builtin();
    r.register(Entry {
        name: "refuses",
        summary: "fails every build",
        params: &[],
        build: |_, _| Err("needs at least one sphere".into()),
        ..REVERSE
    })
    .unwrap();
    let scene = raylab_datasets::resolve("builtin:soup?n=300&seed=7&size=6").unwrap();
    let config = r.parse("refuses").unwrap();
    let e = AnyAccel::build(&config, &scene.prims).unwrap_err();
    assert_eq!(
        e.to_string(),
        "cannot build refuses: needs at least one sphere"
    );
    let (failures, _) = check_structures(&scene, &[config]);
    assert_eq!(failures.len(), 1);
    assert!(failures[0].detail.contains("needs at least one sphere"));
}

//! The measurements behind the k-d trees' defaults, single thread, release build:
//!
//! - `scaling [N ...]`: the SAH build's time on random soup for N = 10k, 100k, 1M; flat
//!   time / (N log2 N) shows the O(N log N) of Wald & Havran 2006.
//! - `rules [SCENE]`: nodes, leaves and primitive tests per ray of the three split rules
//!   on every ray kind (default scene `builtin:soup?n=100000`).
//! - `sweep SCENE CONFIG...`: the same table for each config given (one per argument,
//!   e.g. `kd-sah:ci=5,empty_bonus=0.2`), then the configs ranked by summed time per ray,
//!   to check the defaults by measurement.
//! - `builds SCENE ROUNDS CONFIG...`: each config's build time in interleaved rounds, the
//!   median and its ratio to the first config's, with the tree's size and SAH cost, so
//!   that a change to a builder shows both its speed and whether the tree changed.
//!
//! `cargo run --release -p raylab-tests --features tools --example kd_bench -- rules`
//!
//! Times are the thread's CPU time (`/proc/thread-self/schedstat`; on a shared machine
//! wall time counts other people's work), the fastest of three rounds that interleave the
//! structures, so that a burst of load elsewhere hits all of them alike.
//! Every structure's closest hits are checked against the default `kd-sah` tree, and
//! that tree against naive on a sample, before any figure is printed.

use raylab_accel::{AccelConfig, Accelerator, AnyAccel, Built, Counters, NoStats};
use raylab_geom::Ray;
use raylab_scene::{RayKind, Scene, generate_rays};
use std::time::{Duration, Instant};

/// Rays per kind.
const RAYS: usize = 20_000;

/// Seed of every ray set.
const SEED: u64 = 5;

/// CPU time this thread has run (Linux `/proc/thread-self/schedstat`, in ns); wall time
/// where that file is missing. The kernel updates it only every few milliseconds, so
/// [`cpu_per_call`] times blocks long enough for that not to matter.
fn cpu_now() -> Duration {
    std::fs::read_to_string("/proc/thread-self/schedstat")
        .ok()
        .and_then(|t| t.split_whitespace().next()?.parse().ok())
        .map(Duration::from_nanos)
        .unwrap_or_else(|| {
            static START: std::sync::OnceLock<Instant> = std::sync::OnceLock::new();
            START.get_or_init(Instant::now).elapsed()
        })
}

/// Shortest block of calls that is timed, 100 times the clock's granularity.
const MIN_BLOCK: Duration = Duration::from_millis(400);

/// CPU time per call of `f`, calling it until the block lasts at least [`MIN_BLOCK`];
/// returns the last result too.
fn cpu_per_call<T>(mut f: impl FnMut() -> T) -> (T, Duration) {
    let start = cpu_now();
    let mut calls = 0u32;
    loop {
        let out = f();
        calls += 1;
        let spent = cpu_now() - start;
        if spent >= MIN_BLOCK {
            return (out, spent / calls);
        }
    }
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    print_machine();
    match args.first().map(String::as_str) {
        Some("scaling") => scaling(&args[1..]),
        Some("rules") => rules(args.get(1).map_or("builtin:soup?n=100000", String::as_str)),
        Some("sweep") if args.len() >= 3 => sweep(&args[1], &args[2..]),
        Some("builds") if args.len() >= 4 => builds(&args[1], &args[2], &args[3..]),
        _ => {
            eprintln!(
                "usage: kd_bench scaling [N ...] | rules [SCENE] | sweep SCENE CONFIG... \
                 | builds SCENE ROUNDS CONFIG..."
            );
            std::process::exit(2);
        }
    }
}

fn print_machine() {
    let cpu = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|t| {
            t.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split(':').nth(1))
                .map(|s| s.trim().to_owned())
        })
        .unwrap_or_else(|| "unknown CPU".into());
    let rustc = std::process::Command::new("rustc")
        .arg("--version")
        .output()
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_owned())
        .unwrap_or_else(|_| "rustc unknown".into());
    println!("# {cpu}; {rustc}; one thread");
}

fn scaling(args: &[String]) {
    let sizes: Vec<usize> = args
        .iter()
        .map(|a| a.parse().expect("sizes are integers"))
        .collect();
    let sizes = if sizes.is_empty() {
        vec![10_000, 100_000, 1_000_000]
    } else {
        sizes
    };
    let config = AccelConfig::parse("kd-sah").unwrap();
    println!("# {}", config.label());
    println!(
        "{:>9} {:>9} {:>9} {:>13} {:>9} {:>9} {:>10} {:>6} {:>9}",
        "N",
        "wall_ms",
        "cpu_ms",
        "cpu_ns/NlogN",
        "nodes",
        "leaves",
        "prim_refs",
        "depth",
        "sah_cost"
    );
    for n in sizes {
        let scene = raylab_datasets::resolve(&format!("builtin:soup?n={n}")).unwrap();
        let (built, cpu) = cpu_per_call(|| AnyAccel::build(&config, &scene.prims).expect("builds"));
        let info = built.info;
        let wall = info.build_time;
        let nlogn = n as f64 * (n as f64).log2();
        println!(
            "{:>9} {:>9.1} {:>9.1} {:>13.1} {:>9} {:>9} {:>10} {:>6} {:>9.2}",
            n,
            wall.as_secs_f64() * 1e3,
            cpu.as_secs_f64() * 1e3,
            cpu.as_secs_f64() * 1e9 / nlogn,
            info.nodes,
            info.leaves,
            info.prim_refs,
            info.max_depth,
            info.sah_cost.unwrap_or(f64::NAN)
        );
    }
}

/// The scene's ray sets, made with the default SAH tree (any structure gives the same).
fn ray_sets(scene: &Scene, reference: &Built) -> Vec<(RayKind, Vec<Ray>)> {
    RayKind::ALL
        .iter()
        .map(|&k| (k, generate_rays(scene, &reference.accel, k, RAYS, SEED)))
        .collect()
}

/// Shadow rays ask any-hit, as the renderer does; the others closest-hit.
fn trace<S: raylab_accel::Stats>(a: &AnyAccel, kind: RayKind, rays: &[Ray], stats: &mut S) -> u64 {
    let mut hits = 0;
    for r in rays {
        hits += if kind == RayKind::Shadow {
            a.any_hit(r, stats) as u64
        } else {
            a.closest_hit(r, stats).is_some() as u64
        };
    }
    hits
}

/// Closest hits (any-hit for shadow rays) that differ from `reference`'s.
fn mismatches(a: &AnyAccel, reference: &AnyAccel, kind: RayKind, rays: &[Ray]) -> usize {
    rays.iter()
        .filter(|r| {
            if kind == RayKind::Shadow {
                a.any_hit(r, &mut NoStats) != reference.any_hit(r, &mut NoStats)
            } else {
                a.closest_hit(r, &mut NoStats) != reference.closest_hit(r, &mut NoStats)
            }
        })
        .count()
}

/// Builds and checks the reference tree: the default `kd-sah` against naive on a sample.
fn reference(scene: &Scene) -> Built<'_> {
    let reference =
        AnyAccel::build(&AccelConfig::parse("kd-sah").unwrap(), &scene.prims).expect("builds");
    let naive = Built::naive(&scene.prims);
    for (kind, rays) in ray_sets(scene, &reference) {
        let sample = &rays[..rays.len().min(300)];
        let bad = mismatches(&reference.accel, &naive.accel, kind, sample);
        assert_eq!(bad, 0, "kd-sah differs from naive on {bad} {kind} rays");
    }
    reference
}

fn header(scene: &Scene) {
    println!(
        "# scene {} ({} prims), {RAYS} rays per kind, seed {SEED}",
        scene.name,
        scene.prims.len()
    );
    println!(
        "{:<58} {:>9} {:>8} {:>9} {:>8} {:>8} {:>9} {:>9} {:>8} {:>8} {:>8} {:>5}",
        "structure",
        "kind",
        "rays",
        "nodes/ray",
        "leaf/ray",
        "prim/ray",
        "ns/ray",
        "build_ms",
        "leaves",
        "refs",
        "sah",
        "diff"
    );
}

/// Timing rounds; each config's time per kind is its fastest round.
const ROUNDS: usize = 3;

/// Builds every config, checks it against `reference`, counts its work, then times all
/// of them in interleaved rounds (so that a burst of load elsewhere hits every config
/// alike) and prints one row per config and ray kind. Returns (summed ns/ray, label).
fn measure(scene: &Scene, configs: &[AccelConfig]) -> Vec<(f64, String)> {
    let reference = reference(scene);
    let sets = ray_sets(scene, &reference);
    let built: Vec<(Built, Duration)> = configs
        .iter()
        .map(|c| cpu_per_call(|| AnyAccel::build(c, &scene.prims).expect("builds")))
        .collect();
    let mut best = vec![vec![Duration::MAX; sets.len()]; built.len()];
    for _ in 0..ROUNDS {
        for (b, row) in built.iter().zip(best.iter_mut()) {
            for ((kind, rays), t) in sets.iter().zip(row.iter_mut()) {
                *t = (*t).min(cpu_per_call(|| trace(&b.0.accel, *kind, rays, &mut NoStats)).1);
            }
        }
    }
    header(scene);
    let mut totals = Vec::new();
    for ((b, build), times) in built.iter().zip(&best) {
        let mut total = 0.0;
        for ((kind, rays), t) in sets.iter().zip(times) {
            let bad = mismatches(&b.accel, &reference.accel, *kind, rays);
            let mut c = Counters::default();
            trace(&b.accel, *kind, rays, &mut c);
            let n = rays.len().max(1) as f64;
            let ns = t.as_secs_f64() * 1e9 / n;
            total += ns;
            println!(
                "{:<58} {:>9} {:>8} {:>9.2} {:>8.2} {:>8.2} {:>9.0} {:>9.0} {:>8} {:>8} {:>8.1} {:>5}",
                b.config.label(),
                kind.name(),
                rays.len(),
                c.nodes_visited as f64 / n,
                c.leaves_visited as f64 / n,
                c.prims_tested as f64 / n,
                ns,
                build.as_secs_f64() * 1e3,
                b.info.leaves,
                b.info.prim_refs,
                b.info.sah_cost.unwrap_or(f64::NAN),
                bad
            );
        }
        totals.push((total, b.config.label()));
    }
    totals
}

fn rules(name: &str) {
    let scene = raylab_datasets::resolve(name).unwrap();
    let configs: Vec<AccelConfig> = ["kd-midpoint", "kd-median", "kd-sah"]
        .iter()
        .map(|c| AccelConfig::parse(c).unwrap())
        .collect();
    measure(&scene, &configs);
}

fn sweep(name: &str, configs: &[String]) {
    let scene = raylab_datasets::resolve(name).unwrap();
    let configs: Vec<AccelConfig> = configs
        .iter()
        .map(|c| AccelConfig::parse(c).unwrap_or_else(|e| panic!("{c}: {e}")))
        .collect();
    let mut totals = measure(&scene, &configs);
    totals.sort_by(|a, b| a.0.total_cmp(&b.0));
    println!("# summed ns/ray over the four kinds, best first");
    for (t, label) in totals {
        println!("{t:>9.0}  {label}");
    }
}

fn builds(name: &str, rounds: &str, configs: &[String]) {
    let scene = raylab_datasets::resolve(name).unwrap();
    let rounds = rounds
        .parse::<usize>()
        .expect("ROUNDS is an integer")
        .max(1);
    let configs: Vec<AccelConfig> = configs
        .iter()
        .map(|c| AccelConfig::parse(c).unwrap_or_else(|e| panic!("{c}: {e}")))
        .collect();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .expect("a one-thread pool");
    // Round r builds every config before round r + 1 builds any, so that load elsewhere
    // falls on all of them alike; the ratio to the first config is taken per round.
    let mut times = vec![Vec::with_capacity(rounds); configs.len()];
    let mut infos = Vec::new();
    for _ in 0..rounds {
        infos.clear();
        for (c, t) in configs.iter().zip(times.iter_mut()) {
            let (built, cpu) =
                pool.install(|| cpu_per_call(|| AnyAccel::build(c, &scene.prims).expect("builds")));
            t.push(cpu.as_secs_f64() * 1e3);
            infos.push(built.info);
        }
    }
    let median = |mut v: Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    println!(
        "# scene {} ({} prims), {} rounds, one thread, CPU time",
        scene.name,
        scene.prims.len(),
        rounds
    );
    println!(
        "{:<58} {:>9} {:>9} {:>9} {:>9} {:>10} {:>6} {:>10}",
        "structure", "cpu_ms", "ratio", "nodes", "leaves", "prim_refs", "depth", "sah_cost"
    );
    for ((c, t), info) in configs.iter().zip(&times).zip(&infos) {
        let ratio = median(t.iter().zip(&times[0]).map(|(a, b)| a / b).collect());
        println!(
            "{:<58} {:>9.1} {:>9.3} {:>9} {:>9} {:>10} {:>6} {:>10.4}",
            c.label(),
            median(t.clone()),
            ratio,
            info.nodes,
            info.leaves,
            info.prim_refs,
            info.max_depth,
            info.sah_cost.unwrap_or(f64::NAN)
        );
    }
}

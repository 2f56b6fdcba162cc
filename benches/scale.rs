//! How one update grows with the mechanism: the generated families of
//! `axode_core::generate` (planar scissor lift, spatial R-RR-S-R chain) at about
//! 10, 25, 50, 100 and 200 links, every pair selected.
//!
//! - `full`: what the node does per JointState: `Analyzer::ingest` of the driver one
//!   0.01 rad step further, then `Analyzer::compute` (warm position solve, joint screws,
//!   velocity analysis, rates, the axis table of every pair, the snapshot);
//! - `ground`: the same with the node's `pairs: ground` selection (n - 1 pairs), only
//!   those computed (`Analyzer::set_selected_pairs_only`);
//! - `table`: the velocity analysis and axis table alone (`analyse`, `solve_rates`,
//!   `compute_axis_table`) at a fixed instant, `VelocityMethod::Auto`;
//! - `velocity`: `analyse` and `solve_rates` alone (Auto: structured from
//!   `STRUCTURED_MIN_FREEDOMS` freedoms on);
//! - `dense`: the same with `VelocityMethod::Dense` (the reference it replaces);
//! - `banded`: the same with `VelocityMethod::Structured` at every size (where `Auto`
//!   switches: `STRUCTURED_MIN_FREEDOMS`);
//! - `position`: the warm position solve alone after the same step.
//!
//! After criterion's runs it prints a summary: the median time per case (its own short
//! measurement, in the thread's CPU time, so that other processes on a shared machine
//! do not count) and the growth exponent `k` of `t ~ n^k` fitted by least squares on
//! log t against log n. Run: `cargo bench --no-default-features --bench scale`
//! (`AXODE_SCALE_LINKS=10,50` to choose the sizes). Results are in docs/BENCHMARKS.md.

mod growth;
use axode::analyzer::{Analyzer, PairSelection};
use axode::axis_table::compute_axis_table;
use axode::generate::{Family, Generated};
use axode::position::PositionSolver;
use axode::velocity::{analyse, solve_rates, VelocityMethod};
use axode::{Input, Workspace};
use criterion::{BenchmarkId, Criterion};
use growth::{benchmarking, sizes, slope};
use std::hint::black_box;
use std::time::{Duration, Instant};

/// A seed whose mechanisms follow the oscillation at every size (see axode_core::generate).
const SEED: u64 = 3;

/// The driver oscillating within +-0.05 rad by 0.01 rad steps.
struct Osc {
    angle: f64,
    dir: f64,
}

impl Osc {
    fn new() -> Self {
        Osc {
            angle: 0.0,
            dir: 1.0,
        }
    }
    fn next(&mut self) -> f64 {
        if self.angle.abs() > 0.05 {
            self.dir = -self.dir;
        }
        self.angle += 0.01 * self.dir;
        self.angle
    }
}

/// One family at one size, ready to run each case.
struct Case {
    g: Generated,
    analyzer: Analyzer,
    ground: Analyzer,
    dense: Workspace,
    banded: Workspace,
    solver: PositionSolver,
    model: axode::kinematics::KinematicModel,
    ws: Workspace,
    input: [Input; 1],
    coord: usize,
    osc: Osc,
}

impl Case {
    fn new(family: Family, links: usize) -> Case {
        let g = Generated::with_links(family, links, SEED);
        let model = axode::urdf::load_str(&g.urdf, "generated.urdf", None).unwrap();
        let mut analyzer = Analyzer::new(model.clone(), "", &PairSelection::All).unwrap();
        // The first compute also runs the geometric engine (once per model).
        analyzer.ingest(&[g.driver.as_str()], &[0.0], &[]).unwrap();
        analyzer.compute().unwrap();
        let mut ground = Analyzer::new(model.clone(), "", &PairSelection::Ground).unwrap();
        ground.set_selected_pairs_only(true);
        ground.ingest(&[g.driver.as_str()], &[0.0], &[]).unwrap();
        ground.compute().unwrap();
        let j = model.joint_id(&g.driver).unwrap();
        let coord = model.joints()[j].first_coord;
        let input = [Input::unit(model.joints()[j].mech_joint.unwrap())];
        let solver = PositionSolver::new(&model);
        let mut ws = Workspace::new(model.mechanism());
        solver.write_screws(&model, &mut ws).unwrap();
        let mut dense = ws.clone();
        dense.set_velocity_method(VelocityMethod::Dense);
        let mut banded = ws.clone();
        banded.set_velocity_method(VelocityMethod::Structured);
        Case {
            g,
            analyzer,
            ground,
            dense,
            banded,
            solver,
            model,
            ws,
            input,
            coord,
            osc: Osc::new(),
        }
    }

    fn full(&mut self) -> f64 {
        let q = self.osc.next();
        self.analyzer
            .ingest(&[self.g.driver.as_str()], &[q], &[])
            .unwrap();
        self.analyzer.compute().unwrap().residual
    }

    fn ground(&mut self) -> f64 {
        let q = self.osc.next();
        self.ground
            .ingest(&[self.g.driver.as_str()], &[q], &[])
            .unwrap();
        self.ground.compute().unwrap().residual
    }

    fn velocity(&mut self, method: VelocityMethod) -> f64 {
        let mech = self.model.mechanism();
        let ws = match method {
            VelocityMethod::Auto => &mut self.ws,
            VelocityMethod::Dense => &mut self.dense,
            VelocityMethod::Structured => &mut self.banded,
        };
        analyse(mech, ws, Some(1)).unwrap();
        solve_rates(mech, ws, &self.input).unwrap();
        ws.rates()[0]
    }

    fn table(&mut self) -> f64 {
        let mech = self.model.mechanism();
        analyse(mech, &mut self.ws, Some(1)).unwrap();
        solve_rates(mech, &mut self.ws, &self.input).unwrap();
        compute_axis_table(mech, &mut self.ws).pairs()[0].twist.w.x
    }

    fn position(&mut self) -> f64 {
        let q = self.osc.next();
        self.solver
            .solve(&self.model, &[(self.coord, q)])
            .unwrap()
            .residual
    }

    fn run(&mut self, what: &str) -> f64 {
        match what {
            "full" => self.full(),
            "ground" => self.ground(),
            "table" => self.table(),
            "velocity" => self.velocity(VelocityMethod::Auto),
            "dense" => self.velocity(VelocityMethod::Dense),
            "banded" => self.velocity(VelocityMethod::Structured),
            _ => self.position(),
        }
    }
}

const CASES: [&str; 7] = [
    "full", "ground", "table", "velocity", "dense", "banded", "position",
];

/// A family's (links, seconds) points of each case.
type Fit = (Family, [Vec<(f64, f64)>; 7]);

/// Median seconds per call over batches of about 20 ms (at least 5 batches, 0.3 s).
fn median_time(case: &mut Case, what: &str) -> f64 {
    let t0 = thread_cpu_seconds();
    black_box(case.run(what));
    let once = (thread_cpu_seconds() - t0).max(1e-7);
    let per_batch = ((0.02 / once) as usize).max(1);
    let mut samples = Vec::new();
    let start = Instant::now();
    while samples.len() < 5 || start.elapsed() < Duration::from_millis(300) {
        let t = thread_cpu_seconds();
        for _ in 0..per_batch {
            black_box(case.run(what));
        }
        samples.push((thread_cpu_seconds() - t) / per_batch as f64);
    }
    samples.sort_by(f64::total_cmp);
    samples[samples.len() / 2]
}

/// CPU time of the calling thread (`CLOCK_THREAD_CPUTIME_ID`): on a shared machine the
/// time the work took, without the time other processes held the core (their cache
/// traffic is still in it, so a loaded machine still reads somewhat slower).
fn thread_cpu_seconds() -> f64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `ts` is a valid, writable timespec; the clock id is a constant.
    unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) };
    ts.tv_sec as f64 + ts.tv_nsec as f64 * 1e-9
}

fn main() {
    let mut c = Criterion::default()
        .warm_up_time(Duration::from_millis(300))
        .measurement_time(Duration::from_secs(1))
        .sample_size(20)
        .configure_from_args();
    let mut cases: Vec<Case> = Vec::new();
    for family in Family::ALL {
        for &n in &sizes("AXODE_SCALE_LINKS", &[10, 25, 50, 100, 200], &[10, 25]) {
            cases.push(Case::new(family, n));
        }
    }
    for what in CASES {
        let mut group = c.benchmark_group(format!("scale_{what}"));
        for case in cases.iter_mut() {
            let id = BenchmarkId::new(case.g.family.name(), case.g.links);
            group.bench_function(id, |b| b.iter(|| black_box(case.run(what))));
        }
        group.finish();
    }
    c.final_summary();
    if !benchmarking() {
        return;
    }
    // The summary with the fitted exponents.
    println!("\nscale summary (median per call; k: t ~ n^k fitted on log-log)");
    print!(
        "{:<14} {:>6} {:>7} {:>7} {:>7}",
        "family", "links", "joints", "freedom", "pairs"
    );
    for w in CASES {
        print!(" {w:>11}");
    }
    println!();
    let mut fits: Vec<Fit> = Vec::new();
    for case in cases.iter_mut() {
        let t: Vec<f64> = CASES.iter().map(|w| median_time(case, w)).collect();
        let n = case.g.links;
        print!(
            "{:<14} {:>6} {:>7} {:>7} {:>7}",
            case.g.family.name(),
            n,
            case.g.joints,
            case.model.mechanism().freedoms(),
            n * (n - 1) / 2,
        );
        for tk in &t {
            print!(" {:>9.1}us", tk * 1e6);
        }
        println!(" ({:?})", case.ws.velocity_path());
        let fam = case.g.family;
        if !fits.iter().any(|(f, _)| *f == fam) {
            fits.push((fam, Default::default()));
        }
        let entry = &mut fits.iter_mut().find(|(f, _)| *f == fam).unwrap().1;
        for (k, &tk) in t.iter().enumerate() {
            entry[k].push((n as f64, tk));
        }
    }
    for (fam, pts) in &fits {
        if pts[0].len() >= 2 {
            print!("{:<14} growth exponent k:", fam.name());
            for (w, p) in CASES.iter().zip(pts) {
                print!(" {w} {:.2}", slope(p));
            }
            println!();
        }
    }
}

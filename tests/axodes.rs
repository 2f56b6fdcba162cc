//! Axodes against closed forms: the four-bar's fixed centrode (intersection of the crank
//! and rocker lines), rolling without slipping of the centrodes (equal arc lengths,
//! converging as the steps double), the spherical four-bar's cones (every ruling through
//! the centre, the ISA where the two planes of the crank and of the rocker meet), the
//! Bennett linkage's striction points and distribution parameter against common
//! perpendiculars of ISA lines at neighbouring instants, and the command's files.

mod common;

use axode::analyzer::{Analyzer, PairSelection};
use axode::axodes::{AxodeKind, Axodes, Sample, RULING_VERTICES};
use axode::isa::Isa;
use axode::math::{vec3, Vec3};
use std::f64::consts::PI;
use std::path::PathBuf;
use std::process::Command;

fn urdf(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("urdf")
        .join(name)
}

fn analyzer(file: &str, a: &str, b: &str) -> Analyzer {
    let model = axode::urdf::load_file(&urdf(file)).unwrap();
    // (The solver polishes every closure to 1e-13 of the size, below the tolerance.)
    Analyzer::new(
        model,
        "",
        &PairSelection::Explicit(vec![(a.into(), b.into())]),
    )
    .unwrap()
}

/// Drives `joint` over `values` (warm starts) and returns the samples of pair 0; `each`
/// sees the analyzer at every analysed instant.
fn drive(
    an: &mut Analyzer,
    joint: &str,
    values: &[f64],
    mut each: impl FnMut(usize, &Analyzer),
) -> Vec<Sample> {
    let mut out = Vec::new();
    for (step, &v) in values.iter().enumerate() {
        an.ingest(&[joint], &[v], &[]).unwrap();
        if an.compute().is_err() {
            continue;
        }
        if let Ok(s) = Sample::from_analyzer(an, 0, step, v) {
            each(step, an);
            out.push(s);
        }
    }
    out
}

fn grid(from: f64, to: f64, steps: usize) -> Vec<f64> {
    (0..=steps)
        .map(|i| from + (to - from) * i as f64 / steps as f64)
        .collect()
}

/// Rocker pin of the four-bar (ground 0.4, crank 0.1, coupler 0.35, rocker 0.3) for the
/// crank pin `a`, on the branch nearest `prev`.
fn rocker_pin(a: [f64; 2], prev: [f64; 2]) -> [f64; 2] {
    let (o4, l3, l4) = ([0.4, 0.0], 0.35, 0.3);
    let (dx, dy) = (o4[0] - a[0], o4[1] - a[1]);
    let d = dx.hypot(dy);
    let x = (l3 * l3 - l4 * l4 + d * d) / (2.0 * d);
    let h = (l3 * l3 - x * x).sqrt();
    let (ux, uy) = (dx / d, dy / d);
    let m = [a[0] + x * ux, a[1] + x * uy];
    let c1 = [m[0] - h * uy, m[1] + h * ux];
    let c2 = [m[0] + h * uy, m[1] - h * ux];
    let dist = |c: [f64; 2]| (c[0] - prev[0]).hypot(c[1] - prev[1]);
    if dist(c1) <= dist(c2) {
        c1
    } else {
        c2
    }
}

/// Intersection of the line through p1 along u1 and the line through p2 along u2.
fn meet(p1: [f64; 2], u1: [f64; 2], p2: [f64; 2], u2: [f64; 2]) -> Option<[f64; 2]> {
    let det = u1[0] * (-u2[1]) - u1[1] * (-u2[0]);
    if det.abs() < 1e-12 {
        return None;
    }
    let (rx, ry) = (p2[0] - p1[0], p2[1] - p1[1]);
    let s = (rx * (-u2[1]) - ry * (-u2[0])) / det;
    Some([p1[0] + s * u1[0], p1[1] + s * u1[1]])
}

fn fourbar(from: f64, to: f64, steps: usize) -> Axodes {
    let mut an = analyzer("fourbar.urdf", "ground", "coupler");
    let samples = drive(&mut an, "crank_joint", &grid(from, to, steps), |_, _| {});
    Axodes::build("ground", "coupler", &samples, Vec::new(), 1e9).unwrap()
}

#[test]
fn fourbar_fixed_centrode_is_the_crank_rocker_intersection() {
    let steps = 360;
    let ax = fourbar(0.0, 2.0 * PI, steps);
    assert!(matches!(ax.kind, AxodeKind::Planar { .. }), "{:?}", ax.kind);
    let cen = ax.centrodes().unwrap();
    // Every instant but the two where crank and rocker are parallel (coupler translating).
    assert!(ax.rulings.len() >= steps + 1 - 2, "{}", ax.rulings.len());
    let mut b = [0.2987, 0.2824];
    let (mut worst, mut far) = (0.0f64, 0.0f64);
    for (r, c) in ax.rulings.iter().zip(&cen.fixed) {
        let th = r.value;
        let a = [-0.1 * th.sin(), 0.1 * th.cos()];
        b = rocker_pin(a, b);
        let p = meet([0.0, 0.0], a, [0.4, 0.0], [b[0] - 0.4, b[1]]).unwrap();
        let size = 1.0 + p[0].hypot(p[1]);
        let err = (c[0] - p[0]).hypot(c[1] - p[1]) / size;
        worst = worst.max(err);
        far = far.max(size);
        // The 3-D striction point is that centre, in the plane z = 0 of the ground frame.
        assert!(r.fixed.striction.z.abs() < 1e-9);
        assert!((r.fixed.striction.x - c[0]).abs() < 1e-12);
        assert!(r.fixed.distribution.is_none());
    }
    eprintln!(
        "four-bar fixed centrode: worst relative error {worst:.2e}, farthest centre {far:.1} m"
    );
    assert!(worst < 1e-7, "worst relative error {worst:e}");
    assert!(far > 2.0, "the sweep passes near a translation");
}

/// Largest relative difference between the fixed and moving centrodes' chord lengths of
/// one step, and the relative difference of their total lengths.
fn rolling_error(ax: &Axodes) -> (f64, f64) {
    let cen = ax.centrodes().unwrap();
    let (mut worst, mut lf, mut lm) = (0.0f64, 0.0, 0.0);
    for i in 1..cen.fixed.len() {
        let d = |c: &[[f64; 2]]| (c[i][0] - c[i - 1][0]).hypot(c[i][1] - c[i - 1][1]);
        let (f, m) = (d(&cen.fixed), d(&cen.moving));
        worst = worst.max((f - m).abs() / f.max(m));
        lf += f;
        lm += m;
    }
    (worst, (lf - lm).abs() / lf)
}

#[test]
fn fourbar_centrodes_roll_without_slipping() {
    // A range where the centre stays within 2 m of the linkage (it goes to infinity
    // near -2.5 and 0.5 rad, where crank and rocker are parallel).
    let mut last = None;
    for steps in [25, 50, 100, 200] {
        let ax = fourbar(-2.0, 0.2, steps);
        assert_eq!(ax.rulings.len(), steps + 1);
        let (step_err, total_err) = rolling_error(&ax);
        eprintln!(
            "{steps} steps: chord mismatch per step {step_err:.3e}, of the total {total_err:.3e}"
        );
        if let Some((s0, t0)) = last {
            // Second order: doubling the steps divides both by about 4.
            assert!(step_err < s0 / 3.0, "{step_err:e} vs {s0:e}");
            assert!(total_err < t0 / 3.0, "{total_err:e} vs {t0:e}");
        }
        last = Some((step_err, total_err));
    }
    let (s, t) = last.unwrap();
    assert!(s < 1e-5 && t < 1e-6, "{s:e} {t:e}");
    // The moving centrode touches the fixed one at every instant: the contact point is
    // the same point of the plane.
    let ax = fourbar(-2.0, 0.2, 50);
    let r = &ax.rulings[0];
    let p = ax.t_a_b0.transform_point(&r.moving.striction.into()).coords;
    assert!((p - r.fixed.striction).norm() < 1e-9);
}

#[test]
fn spherical_fourbar_rulings_pass_through_the_centre() {
    let mut an = analyzer("spherical_fourbar.urdf", "ground", "coupler");
    let steps = 120;
    let mut worst_plane = 0.0f64;
    let samples = drive(
        &mut an,
        "crank_joint",
        &grid(0.0, 2.0 * PI, steps),
        |_, an| {
            // Closed form: the coupler's axis is where the plane of the ground and coupler
            // joints of the crank meets that of the rocker.
            let crank = an.link_pose("crank").unwrap();
            let coupler = an.link_pose("coupler").unwrap();
            let u12 = vec3(1.0, 0.0, 0.0);
            let u23 = crank.rotation * vec3(0.866025403784439, 0.0, 0.5);
            let u14 = vec3(0.17364817766693, 0.984807753012208, 0.0);
            let u34 =
                coupler.rotation * vec3(-0.0937355667430814, 0.524241415411677, 0.846395050726618);
            let axis = u12.cross(&u23).cross(&u14.cross(&u34)).normalize();
            let snap = an.snapshot().unwrap();
            if let Some(Isa::Screw { direction, .. }) = snap.pairs[0].axis.axis() {
                worst_plane = worst_plane.max(axis.cross(&direction).norm());
            }
        },
    );
    assert_eq!(samples.len(), steps + 1);
    assert!(worst_plane < 1e-9, "{worst_plane:e}");
    let ax = Axodes::build("ground", "coupler", &samples, Vec::new(), 10.0).unwrap();
    let AxodeKind::Spherical { centre_a, centre_b } = ax.kind else {
        panic!("{:?}", ax.kind)
    };
    assert!(centre_a.norm() < 1e-9, "{centre_a}");
    for (s, r) in samples.iter().zip(&ax.rulings) {
        // Every ISA passes through the centre (its foot from the origin is the origin).
        let Isa::Screw { point, pitch, .. } = s.isa else {
            panic!()
        };
        assert!(point.norm() < 1e-9 && pitch.abs() < 1e-9);
        // ... which is a fixed point of the coupler.
        let c = s
            .t_base_b
            .inverse()
            .transform_point(&Vec3::zeros().into())
            .coords;
        assert!((c - centre_b).norm() < 1e-9);
        assert_eq!(r.fixed.striction, centre_a);
        assert_eq!(r.fixed.distribution, Some(0.0));
    }
    let cones = ax.cones().unwrap();
    let mut prev: Option<Vec3> = None;
    for (f, m) in cones.fixed.iter().zip(&cones.moving) {
        assert!((f.norm() - 1.0).abs() < 1e-12 && (m.norm() - 1.0).abs() < 1e-12);
        if let Some(p) = prev {
            // Oriented continuously: neighbours are close on the sphere.
            assert!(p.angle(f) < 0.2, "{}", p.angle(f));
        }
        prev = Some(*f);
    }
    // The two cones touch along the ISA: the moving cone placed at the first instant.
    let m0 = ax.t_a_b0.rotation * cones.moving[0];
    assert!((m0 - cones.fixed[0]).norm() < 1e-9);
}

/// Common perpendicular of the lines (d1 through p1) and (d2 through p2): its midpoint
/// and the signed distance over the angle (the closed form of two skew lines).
fn common_perpendicular(p1: Vec3, d1: Vec3, p2: Vec3, d2: Vec3) -> (Vec3, f64) {
    let n = d1.cross(&d2);
    let s = n.norm();
    let r = p2 - p1;
    // Feet: p1 + t1 d1 and p2 + t2 d2 with (feet difference) along n.
    let t1 = r.cross(&d2).dot(&n) / (s * s);
    let t2 = r.cross(&d1).dot(&n) / (s * s);
    let (f1, f2) = (p1 + d1 * t1, p2 + d2 * t2);
    ((f1 + f2) / 2.0, r.dot(&n) / s / s.asin())
}

fn line(isa: &Isa) -> (Vec3, Vec3) {
    match *isa {
        Isa::Screw {
            direction, point, ..
        } => (direction, point),
        _ => panic!("{isa:?}"),
    }
}

/// The Bennett linkage's coupler (link2) relative to the ground: the core's striction
/// points and distribution parameters (central differences over the sweep) against the
/// common perpendicular of the ISA lines at +-1e-4 rad of every instant.
fn bennett_errors(steps: usize) -> (f64, f64, f64, f64, f64) {
    let (from, to) = (-0.3, 0.3);
    let mut an = analyzer("bennett.urdf", "ground", "link2");
    let samples = drive(&mut an, "J1", &grid(from, to, steps), |_, _| {});
    assert_eq!(samples.len(), steps + 1);
    let ax = Axodes::build("ground", "link2", &samples, Vec::new(), 10.0).unwrap();
    assert_eq!(ax.kind, AxodeKind::Spatial);
    let mut probe = analyzer("bennett.urdf", "ground", "link2");
    let eps = 1e-4;
    let (mut es, mut ed, mut em, mut dmax, mut hmax) = (0.0f64, 0.0f64, 0.0f64, 0.0f64, 0.0f64);
    for (s, r) in samples.iter().zip(&ax.rulings) {
        let mut at = |v: f64| {
            probe.ingest(&["J1"], &[v], &[]).unwrap();
            probe.compute().unwrap();
            let snap = probe.snapshot().unwrap();
            line(&snap.pairs[0].axis.axis().unwrap())
        };
        let (d1, p1) = at(s.value - eps);
        let (d2, p2) = at(s.value + eps);
        let (mid, delta) = common_perpendicular(p1, d1, p2, d2);
        let df = r.fixed.distribution.unwrap();
        es = es.max((mid - r.fixed.striction).norm());
        ed = ed.max((delta - df).abs());
        dmax = dmax.max(delta.abs());
        // The moving axode's own descriptors: the same point of space, the same parameter.
        let t_a_b = s.t_base_a.inverse() * s.t_base_b;
        let sb = t_a_b.transform_point(&r.moving.striction.into()).coords;
        em = em
            .max((sb - r.fixed.striction).norm())
            .max((r.moving.distribution.unwrap() - df).abs());
        hmax = hmax.max(r.pitch.abs());
    }
    (es, ed, em, dmax, hmax)
}

#[test]
fn bennett_striction_and_distribution_match_common_perpendiculars() {
    let (es1, ed1, em1, dmax, hmax) = bennett_errors(30);
    let (es2, ed2, em2, _, _) = bennett_errors(60);
    eprintln!(
        "Bennett: striction error {es1:.2e} -> {es2:.2e} m, distribution error {ed1:.2e} -> {ed2:.2e} m/rad (|d| up to {dmax:.3}), fixed vs moving {em1:.2e} -> {em2:.2e}, |pitch| up to {hmax:.3}"
    );
    // A genuinely spatial motion: the rulings are skew and the ISA has a pitch.
    assert!(dmax > 1e-2 && hmax > 1e-3, "{dmax} {hmax}");
    // Second order in the step (0.02 then 0.01 rad).
    assert!(
        es2 < es1 / 3.0 && ed2 < ed1 / 3.0,
        "{es1} {es2} {ed1} {ed2}"
    );
    assert!(es2 < 1e-4 && ed2 < 1e-3 * dmax, "{es2} {ed2}");
    assert!(em2 < 2e-4 && em2 < em1 / 3.0, "{em1} {em2}");
}

fn ply_counts(path: &std::path::Path) -> (usize, usize) {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some("ply"));
    assert_eq!(lines.next(), Some("format ascii 1.0"));
    let (mut nv, mut nf) = (0, 0);
    for l in lines.by_ref() {
        if let Some(n) = l.strip_prefix("element vertex ") {
            nv = n.parse().unwrap();
        } else if let Some(n) = l.strip_prefix("element face ") {
            nf = n.parse().unwrap();
        } else if l == "end_header" {
            break;
        }
    }
    let body: Vec<&str> = lines.collect();
    assert_eq!(body.len(), nv + nf);
    for v in &body[..nv] {
        let f: Vec<&str> = v.split(' ').collect();
        assert_eq!(f.len(), 6, "{v}");
        for x in &f[..3] {
            assert!(x.parse::<f64>().unwrap().is_finite());
        }
    }
    for face in &body[nv..] {
        let idx: Vec<usize> = face.split(' ').map(|x| x.parse().unwrap()).collect();
        assert_eq!(idx[0], 3);
        assert!(idx[1..].iter().all(|&i| i < nv), "{face}");
    }
    (nv, nf)
}

/// `axode axodes FILE --pair PAIR --joint JOINT --from A --to B --steps N --out OUT`,
/// which must succeed.
fn run_axodes(file: &str, pair: &str, joint: &str, range: [&str; 3], out: &std::path::Path) {
    let run = Command::new(env!("CARGO_BIN_EXE_axode"))
        .args(["axodes", urdf(file).to_str().unwrap()])
        .args(["--pair", pair, "--joint", joint])
        .args(["--from", range[0], "--to", range[1], "--steps", range[2]])
        .arg("--out")
        .arg(out)
        .output()
        .unwrap();
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
}

#[test]
fn cli_writes_the_axode_files() {
    let dir = common::TempDir::new("axodes_cli");
    let out = dir.join("fourbar");
    run_axodes(
        "fourbar.urdf",
        "ground/coupler",
        "crank_joint",
        ["-0.6", "0.2", "20"],
        &out,
    );
    let k = RULING_VERTICES;
    for f in ["fixed.ply", "moving.ply"] {
        assert_eq!(ply_counts(&out.join(f)), (21 * k, 20 * 2 * (k - 1)), "{f}");
    }
    let csv = std::fs::read_to_string(out.join("axodes.csv")).unwrap();
    let rows: Vec<&str> = csv.lines().collect();
    assert_eq!(rows.len(), 22);
    assert!(rows[0].starts_with("step,value,segment,sx_a,sy_a,sz_a,sx_b"));
    let first: Vec<&str> = rows[1].split(',').collect();
    assert_eq!(first.len(), rows[0].split(',').count());
    assert_eq!((first[0], first[1]), ("0", "-0.6"));
    // Planar: centrode columns filled, distribution empty, pitch zero.
    assert!(first[16].is_empty() && !first[18].is_empty());
    assert!(first[15].parse::<f64>().unwrap().abs() < 1e-9);
    let svg = std::fs::read_to_string(out.join("centrodes.svg")).unwrap();
    assert!(svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"));
    assert!(svg.contains("coupler") && svg.matches("<path").count() >= 2);

    // Spherical: cones.svg instead.
    let out = dir.join("spherical");
    run_axodes(
        "spherical_fourbar.urdf",
        "ground/coupler",
        "crank_joint",
        ["0", "6.283185307179586", "60"],
        &out,
    );
    assert!(out.join("cones.svg").exists() && !out.join("centrodes.svg").exists());
    assert_eq!(ply_counts(&out.join("fixed.ply")).0, 61 * k);

    // Spatial (Bennett): axodes.svg, both surfaces in the ground's frame; the moving
    // axode placed at the first instant touches the fixed one along the first ruling, so
    // the first blue and orange segments coincide.
    let out = dir.join("bennett");
    run_axodes(
        "bennett.urdf",
        "ground/link2",
        "J1",
        ["-0.6", "0.6", "120"],
        &out,
    );
    let svg = std::fs::read_to_string(out.join("axodes.svg")).unwrap();
    assert!(!out.join("cones.svg").exists() && !out.join("centrodes.svg").exists());
    let segments = |colour: &str| -> Vec<[f64; 4]> {
        svg.lines()
            .filter(|l| l.starts_with("<line") && l.contains(&format!("stroke=\"{colour}\"")))
            .map(|l| {
                let v = |k: &str| -> f64 {
                    let i = l.find(&format!(" {k}=\"")).unwrap() + k.len() + 3;
                    l[i..i + l[i..].find('"').unwrap()].parse().unwrap()
                };
                [v("x1"), v("y1"), v("x2"), v("y2")]
            })
            .collect()
    };
    let (blue, orange, red) = (
        segments("#4e79a7"),
        segments("#f28e2b"),
        segments("#d1401f"),
    );
    // 121 rulings, every second drawn.
    assert_eq!((blue.len(), orange.len(), red.len()), (61, 61, 1));
    for k in 0..4 {
        assert!(
            (blue[0][k] - orange[0][k]).abs() < 0.5,
            "{:?} vs {:?}",
            blue[0],
            orange[0]
        );
        assert!((blue[0][k] - red[0][k]).abs() < 1e-9);
    }
    assert!(blue.iter().flatten().all(|x| x.is_finite()));
    assert_eq!(svg.matches("<path").count(), 2, "the two striction curves");

    // A pair that is not one: a named error, no files.
    let run = Command::new(env!("CARGO_BIN_EXE_axode"))
        .args(["axodes", urdf("fourbar.urdf").to_str().unwrap()])
        .args(["--pair", "ground/nothing", "--joint", "crank_joint"])
        .args(["--from", "0", "--to", "1", "--out"])
        .arg(dir.join("bad"))
        .output()
        .unwrap();
    assert!(!run.status.success());
    assert!(String::from_utf8_lossy(&run.stderr).contains("nothing"));
    assert!(!dir.join("bad").exists());
}

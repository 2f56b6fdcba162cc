//! Scalable test mechanisms: URDF text for families of closed chains of 10 to a few
//! hundred links, for benchmarks and tests of how the analysis grows with the model.
//!
//! Every family is written as `tools/gen_urdf.py` writes the models of `urdf/`: the
//! mechanism is described by its joints at a reference pose (a point on each axis and the
//! axis direction, ground frame); every link frame has the ground's orientation and sits
//! on the point of its tree joint, so every joint value is zero at the reference pose and
//! every loop is closed there exactly. Closures are `<loop_joint>`s. Every joint point
//! (and, in the spatial family, every axis direction) is perturbed by a deterministic
//! pseudo-random amount from `seed`, so no two bars are equal, no axes are parallel by
//! accident and nothing is special; the same `(family, cells, seed)` always gives the
//! same text.
//!
//! | family | cell | links | joints | loops | mobility |
//! |---|---|---|---|---|---|
//! | [`Family::ScissorLift`] | a crossed pair of bars (planar, revolutes) | `2c + 2` | `3c + 1` | `c` | 1 |
//! | [`Family::SpatialChain`] | an R-RR-S-R loop (spatial) | `3c + 2` | `4c + 1` | `c` | 1 |
//!
//! Each loop touches only the joints of one cell and its neighbour, so the closure
//! equations are banded: what the position solver and the velocity analysis can exploit.
//!
//! **Range of motion.** The reference pose is a regular configuration, but a long chain
//! moves only a little from it before some cell reaches a dead point: the scissor lift of
//! 200 links follows its driver over at least ±0.06 rad for seeds 1 to 3, the spatial
//! chain over ±0.08 rad for seed 3 at 26 to 200 links (other seeds can put a cell
//! close to a dead point; the benchmarks use seed 3).
//!
//! ```
//! use axode_core::generate::{Family, Generated};
//! let g = Generated::new(Family::ScissorLift, 4, 7);
//! assert_eq!((g.links, g.joints, g.loops, g.mobility), (10, 13, 4, 1));
//! let model = axode_core::urdf::load_str(&g.urdf, "scissor.urdf", None)?;
//! assert_eq!(model.closures().len(), 4);
//! assert!(model.joint_id(&g.driver).is_some());
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

use std::fmt::Write;

/// A family of scalable mechanisms (see the module docs).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Family {
    /// A planar scissor lift: `c` crossed cells of two bars each, pinned at their
    /// middles and to the next cell's ends; the bottom of one bar is pinned to the ground,
    /// the other bottom end rides on a rocker pinned to the ground. Every loop is a
    /// four-bar (ground-bar-bar-rocker at the bottom, then one per pair of cells). All
    /// joints revolute (z axes); driven by the ground pin.
    ScissorLift,
    /// A spatial chain: levers `b_0 .. b_c` pinned to the ground on skew axes; cell `k`
    /// couples `b_{k-1}` to `b_k` by a two-link revolute dyad and a ball joint at `b_k`
    /// (the loop R-R-R-S-R through the ground: seven freedoms, one mobility). Driven by
    /// the ground pin of `b_0`.
    SpatialChain,
}

impl Family {
    /// Both families.
    pub const ALL: [Family; 2] = [Family::ScissorLift, Family::SpatialChain];

    /// A short name (`scissor_lift`, `spatial_chain`).
    pub fn name(&self) -> &'static str {
        match self {
            Family::ScissorLift => "scissor_lift",
            Family::SpatialChain => "spatial_chain",
        }
    }

    /// Number of links of the mechanism with `cells` cells.
    pub fn links(&self, cells: usize) -> usize {
        match self {
            Family::ScissorLift => 2 * cells + 2,
            Family::SpatialChain => 3 * cells + 2,
        }
    }

    /// The fewest cells (at least 1) giving at least `links` links. A planar chain of
    /// one freedom with lower pairs has an even number of links, so an odd request is
    /// rounded up; the spatial family reaches `3c + 2`.
    pub fn cells_for(&self, links: usize) -> usize {
        let per = match self {
            Family::ScissorLift => 2,
            Family::SpatialChain => 3,
        };
        links.saturating_sub(2).div_ceil(per).max(1)
    }
}

/// A generated mechanism: its URDF and what it is known to have.
#[derive(Clone, Debug, PartialEq)]
pub struct Generated {
    /// The family.
    pub family: Family,
    /// Number of cells.
    pub cells: usize,
    /// The URDF text (robot name `<family>_<cells>`).
    pub urdf: String,
    /// Links (every one with geometry: all of them are Mechanism links).
    pub links: usize,
    /// Joints (tree joints and closures, all with freedoms).
    pub joints: usize,
    /// Loop closures (`<loop_joint>`s): `joints - links + 1`.
    pub loops: usize,
    /// The mobility at the reference pose.
    pub mobility: usize,
    /// The joint to drive (a revolute on the ground).
    pub driver: String,
}

impl Generated {
    /// The mechanism of `family` with `cells` cells (at least 1), perturbed from `seed`.
    pub fn new(family: Family, cells: usize, seed: u64) -> Generated {
        let cells = cells.max(1);
        let mut rng = Rng::new(seed ^ (family as u64).wrapping_mul(0x9e37_79b9_7f4a_7c15));
        let (mech, driver) = match family {
            Family::ScissorLift => scissor_lift(cells, &mut rng),
            Family::SpatialChain => spatial_chain(cells, &mut rng),
        };
        let name = format!("{}_{}", family.name(), cells);
        let urdf = mech.write(&name, family, seed);
        let loops = mech.joints.iter().filter(|j| j.closure).count();
        Generated {
            family,
            cells,
            urdf,
            links: mech.links.len(),
            joints: mech.joints.len(),
            loops,
            mobility: 1,
            driver,
        }
    }

    /// The mechanism of `family` with at least `links` links (see [`Family::cells_for`]).
    pub fn with_links(family: Family, links: usize, seed: u64) -> Generated {
        Generated::new(family, family.cells_for(links), seed)
    }
}

/// SplitMix64: a small deterministic generator (the same numbers on every platform).
struct Rng(u64);

impl Rng {
    fn new(seed: u64) -> Rng {
        Rng(seed)
    }
    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }
    /// Uniform in [-1, 1).
    fn sym(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 52) as f64 - 1.0
    }
    fn jitter(&mut self, p: [f64; 3], amount: [f64; 3]) -> [f64; 3] {
        [
            p[0] + amount[0] * self.sym(),
            p[1] + amount[1] * self.sym(),
            p[2] + amount[2] * self.sym(),
        ]
    }
}

type P3 = [f64; 3];
const Z: P3 = [0.0, 0.0, 1.0];

fn sub(a: P3, b: P3) -> P3 {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn add(a: P3, b: P3) -> P3 {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

fn dot(a: P3, b: P3) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn cross(a: P3, b: P3) -> P3 {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

fn scale(a: P3, k: f64) -> P3 {
    [a[0] * k, a[1] * k, a[2] * k]
}

fn norm(a: P3) -> f64 {
    (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt()
}

fn unit(a: P3) -> P3 {
    let n = norm(a);
    [a[0] / n, a[1] / n, a[2] / n]
}

struct GJoint {
    name: String,
    jtype: &'static str,
    parent: usize,
    child: usize,
    point: P3,
    axis: P3,
    closure: bool,
}

/// Links and joints at the reference pose (what `tools/gen_urdf.py`'s `Mech` holds).
#[derive(Default)]
struct Mech {
    links: Vec<String>,
    joints: Vec<GJoint>,
    /// Points drawn on a link besides its joints (free ends).
    extra: Vec<(usize, P3)>,
}

impl Mech {
    fn link(&mut self, name: String) -> usize {
        self.links.push(name);
        self.links.len() - 1
    }

    #[allow(clippy::too_many_arguments)]
    fn joint(
        &mut self,
        name: String,
        jtype: &'static str,
        parent: usize,
        child: usize,
        point: P3,
        axis: P3,
        closure: bool,
    ) {
        self.joints.push(GJoint {
            name,
            jtype,
            parent,
            child,
            point,
            axis,
            closure,
        });
    }

    fn write(&self, name: &str, family: Family, seed: u64) -> String {
        let n = self.links.len();
        let mut frame = vec![[0.0; 3]; n];
        let mut points: Vec<Vec<P3>> = vec![Vec::new(); n];
        for j in &self.joints {
            if !j.closure {
                frame[j.child] = j.point;
            }
            points[j.parent].push(j.point);
            points[j.child].push(j.point);
        }
        for &(l, p) in &self.extra {
            points[l].push(p);
        }
        let mut out = String::with_capacity(600 * (n + self.joints.len()));
        let _ = writeln!(out, "<?xml version=\"1.0\"?>");
        let _ = writeln!(
            out,
            "<!-- {}: {} links, {} joints, {} loops, seed {seed} -->",
            family.name(),
            n,
            self.joints.len(),
            self.joints.iter().filter(|j| j.closure).count()
        );
        let _ = writeln!(out, "<!-- mobility: 1 -->");
        let _ = writeln!(
            out,
            "<!-- generated by axode_core::generate; dimensions in metres -->"
        );
        let _ = writeln!(out, "<robot name=\"{name}\">");
        for (i, l) in self.links.iter().enumerate() {
            let _ = writeln!(out, "  <link name=\"{l}\">");
            let pts = &points[i];
            // Bars from the first point to each other one (a box for a single point).
            let mut drawn = false;
            for &b in pts.iter().skip(1) {
                let a = pts[0];
                let d = sub(b, a);
                let len = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
                if len < 1e-9 {
                    continue;
                }
                let pitch = d[0].hypot(d[1]).atan2(d[2]);
                let yaw = d[1].atan2(d[0]);
                let mid = sub(
                    [
                        (a[0] + b[0]) / 2.0,
                        (a[1] + b[1]) / 2.0,
                        (a[2] + b[2]) / 2.0,
                    ],
                    frame[i],
                );
                let _ = writeln!(
                    out,
                    "    <visual><origin xyz=\"{}\" rpy=\"0 {pitch:.15} {yaw:.15}\"/><geometry><cylinder radius=\"0.006\" length=\"{len:.15}\"/></geometry></visual>",
                    fmt(mid)
                );
                drawn = true;
            }
            if !drawn {
                let c = pts.first().map_or([0.0; 3], |p| sub(*p, frame[i]));
                let _ = writeln!(
                    out,
                    "    <visual><origin xyz=\"{}\" rpy=\"0 0 0\"/><geometry><box size=\"0.03 0.03 0.03\"/></geometry></visual>",
                    fmt(c)
                );
            }
            let _ = writeln!(out, "  </link>");
        }
        for j in &self.joints {
            let (par, ch) = (&self.links[j.parent], &self.links[j.child]);
            if j.closure {
                let _ = writeln!(
                    out,
                    "  <loop_joint name=\"{}\" type=\"{}\">",
                    j.name, j.jtype
                );
                let _ = writeln!(
                    out,
                    "    <link1 link=\"{par}\" xyz=\"{}\" rpy=\"0 0 0\"/>",
                    fmt(sub(j.point, frame[j.parent]))
                );
                let _ = writeln!(
                    out,
                    "    <link2 link=\"{ch}\" xyz=\"{}\" rpy=\"0 0 0\"/>",
                    fmt(sub(j.point, frame[j.child]))
                );
                if j.jtype != "spherical" {
                    let _ = writeln!(out, "    <axis xyz=\"{}\"/>", fmt(j.axis));
                }
                let _ = writeln!(out, "  </loop_joint>");
            } else {
                let _ = writeln!(out, "  <joint name=\"{}\" type=\"{}\">", j.name, j.jtype);
                let _ = writeln!(out, "    <parent link=\"{par}\"/>");
                let _ = writeln!(out, "    <child link=\"{ch}\"/>");
                let _ = writeln!(
                    out,
                    "    <origin xyz=\"{}\" rpy=\"0 0 0\"/>",
                    fmt(sub(j.point, frame[j.parent]))
                );
                let _ = writeln!(out, "    <axis xyz=\"{}\"/>", fmt(j.axis));
                let _ = writeln!(out, "  </joint>");
            }
        }
        out.push_str("</robot>\n");
        out
    }
}

fn fmt(v: P3) -> String {
    format!("{:.15} {:.15} {:.15}", v[0] + 0.0, v[1] + 0.0, v[2] + 0.0)
}

/// The scissor lift (see [`Family::ScissorLift`]): cell width 0.5 m, cell height 0.2 m,
/// every joint point moved by up to 1 % of the width (5 mm) in x and y.
fn scissor_lift(cells: usize, rng: &mut Rng) -> (Mech, String) {
    let (w, h) = (0.5, 0.2);
    let e = [0.01 * w, 0.01 * w, 0.0];
    let mut m = Mech::default();
    let ground = m.link("ground".into());
    let rocker = m.link("rocker".into());
    let mut a = Vec::with_capacity(cells);
    let mut b = Vec::with_capacity(cells);
    for s in 0..cells {
        a.push(m.link(format!("a{s}")));
        b.push(m.link(format!("b{s}")));
    }
    // Level points (left, right) of levels 0..=cells, perturbed.
    let left: Vec<P3> = (0..=cells)
        .map(|s| rng.jitter([0.0, s as f64 * h, 0.0], e))
        .collect();
    let right: Vec<P3> = (0..=cells)
        .map(|s| rng.jitter([w, s as f64 * h, 0.0], e))
        .collect();
    let centre: Vec<P3> = (0..cells)
        .map(|s| rng.jitter([0.5 * w, (s as f64 + 0.5) * h, 0.0], e))
        .collect();
    let pivot = rng.jitter([w, -0.3, 0.0], e);
    // a_s: bottom left -> top right; b_s: bottom right -> top left.
    m.joint(
        "ground_pin".into(),
        "continuous",
        ground,
        a[0],
        left[0],
        Z,
        false,
    );
    m.joint(
        "centre0".into(),
        "continuous",
        a[0],
        b[0],
        centre[0],
        Z,
        false,
    );
    m.joint(
        "rocker_pin".into(),
        "continuous",
        ground,
        rocker,
        pivot,
        Z,
        false,
    );
    m.joint("foot".into(), "revolute", rocker, b[0], right[0], Z, true);
    for s in 1..cells {
        // b_{s-1}'s top meets a_s's bottom on the left; a_{s-1}'s top meets b_s's bottom
        // on the right (the closure of the loop of cells s-1 and s).
        m.joint(
            format!("left{s}"),
            "continuous",
            b[s - 1],
            a[s],
            left[s],
            Z,
            false,
        );
        m.joint(
            format!("centre{s}"),
            "continuous",
            a[s],
            b[s],
            centre[s],
            Z,
            false,
        );
        m.joint(
            format!("right{s}"),
            "revolute",
            a[s - 1],
            b[s],
            right[s],
            Z,
            true,
        );
    }
    m.extra.push((a[cells - 1], right[cells]));
    m.extra.push((b[cells - 1], left[cells]));
    (m, "ground_pin".into())
}

/// The spatial chain (see [`Family::SpatialChain`]): cells about 0.3 m apart, every
/// point moved by up to 0.02 m and every dyad axis tilted by up to about 0.3 rad; each
/// lever's pivot and axis are then chosen so that the cell is mid-range with a
/// transmission ratio of one (below).
fn spatial_chain(cells: usize, rng: &mut Rng) -> (Mech, String) {
    let s = 0.3;
    let e = [0.02; 3];
    let tilt = [0.3; 3];
    let mut m = Mech::default();
    let ground = m.link("ground".into());
    let mut lever = Vec::with_capacity(cells + 1);
    lever.push(m.link("lever0".into()));
    let pivot = |k: usize, rng: &mut Rng| rng.jitter([k as f64 * s, 0.0, 0.0], e);
    let mut p_prev = pivot(0, rng);
    let axis0 = unit(rng.jitter(Z, tilt));
    let mut a_prev = axis0;
    m.joint(
        "lever0_pin".into(),
        "continuous",
        ground,
        lever[0],
        p_prev,
        axis0,
        false,
    );
    for k in 1..=cells {
        let upper = m.link(format!("upper{k}"));
        let lower = m.link(format!("lower{k}"));
        let lk = m.link(format!("lever{k}"));
        lever.push(lk);
        // The dyad: from a point on lever k-1 up and across to the ball on lever k.
        // Lever k's pivot and axis: the ball's circle about that axis crosses the surface
        // the dyad's ball reaches (lever k-1 held) at right angles, so the reference pose
        // is mid-range, far from a dead point: its tangent a0 x (p3 - p0) is the surface
        // normal nrm. The lever arm r = p3 - p0 points down to about the next pivot on
        // the x axis (its part along nrm removed), and its length makes the cell's
        // transmission ratio one at the reference pose: with a0 x r = -|r| nrm, the
        // ball's speed along nrm gives |w_k / w_{k-1}| = |nrm . (a_{k-1} x (p3 -
        // p_{k-1}))| / |r|, so the levers of a long chain turn alike instead of by a
        // product of ratios. Draws whose dyad is nearly stretched (its two tangents at
        // the ball within 30 degrees) or whose arm would be outside [0.5 s, 1.5 s] are
        // drawn again (deterministically).
        let mut tries = 0;
        let (p1, p2, p3, a1, a2, a0, p0) = loop {
            tries += 1;
            let p1 = rng.jitter(add(p_prev, [0.25 * s, 0.5 * s, 0.3 * s]), e);
            let p2 = rng.jitter(add(p1, [0.35 * s, 0.3 * s, 0.4 * s]), e);
            let p3 = rng.jitter(add(p2, [0.3 * s, -0.3 * s, -0.1 * s]), e);
            let a1 = unit(rng.jitter([1.0, 0.0, 0.3], tilt));
            let a2 = unit(rng.jitter([0.2, 1.0, 0.0], tilt));
            let t1 = unit(cross(a1, sub(p3, p1)));
            let t2 = unit(cross(a2, sub(p3, p2)));
            let sin12 = norm(cross(t1, t2));
            let nrm = unit(cross(t1, t2));
            let want = sub(p3, pivot(k, rng));
            let dir = unit(sub(want, scale(nrm, dot(nrm, want))));
            let arm = dot(nrm, cross(a_prev, sub(p3, p_prev))).abs();
            let ok = sin12 > 0.5 && (0.5 * s..=1.5 * s).contains(&arm);
            if ok || tries >= 1000 {
                let r = scale(dir, arm.max(0.5 * s));
                break (p1, p2, p3, a1, a2, unit(cross(nrm, r)), sub(p3, r));
            }
        };
        m.joint(
            format!("upper{k}_pin"),
            "continuous",
            lever[k - 1],
            upper,
            p1,
            a1,
            false,
        );
        m.joint(
            format!("lower{k}_pin"),
            "continuous",
            upper,
            lower,
            p2,
            a2,
            false,
        );
        m.joint(
            format!("lever{k}_pin"),
            "continuous",
            ground,
            lk,
            p0,
            a0,
            false,
        );
        m.joint(format!("ball{k}"), "spherical", lower, lk, p3, Z, true);
        p_prev = p0;
        a_prev = a0;
    }
    (m, "lever0_pin".into())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::position::PositionSolver;
    use crate::velocity::analyse;
    use crate::workspace::Workspace;

    #[test]
    fn every_family_loads_with_the_stated_counts_and_mobility_one() {
        for family in Family::ALL {
            for cells in [1, 3, 8] {
                let g = Generated::new(family, cells, 1);
                let model = crate::urdf::load_str(&g.urdf, "gen.urdf", None).unwrap();
                assert_eq!(model.closures().len(), g.loops, "{family:?} {cells}");
                assert_eq!(g.loops, g.joints + 1 - g.links);
                assert_eq!(g.links, family.links(cells));
                let mech = model.mechanism();
                assert_eq!(mech.links().len(), g.links);
                assert_eq!(mech.loops().len(), g.loops);
                let mut solver = PositionSolver::new(&model);
                assert!(solver.residual(&model) < 1e-12);
                let mut ws = Workspace::new(mech);
                solver.write_screws(&model, &mut ws).unwrap();
                let an = analyse(mech, &mut ws, None).unwrap();
                assert_eq!(an.mobility, 1, "{family:?} {cells}: {an:?}");
            }
        }
    }

    /// The loops are closed walks and short: on the scissor lift the cells, of bounded
    /// length at any height (the fundamental cycles of the BFS tree grow with it).
    #[test]
    fn loops_are_closed_and_of_bounded_length() {
        for (family, bound) in [(Family::ScissorLift, 4), (Family::SpatialChain, 5)] {
            let g = Generated::with_links(family, 200, 3);
            let model = crate::urdf::load_str(&g.urdf, "gen.urdf", None).unwrap();
            let mech = model.mechanism();
            let mut longest = 0;
            for lp in mech.loops() {
                let mut balance = vec![0.0; mech.links().len()];
                for &(j, sign) in &lp.joints {
                    let [a, b] = mech.joint(j).links;
                    balance[b.0] += sign;
                    balance[a.0] -= sign;
                }
                assert!(balance.iter().all(|&x| x == 0.0), "{family:?}: not closed");
                longest = longest.max(lp.joints.len());
            }
            eprintln!(
                "{family:?}: {} loops, longest {longest}",
                mech.loops().len()
            );
            assert!(longest <= bound, "{family:?}: a loop of {longest} joints");
        }
    }

    #[test]
    fn the_same_seed_gives_the_same_text_and_another_seed_another() {
        let a = Generated::new(Family::SpatialChain, 3, 5);
        assert_eq!(a, Generated::new(Family::SpatialChain, 3, 5));
        assert_ne!(a.urdf, Generated::new(Family::SpatialChain, 3, 6).urdf);
        assert_eq!(Family::ScissorLift.cells_for(25), 12);
        assert_eq!(Family::SpatialChain.cells_for(200), 66);
    }
}

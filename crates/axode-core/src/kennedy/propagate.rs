//! Propagation of the containers to a fixed point: primary axes, then direct
//! Aronhold–Kennedy, reusing every axis found (thesis 3.2, 4.2-4.3, 5.4, 6.4, 7.1).
//!
//! For every unordered pair {i, k} the state holds a container `K(i,k)`: a subspace of
//! se(3) certain to hold `^iV^k`. Joints give their screw systems (the intersection of
//! them when several joints join the same two links); every other pair starts from all
//! of se(3). One *sweep* visits every pair not yet fixed and, for every intermediate j
//! whose two sides are usable inputs, intersects `K(i,k)` with `K(i,j) + K(j,k)` (see
//! [`super::annihilator`]). The axis is fixed once `K(i,k)` is one-dimensional.
//!
//! Sweeps are applied level by level (every update of a sweep reads the state left by
//! the previous one), so the level at which a pair is fixed is the thesis's mark.
//! [`Inputs::Known`] uses only joint systems and fixed axes as inputs — the thesis's
//! direct method. [`Inputs::All`] also uses the Kennedy lines/planes of pairs that are
//! still open (their one-triangle containers): in the Schönflies subalgebra (dim 4) a
//! line `span{S_a, S_b}` plus one primary screw is a 3-system that meets another line
//! in one screw, which is the linear form of the thesis's simultaneous system 6.5.2.

use super::annihilator::{
    clearly_in_span, dot6, Subspace, CLEAR_DEPENDENT, CLEAR_INDEPENDENT, CONTAIN_TOL,
};
use super::frame::{Frame, Vec6};
use super::AxisClass;
use crate::math::Real;
use crate::mechanism::{pair_index, JointId, LinkId, Mechanism};
use crate::workspace::Workspace;

/// A pair's new container, the intermediates that narrowed it and whether a triangle
/// left no room (rest).
type Update = (usize, Subspace, Vec<LinkId>, bool);

/// What a triangle needs of one side (a pair's container), kept for both orders of the
/// pair in an `n x n` table so that the sides of the triangles of a pair {a, b} are read
/// along rows a and b (the pair states themselves are too large to stream).
#[derive(Clone, Copy)]
struct Side {
    /// The first `dim` unit basis vectors when `dim <= 2` (else see the pair's state).
    v: [[Real; 6]; 2],
    dim: usize,
    /// Usable as a side in this pass.
    usable: bool,
    rest: bool,
}

impl Side {
    /// The diagonal (no pair).
    const NONE: Side = Side {
        v: [[0.0; 6]; 2],
        dim: 6,
        usable: false,
        rest: true,
    };
}

/// Three unit axes `x`, `y`, `z` of a triangle's pairs clearly satisfy the theorem of
/// three axes for each of the three pairs: pairwise clearly independent (sines at least
/// 1e-2) and `x` within [`CLEAR_DEPENDENT`] of `span{y, z}`. Then each axis is within
/// `1e-8` of the span of the other two (the distance of y from span{x, z} is that of x
/// times `sin(y,z) / sin(x,z)`), below [`CONTAIN_TOL`]: no triangle of these three pairs is
/// a violation, so [`State::violations`] skips the three separate tests.
fn clearly_consistent(x: &[Real; 6], y: &[Real; 6], z: &[Real; 6]) -> bool {
    const MIN_SIN2: Real = 1e-4;
    let (cxy, cxz, cyz) = (dot6(x, y), dot6(x, z), dot6(y, z));
    if 1.0 - cxy * cxy < MIN_SIN2 || 1.0 - cxz * cxz < MIN_SIN2 || 1.0 - cyz * cyz < MIN_SIN2 {
        return false;
    }
    let mut q2 = [0.0; 6];
    (0..6).for_each(|i| q2[i] = z[i] - cyz * y[i]);
    let s = dot6(&q2, &q2).sqrt();
    if s * s < MIN_SIN2 {
        return false;
    }
    q2.iter_mut().for_each(|v| *v /= s);
    let c2 = dot6(x, &q2);
    let r2: Real = (0..6)
        .map(|i| (x[i] - cxy * y[i] - c2 * q2[i]).powi(2))
        .sum();
    r2 < CLEAR_DEPENDENT * CLEAR_DEPENDENT
}

/// `work(t)` for `t` in `0..threads`, on scoped threads when more than one, the results
/// in the order of `t`.
fn on_threads<T: Send>(threads: usize, work: impl Fn(usize) -> T + Sync) -> Vec<T> {
    if threads <= 1 {
        return vec![work(0)];
    }
    let work = &work;
    std::thread::scope(|scope| {
        let handles: Vec<_> = (0..threads).map(|t| scope.spawn(move || work(t))).collect();
        handles
            .into_iter()
            .map(|h| h.join().expect("a propagation thread panicked"))
            .collect()
    })
}

/// Bytes of one entry of the sides table (for [`super::estimate_bytes`]).
pub(crate) const SIDE_BYTES: usize = std::mem::size_of::<Side>();

/// Threads for a pass over `pairs` pairs with the option `wanted` (0: the machine's
/// parallelism, at most 8): one below a few thousand pairs (about 70 links).
fn threads(pairs: usize, wanted: usize) -> usize {
    if pairs < 2_000 {
        return 1;
    }
    match wanted {
        0 => std::thread::available_parallelism().map_or(1, |n| n.get().min(8)),
        n => n,
    }
}

/// Which containers a sweep may use as the two sides of a triangle.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Inputs {
    /// Joint screw systems and fixed (one-dimensional) axes only: direct Kennedy.
    Known,
    /// Every container smaller than the linkage's subalgebra, open Kennedy lines included.
    All,
}

/// What the engine knows about one pair.
#[derive(Clone, Debug)]
pub(crate) struct PairState {
    pub a: LinkId,
    pub b: LinkId,
    pub space: Subspace,
    pub joint: Option<JointId>,
    pub class: AxisClass,
    pub mark: Option<i32>,
    /// Intermediates whose triangles reduced the container, in order.
    pub via: Vec<LinkId>,
    /// A triangle left no room: the pair is at rest at this instant.
    pub rest: bool,
    /// Index of the parameter process that seeded or fixed it.
    pub process: Option<usize>,
    /// The joint's own unit screw, with its sign (one-freedom joints): the parameter
    /// process writes `lambda a + (1 - lambda) b` with the screws as given.
    pub reference: Option<Vec6>,
    /// The rate coupling (index into [`Mechanism::couplings`]) that fixed this pair's
    /// axis as a primary one (a gear mesh: the pitch point of two gears on one link).
    pub coupling: Option<usize>,
}

impl PairState {
    /// The axis is fixed (or the pair is known to be at rest).
    pub fn fixed(&self) -> bool {
        self.space.dim() == 1 || self.rest
    }
}

/// The containers of every pair.
#[derive(Clone, Debug)]
pub(crate) struct State {
    pub n: usize,
    pub pairs: Vec<PairState>,
    /// Dimension of the span of all joint screws (the subalgebra of the linkage).
    pub g_dim: usize,
    /// Pairs whose inputs changed in the last sweep (only those are revisited).
    dirty: Vec<bool>,
    /// Threads for the passes ([`super::Options::threads`]).
    threads: usize,
}

impl State {
    /// Primary containers from the joints (thesis: the pairs marked -1). Every other
    /// pair starts from `g`, the span of all joint screws: a relative twist is a sum of
    /// joint twists along any path, so it always lies there (se(2), so(3), y_u, x_u or
    /// se(3) itself).
    pub fn init(
        mech: &Mechanism,
        ws: &Workspace,
        frame: &Frame,
        g: &Subspace,
        threads: usize,
    ) -> State {
        let n = mech.links().len();
        let mut pairs = Vec::with_capacity(n * n.saturating_sub(1) / 2);
        for a in 0..n {
            for b in a + 1..n {
                pairs.push(PairState {
                    a: LinkId(a),
                    b: LinkId(b),
                    space: *g,
                    joint: None,
                    class: AxisClass::Unresolved,
                    mark: None,
                    via: Vec::new(),
                    rest: false,
                    process: None,
                    reference: None,
                    coupling: None,
                });
            }
        }
        for (j, joint) in mech.joints().iter().enumerate() {
            let [a, b] = joint.links;
            let vs: Vec<Vec6> = ws
                .joint_screws(mech, JointId(j))
                .iter()
                .map(|s| frame.to_unit(s))
                .collect();
            let sys = Subspace::span(&vs);
            let p = &mut pairs[pair_index(n, a, b)];
            p.space = if p.joint.is_some() {
                p.space.intersect(&sys)
            } else {
                sys
            };
            // A one-freedom joint names the pair's axis; else keep the first joint.
            if p.joint.is_none() || joint.kind.dof() == 1 {
                p.joint = Some(JointId(j));
            }
            if joint.kind.dof() == 1 && p.reference.is_none() {
                p.reference = vs.first().copied();
            }
            p.class = AxisClass::Primary;
            p.mark = Some(-1);
        }
        // Rate couplings of two one-freedom joints on a common link c (gears on one
        // carrier, a mimic joint): with q_s = k q_m, the motion of s relative to m is
        //   V(m -> s) = V(c -> s) - V(c -> m) = qdot_m (k S_s - S_m)
        // (each S taken as the motion of its other link relative to c), a known screw:
        // the pair's axis is primary, fixed by the coupling and not by the triangles
        // (thesis 3.1: the contact of a higher pair is a primary centre).
        for (ci, cp) in mech.couplings().iter().enumerate() {
            let (jm, js) = (mech.joint(cp.master), mech.joint(cp.slave));
            if jm.kind.dof() != 1 || js.kind.dof() != 1 {
                continue;
            }
            let Some(c) = jm.links.iter().copied().find(|l| js.links.contains(l)) else {
                continue;
            };
            // The other link of a joint and the sign that makes its screw the motion of
            // that link relative to c.
            let side = |links: [LinkId; 2]| {
                if links[0] == c {
                    (links[1], 1.0)
                } else {
                    (links[0], -1.0)
                }
            };
            let ((m, sign_m), (sl, sign_s)) = (side(jm.links), side(js.links));
            if m == sl {
                continue; // two joints between the same links: no new pair
            }
            let s_m = ws.joint_screws(mech, cp.master)[0];
            let s_s = ws.joint_screws(mech, cp.slave)[0];
            let rel = s_s * (sign_s * cp.multiplier) - s_m * sign_m;
            let x = frame.to_unit(&rel);
            if x.norm() < 0.5 {
                continue; // no relative motion (equal screws, unit ratio): nothing to add
            }
            let sys = Subspace::span(&[x]);
            let p = &mut pairs[pair_index(n, m, sl)];
            p.space = if p.class == AxisClass::Primary {
                p.space.intersect(&sys)
            } else {
                sys
            };
            p.class = AxisClass::Primary;
            p.mark = Some(-1);
            p.coupling = Some(ci);
            if p.reference.is_none() {
                p.reference = Some(x);
            }
        }
        let dirty = vec![true; pairs.len()];
        State {
            n,
            pairs,
            g_dim: g.dim(),
            dirty,
            threads,
        }
    }

    /// Index of the unordered pair.
    #[inline]
    pub fn idx(&self, a: usize, b: usize) -> usize {
        pair_index(self.n, LinkId(a), LinkId(b))
    }

    fn usable(&self, p: usize, inputs: Inputs) -> bool {
        let s = &self.pairs[p];
        match inputs {
            Inputs::Known => s.joint.is_some() || s.coupling.is_some() || s.space.dim() == 1,
            Inputs::All => s.space.dim() < self.g_dim,
        }
    }

    /// Replaces the container of pair `p` with the one-dimensional `x` (a parameter
    /// process's seed) and marks every pair for revisiting.
    pub fn seed(&mut self, p: usize, x: &Vec6, process: usize) {
        let s = &mut self.pairs[p];
        s.space = Subspace::span(&[*x]);
        s.class = AxisClass::Indeterminate;
        s.mark = Some(0);
        s.process = Some(process);
        self.dirty.iter_mut().for_each(|d| *d = true);
    }

    /// One sweep: the new containers of the pairs it could reduce, with the
    /// intermediates used and whether a triangle left no room (rest), in pair order.
    ///
    /// A triangle i-j-k is visited when one of its two sides changed in the last sweep
    /// (a container only shrinks, so a triangle that did not narrow `K(i,k)` cannot do so
    /// later unless a side changes); the intermediates of a pair are visited in
    /// ascending order. The work is found from the changed pairs (per link, the links
    /// whose pair with it changed), not by visiting every triangle, and the pairs are
    /// split over [`threads`] threads: every update reads only the previous sweep's state,
    /// so the result does not depend on the split.
    fn sweep(&self, inputs: Inputs) -> Vec<Update> {
        // For every link x, the links y (ascending) whose pair {x, y} changed and is
        // usable. Pairs are enumerated as (a, b), a < b, lexicographically, so the pushes
        // for x come in ascending y.
        let mut changed_with: Vec<Vec<usize>> = vec![Vec::new(); self.n];
        for (p, st) in self.pairs.iter().enumerate() {
            if self.dirty[p] && self.usable(p, inputs) {
                changed_with[st.a.0].push(st.b.0);
                changed_with[st.b.0].push(st.a.0);
            }
        }
        let sides = self.sides(inputs);
        let work = |range: std::ops::Range<usize>| -> Vec<Update> {
            range
                .filter_map(|p| self.narrow(p, &sides, &changed_with))
                .collect()
        };
        let threads = threads(self.pairs.len(), self.threads);
        let chunk = self.pairs.len().div_ceil(threads);
        on_threads(threads, |t| {
            work(t * chunk..((t + 1) * chunk).min(self.pairs.len()))
        })
        .into_iter()
        .flatten()
        .collect()
    }

    /// The update of pair `p` from the triangles whose sides changed, if any narrows it.
    fn narrow(&self, p: usize, sides: &[Side], changed_with: &[Vec<usize>]) -> Option<Update> {
        let st = &self.pairs[p];
        if st.rest || st.space.dim() <= 1 {
            return None;
        }
        let (a, b) = (st.a.0, st.b.0);
        let (ca, cb) = (&changed_with[a], &changed_with[b]);
        if ca.is_empty() && cb.is_empty() {
            return None;
        }
        let (row_a, row_b) = (
            &sides[a * self.n..][..self.n],
            &sides[b * self.n..][..self.n],
        );
        let mut current = st.space;
        let mut via = Vec::new();
        let mut rest = false;
        // Merge of the two ascending lists: every j with {a, j} or {j, b} changed.
        let (mut x, mut y) = (0, 0);
        while x < ca.len() || y < cb.len() {
            let j = match (ca.get(x), cb.get(y)) {
                (Some(&u), Some(&v)) if u == v => {
                    x += 1;
                    y += 1;
                    u
                }
                (Some(&u), Some(&v)) if u < v => {
                    x += 1;
                    u
                }
                (Some(&u), None) => {
                    x += 1;
                    u
                }
                (_, Some(&v)) => {
                    y += 1;
                    v
                }
                (None, None) => unreachable!(),
            };
            let (sa, sb) = (&row_a[j], &row_b[j]);
            if j == a || j == b || !sa.usable || !sb.usable || sa.dim + sb.dim >= 6 {
                continue;
            }
            if self.clearly_in_sum(sa, sb, [a, j, b], current.columns(), CLEAR_DEPENDENT) {
                continue;
            }
            let (ka, kb) = (
                &self.pairs[self.idx(a, j)].space,
                &self.pairs[self.idx(j, b)].space,
            );
            let u = ka.sum(kb);
            let cand = current.intersect(&u);
            if cand.dim() < current.dim() {
                if cand.dim() == 0 {
                    rest = true;
                    break;
                }
                current = cand;
                via.push(LinkId(j));
                if current.dim() == 1 {
                    break;
                }
            }
        }
        (current.dim() < st.space.dim() || rest).then_some((p, current, via, rest))
    }

    /// The table of [`Side`]s for a pass with `inputs` (`usable` per [`State::usable`]).
    fn sides(&self, inputs: Inputs) -> Vec<Side> {
        let n = self.n;
        let mut sides = vec![Side::NONE; n * n];
        for (p, st) in self.pairs.iter().enumerate() {
            let mut side = Side {
                v: [[0.0; 6]; 2],
                dim: st.space.dim(),
                usable: self.usable(p, inputs),
                rest: st.rest,
            };
            if side.dim <= 2 {
                side.v[..side.dim].copy_from_slice(st.space.columns());
            }
            sides[st.a.0 * n + st.b.0] = side;
            sides[st.b.0 * n + st.a.0] = side;
        }
        sides
    }

    /// [`clearly_in_span`] for the sides {a, j} and {j, b} of a triangle, from the compact
    /// sides when both are at most 2-dimensional.
    #[inline]
    fn clearly_in_sum(
        &self,
        sa: &Side,
        sb: &Side,
        [a, j, b]: [usize; 3],
        xs: &[[Real; 6]],
        within: Real,
    ) -> bool {
        if sa.dim <= 2 && sb.dim <= 2 {
            clearly_in_span(&sa.v[..sa.dim], &sb.v[..sb.dim], xs, within)
        } else {
            let (ka, kb) = (
                &self.pairs[self.idx(a, j)].space,
                &self.pairs[self.idx(j, b)].space,
            );
            clearly_in_span(ka.columns(), kb.columns(), xs, within)
        }
    }

    /// Sweeps until nothing changes. Pairs fixed here get `class` and the mark
    /// `fixed_mark` (when given) or the sweep level counted from `first_level`.
    /// Returns the number of sweeps that changed something.
    pub fn run(
        &mut self,
        inputs: Inputs,
        class: AxisClass,
        fixed_mark: Option<i32>,
        first_level: i32,
        process: Option<usize>,
    ) -> i32 {
        let mut sweeps = 0;
        // Every pair a bounded number of times: each update lowers a dimension.
        for level in (first_level..).take(6 * self.pairs.len() + 1) {
            let updates = self.sweep(inputs);
            self.dirty.iter_mut().for_each(|d| *d = false);
            if updates.is_empty() {
                break;
            }
            for (p, space, via, rest) in updates {
                let s = &mut self.pairs[p];
                s.space = space;
                s.via.extend(via);
                s.rest |= rest;
                if s.joint.is_none() && s.fixed() {
                    s.class = class;
                    s.mark = Some(fixed_mark.unwrap_or(level));
                    s.process = process;
                }
                self.dirty[p] = true;
            }
            sweeps += 1;
        }
        // Leave everything dirty so that a later run with other inputs revisits all.
        self.dirty.iter_mut().for_each(|d| *d = true);
        sweeps
    }

    /// Triangles that contradict a fixed axis, per pair: for every fixed pair and every
    /// intermediate, the axis must lie in `K(i,j) + K(j,k)`. A wrong root of a
    /// parameter process shows up here; with the right geometry a contradiction means
    /// the pair's twist is zero (it lies in `span{x} ∩ U = {0}`): the pair is at rest.
    pub fn violations(&self) -> Vec<usize> {
        let n = self.n;
        let sides = self.sides(Inputs::All);
        // Every triangle {a < j < b} once: its fixed pairs' violations, with one test for
        // the common case of three fixed axes that clearly agree.
        let triangles_from = |a: usize, count: &mut [usize]| {
            for j in a + 1..n {
                for b in j + 1..n {
                    let (ab, aj, jb) = (&sides[a * n + b], &sides[a * n + j], &sides[j * n + b]);
                    if [ab, aj, jb].iter().all(|s| s.dim == 1 && !s.rest)
                        && clearly_consistent(&ab.v[0], &aj.v[0], &jb.v[0])
                    {
                        continue;
                    }
                    for (t0, t1, mid) in [(a, b, j), (a, j, b), (j, b, a)] {
                        if self.violated(&sides, t0, t1, mid) {
                            count[self.idx(t0, t1)] += 1;
                        }
                    }
                }
            }
        };
        let threads = threads(self.pairs.len(), self.threads);
        // Links interleaved over the threads (the triangles from a fall with a).
        let parts = on_threads(threads, |t| {
            let mut count = vec![0; self.pairs.len()];
            (t..n)
                .step_by(threads)
                .for_each(|a| triangles_from(a, &mut count));
            count
        });
        let mut count = vec![0; self.pairs.len()];
        for part in parts {
            count.iter_mut().zip(part).for_each(|(c, p)| *c += p);
        }
        count
    }

    /// Pair {t0, t1} has a fixed axis that the triangle through `mid` contradicts: the axis
    /// is not in `K(t0, mid) + K(mid, t1)` (sides at rest or filling se(3) say nothing).
    fn violated(&self, sides: &[Side], t0: usize, t1: usize, mid: usize) -> bool {
        let n = self.n;
        let (st, sa, sb) = (
            &sides[t0 * n + t1],
            &sides[t0 * n + mid],
            &sides[mid * n + t1],
        );
        if st.rest || st.dim != 1 || sa.rest || sb.rest || sa.dim + sb.dim >= 6 {
            return false;
        }
        let x = &st.v[..1];
        if self.clearly_in_sum(sa, sb, [t0, mid, t1], x, CONTAIN_TOL / 10.0) {
            return false;
        }
        let (ka, kb) = (
            &self.pairs[self.idx(t0, mid)].space,
            &self.pairs[self.idx(mid, t1)].space,
        );
        // Two fixed axes at an angle of sine s span a plane whose orientation carries
        // their rounding divided by s: the tolerance grows as 1 + 1/s (nearly parallel
        // Kennedy lines meet at far centres, where the axes are least accurate).
        let tol = if sa.dim == 1 && sb.dim == 1 {
            let (y, z) = (&sa.v[0], &sb.v[0]);
            let c = dot6(y, z);
            let s = (0..6)
                .map(|i| (z[i] - c * y[i]).powi(2))
                .sum::<Real>()
                .sqrt();
            CONTAIN_TOL * (1.0 + 1.0 / s.max(CLEAR_INDEPENDENT))
        } else {
            CONTAIN_TOL
        };
        ka.sum(kb).distance(&x[0].into()) > tol
    }

    /// Marks every pair with a contradicting triangle as at rest; returns the number
    /// of contradicting triangles.
    pub fn mark_rest(&mut self) -> usize {
        let v = self.violations();
        for (p, &c) in v.iter().enumerate() {
            if c > 0 {
                self.pairs[p].rest = true;
            }
        }
        v.iter().sum()
    }

    /// Pairs without a joint whose axis is still open.
    pub fn open(&self) -> usize {
        self.pairs
            .iter()
            .filter(|p| p.joint.is_none() && !p.fixed())
            .count()
    }
}

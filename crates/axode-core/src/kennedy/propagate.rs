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

use super::annihilator::Subspace;
use super::frame::{Frame, Vec6};
use super::AxisClass;
use crate::mechanism::{pair_index, JointId, LinkId, Mechanism};
use crate::workspace::Workspace;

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
}

impl State {
    /// Primary containers from the joints (thesis: the pairs marked -1). Every other
    /// pair starts from `g`, the span of all joint screws: a relative twist is a sum of
    /// joint twists along any path, so it always lies there (se(2), so(3), y_u, x_u or
    /// se(3) itself).
    pub fn init(mech: &Mechanism, ws: &Workspace, frame: &Frame, g: &Subspace) -> State {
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
    /// intermediates used and whether a triangle left no room (rest).
    fn sweep(&self, inputs: Inputs) -> Vec<(usize, Subspace, Vec<LinkId>, bool)> {
        let mut out = Vec::new();
        for (p, st) in self.pairs.iter().enumerate() {
            if st.rest || st.space.dim() <= 1 {
                continue;
            }
            let (a, b) = (st.a.0, st.b.0);
            let mut current = st.space;
            let mut via = Vec::new();
            let mut rest = false;
            for j in (0..self.n).filter(|&j| j != a && j != b) {
                let (pa, pb) = (self.idx(a, j), self.idx(j, b));
                if !(self.dirty[pa] || self.dirty[pb])
                    || !self.usable(pa, inputs)
                    || !self.usable(pb, inputs)
                {
                    continue;
                }
                let (ka, kb) = (&self.pairs[pa].space, &self.pairs[pb].space);
                if ka.dim() + kb.dim() >= 6 {
                    continue;
                }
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
            if current.dim() < st.space.dim() || rest {
                out.push((p, current, via, rest));
            }
        }
        out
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
        let mut count = vec![0; self.pairs.len()];
        for (p, st) in self.pairs.iter().enumerate() {
            if st.rest || st.space.dim() != 1 {
                continue;
            }
            let x = st.space.vector(0);
            let (a, b) = (st.a.0, st.b.0);
            for j in (0..self.n).filter(|&j| j != a && j != b) {
                let (pa, pb) = (self.idx(a, j), self.idx(j, b));
                let (sa, sb) = (&self.pairs[pa], &self.pairs[pb]);
                if sa.rest || sb.rest || sa.space.dim() + sb.space.dim() >= 6 {
                    continue;
                }
                if !sa.space.sum(&sb.space).contains(&x) {
                    count[p] += 1;
                }
            }
        }
        count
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

//! The ISA of every unordered link pair at one instant: `n(n-1)/2` entries, computed
//! from the link twists of one velocity solve (not one solve per pair): the link twists
//! relative to the ground once, then O(1) per pair, so [`compute_axis_pairs`] fills
//! only the pairs asked for.

use crate::isa::{Isa, MotionKind};
use crate::mechanism::{pair_index, LinkId, Mechanism};
use crate::screw::Twist;
use crate::workspace::Workspace;

/// One pair's entry: the motion of `b` relative to `a`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PairAxis {
    /// First link (the reference).
    pub a: LinkId,
    /// Second link (the moving one).
    pub b: LinkId,
    /// Twist of b relative to a, in the base frame, referred to the origin.
    pub twist: Twist,
    /// The ISA of `twist`.
    pub isa: Isa,
    /// For a pair joined by a one-freedom joint: that joint's axis (unit rate), which is
    /// the pair's ISA even when the joint's rate is zero at this instant.
    pub primary: Option<Isa>,
    /// False when the inputs leave this pair's relative motion free (idle freedoms,
    /// [`crate::velocity::solve_rates_partial`]): `twist` and `isa` are then only the
    /// least-norm completion and must not be shown as the pair's axis.
    pub determined: bool,
}

impl PairAxis {
    pub(crate) fn empty(a: LinkId, b: LinkId) -> Self {
        PairAxis {
            a,
            b,
            twist: Twist::ZERO,
            isa: Isa::Rest,
            primary: None,
            determined: true,
        }
    }

    /// The kind of relative motion ([`MotionKind::Undetermined`] when the inputs do not
    /// fix it).
    pub fn motion(&self) -> MotionKind {
        if self.determined {
            self.isa.kind()
        } else {
            MotionKind::Undetermined
        }
    }

    /// The pair's axis: the ISA of its twist, or the joint's own axis for a
    /// one-freedom pair at rest. `None` for a pair at rest with no such joint, and for
    /// an undetermined pair.
    pub fn axis(&self) -> Option<Isa> {
        if !self.determined {
            return None;
        }
        match (self.isa, self.primary) {
            (Isa::Rest, p) => p,
            (isa, _) => Some(isa),
        }
    }
}

/// A view of the axis table held in a [`Workspace`].
#[derive(Clone, Copy, Debug)]
pub struct AxisTable<'a> {
    n: usize,
    pairs: &'a [PairAxis],
}

impl<'a> AxisTable<'a> {
    /// Every pair, ordered (0,1), (0,2), ..., (1,2), ... by link index.
    pub fn pairs(&self) -> &'a [PairAxis] {
        self.pairs
    }

    /// The entry for the unordered pair {a, b}; its twist is that of the higher-index
    /// link relative to the lower one (use [`AxisTable::twist_between`] for a given order).
    pub fn axis_between(&self, a: LinkId, b: LinkId) -> &'a PairAxis {
        &self.pairs[pair_index(self.n, a, b)]
    }

    /// Twist of `b` relative to `a`, in that order.
    pub fn twist_between(&self, a: LinkId, b: LinkId) -> Twist {
        let p = self.axis_between(a, b);
        if p.a == a {
            p.twist
        } else {
            -p.twist
        }
    }
}

/// Fills the axis table of `ws` from the link twists of the last solved motion and
/// returns a view of it. No allocation.
///
/// # Panics
/// In debug builds, if no motion was solved for the current screws.
pub fn compute_axis_table<'w>(mech: &Mechanism, ws: &'w mut Workspace) -> AxisTable<'w> {
    let count = ws.pairs.len();
    fill_pairs(mech, ws, 0..count);
    AxisTable {
        n: mech.links().len(),
        pairs: &ws.pairs,
    }
}

/// Fills only the entries `pairs` (indices of [`crate::mechanism::pair_index`]; others
/// are skipped) of the axis table of `ws`: each the same value [`compute_axis_table`]
/// gives it, at O(1) per pair from the link twists relative to the ground. The other
/// entries keep what they held: a caller that reads them must fill them. No allocation.
pub fn compute_axis_pairs(mech: &Mechanism, ws: &mut Workspace, pairs: &[usize]) {
    let count = ws.pairs.len();
    fill_pairs(mech, ws, pairs.iter().copied().filter(|&i| i < count));
}

/// The entries `which` of the table from the last solved motion (see [`compute_axis_table`]).
fn fill_pairs(mech: &Mechanism, ws: &mut Workspace, which: impl Iterator<Item = usize>) {
    debug_assert!(ws.solved, "solve the velocities first");
    let scale = ws.scale;
    let unit = crate::isa::MotionScale {
        speed: 1.0,
        ..scale
    };
    // The largest link motion of each free direction (the scale of "no change").
    let n = mech.links().len();
    for d in 0..ws.free_dirs {
        ws.free_coef[d] = ws.free_twists[d * n..(d + 1) * n]
            .iter()
            .map(|t| scale.size_of(t))
            .fold(0.0, f64::max);
    }
    let Workspace {
        pairs,
        free_dirs,
        free_twists,
        free_coef,
        link_twists,
        screws,
        ..
    } = ws;
    let parts = Parts {
        free_dirs: *free_dirs,
        free_twists,
        free_coef,
        link_twists,
        screws,
        scale,
        unit,
        n,
    };
    for i in which {
        let (a, b) = (pairs[i].a, pairs[i].b);
        pairs[i] = parts.pair(mech, a, b);
    }
}

/// What one entry is computed from.
struct Parts<'w> {
    free_dirs: usize,
    free_twists: &'w [Twist],
    free_coef: &'w [f64],
    link_twists: &'w [Twist],
    screws: &'w [Twist],
    scale: crate::isa::MotionScale,
    unit: crate::isa::MotionScale,
    n: usize,
}

impl Parts<'_> {
    fn pair(&self, mech: &Mechanism, a: LinkId, b: LinkId) -> PairAxis {
        let n = self.n;
        let determined = (0..self.free_dirs).all(|d| {
            let (ta, tb) = (self.free_twists[d * n + a.0], self.free_twists[d * n + b.0]);
            self.scale.size_of(&(tb - ta)) <= 1e-7 * self.free_coef[d]
        });
        let twist = self.link_twists[b.0] - self.link_twists[a.0];
        PairAxis {
            a,
            b,
            twist,
            isa: Isa::of(&twist, &self.scale),
            primary: mech.joint_between(a, b).map(|j| {
                let joint = mech.joint(j);
                Isa::of(&self.screws[joint.first_freedom], &self.unit)
            }),
            determined,
        }
    }
}

/// The entry of pair {a, b} (a < b) as [`compute_axis_table`] fills it, computed without
/// storing it, after a [`compute_axis_table`] or [`compute_axis_pairs`] of the current
/// motion (which set the free directions' scales).
pub(crate) fn pair_axis(mech: &Mechanism, ws: &Workspace, a: LinkId, b: LinkId) -> PairAxis {
    let scale = ws.scale;
    Parts {
        free_dirs: ws.free_dirs,
        free_twists: &ws.free_twists,
        free_coef: &ws.free_coef,
        link_twists: &ws.link_twists,
        screws: &ws.screws,
        scale,
        unit: crate::isa::MotionScale {
            speed: 1.0,
            ..scale
        },
        n: mech.links().len(),
    }
    .pair(mech, a, b)
}

/// The table last computed in `ws` (see [`compute_axis_table`]).
pub fn axis_table<'w>(mech: &Mechanism, ws: &'w Workspace) -> AxisTable<'w> {
    AxisTable {
        n: mech.links().len(),
        pairs: &ws.pairs,
    }
}

//! The ISA of every unordered link pair at one instant: `n(n-1)/2` entries, computed
//! from the link twists of one velocity solve (not one solve per pair): the link twists
//! relative to the ground once, then O(1) per pair, so [`compute_axis_pairs`] fills
//! only the pairs asked for.

use crate::isa::Isa;
use crate::mechanism::{pair_index, LinkId, Mechanism};
use crate::screw::Twist;
use crate::workspace::Workspace;

pub use crate::isa::PairAxis;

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
    prepare(mech, ws);
    let n = mech.links().len();
    let (parts, pairs) = Parts::split(ws, n);
    // In table order, the pairs joined by a one-freedom joint met in the same order
    // (`Mechanism::pair_joints` is sorted by pair index): no search per pair.
    let pair_joints = mech.pair_joints();
    let mut next = 0;
    let mut k = 0;
    for a in 0..n {
        for b in a + 1..n {
            let primary = match pair_joints.get(next) {
                Some(&(p, j)) if p == k => {
                    next += 1;
                    Some(parts.primary(mech, j))
                }
                _ => None,
            };
            parts.write(&mut pairs[k], LinkId(a), LinkId(b), primary);
            k += 1;
        }
    }
    AxisTable {
        n,
        pairs: &ws.pairs,
    }
}

/// Fills only the entries `pairs` (indices of [`crate::mechanism::pair_index`]; others
/// are skipped) of the axis table of `ws`: each the same value [`compute_axis_table`]
/// gives it, at O(1) per pair from the link twists relative to the ground. The other
/// entries keep what they held: a caller that reads them must fill them. No allocation.
pub fn compute_axis_pairs(mech: &Mechanism, ws: &mut Workspace, pairs: &[usize]) {
    prepare(mech, ws);
    let n = mech.links().len();
    let (parts, table) = Parts::split(ws, n);
    let count = table.len();
    for &i in pairs.iter().filter(|&&i| i < count) {
        let (a, b) = (table[i].a, table[i].b);
        table[i] = parts.pair(mech, a, b);
    }
}

/// The scale of "no change" of each free direction: its largest link motion.
fn prepare(mech: &Mechanism, ws: &mut Workspace) {
    debug_assert!(ws.solved, "solve the velocities first");
    let scale = ws.scale;
    let n = mech.links().len();
    for d in 0..ws.free_dirs {
        ws.free_coef[d] = ws.free_twists[d * n..(d + 1) * n]
            .iter()
            .map(|t| scale.size_of(t))
            .fold(0.0, f64::max);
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

impl<'w> Parts<'w> {
    /// The parts of `ws` (after [`prepare`]) and its table, borrowed apart.
    fn split(ws: &'w mut Workspace, n: usize) -> (Parts<'w>, &'w mut [PairAxis]) {
        let scale = ws.scale;
        let Workspace {
            pairs,
            free_dirs,
            free_twists,
            free_coef,
            link_twists,
            screws,
            ..
        } = ws;
        (
            Parts {
                free_dirs: *free_dirs,
                free_twists,
                free_coef,
                link_twists,
                screws,
                scale,
                unit: crate::isa::MotionScale {
                    speed: 1.0,
                    ..scale
                },
                n,
            },
            pairs,
        )
    }

    /// The axis of one-freedom joint `j` (unit rate): a pair's primary axis.
    #[inline]
    fn primary(&self, mech: &Mechanism, j: crate::mechanism::JointId) -> Isa {
        Isa::of(&self.screws[mech.joint(j).first_freedom], &self.unit)
    }

    fn pair(&self, mech: &Mechanism, a: LinkId, b: LinkId) -> PairAxis {
        let primary = mech.joint_between(a, b).map(|j| self.primary(mech, j));
        self.pair_with(a, b, primary)
    }

    #[inline]
    fn pair_with(&self, a: LinkId, b: LinkId, primary: Option<Isa>) -> PairAxis {
        let mut out = PairAxis::empty(a, b);
        self.write(&mut out, a, b, primary);
        out
    }

    /// Writes the entry of (a, b) into `out` field by field (the twist kept in
    /// registers: building the entry and copying it stalled on the copy).
    #[inline(always)]
    fn write(&self, out: &mut PairAxis, a: LinkId, b: LinkId, primary: Option<Isa>) {
        let n = self.n;
        let determined = (0..self.free_dirs).all(|d| {
            let (ta, tb) = (self.free_twists[d * n + a.0], self.free_twists[d * n + b.0]);
            self.scale.size_of(&(tb - ta)) <= 1e-7 * self.free_coef[d]
        });
        let twist = self.link_twists[b.0] - self.link_twists[a.0];
        out.a = a;
        out.b = b;
        out.isa = Isa::of(&twist, &self.scale);
        out.twist = twist;
        out.primary = primary;
        out.determined = determined;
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

//! The thesis's geometric method: every secondary ISA from the joints alone, by the
//! theorem of three axes, with no velocity magnitudes and no loop-closure null space
//! (thesis ch. 3-7; DESIGN.md; fixtures/METHOD_*.md).
//!
//! For three links `^iV^k = ^iV^j + ^jV^k` (eq. 7.95). If `^iV^j` lies in the known
//! space `K(i,j)` (a joint's screw system, or an axis already found) and `^jV^k` in
//! `K(j,k)`, then `^iV^k` lies in `K(i,j) + K(j,k)`; the Klein annihilators of those sums
//! are linear equations on `^iS^k`, and intersecting them over the intermediates j fixes
//! the axis once the intersection is one-dimensional ([`annihilator`]; the propagation lives in `propagate.rs`).
//! Planar linkages give Aronhold–Kennedy (the centre lies on the line of two known
//! centres, 3.2), spherical ones the plane of two known axes (4.1), y_u and Schönflies the
//! line plus the pitch equation (5.4, 6.4), spatial ones the intersection of screw
//! systems (7.1).
//!
//! [`locate_axes`] runs the thesis's stages in order:
//! 1. **primary** (mark -1): the joints' screw systems;
//! 2. **direct** (mark -2): propagation to a fixed point using only joint systems and
//!    axes already found;
//! 3. **coupled** (`coupled.rs`): open Kennedy lines used as inputs too — the linear form
//!    of the Schönflies five-bars' simultaneous system;
//! 4. **parameter process** ([`parameter`]): for planar and spherical indeterminate
//!    linkages, one open axis on a known line/plane with parameter lambda (mark 0), a
//!    polynomial condition at an over-determined pair, root choice, completion (marks
//!    1, 2, ... are the levels of the continued propagation);
//! 5. whatever is still open is **unresolved** (e.g. spatial linkages whose intersections
//!    stay larger than one screw).
//!
//! ```
//! use axode_core::{fixture::Fixture, kennedy::{locate_axes, AxisClass}};
//! // The built-in demo of the CLI (config/demo_fourbar.json).
//! let text = include_str!("../../../../config/demo_fourbar.json");
//! let fx = Fixture::parse(text, "demo")?;
//! let inst = fx.instantiate()?;
//! let table = locate_axes(&inst.mechanism, &inst.workspace)?;
//! let id = |n: &str| inst.mechanism.link_id(n).unwrap();
//! // The coupler's instant centre relative to the ground: direct Kennedy (via crank, rocker).
//! let p = table.pair(id("ground"), id("coupler"));
//! assert_eq!(p.class, AxisClass::Direct);
//! assert_eq!(p.via, [id("crank"), id("rocker")]);
//! assert!(table.is_complete());
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

pub mod annihilator;
mod coupled;
pub mod frame;
pub mod parameter;
pub mod poly;
mod propagate;
pub mod report;

use crate::isa::{Isa, MotionScale};
use crate::math::{Real, Vec3};
use crate::mechanism::{pair_index, JointId, LinkId, Mechanism};
use crate::screw::Twist;
use crate::workspace::Workspace;
use annihilator::Subspace;
use frame::{Frame, Vec6};
pub use parameter::{ParameterProcess, RejectedRoot, Rejection, Seed};
use propagate::{Inputs, State};
use serde::Serialize;

/// How a pair's axis was found (the thesis's classification).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum AxisClass {
    /// The pair is joined by a joint, or its axis follows from a rate coupling of two
    /// joints on a common link (a gear mesh) (thesis mark -1).
    Primary,
    /// Direct Aronhold–Kennedy from primary and earlier direct axes (the fixtures'
    /// "secondary"; mark -2 here).
    Direct,
    /// Found only by the coupled system or a parameter process (marks 0, 1, 2, ...).
    Indeterminate,
    /// Not determined by the geometric method.
    Unresolved,
}

/// An axis located from the geometry (no rate: the engine knows no magnitudes).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum KennedyAxis {
    /// A finite axis: unit `direction`, `point` the foot of the perpendicular from the
    /// origin, `pitch` (None when only the line is known, e.g. a cylindrical pair whose
    /// pitch the triangles do not fix).
    Screw {
        /// Unit direction (sign normalised: first clearly non-zero component positive).
        direction: Vec3,
        /// Foot of the perpendicular from the origin.
        point: Vec3,
        /// Translation per radian, if known.
        pitch: Option<Real>,
    },
    /// A pure translation (axis at infinity, infinite pitch) along `direction`.
    Translation {
        /// Unit direction.
        direction: Vec3,
    },
}

impl KennedyAxis {
    /// Unit direction.
    pub fn direction(&self) -> Vec3 {
        match *self {
            KennedyAxis::Screw { direction, .. } | KennedyAxis::Translation { direction } => {
                direction
            }
        }
    }

    /// The unit screw `[d; r x d + h d]` (`[0; d]` for a translation; pitch 0 if unknown).
    pub fn unit_screw(&self) -> Twist {
        match *self {
            KennedyAxis::Screw {
                direction,
                point,
                pitch,
            } => Twist::new(
                direction,
                point.cross(&direction) + direction * pitch.unwrap_or(0.0),
            ),
            KennedyAxis::Translation { direction } => Twist::new(Vec3::zeros(), direction),
        }
    }
}

/// The engine's result for one unordered pair (a < b by link index).
#[derive(Clone, Debug, PartialEq)]
pub struct KennedyPair {
    /// First link.
    pub a: LinkId,
    /// Second link.
    pub b: LinkId,
    /// How the axis was found.
    pub class: AxisClass,
    /// The thesis's mark: -1 primary, -2 direct, 0/1/2... levels of the coupled or
    /// parameter process; None when unresolved.
    pub mark: Option<i32>,
    /// The axis, when fixed (None for unresolved pairs and pairs at rest).
    pub axis: Option<KennedyAxis>,
    /// The triangles left no room for a motion: the pair is at rest at this instant.
    pub at_rest: bool,
    /// Dimension of the final container (1 when the axis is fixed).
    pub container_dim: usize,
    /// The pair's joint (primary pairs).
    pub joint: Option<JointId>,
    /// Intermediate links of the triangles that narrowed the container, in order.
    pub via: Vec<LinkId>,
    /// The parameter process that seeded or fixed it (index into
    /// [`KennedyTable::processes`]).
    pub process: Option<usize>,
    /// The rate coupling that fixed a primary axis without a joint (index into
    /// [`Mechanism::couplings`]): two gears, or a mimic joint, on a common link.
    pub coupling: Option<usize>,
}

/// Every pair's axis from the geometry, with the certificates.
#[derive(Clone, Debug, PartialEq)]
pub struct KennedyTable {
    n: usize,
    /// Every pair, ordered (0,1), (0,2), ..., (1,2), ... by link index.
    pub pairs: Vec<KennedyPair>,
    /// The parameter processes run, in order.
    pub processes: Vec<ParameterProcess>,
    /// Dimension of the span of the joint screws (3: planar/spherical/y_u, 4: Schönflies).
    pub subalgebra_dim: usize,
    /// Triangles that contradict a fixed axis; each makes its pair "at rest" (its twist
    /// lies in the axis and in a container that misses it, so it is zero).
    pub violations: usize,
    /// The dimensionless frame used for rank decisions.
    pub frame: Frame,
}

impl KennedyTable {
    /// The entry of the unordered pair {a, b}.
    ///
    /// # Panics
    /// If `a == b` or a link is out of range.
    pub fn pair(&self, a: LinkId, b: LinkId) -> &KennedyPair {
        &self.pairs[pair_index(self.n, a, b)]
    }

    /// Pairs without a joint whose axis is still open.
    pub fn unresolved(&self) -> Vec<(LinkId, LinkId)> {
        self.pairs
            .iter()
            .filter(|p| p.class == AxisClass::Unresolved)
            .map(|p| (p.a, p.b))
            .collect()
    }

    /// True when every pair is fixed (or at rest).
    pub fn is_complete(&self) -> bool {
        self.pairs.iter().all(|p| p.class != AxisClass::Unresolved)
    }

    /// Number of links.
    pub fn links(&self) -> usize {
        self.n
    }
}

/// Errors of [`locate_axes`]; each names the offending item.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum KennedyError {
    /// The screws of a joint were never set.
    #[error("joint `{joint}` has no screws set for this instant")]
    ScrewsNotSet {
        /// The joint.
        joint: String,
    },
    /// A joint screw is not finite.
    #[error("joint `{joint}` screw {index} has a non-finite component")]
    NonFiniteScrew {
        /// The joint.
        joint: String,
        /// Which of its screws.
        index: usize,
    },
    /// The mechanism has more links than the engine accepts ([`check_size`]).
    #[error(
        "{links} links exceed the geometric engine's limit of {limit} links (its work grows \
         as the cube of the link count; it would need about {} MB)",
        bytes / 1_000_000
    )]
    TooManyLinks {
        /// The mechanism's links.
        links: usize,
        /// The limit ([`Options::max_links`]).
        limit: usize,
        /// The memory the engine's state would take ([`estimate_bytes`]).
        bytes: usize,
    },
}

/// Choices the thesis leaves to the analyst.
#[derive(Clone, Debug, PartialEq)]
pub struct Options {
    /// Seeds to try first in the parameter process (the thesis's selected centres,
    /// e.g. O62 then O72 in the single flyer); the engine falls back to its own order.
    pub seeds: Vec<Seed>,
    /// Most links accepted ([`MAX_LINKS`] by default; see [`check_size`]).
    pub max_links: usize,
    /// Threads the propagation may use on a big mechanism (from about 70 links); 0 (the
    /// default) takes the machine's parallelism, at most 8. The result does not depend on
    /// it: every sweep reads only the previous sweep's state.
    pub threads: usize,
}

impl Default for Options {
    fn default() -> Self {
        Options {
            seeds: Vec::new(),
            max_links: MAX_LINKS,
            threads: 0,
        }
    }
}

/// Most links [`locate_axes`] accepts by default. The engine keeps a container (a 6x6
/// basis) and a certificate for each of the `n (n - 1) / 2` pairs and a compact copy of
/// the containers for both orders of each pair (`n^2` entries); a sweep visits the
/// triangles with a side changed by the previous one, and the final consistency check
/// every triangle once (`n^3 / 6`). At 200 links that is 19,900 pairs (some 14 MB) and
/// 1.3 million triangles; a 3,000-link ring would take 4.5 million pairs (about 3 GB)
/// and minutes. Mechanisms with more links are refused with
/// [`KennedyError::TooManyLinks`] before anything is allocated;
/// [`Options::max_links`] raises the limit.
pub const MAX_LINKS: usize = 200;

/// Bytes the engine's working state takes for `links` links (the per-pair state, about
/// 0.5 KB a pair, and the `n^2` compact sides, before the parameter processes' copies);
/// saturates instead of overflowing.
pub fn estimate_bytes(links: usize) -> usize {
    let pairs = links.saturating_mul(links.saturating_sub(1)) / 2;
    pairs
        .saturating_mul(
            std::mem::size_of::<propagate::PairState>() + std::mem::size_of::<KennedyPair>(),
        )
        .saturating_add(
            links
                .saturating_mul(links)
                .saturating_mul(propagate::SIDE_BYTES),
        )
}

/// The check [`locate_axes_with`] makes first: refuses a mechanism of more than
/// `max_links` links ([`MAX_LINKS`] for [`locate_axes`]) with
/// [`KennedyError::TooManyLinks`], before allocating anything. A caller that runs the
/// engine once per model (the node's analyzer) can call it up front to report the
/// refusal once.
pub fn check_size(mech: &Mechanism, max_links: usize) -> Result<(), KennedyError> {
    let links = mech.links().len();
    if links > max_links {
        return Err(KennedyError::TooManyLinks {
            links,
            limit: max_links,
            bytes: estimate_bytes(links),
        });
    }
    Ok(())
}

/// Locates and classifies the axis of every link pair from the joint screws in `ws`
/// (set with [`Workspace::set_joint_screws`]); reads nothing else of the workspace
/// (no rates, no null space). Allocates the table and its working state.
pub fn locate_axes(mech: &Mechanism, ws: &Workspace) -> Result<KennedyTable, KennedyError> {
    locate_axes_with(mech, ws, &Options::default())
}

/// [`locate_axes`] with explicit [`Options`].
pub fn locate_axes_with(
    mech: &Mechanism,
    ws: &Workspace,
    options: &Options,
) -> Result<KennedyTable, KennedyError> {
    check_size(mech, options.max_links)?;
    if let Some(j) = ws.unset_joint() {
        return Err(KennedyError::ScrewsNotSet {
            joint: mech.joint(j).name.clone(),
        });
    }
    for (j, joint) in mech.joints().iter().enumerate() {
        if let Some(index) = ws
            .joint_screws(mech, JointId(j))
            .iter()
            .position(|s| !s.is_finite())
        {
            return Err(KennedyError::NonFiniteScrew {
                joint: joint.name.clone(),
                index,
            });
        }
    }
    let all: Vec<Twist> = (0..mech.joints().len())
        .flat_map(|j| ws.joint_screws(mech, JointId(j)).iter().copied())
        .collect();
    let frame = Frame::of_screws(all.iter());
    let units: Vec<Vec6> = all.iter().map(|s| frame.to_unit(s)).collect();
    let mut g = Subspace::span(&[]);
    for chunk in units.chunks(6) {
        g = g.sum(&Subspace::span(chunk));
    }

    let mut state = State::init(mech, ws, &frame, &g, options.threads);
    state.run(Inputs::Known, AxisClass::Direct, Some(-2), 0, None);
    if state.open() > 0 {
        coupled::run(&mut state);
    }
    let mut processes = Vec::new();
    while state.open() > 0 {
        match parameter::resolve(&state, &g, processes.len(), &options.seeds) {
            Some((s, p)) => {
                state = s;
                processes.push(p);
            }
            None => break,
        }
    }
    let violations = state.mark_rest();

    let pairs = state
        .pairs
        .iter()
        .map(|s| {
            let axis = if s.rest && s.joint.is_none() {
                None
            } else if s.space.dim() == 1 {
                axis_of(&frame, &s.space.vector(0))
            } else {
                s.space.common_axis().and_then(|x| {
                    axis_of(&frame, &x).map(|a| match a {
                        KennedyAxis::Screw {
                            direction, point, ..
                        } => KennedyAxis::Screw {
                            direction,
                            point,
                            pitch: None,
                        },
                        t => t,
                    })
                })
            };
            let class = if s.joint.is_none() && s.coupling.is_none() && !s.fixed() {
                AxisClass::Unresolved
            } else {
                s.class
            };
            KennedyPair {
                a: s.a,
                b: s.b,
                class,
                mark: if class == AxisClass::Unresolved {
                    None
                } else {
                    s.mark
                },
                axis,
                at_rest: s.rest,
                container_dim: s.space.dim(),
                joint: s.joint,
                via: s.via.clone(),
                process: s.process,
                coupling: s.coupling,
            }
        })
        .collect();
    Ok(KennedyTable {
        n: mech.links().len(),
        pairs,
        processes,
        subalgebra_dim: g.dim(),
        violations,
        frame,
    })
}

/// The axis of the one-dimensional container spanned by `x` (dimensionless).
fn axis_of(frame: &Frame, x: &Vec6) -> Option<KennedyAxis> {
    let t = frame.to_twist(x);
    let scale = MotionScale {
        length: frame.length,
        centre: frame.centre,
        speed: 0.0,
        rel: MotionScale::DEFAULT_REL,
    };
    let scale = MotionScale {
        speed: scale.size_of(&t),
        ..scale
    };
    let orient = |d: Vec3| {
        let first = d.iter().copied().find(|c| c.abs() > 1e-9).unwrap_or(1.0);
        if first < 0.0 {
            -d
        } else {
            d
        }
    };
    match Isa::of(&t, &scale) {
        Isa::Screw {
            direction,
            point,
            pitch,
            ..
        } => Some(KennedyAxis::Screw {
            direction: orient(direction),
            point,
            pitch: Some(pitch),
        }),
        Isa::Translation { direction, .. } => Some(KennedyAxis::Translation {
            direction: orient(direction),
        }),
        Isa::Rest => None,
    }
}

#[cfg(test)]
mod limit_tests {
    use super::*;
    use crate::joint::JointKind;
    use crate::mechanism::MechanismBuilder;

    fn ring(n: usize) -> Mechanism {
        let mut b = MechanismBuilder::new("ring");
        for i in 0..n {
            b.link(i.to_string());
        }
        for i in 0..n {
            b.joint(
                format!("J{i}"),
                JointKind::Revolute,
                i.to_string(),
                ((i + 1) % n).to_string(),
            );
        }
        b.build().unwrap()
    }

    /// A 3,000-link ring allocated 3 GB; above the limit it is refused before anything
    /// is allocated (its screws are not even set), naming the limit.
    #[test]
    fn a_mechanism_above_the_link_limit_is_refused_before_allocating() {
        let big = ring(3_000);
        let ws = Workspace::new(&ring(4));
        match locate_axes(&big, &ws) {
            Err(KennedyError::TooManyLinks {
                links,
                limit,
                bytes,
            }) => {
                assert_eq!((links, limit), (3_000, MAX_LINKS));
                assert!(bytes > 1_000_000_000, "{bytes}");
            }
            other => panic!("{other:?}"),
        }
        assert!(check_size(&big, 3_000).is_ok());
        assert!(check_size(&ring(MAX_LINKS), MAX_LINKS).is_ok());
        assert_eq!(estimate_bytes(usize::MAX), usize::MAX);
    }
}

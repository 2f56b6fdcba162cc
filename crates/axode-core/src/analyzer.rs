//! The pipeline, free of ROS: joint positions (and rates) in, a [`Snapshot`] of every
//! selected pair's screw axis out, in the chosen base frame.
//!
//! ```text
//! ingest(names, positions, velocities)   validate, merge into the measured state
//! compute() -> &Snapshot                 position closure (warm start) -> joint screws
//!                                        -> velocity analysis -> axis table
//!                                        -> classes (geometric engine, once per model)
//!                                        -> the Snapshot, in the base frame
//! ```
//!
//! [`Analyzer::ingest`] validates one input and merges it into the measured state
//! (partial inputs are normal: unknown names are ignored and reported, joints not named
//! keep their last value). [`Analyzer::compute`] solves the instant from every measured
//! joint and builds the [`Snapshot`] once: every output of the node (axis array, twists,
//! markers, iceoryx2 frame) and of the command line reads it, so nothing else converts
//! frames or recomputes an axis. The rates are the measured rates of the first
//! `mobility` measured joints, or a unit rate of them when the input had no velocities.
//! Ingesting is cheap, so a burst is coalesced by ingesting all of it and computing once.
//!
//! ```
//! use axode_core::analyzer::{Analyzer, PairSelection};
//! use axode_core::isa::MotionKind;
//! let urdf = include_str!("../../../urdf/fourbar.urdf");
//! let model = axode_core::urdf::load_str(urdf, "fourbar.urdf", None)?;
//! let mut analyzer = Analyzer::new(model, "", &PairSelection::Ground)?;
//! analyzer.ingest(&["crank_joint"], &[0.3], &[2.0])?;
//! let snap = analyzer.compute()?;
//! assert_eq!((snap.mobility, snap.base_frame.as_str()), (1, "ground"));
//! let coupler = snap.pairs.iter().find(|p| p.pair.b_name == "coupler").unwrap();
//! // A planar linkage: the coupler turns about its instant centre relative to the ground.
//! assert_eq!(coupler.axis.motion(), MotionKind::Screw);
//! assert!(snap.planar && coupler.axis.twist.w.z.abs() > 0.0);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
//!
//! Model and data (Pinocchio's split): the [`KinematicModel`] never changes; the
//! position solver, the [`Workspace`] and the snapshot are allocated once per model (and
//! per selection), so the steady state does not allocate.

use crate::axis_table::{axis_table, compute_axis_pairs, compute_axis_table, AxisTable, PairAxis};
use crate::isa::{Isa, MotionScale};
use crate::joint::JointKind;
use crate::kennedy::AxisClass;
use crate::kinematics::{rotation_vector, KinematicModel};
use crate::math::{Iso3, Real, Vec3};
use crate::mechanism::{pair_index, LinkId, Mechanism};
use crate::position::{ClosureGap, PositionError, PositionSolver, SolverOptions};
use crate::screw::Twist;
use crate::velocity::{self, Input, VelocityError};
use crate::workspace::Workspace;

/// Which pairs are analysed into the [`Snapshot`].
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum PairSelection {
    /// Every pair of the (non-dummy) links.
    All,
    /// Every link relative to the base (ground) link.
    Ground,
    /// These `(a, b)` pairs: the motion of b relative to a.
    Explicit(Vec<(String, String)>),
}

/// A selected pair: the motion of `b` relative to `a` (Mechanism links).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct SelectedPair {
    /// Reference link.
    pub a: LinkId,
    /// Moving link.
    pub b: LinkId,
    /// Names as given.
    pub a_name: String,
    /// Names as given.
    pub b_name: String,
}

impl SelectedPair {
    /// `a/b`.
    pub fn label(&self) -> String {
        format!("{}/{}", self.a_name, self.b_name)
    }
}

/// Why an input was rejected (nothing of it is used).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum Rejected {
    /// `position` is not as long as `name`.
    #[error("{names} names but {positions} positions")]
    PositionLength {
        /// Names.
        names: usize,
        /// Positions.
        positions: usize,
    },
    /// `velocity` is neither empty nor as long as `name`.
    #[error("{names} names but {velocities} velocities")]
    VelocityLength {
        /// Names.
        names: usize,
        /// Velocities.
        velocities: usize,
    },
    /// A NaN or infinite value.
    #[error("non-finite {what} of joint `{joint}`")]
    NonFinite {
        /// position or velocity.
        what: &'static str,
        /// The joint.
        joint: String,
    },
    /// A name given twice.
    #[error("joint `{0}` appears twice")]
    Duplicate(String),
}

/// What [`Analyzer::ingest`] did with an accepted input.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Ingested {
    /// Joints of the model whose position was updated.
    pub used: usize,
    /// Names that are not one-coordinate joints of the model (ignored).
    pub unknown: Vec<String>,
}

/// Why no snapshot could be computed (the last good one is kept).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum ComputeError {
    /// No joint position has been received yet.
    #[error("no joint position received yet")]
    NoInput,
    /// The position closure failed.
    #[error(transparent)]
    Position(#[from] PositionError),
    /// The velocity analysis failed.
    #[error(transparent)]
    Velocity(#[from] VelocityError),
    /// The measured joints contradict each other: no closed configuration comes within
    /// the refusal distance of all of them. Nothing of the input is kept.
    #[error("the measured joints do not fit one closed configuration: `{worst}` is {distance:.3e} {unit} from the nearest one (refused above {limit:.1e}; joints off: {})", joints.join(", "))]
    InconsistentInput {
        /// The joint farthest from the closed configuration.
        worst: String,
        /// Its distance (rad, or m for a length).
        distance: Real,
        /// `rad` or `m`.
        unit: &'static str,
        /// The refusal threshold (dimensionless: rad, lengths relative to the model's size).
        limit: Real,
        /// Every measured joint off by more than the warning threshold.
        joints: Vec<String>,
    },
}

/// Why a rate given by name was refused ([`Analyzer::set_rates`]).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum RateError {
    /// No such joint.
    #[error("no joint `{joint}` for a rate")]
    UnknownJoint {
        /// The name.
        joint: String,
    },
    /// A freedom suffix the joint does not have.
    #[error("`{name}`: no such freedom (use joint/0, joint/1, joint/2 or joint/x, /y, /z)")]
    UnknownFreedom {
        /// The name as given.
        name: String,
    },
    /// A multi-freedom joint named without its freedom.
    #[error("joint `{joint}` has {dof} freedoms: give each as `{joint}/0` .. (or /x, /y, /z)")]
    NeedsFreedom {
        /// The joint.
        joint: String,
        /// Its freedoms.
        dof: usize,
    },
    /// A NaN or infinite rate.
    #[error("the rate of `{joint}` is not finite")]
    NonFinite {
        /// The name.
        joint: String,
    },
}

/// The tolerances of the pipeline, each relative to the mechanism's size `L` where it
/// is a length (a metre-size robot rounded to micrometres passes the defaults).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Tolerances {
    /// Loop closure: a configuration is closed when its stacked closure error (rad,
    /// lengths / L) is at most this. Loops that cannot close exactly (CAD-rounded,
    /// over-constrained geometry) close to their least-squares minimum if it is within.
    pub closure: Real,
    /// Numerical rank of the constraint matrix: pivots at most this, relative to the
    /// largest, count as zero.
    pub rank: Real,
    /// Measured joints farther than this (rad, lengths / L) from the closed configuration
    /// are projected onto it; nearer ones are taken as they are.
    pub consistent: Real,
    /// A projection distance above this gives a warning.
    pub warn: Real,
    /// A projection distance above this refuses the input.
    pub refuse: Real,
}

impl Default for Tolerances {
    fn default() -> Self {
        Tolerances {
            closure: 1e-5,
            rank: 1e-5,
            consistent: 1e-9,
            warn: 1e-3,
            refuse: 5e-2,
        }
    }
}

/// The scalar results of a successful [`Analyzer::compute`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Computed {
    /// Mobility at this instant.
    pub mobility: usize,
    /// Rates are for unit input rates (no measured velocities, or they could not be used).
    pub unit_rate: bool,
    /// Position residual.
    pub residual: Real,
}

/// Errors of building an analyzer or changing its selection.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum SetupError {
    /// base_frame is not a link.
    #[error("base_frame `{0}` is not a link of the URDF")]
    BaseFrame(String),
    /// A pair names an unknown link.
    #[error("pair `{pair}`: `{link}` is not a link of the URDF")]
    UnknownLink {
        /// The pair.
        pair: String,
        /// The link.
        link: String,
    },
    /// Both links of a pair are one rigid body.
    #[error("pair `{0}`: both links are one rigid body (joined by fixed joints)")]
    SameBody(String),
    /// The mechanism has more links than an analyzer takes.
    #[error("the mechanism has {links} links; the analysis takes at most {max} (its tables grow as the square of the links)")]
    TooBig {
        /// Links of the mechanism (bodies, after merging fixed joints).
        links: usize,
        /// [`MAX_LINKS`].
        max: usize,
    },
}

/// Most links (rigid bodies) an [`Analyzer`] takes: 1,000 links are 499,500 pairs, whose
/// tables take about 100 MB; a 10,000-link model would need over 10 GB, so it is refused
/// by name rather than left to exhaust the memory. The frames have the same limit
/// (`axode_msg::frame::MAX_LINKS`).
pub const MAX_LINKS: usize = 1000;

/// One selected pair at one instant, in the base frame.
#[derive(Clone, Debug, PartialEq)]
pub struct PairSnapshot {
    /// The pair and its names.
    pub pair: SelectedPair,
    /// The motion of `pair.b` relative to `pair.a`: twist (referred to the base frame's
    /// origin), ISA and, for a one-freedom joint, the joint's axis, all in the base frame.
    pub axis: PairAxis,
    /// The class of the axis by the geometric engine (thesis method).
    pub class: AxisClass,
}

/// One instant, built once per [`Analyzer::compute`] in the base frame: what every output
/// shows. Refilled in place (no allocation once sized for the model and the selection).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Snapshot {
    /// The mechanism's name.
    pub mechanism: String,
    /// The base frame (a URDF link) every vector is expressed in.
    pub base_frame: String,
    /// Mobility at this instant.
    pub mobility: usize,
    /// Rates are for unit input rates.
    pub unit_rate: bool,
    /// Position closure residual.
    pub residual: Real,
    /// One position per Mechanism freedom: each joint's configuration, the rotation
    /// vector of a spherical joint, 0 for a virtual helical pair.
    pub joint_positions: Vec<Real>,
    /// The solved rate of every Mechanism freedom.
    pub joint_rates: Vec<Real>,
    /// Every selected pair, in selection order.
    pub pairs: Vec<PairSnapshot>,
    /// The origin of (the URDF link of) every Mechanism link, in the base frame.
    pub link_origins: Vec<Vec3>,
    /// Every finite axis of the instant is parallel and pitch-free (a planar instant).
    pub planar: bool,
    /// The mechanism's size (m): the scale of lengths and of "zero".
    pub length: Real,
    /// The joints whose measured values drove the position solve (as many independent
    /// ones as the mobility allows, most recent first).
    pub drivers: Vec<String>,
    /// How far the measured joints were from the closed configuration reported (rad,
    /// lengths / L): 0 when they fit, the least-squares distance when over-given joints
    /// disagreed and were projected onto the closure.
    pub projection: Real,
    /// The joint at that distance (empty when `projection` is 0).
    pub projection_joint: String,
    /// Relative least-squares residual of measured rates that over-determine the motion.
    pub rate_residual: Real,
    /// Directions of motion the inputs leave free (idle freedoms); pairs they move are
    /// reported undetermined.
    pub free_directions: usize,
    /// Links that spin idly about the line of their two spherical joints (S-S rods), one
    /// entry per spinning group (`leg1_lower+leg1_upper`: an S-P-S leg spinning whole).
    pub idle_spins: Vec<String>,
    /// Ratio of the smallest kept to the largest dropped pivot of the rank decision
    /// (infinite when none dropped): below about 100 the instant is near a singularity.
    pub rank_margin: Real,
}

impl Snapshot {
    /// The scalar results.
    pub fn computed(&self) -> Computed {
        Computed {
            mobility: self.mobility,
            unit_rate: self.unit_rate,
            residual: self.residual,
        }
    }
}

/// The pipeline of one model: measured state, solver, data and the last [`Snapshot`].
#[derive(Debug)]
pub struct Analyzer {
    model: KinematicModel,
    solver: PositionSolver,
    ws: Workspace,
    base_link: usize,
    base_frame: String,
    pairs: Vec<SelectedPair>,
    /// Pair indices of the selected pairs (distinct links), and whether they are all.
    pair_indices: Vec<usize>,
    all_pairs: bool,
    /// Compute only the selected pairs ([`Analyzer::set_selected_pairs_only`]), and
    /// whether the table of the last instant is so partial.
    selected_only: bool,
    table_partial: bool,
    /// Measured joints, in first-seen order (see [`Analyzer::ingest`] for the rule).
    measured: Vec<Measured>,
    /// Model joint -> its entry in `measured`.
    slot: Vec<Option<usize>>,
    /// Model joint -> the ingest that last named it (duplicate check in O(1)).
    seen: Vec<u64>,
    ingests: u64,
    order: u64,
    had_velocity: bool,
    tol: Tolerances,
    /// Candidate drivers (indices into `measured`), in preference order.
    candidates: Vec<usize>,
    /// Chosen drivers (indices into `measured`).
    drivers: Vec<usize>,
    /// Orthonormal basis of the drivers' null-space rows (mobility each).
    basis: Vec<Real>,
    given: Vec<(usize, Real)>,
    inputs: Vec<Input>,
    /// Rates given per freedom that replace the measured ones ([`Analyzer::set_rates`]).
    rate_override: Vec<Input>,
    /// Least-squares projection buffers: measured rows x drivers, and the normal system.
    jac: Vec<Real>,
    err: Vec<Real>,
    normal: Vec<Real>,
    /// The links found to spin idly, for the count of free directions they were found
    /// at (found again only when that count changes: it allocates).
    idle: Option<(usize, Vec<Vec<LinkId>>)>,
    /// Closure residual of the last solve.
    residual: Real,
    /// Relative residual of the last measured rates.
    rate_residual: Real,
    /// Projection distance of the last instant and the measured joint at it.
    projection: Real,
    projection_joint: Option<usize>,
    computed: Option<Computed>,
    nominal_mobility: Option<usize>,
    body_link: Vec<usize>,
    /// The twist of every link relative to the ground in the base frame at the last
    /// computed instant: a pair's twist in the base frame is the difference of two.
    base_twists: Vec<Twist>,
    snapshot: Snapshot,
    /// The class of every pair (pair index order) from the geometric engine, found once
    /// per model at the first computed instant: at once, or on a worker thread
    /// ([`Analyzer::set_background_classes`]; it allocates and grows as a power of the
    /// links, so a node does not run it on its update path).
    classes: Classes,
    background: bool,
    /// A finished worker's classes wait ([`Analyzer::hold_classes`]).
    hold: bool,
    /// Why the geometric engine failed, until [`Analyzer::take_warning`].
    warning: Option<String>,
}

/// The geometric engine's classes of a model: not yet asked for, being found on a worker
/// thread, or found.
#[derive(Debug)]
enum Classes {
    NotYet,
    Pending(std::sync::mpsc::Receiver<(Vec<AxisClass>, Option<String>)>),
    Ready(Vec<AxisClass>),
}

impl Classes {
    fn ready(&self) -> Option<&[AxisClass]> {
        match self {
            Classes::Ready(c) => Some(c),
            _ => None,
        }
    }
}

/// The base link and the selected pairs of a model (what [`Analyzer::new`] and
/// [`Analyzer::reselect`] check and set).
#[derive(Debug)]
struct Selection {
    base_link: usize,
    base_frame: String,
    pairs: Vec<SelectedPair>,
    body_link: Vec<usize>,
}

fn select(
    model: &KinematicModel,
    base_frame: &str,
    pairs: &PairSelection,
) -> Result<Selection, SetupError> {
    let root = model.root();
    let base_link = if base_frame.is_empty() {
        root
    } else {
        model
            .link_id(base_frame)
            .ok_or_else(|| SetupError::BaseFrame(base_frame.to_string()))?
    };
    let base_frame = model.links()[base_link].name.clone();
    let mech = model.mechanism();
    let nb = mech.links().len();
    // A URDF link of each body (the one the body is named after).
    let body_link: Vec<usize> = (0..nb)
        .map(|b| {
            model
                .link_id(&mech.link(LinkId(b)).name)
                .unwrap_or_else(|| {
                    (0..model.links().len())
                        .find(|&l| model.body_of(l) == LinkId(b))
                        .unwrap_or(root)
                })
        })
        .collect();
    let body = |name: &str, pair: &str| -> Result<LinkId, SetupError> {
        let l = model.link_id(name).ok_or_else(|| SetupError::UnknownLink {
            pair: pair.to_string(),
            link: name.to_string(),
        })?;
        Ok(model.body_of(l))
    };
    let shown: Vec<String> = model.default_links();
    let mut selected = Vec::new();
    match pairs {
        PairSelection::All => {
            for (i, a) in shown.iter().enumerate() {
                for b in &shown[i + 1..] {
                    let (la, lb) = (body(a, a)?, body(b, b)?);
                    if la != lb {
                        selected.push(SelectedPair {
                            a: la,
                            b: lb,
                            a_name: a.clone(),
                            b_name: b.clone(),
                        });
                    }
                }
            }
        }
        PairSelection::Ground => {
            let g = model.body_of(base_link);
            let gname = mech.link(g).name.clone();
            for b in &shown {
                let lb = body(b, b)?;
                if lb != g {
                    selected.push(SelectedPair {
                        a: g,
                        b: lb,
                        a_name: gname.clone(),
                        b_name: b.clone(),
                    });
                }
            }
        }
        PairSelection::Explicit(list) => {
            for (a, b) in list {
                let label = format!("{a}/{b}");
                let (la, lb) = (body(a, &label)?, body(b, &label)?);
                if la == lb {
                    return Err(SetupError::SameBody(label));
                }
                selected.push(SelectedPair {
                    a: la,
                    b: lb,
                    a_name: a.clone(),
                    b_name: b.clone(),
                });
            }
        }
    }
    Ok(Selection {
        base_link,
        base_frame,
        pairs: selected,
        body_link,
    })
}

/// One measured joint: its latest value and rate, and what to restore if the instant
/// they belong to cannot be computed.
#[derive(Clone, Copy, Debug)]
struct Measured {
    /// Model joint.
    joint: usize,
    /// Its coordinate.
    coord: usize,
    value: Real,
    rate: Real,
    /// Set since the last [`Analyzer::compute`] (this instant's measurements).
    fresh: bool,
    /// When it was last set (a counter over every name ingested).
    order: u64,
    /// The committed value, rate and order before this fresh one (None: first seen).
    prev: Option<(Real, Real, u64)>,
}

impl Analyzer {
    /// Builds the analyzer: the base frame (empty = the URDF root) and the pair selection.
    pub fn new(
        model: KinematicModel,
        base_frame: &str,
        pairs: &PairSelection,
    ) -> Result<Analyzer, SetupError> {
        let links = model.mechanism().links().len();
        if links > MAX_LINKS {
            return Err(SetupError::TooBig {
                links,
                max: MAX_LINKS,
            });
        }
        let s = select(&model, base_frame, pairs)?;
        let solver = PositionSolver::new(&model);
        let ws = Workspace::new(model.mechanism());
        let coords = model.coords();
        let mut solver = solver;
        solver.set_options(SolverOptions {
            tol: Tolerances::default().closure,
            ..SolverOptions::default()
        });
        let mut ws = ws;
        ws.set_rank_tolerance(Tolerances::default().rank);
        let mut a = Analyzer {
            solver,
            ws,
            base_link: 0,
            base_frame: String::new(),
            pairs: Vec::new(),
            pair_indices: Vec::new(),
            all_pairs: true,
            selected_only: false,
            table_partial: false,
            measured: Vec::with_capacity(coords),
            slot: vec![None; model.joints().len()],
            seen: vec![0; model.joints().len()],
            ingests: 0,
            order: 0,
            had_velocity: false,
            tol: Tolerances::default(),
            candidates: Vec::with_capacity(coords),
            drivers: Vec::with_capacity(coords),
            basis: Vec::new(),
            given: Vec::with_capacity(coords),
            inputs: Vec::with_capacity(coords),
            rate_override: Vec::new(),
            jac: Vec::new(),
            err: Vec::new(),
            normal: Vec::new(),
            idle: None,
            residual: 0.0,
            rate_residual: 0.0,
            projection: 0.0,
            projection_joint: None,
            computed: None,
            nominal_mobility: None,
            body_link: Vec::new(),
            base_twists: vec![Twist::ZERO; model.mechanism().links().len()],
            snapshot: Snapshot::default(),
            classes: Classes::NotYet,
            background: false,
            hold: false,
            warning: None,
            model,
        };
        a.apply_selection(s);
        Ok(a)
    }

    /// Changes the base frame and the pair selection (the node's parameters `base_frame`
    /// and `pairs` set at runtime). All or nothing: on an error the analyzer is unchanged.
    /// The measured state is kept, and the last snapshot is rebuilt at once in the new
    /// frame and selection.
    pub fn reselect(&mut self, base_frame: &str, pairs: &PairSelection) -> Result<(), SetupError> {
        let s = select(&self.model, base_frame, pairs)?;
        self.apply_selection(s);
        if self.computed.is_some() {
            if self.table_partial {
                self.fill_table();
            }
            self.build_snapshot();
        }
        Ok(())
    }

    fn apply_selection(&mut self, s: Selection) {
        self.base_link = s.base_link;
        self.base_frame = s.base_frame;
        self.pairs = s.pairs;
        self.body_link = s.body_link;
        let mech = self.model.mechanism();
        let n = mech.links().len();
        self.pair_indices = self
            .pairs
            .iter()
            .filter(|p| p.a != p.b)
            .map(|p| pair_index(n, p.a, p.b))
            .collect();
        self.pair_indices.sort_unstable();
        self.pair_indices.dedup();
        self.all_pairs = self.pair_indices.len() == mech.pair_count();
        let snap = &mut self.snapshot;
        snap.mechanism = self.model.name().to_string();
        snap.base_frame.clone_from(&self.base_frame);
        snap.length = self.model.length();
        snap.pairs = self
            .pairs
            .iter()
            .map(|p| PairSnapshot {
                pair: p.clone(),
                axis: PairAxis::empty(p.a, p.b),
                class: AxisClass::Unresolved,
            })
            .collect();
        snap.link_origins = vec![Vec3::zeros(); mech.links().len()];
        snap.joint_positions = vec![0.0; mech.freedoms()];
        snap.joint_rates = Vec::with_capacity(mech.freedoms());
    }

    /// The model.
    pub fn model(&self) -> &KinematicModel {
        &self.model
    }

    /// The mechanism of the model.
    pub fn mechanism(&self) -> &Mechanism {
        self.model.mechanism()
    }

    /// The data of the last computed instant (joint screws, rates, the axis table in the
    /// URDF root frame).
    pub fn workspace(&self) -> &Workspace {
        &self.ws
    }

    /// The base frame's name (a URDF link).
    pub fn base_frame(&self) -> &str {
        &self.base_frame
    }

    /// Is the base frame the URDF root (no conversion needed)?
    pub fn base_is_root(&self) -> bool {
        self.base_link == self.model.root()
    }

    /// The selected pairs.
    pub fn pairs(&self) -> &[SelectedPair] {
        &self.pairs
    }

    /// The joints that drive the mechanism by default: the model's non-mimic
    /// one-coordinate tree joints, in URDF order.
    pub fn actuated_joints(&self) -> Vec<String> {
        self.model
            .joints()
            .iter()
            .filter(|j| !j.closure && j.mimic.is_none() && j.jtype.coords() == 1)
            .map(|j| j.name.clone())
            .collect()
    }

    /// The links of the mechanism that can spin idly at the last computed instant,
    /// whatever the inputs: some motion of the mechanism moves that link alone (the spin
    /// of an S-S rod). Allocates (for reports, not the update path).
    pub fn idle_links_of_mechanism(&self) -> Vec<String> {
        if self.computed.is_none() {
            return Vec::new();
        }
        let mech = self.model.mechanism();
        let mut ws = self.ws.clone();
        if velocity::solve_rates_partial(mech, &mut ws, &[]).is_err() {
            return Vec::new();
        }
        idle_links(&self.model, &ws)
            .iter()
            .map(|g| spin_name(mech, g))
            .collect()
    }

    /// Runs the geometric engine (the axis classes) on a worker thread instead of in the
    /// first [`Analyzer::compute`] of the model: until it is done, a pair's class is
    /// primary when a one-freedom joint joins it, else unresolved; the instant it is
    /// done is picked up by the next compute. For a node, whose updates must not wait
    /// seconds on a big model.
    pub fn set_background_classes(&mut self, on: bool) {
        self.background = on;
    }

    /// While `hold` is set, classes the worker thread has finished are not taken up by
    /// [`Analyzer::compute`] (they wait for a compute without hold): a node holds them
    /// when it answers a stamp it answered before, so that the same input never gets
    /// two sets of classes.
    pub fn hold_classes(&mut self, hold: bool) {
        self.hold = hold;
    }

    /// True when the geometric engine's classes are in (not the joints-only fallback).
    pub fn classes_ready(&self) -> bool {
        self.classes.ready().is_some()
    }

    /// Starts, polls or runs the geometric engine (see [`Analyzer::set_background_classes`]).
    fn update_classes(&mut self) {
        let mech = self.model.mechanism();
        match &self.classes {
            Classes::Ready(_) => {}
            Classes::NotYet if !self.background => {
                let (classes, warning) = kennedy_classes(mech, &self.ws);
                self.classes = Classes::Ready(classes);
                if warning.is_some() {
                    self.warning = warning;
                }
            }
            Classes::NotYet => {
                let (tx, rx) = std::sync::mpsc::channel();
                let (m, ws) = (mech.clone(), self.ws.clone());
                let spawned = std::thread::Builder::new()
                    .name("axode-classes".into())
                    .spawn(move || {
                        let _ = tx.send(kennedy_classes(&m, &ws));
                    });
                self.classes = match spawned {
                    Ok(_) => Classes::Pending(rx),
                    Err(e) => {
                        self.warning = Some(format!(
                            "cannot start the geometric engine's thread ({e}); classes from the joints only"
                        ));
                        Classes::Ready(joint_classes(mech))
                    }
                };
            }
            Classes::Pending(_) if self.hold => {}
            Classes::Pending(rx) => match rx.try_recv() {
                Ok((classes, warning)) => {
                    self.classes = Classes::Ready(classes);
                    if warning.is_some() {
                        self.warning = warning;
                    }
                }
                Err(std::sync::mpsc::TryRecvError::Empty) => {}
                Err(std::sync::mpsc::TryRecvError::Disconnected) => {
                    self.warning =
                        Some("the geometric engine stopped; classes from the joints only".into());
                    self.classes = Classes::Ready(joint_classes(mech));
                }
            },
        }
    }

    /// Chooses the factorisation of the velocity analysis ([`velocity::VelocityMethod`];
    /// `Auto` by default: the structured one for large models when its rank decision is
    /// clear, else the dense reference). The next [`Analyzer::compute`] uses it.
    pub fn set_velocity_method(&mut self, method: velocity::VelocityMethod) {
        self.ws.set_velocity_method(method);
    }

    /// When on and the selection is not every pair (the node's `pairs: ground` or a
    /// list), [`Analyzer::compute`] fills only the selected pairs of the axis table:
    /// O(1) per pair from the link twists (the `ground` selection needs n - 1 entries,
    /// not n(n-1)/2). The snapshot is the same (its `planar` is still decided on every
    /// pair, computed without being stored); [`Analyzer::table`] is then `None`, and with
    /// it [`Analyzer::pairs_in_base`] is empty and [`Analyzer::pair_class`] unresolved,
    /// so that no consumer reads an entry that was not computed (frames, which carry
    /// every pair, need it off). Off by default.
    pub fn set_selected_pairs_only(&mut self, on: bool) {
        self.selected_only = on;
    }

    /// Fills the axis table for the solved motion: every pair, or only the selected
    /// ones ([`Analyzer::set_selected_pairs_only`]).
    fn fill_table(&mut self) {
        let mech = self.model.mechanism();
        if self.selected_only && !self.all_pairs {
            compute_axis_pairs(mech, &mut self.ws, &self.pair_indices);
            self.table_partial = true;
        } else {
            compute_axis_table(mech, &mut self.ws);
            self.table_partial = false;
        }
    }

    /// The tolerances in use.
    pub fn tolerances(&self) -> Tolerances {
        self.tol
    }

    /// Sets the tolerances (closure, rank, projection); the next [`Analyzer::compute`]
    /// uses them. The model's nominal mobility is found again with the new rank rule.
    pub fn set_tolerances(&mut self, tol: Tolerances) {
        self.tol = tol;
        self.solver.set_options(SolverOptions {
            tol: tol.closure,
            ..SolverOptions::default()
        });
        self.ws.set_rank_tolerance(tol.rank);
        self.nominal_mobility = None;
    }

    /// Validates one input (`positions` as long as `names`; `velocities` empty or as long)
    /// and merges it into the measured state. O(n) in the input's length.
    ///
    /// **The input rule.** The joints an input names are this instant's measurements:
    /// the next [`Analyzer::compute`] drives the position solve with as many independent
    /// ones as the mobility allows (most recently named first; a mimic joint drives its
    /// master), and checks every other one named since the last compute against the
    /// closed configuration (projecting small disagreements, refusing large ones). Joints
    /// named only by earlier inputs fill in for directions the latest ones leave open
    /// (several publishers, each naming some joints). If the instant cannot be computed,
    /// its measurements are dropped again, so a bad input never affects later ones.
    /// Unknown names, and joints without one position coordinate, are ignored and listed.
    pub fn ingest<S: AsRef<str>>(
        &mut self,
        names: &[S],
        positions: &[Real],
        velocities: &[Real],
    ) -> Result<Ingested, Rejected> {
        let n = names.len();
        if positions.len() != n {
            return Err(Rejected::PositionLength {
                names: n,
                positions: positions.len(),
            });
        }
        if !velocities.is_empty() && velocities.len() != n {
            return Err(Rejected::VelocityLength {
                names: n,
                velocities: velocities.len(),
            });
        }
        self.ingests += 1;
        let epoch = self.ingests;
        for (i, name) in names.iter().enumerate() {
            let name = name.as_ref();
            if !positions[i].is_finite() {
                return Err(Rejected::NonFinite {
                    what: "position",
                    joint: name.to_string(),
                });
            }
            if velocities.get(i).is_some_and(|v| !v.is_finite()) {
                return Err(Rejected::NonFinite {
                    what: "velocity",
                    joint: name.to_string(),
                });
            }
            // A repeated model joint is found by its stamp (unknown names are ignored,
            // repeated or not).
            if let Some(j) = self.model.joint_id(name) {
                if self.seen[j] == epoch {
                    return Err(Rejected::Duplicate(name.to_string()));
                }
                self.seen[j] = epoch;
            }
        }
        let mut out = Ingested::default();
        for (i, name) in names.iter().enumerate() {
            let name = name.as_ref();
            let Some(j) = self.model.joint_id(name) else {
                push_unknown(&mut out.unknown, name);
                continue;
            };
            let jt = &self.model.joints()[j];
            if jt.jtype.coords() != 1 {
                push_unknown(&mut out.unknown, name);
                continue;
            }
            let rate = velocities.get(i).copied().unwrap_or(1.0);
            self.order += 1;
            let order = self.order;
            match self.slot[j] {
                Some(s) => {
                    let m = &mut self.measured[s];
                    if !m.fresh {
                        m.prev = Some((m.value, m.rate, m.order));
                    }
                    m.value = positions[i];
                    m.rate = rate;
                    m.fresh = true;
                    m.order = order;
                }
                None => {
                    self.slot[j] = Some(self.measured.len());
                    self.measured.push(Measured {
                        joint: j,
                        coord: jt.first_coord,
                        value: positions[i],
                        rate,
                        fresh: true,
                        order,
                        prev: None,
                    });
                }
            }
            out.used += 1;
        }
        if out.used > 0 {
            self.had_velocity = !velocities.is_empty();
        }
        Ok(out)
    }

    /// Rates of chosen joint freedoms (by name: `joint` for a one-freedom joint, or
    /// `joint/k` for freedom k of a multi-freedom one, `k` = 0, 1, 2 or x, y, z) that
    /// select the motion instead of the measured rates, from the next
    /// [`Analyzer::compute`] on; an empty list goes back to the measured ones.
    pub fn set_rates(&mut self, rates: &[(String, Real)]) -> Result<(), RateError> {
        let mech = self.model.mechanism();
        let mut out = Vec::with_capacity(rates.len());
        for (name, rate) in rates {
            if !rate.is_finite() {
                return Err(RateError::NonFinite {
                    joint: name.clone(),
                });
            }
            let (joint, freedom) = match name.rsplit_once('/') {
                Some((j, k)) if mech.joint_id(j).is_some() => {
                    let k = match k {
                        "x" | "0" => 0,
                        "y" | "1" => 1,
                        "z" | "2" => 2,
                        _ => return Err(RateError::UnknownFreedom { name: name.clone() }),
                    };
                    (j, k)
                }
                _ => (name.as_str(), 0),
            };
            let jid = mech
                .joint_id(joint)
                .or_else(|| {
                    // A mimic or a helical pair's own name: its Mechanism joint.
                    self.model
                        .joint_id(joint)
                        .and_then(|j| self.model.joints()[j].mech_joint)
                })
                .ok_or_else(|| RateError::UnknownJoint {
                    joint: joint.to_string(),
                })?;
            let dof = mech.joint(jid).kind.dof();
            if freedom >= dof {
                return Err(RateError::UnknownFreedom { name: name.clone() });
            }
            if dof > 1 && !name.contains('/') {
                return Err(RateError::NeedsFreedom {
                    joint: joint.to_string(),
                    dof,
                });
            }
            out.push(Input {
                joint: jid,
                freedom,
                rate: *rate,
            });
        }
        self.rate_override = out;
        Ok(())
    }

    /// Takes the pose as written for the first instant: the first actuated joints (as
    /// many independent ones as the mobility at the written pose) at their written value
    /// 0, so that [`Analyzer::compute`] closes the loops from the written pose holding
    /// them. Returns the written pose's largest closure gap (loop joint, metres,
    /// radians): a warning worth showing when it is above the closure tolerance.
    pub fn ingest_written_pose(&mut self) -> Result<Option<ClosureGap>, ComputeError> {
        let gap = self.solver.worst_gap(&self.model);
        self.solver.write_screws(&self.model, &mut self.ws)?;
        let mech = self.model.mechanism();
        let analysis = velocity::analyse(mech, &mut self.ws, None)?;
        let actuated: Vec<usize> = self
            .model
            .joints()
            .iter()
            .enumerate()
            .filter(|(_, j)| !j.closure && j.mimic.is_none() && j.jtype.coords() == 1)
            // The parts of a composed joint (a ball made of three revolutes) are no
            // actuators: their freedoms stay idle unless a rate is given.
            .filter(|(_, j)| {
                !self.model.body_is_frame_only(self.model.body_of(j.parent))
                    && !self.model.body_is_frame_only(self.model.body_of(j.child))
            })
            .map(|(i, _)| i)
            .collect();
        let f = mech.freedoms();
        let mut basis: Vec<Vec<Real>> = Vec::new();
        let mut names = Vec::new();
        for j in actuated {
            if basis.len() == analysis.mobility {
                break;
            }
            let Some(mj) = self.model.joints()[j].mech_joint else {
                continue;
            };
            let c = mech.joint(mj).first_freedom;
            let row: Vec<Real> = (0..analysis.mobility)
                .map(|b| self.ws.null[b * f + c])
                .collect();
            if let Some(r) = independent_part(&basis, &row) {
                basis.push(r);
                names.push(self.model.joints()[j].name.clone());
            }
        }
        if names.is_empty() {
            if let Some(j) = self.actuated_joints().into_iter().next() {
                names.push(j);
            }
        }
        let zeros = vec![0.0; names.len()];
        self.ingest(&names, &zeros, &[])
            .expect("names of the model, once each, finite values");
        Ok(gap.filter(|g| g.relative > self.tol.closure))
    }

    /// Solves the instant from the measured state and builds its [`Snapshot`] (see
    /// [`Analyzer::ingest`] for the input rule). On an error nothing of this instant's
    /// measurements is kept and the last snapshot stays.
    pub fn compute(&mut self) -> Result<&Snapshot, ComputeError> {
        if self.measured.is_empty() {
            return Err(ComputeError::NoInput);
        }
        match self.compute_instant() {
            Ok(()) => {
                for m in &mut self.measured {
                    m.fresh = false;
                    m.prev = None;
                }
                self.build_snapshot();
                Ok(&self.snapshot)
            }
            Err(e) => {
                self.revert_fresh();
                Err(e)
            }
        }
    }

    /// Drops this instant's measurements: the committed values come back, joints first
    /// seen in it are forgotten.
    fn revert_fresh(&mut self) {
        let mut i = 0;
        while i < self.measured.len() {
            let m = &mut self.measured[i];
            if m.fresh {
                match m.prev.take() {
                    Some((v, r, o)) => {
                        m.value = v;
                        m.rate = r;
                        m.order = o;
                        m.fresh = false;
                    }
                    None => {
                        let j = m.joint;
                        self.measured.swap_remove(i);
                        self.slot[j] = None;
                        if let Some(moved) = self.measured.get(i) {
                            self.slot[moved.joint] = Some(i);
                        }
                        continue;
                    }
                }
            }
            i += 1;
        }
    }

    /// The (coordinate, value) a measured joint drives: its own, or for a mimic joint its
    /// master's (`q_master = (q - offset) / multiplier`). None when it cannot drive.
    fn driven(&self, m: &Measured) -> Option<(usize, Real)> {
        match self.model.joints()[m.joint].mimic {
            None => Some((m.coord, m.value)),
            Some((master, mult, off)) if mult.abs() > 1e-12 => Some((
                self.model.joints()[master].first_coord,
                (m.value - off) / mult,
            )),
            Some(_) => None,
        }
    }

    /// The Mechanism freedom of a measured joint's coordinate.
    fn freedom_of(&self, m: &Measured) -> Option<usize> {
        let mj = self.model.joints()[m.joint].mech_joint?;
        Some(self.model.mechanism().joint(mj).first_freedom)
    }

    /// Orders the candidate drivers: this instant's measurements (tree joints before
    /// loop joints, in the order named), then earlier ones, most recent first.
    fn order_candidates(&mut self) {
        self.candidates.clear();
        self.candidates.extend(0..self.measured.len());
        let (measured, joints) = (&self.measured, self.model.joints());
        self.candidates.sort_unstable_by_key(|&i| {
            let m = &measured[i];
            let closure = joints[m.joint].closure;
            if m.fresh {
                (0u8, closure as u8, m.order as i128)
            } else {
                (1u8, 0u8, -(m.order as i128))
            }
        });
    }

    /// Picks the drivers among the candidates: greedily, each one whose null-space row
    /// (at the last analysed instant) is independent of the rows picked before, up to the
    /// mobility. Without an analysis yet, every candidate up to the count of freedoms.
    fn pick_drivers(&mut self, analysed: bool) {
        self.drivers.clear();
        let mech = self.model.mechanism();
        let f = mech.freedoms();
        let mobility = if analysed {
            self.ws.analysis().mobility
        } else {
            f
        };
        self.basis.clear();
        let mut picked = 0;
        for k in 0..self.candidates.len() {
            if picked == mobility {
                break;
            }
            let i = self.candidates[k];
            let m = self.measured[i];
            if self.driven(&m).is_none() {
                continue;
            }
            if !analysed {
                self.drivers.push(i);
                picked += 1;
                continue;
            }
            let Some(c) = self.freedom_of(&m) else {
                continue;
            };
            // Gram-Schmidt of the row against the picked ones.
            let start = self.basis.len();
            self.basis
                .extend((0..mobility).map(|b| self.ws.null[b * f + c]));
            let norm0 = norm(&self.basis[start..]);
            for p in 0..picked {
                let (done, row) = self.basis.split_at_mut(start);
                let e = &done[p * mobility..(p + 1) * mobility];
                let dot: Real = e.iter().zip(row.iter()).map(|(x, y)| x * y).sum();
                row.iter_mut().zip(e).for_each(|(r, x)| *r -= dot * x);
            }
            let n = norm(&self.basis[start..]);
            if norm0 > velocity::INPUT_TOL && n > 1e-6 * norm0.max(1.0) {
                self.basis[start..].iter_mut().for_each(|x| *x /= n);
                self.drivers.push(i);
                picked += 1;
            } else {
                self.basis.truncate(start);
            }
        }
    }

    /// Closes the loops with the drivers at `values` (one per driver; the measured values
    /// when None).
    fn solve_drivers(&mut self, values: Option<&[Real]>) -> Result<(), ComputeError> {
        self.given.clear();
        for (k, &i) in self.drivers.iter().enumerate() {
            let m = self.measured[i];
            if let Some((c, v)) = self.driven(&m) {
                let v = values.map_or(v, |vs| vs[k]);
                if !self.given.iter().any(|&(gc, _)| gc == c) {
                    self.given.push((c, v));
                }
            }
        }
        let report = self.solver.solve(&self.model, &self.given)?;
        self.residual = report.residual;
        Ok(())
    }

    /// The measured-minus-solved difference of a measured joint (rad wrapped to
    /// (-pi, pi] for rotations; lengths relative to L), dimensionless.
    fn misfit(&self, m: &Measured) -> Real {
        let jt = &self.model.joints()[m.joint];
        let d = m.value - self.solver.q()[m.coord];
        match jt.jtype {
            JointKind::Prismatic => d / self.model.length(),
            _ => wrap_angle(d),
        }
    }

    fn compute_instant(&mut self) -> Result<(), ComputeError> {
        // 1. Drivers, from the null space of the last instant (or of the current pose).
        self.order_candidates();
        if !self.ws.analysis_valid() {
            self.solver.write_screws(&self.model, &mut self.ws)?;
            velocity::analyse(self.model.mechanism(), &mut self.ws, None)?;
        }
        self.pick_drivers(true);
        if self.drivers.is_empty() {
            self.pick_drivers(false);
            self.drivers.truncate(1);
        }
        // 2. Close the loops holding the drivers.
        self.solve_drivers(None)?;
        // 3. Other joints measured for this instant: check, or project by least squares
        //    over the drivers' values (Gauss-Newton on the closed configurations).
        self.project()?;
        // 4. Velocities.
        self.solver.write_screws(&self.model, &mut self.ws)?;
        let analysis =
            velocity::analyse(self.model.mechanism(), &mut self.ws, self.nominal_mobility)?;
        if self.nominal_mobility.is_none() {
            self.nominal_mobility = Some(analysis.mobility);
        }
        let mobility = analysis.mobility;
        // The drivers again, at this instant (a driver may lock at a toggle).
        self.pick_drivers(true);
        let mut unit_rate = !self.had_velocity;
        if self.rate_override.is_empty() {
            self.fill_rate_inputs(unit_rate);
        } else {
            unit_rate = false;
            self.inputs.clear();
            self.inputs.extend_from_slice(&self.rate_override);
        }
        let mut solution =
            velocity::solve_rates_partial(self.model.mechanism(), &mut self.ws, &self.inputs)?;
        if !unit_rate && solution.residual > self.tol.refuse {
            // Measured rates that do not fit the closure: unit rates of the drivers.
            self.warning = Some(format!(
                "the measured rates do not fit the loop closure (relative residual {:.3e}); showing unit rates of the drivers",
                solution.residual
            ));
            unit_rate = true;
            self.fill_rate_inputs(true);
            solution =
                velocity::solve_rates_partial(self.model.mechanism(), &mut self.ws, &self.inputs)?;
        }
        if solution.free == mobility && mobility == 1 {
            // A toggle position of every input: the null-space motion.
            unit_rate = true;
            velocity::solve_rates_normalized(self.model.mechanism(), &mut self.ws)?;
            solution = velocity::RateSolution::default();
        }
        self.fill_table();
        self.update_classes();
        self.rate_residual = if unit_rate { 0.0 } else { solution.residual };
        self.computed = Some(Computed {
            mobility,
            unit_rate,
            residual: self.residual,
        });
        Ok(())
    }

    /// The rate inputs: with measured rates, every joint measured for this instant and
    /// the drivers (least squares when they over-determine the motion); else a unit rate
    /// of each driver.
    fn fill_rate_inputs(&mut self, unit_rate: bool) {
        self.inputs.clear();
        let mech = self.model.mechanism();
        for i in 0..self.measured.len() {
            let m = self.measured[i];
            let is_driver = self.drivers.contains(&i);
            if !(is_driver || (!unit_rate && m.fresh)) {
                continue;
            }
            let Some(mj) = self.model.joints()[m.joint].mech_joint else {
                continue;
            };
            if self.inputs.len() == mech.freedoms() {
                break;
            }
            self.inputs.push(Input {
                joint: mj,
                freedom: 0,
                rate: if unit_rate { 1.0 } else { m.rate },
            });
        }
    }

    /// Step 3 of [`Analyzer::compute`]: the misfit of this instant's other measured
    /// joints, projected away by Gauss-Newton over the drivers' values when above the
    /// consistency tolerance. Sets the projection distance; refuses above `refuse`.
    fn project(&mut self) -> Result<(), ComputeError> {
        self.projection = 0.0;
        self.projection_joint = None;
        let rows: usize = self.measured.iter().filter(|m| m.fresh).count();
        let nd = self.drivers.len();
        let worst = |me: &Self| -> (Real, Option<usize>) {
            let mut w = (0.0, None);
            for (i, m) in me.measured.iter().enumerate() {
                if m.fresh {
                    let e = me.misfit(m).abs();
                    if e > w.0 {
                        w = (e, Some(i));
                    }
                }
            }
            w
        };
        let (mut dist, mut at) = worst(self);
        if dist <= self.tol.consistent || nd == 0 {
            self.projection = dist;
            self.projection_joint = at;
            return Ok(());
        }
        self.jac.resize(rows * nd, 0.0);
        self.err.resize(rows.max(nd), 0.0);
        self.normal.resize(nd * nd + nd, 0.0);
        let mut values: Vec<Real> = self
            .drivers
            .iter()
            .map(|&i| self.driven(&self.measured[i]).map_or(0.0, |(_, v)| v))
            .collect();
        let mech_f = self.model.mechanism().freedoms();
        for _ in 0..8 {
            // Jacobian of the measured coordinates in the drivers' values: the joint
            // rates for a unit rate of one driver (the others held).
            self.solver.write_screws(&self.model, &mut self.ws)?;
            let mech = self.model.mechanism();
            velocity::analyse(mech, &mut self.ws, None)?;
            for k in 0..nd {
                self.inputs.clear();
                for (kk, &i) in self.drivers.iter().enumerate() {
                    let m = self.measured[i];
                    let jt = &self.model.joints()[m.joint];
                    let mult = jt.mimic.map_or(1.0, |(_, mult, _)| mult);
                    if let Some(mj) = jt.mech_joint {
                        self.inputs.push(Input {
                            joint: mj,
                            freedom: 0,
                            rate: if kk == k { mult } else { 0.0 },
                        });
                    }
                }
                velocity::solve_rates_partial(mech, &mut self.ws, &self.inputs)?;
                for (r, m) in self.measured.iter().filter(|m| m.fresh).enumerate() {
                    let c = self.model.joints()[m.joint]
                        .mech_joint
                        .map(|mj| mech.joint(mj).first_freedom);
                    let scale = match self.model.joints()[m.joint].jtype {
                        JointKind::Prismatic => 1.0 / self.model.length(),
                        _ => 1.0,
                    };
                    self.jac[r * nd + k] = c
                        .filter(|&c| c < mech_f)
                        .map_or(0.0, |c| self.ws.rates()[c])
                        * scale;
                }
            }
            let mut r = 0;
            for i in 0..self.measured.len() {
                if self.measured[i].fresh {
                    self.err[r] = self.misfit(&self.measured[i]);
                    r += 1;
                }
            }
            // Normal equations (J^T J) dd = J^T e, lightly damped.
            let (jac, err) = (&self.jac, &self.err);
            let (jtj, jte) = self.normal.split_at_mut(nd * nd);
            for a in 0..nd {
                jte[a] = (0..rows).map(|r| jac[r * nd + a] * err[r]).sum();
                for b in 0..nd {
                    jtj[a * nd + b] = (0..rows).map(|r| jac[r * nd + a] * jac[r * nd + b]).sum();
                }
                jtj[a * nd + a] *= 1.0 + 1e-12;
            }
            if !solve_dense(jtj, nd, jte) {
                break;
            }
            let step = norm(jte);
            for (v, dv) in values.iter_mut().zip(jte.iter()) {
                *v += dv;
            }
            self.solve_drivers(Some(&values))?;
            let (d, a) = worst(self);
            dist = d;
            at = a;
            if step < 1e-13 {
                break;
            }
        }
        self.projection = dist;
        self.projection_joint = at;
        if dist > self.tol.refuse {
            let joints = self
                .measured
                .iter()
                .filter(|m| m.fresh && self.misfit(m).abs() > self.tol.warn)
                .map(|m| self.model.joints()[m.joint].name.clone())
                .collect();
            let m = self.measured[at.unwrap_or(0)];
            let jt = &self.model.joints()[m.joint];
            let (distance, unit) = match jt.jtype {
                JointKind::Prismatic => (dist * self.model.length(), "m"),
                _ => (dist, "rad"),
            };
            return Err(ComputeError::InconsistentInput {
                worst: jt.name.clone(),
                distance,
                unit,
                limit: self.tol.refuse,
                joints,
            });
        }
        if dist > self.tol.warn {
            let name = &self.model.joints()[self.measured[at.unwrap_or(0)].joint].name;
            self.warning = Some(format!(
                "the measured joints disagree with the loop closure; projected onto it (`{name}` moved by {dist:.3e})"
            ));
        }
        Ok(())
    }

    /// The snapshot of the last computed instant.
    pub fn snapshot(&self) -> Option<&Snapshot> {
        self.computed.map(|_| &self.snapshot)
    }

    /// The scalar results of the last computed instant.
    pub fn computed(&self) -> Option<Computed> {
        self.computed
    }

    /// A warning of the last computation that the caller should log once (the
    /// geometric engine failed and the classes come from the joints only).
    pub fn take_warning(&mut self) -> Option<String> {
        self.warning.take()
    }

    /// Fills the snapshot from the workspace (the one place the base-frame conversion
    /// of the selected pairs happens).
    fn build_snapshot(&mut self) {
        let Some(c) = self.computed else { return };
        let t = self.t_base_root();
        let mech = self.model.mechanism();
        let table = axis_table(mech, &self.ws);
        let scale = self.base_scale(&t);
        // n frame changes, not one per pair.
        for (out, tw) in self.base_twists.iter_mut().zip(&self.ws.link_twists) {
            *out = tw.transformed(&t);
        }
        let frame = BaseFrame::new(t, scale);
        let snap = &mut self.snapshot;
        snap.mobility = c.mobility;
        snap.unit_rate = c.unit_rate;
        snap.residual = c.residual;
        for (i, p) in self.pairs.iter().enumerate() {
            let class = pair_class(self.classes.ready(), mech, &table, p.a, p.b);
            let s = &mut snap.pairs[i];
            write_pair_in_frame(&mut s.axis, &table, &self.base_twists, p.a, p.b, &frame);
            s.class = class;
        }
        for (l, o) in snap.link_origins.iter_mut().enumerate() {
            let p = self.solver.poses()[self.body_link[l]].translation.vector;
            *o = t.transform_point(&p.into()).coords;
        }
        // Joint positions per Mechanism freedom.
        snap.joint_positions.fill(0.0);
        let q = self.solver.q();
        for jt in self.model.joints() {
            let Some(mj) = jt.mech_joint else { continue };
            let out = &mut snap.joint_positions[mech.joint(mj).freedoms()];
            if let Some(s) = jt.sphere {
                let r = rotation_vector(&self.solver.sphere_rotations()[s]);
                if out.len() == 3 {
                    out.copy_from_slice(&[r.x, r.y, r.z]);
                }
            } else if jt.jtype.coords() == out.len() {
                out.copy_from_slice(&q[jt.first_coord..jt.first_coord + out.len()]);
            }
        }
        snap.joint_rates.clear();
        snap.joint_rates.extend_from_slice(self.ws.rates());
        snap.planar = planar_of_every_pair(mech, &self.ws, snap.length);
        snap.drivers.resize_with(self.drivers.len(), String::new);
        for (out, &i) in snap.drivers.iter_mut().zip(&self.drivers) {
            out.clone_from(&self.model.joints()[self.measured[i].joint].name);
        }
        snap.projection = self.projection;
        snap.projection_joint.clear();
        if let Some(i) = self.projection_joint.filter(|_| self.projection > 0.0) {
            if let Some(m) = self.measured.get(i) {
                snap.projection_joint
                    .push_str(&self.model.joints()[m.joint].name);
            }
        }
        snap.rate_residual = self.rate_residual;
        snap.free_directions = self.ws.free_directions();
        snap.rank_margin = self.ws.analysis().rank_gap;
        let free = snap.free_directions;
        if free == 0 {
            snap.idle_spins.clear();
        } else if self.idle.as_ref().map(|(n, _)| *n) != Some(free) {
            let links = idle_links(&self.model, &self.ws);
            snap.idle_spins = links.iter().map(|g| spin_name(mech, g)).collect();
            self.idle = Some((free, links));
        }
    }

    /// The axis table of the last computed instant (URDF root frame).
    /// `None` before the first computation and while only the selected pairs are
    /// computed ([`Analyzer::set_selected_pairs_only`]).
    pub fn table(&self) -> Option<AxisTable<'_>> {
        self.computed
            .filter(|_| !self.table_partial)
            .map(|_| axis_table(self.model.mechanism(), &self.ws))
    }

    /// The transform from the URDF root frame to the base frame.
    pub fn t_base_root(&self) -> Iso3 {
        self.solver.poses()[self.base_link].inverse()
    }

    /// The pose of a URDF link in the base frame at the last computed instant (`None`
    /// for an unknown link or before the first computation).
    pub fn link_pose(&self, link: &str) -> Option<Iso3> {
        self.computed?;
        let l = self.model.link_id(link)?;
        Some(self.t_base_root() * self.solver.poses()[l])
    }

    /// The scale zero is judged on: the table's, moved to the frame `t` maps to.
    fn base_scale(&self, t: &Iso3) -> MotionScale {
        let mut scale = *self.ws.motion_scale();
        scale.centre = t.transform_point(&scale.centre.into()).coords;
        scale
    }

    /// Every link pair of the last computed instant, in table order ((0,1), (0,2), ...,
    /// (1,2), ...: `a < b`), in the base frame: computed exactly as the snapshot's pairs
    /// are (a selected pair `(a, b)` with `a < b` is bit for bit its [`PairSnapshot::axis`]).
    /// Empty before the first computation. No allocation.
    pub fn pairs_in_base(&self) -> impl Iterator<Item = PairAxis> + '_ {
        self.table().into_iter().flat_map(move |table| {
            let t = self.t_base_root();
            let frame = BaseFrame::new(t, self.base_scale(&t));
            table.pairs().iter().map(move |p| {
                let mut out = PairAxis::empty(p.a, p.b);
                write_pair_in_frame(&mut out, &table, &self.base_twists, p.a, p.b, &frame);
                out
            })
        })
    }

    fn selected(&self, p: &SelectedPair) -> Option<&PairSnapshot> {
        self.computed?;
        self.snapshot
            .pairs
            .iter()
            .find(|s| s.pair.a == p.a && s.pair.b == p.b)
    }

    /// The twist of `b` relative to `a` in the base frame, referred to its origin (a
    /// selected pair; `None` before the first computation).
    pub fn twist(&self, p: &SelectedPair) -> Option<Twist> {
        self.selected(p).map(|s| s.axis.twist)
    }

    /// The class of the axis of a pair: the geometric engine's, or, before it ran,
    /// primary when a one-freedom joint joins it, else unresolved (secondary).
    pub fn pair_class(&self, a: LinkId, b: LinkId) -> AxisClass {
        match self.table() {
            Some(t) => pair_class(self.classes.ready(), self.model.mechanism(), &t, a, b),
            None => AxisClass::Unresolved,
        }
    }
}

fn pair_class(
    classes: Option<&[AxisClass]>,
    mech: &Mechanism,
    table: &AxisTable<'_>,
    a: LinkId,
    b: LinkId,
) -> AxisClass {
    if let (Some(classes), true) = (classes, a != b) {
        return classes[pair_index(mech.links().len(), a, b)];
    }
    if table.axis_between(a, b).primary.is_some() {
        AxisClass::Primary
    } else {
        AxisClass::Unresolved
    }
}

/// The base frame of a snapshot: the map from the table's frame, whether it is the
/// identity, and the scale of zero moved alike.
struct BaseFrame {
    t: Iso3,
    identity: bool,
    scale: MotionScale,
}

impl BaseFrame {
    fn new(t: Iso3, scale: MotionScale) -> Self {
        BaseFrame {
            identity: t == Iso3::identity(),
            t,
            scale,
        }
    }
}

/// Writes into `out` the motion of `b` relative to `a` (ordered as asked), carried from
/// the table's frame into the base frame, its ISA judged on the frame's scale.
/// `base_twists` are the link twists of the table carried into the base frame.
#[inline]
fn write_pair_in_frame(
    out: &mut PairAxis,
    table: &AxisTable<'_>,
    base_twists: &[Twist],
    a: LinkId,
    b: LinkId,
    frame: &BaseFrame,
) {
    let e = table.axis_between(a, b);
    if frame.identity && a == e.a && e.determined {
        // The table's frame and order: its entry, as computed below but for the primary
        // axis's foot point, here not recomputed (the same to rounding).
        *out = *e;
        return;
    }
    // An undetermined pair carries no motion of its own: its twist is only the
    // least-norm completion of the idle freedoms, which no output shows.
    let twist = if e.determined {
        base_twists[b.0] - base_twists[a.0]
    } else {
        Twist::ZERO
    };
    out.a = a;
    out.b = b;
    out.isa = Isa::of(&twist, &frame.scale);
    out.twist = twist;
    out.primary = e.primary.map(|i| transform_isa(&i, &frame.t));
    out.determined = e.determined;
}

/// Lists an ignored name (at most 32 are listed, so a hostile input cannot grow it).
fn push_unknown(list: &mut Vec<String>, name: &str) {
    if list.len() < 32 {
        list.push(name.to_string());
    }
}

fn norm(v: &[Real]) -> Real {
    v.iter().map(|x| x * x).sum::<Real>().sqrt()
}

/// An angle difference wrapped to (-pi, pi].
fn wrap_angle(d: Real) -> Real {
    let tau = std::f64::consts::TAU;
    let r = d - tau * (d / tau).round();
    if r <= -std::f64::consts::PI {
        r + tau
    } else {
        r
    }
}

/// The part of `row` orthogonal to the orthonormal `basis`, normalised; None when it is
/// (nearly) in their span or (nearly) zero.
fn independent_part(basis: &[Vec<Real>], row: &[Real]) -> Option<Vec<Real>> {
    let n0 = norm(row);
    if n0 <= crate::velocity::INPUT_TOL {
        return None;
    }
    let mut r = row.to_vec();
    for e in basis {
        let dot: Real = e.iter().zip(&r).map(|(x, y)| x * y).sum();
        r.iter_mut().zip(e).for_each(|(x, y)| *x -= dot * y);
    }
    let n = norm(&r);
    (n > 1e-6 * n0.max(1.0)).then(|| {
        r.iter_mut().for_each(|x| *x /= n);
        r
    })
}

/// Solves the n x n symmetric positive (semi)definite system `a x = b` in place by
/// Gaussian elimination with partial pivoting; false when singular.
fn solve_dense(a: &mut [Real], n: usize, b: &mut [Real]) -> bool {
    for k in 0..n {
        let p = (k..n)
            .max_by(|&i, &j| a[i * n + k].abs().total_cmp(&a[j * n + k].abs()))
            .unwrap_or(k);
        if a[p * n + k].abs() <= 1e-300 {
            return false;
        }
        if p != k {
            for c in 0..n {
                a.swap(k * n + c, p * n + c);
            }
            b.swap(k, p);
        }
        for i in k + 1..n {
            let f = a[i * n + k] / a[k * n + k];
            for c in k..n {
                a[i * n + c] -= f * a[k * n + c];
            }
            b[i] -= f * b[k];
        }
    }
    for k in (0..n).rev() {
        let s: Real = (k + 1..n).map(|c| a[k * n + c] * b[c]).sum();
        b[k] = (b[k] - s) / a[k * n + k];
    }
    b.iter().all(|x| x.is_finite())
}

/// The links that spin idly, in groups: a group spins when some motion along the free
/// directions moves it alone, rigidly (every other body, and the ground, at rest), as
/// an S-S rod spins about the line of its ball centres, or an S-P-S leg (two bodies on a
/// slide) about its own line. That is: for a moving body `L`, its group is every body
/// whose free twists are `L`'s in every free direction, and the free twists of the
/// bodies outside the group have a rank below the number of free directions.
fn idle_links(model: &KinematicModel, ws: &Workspace) -> Vec<Vec<LinkId>> {
    let mech = model.mechanism();
    let n = mech.links().len();
    let free = ws.free_directions();
    let bodies: Vec<usize> = (0..n)
        .filter(|&b| !model.body_is_frame_only(LinkId(b)))
        .collect();
    let scale = ws.motion_scale();
    let entries = |d: usize, l: usize| -> [Real; 6] {
        let t = ws.free_twist_of(d, LinkId(l));
        let w = t.w * scale.length;
        let v = t.velocity_at(scale.centre);
        [w.x, w.y, w.z, v.x, v.y, v.z]
    };
    let big = (0..free)
        .flat_map(|d| (0..n).map(move |l| (d, l)))
        .map(|(d, l)| entries(d, l).iter().fold(0.0, |a: Real, x| a.max(x.abs())))
        .fold(0.0, Real::max);
    if big == 0.0 {
        return Vec::new();
    }
    let tol = 1e-7 * big;
    let mut grouped = vec![false; n];
    let mut groups = Vec::new();
    for &l in &bodies {
        if grouped[l] || !(0..free).any(|d| entries(d, l).iter().any(|x| x.abs() > tol)) {
            continue;
        }
        let group: Vec<usize> = bodies
            .iter()
            .copied()
            .filter(|&o| {
                (0..free).all(|d| {
                    let (a, b) = (entries(d, l), entries(d, o));
                    (0..6).all(|k| (a[k] - b[k]).abs() <= tol)
                })
            })
            .collect();
        let others: Vec<usize> = bodies
            .iter()
            .copied()
            .filter(|o| !group.contains(o))
            .collect();
        let m = nalgebra::DMatrix::from_fn(6 * others.len().max(1), free, |r, d| {
            others.get(r / 6).map_or(0.0, |&o| entries(d, o)[r % 6])
        });
        if m.svd(false, false).rank(tol) < free {
            for &g in &group {
                grouped[g] = true;
            }
            groups.push(group.into_iter().map(LinkId).collect());
        }
    }
    groups
}

/// The name of a group of links spinning idly together: their names joined by `+`
/// (`rod1` for a binary rod, `leg1_lower+leg1_upper` for an S-P-S leg).
fn spin_name(mech: &Mechanism, group: &[LinkId]) -> String {
    let names: Vec<&str> = group.iter().map(|&l| mech.link(l).name.as_str()).collect();
    names.join("+")
}

/// [`planar`] of the full table, each entry computed without storing it (for a table
/// filled only at the selected pairs).
/// [`planar`] of the whole table of the solved motion in `ws`, without the table: each
/// pair's axis as [`PairAxis::axis`] gives it, from the link twists, the tests of
/// [`planar_step`] on squared norms (no entry built, no square root or division per
/// pair; a joint looked up only for pairs at rest). Stops at the first pair that is not
/// planar.
fn planar_of_every_pair(mech: &Mechanism, ws: &Workspace, length: Real) -> bool {
    let n = mech.links().len();
    let scale = *ws.motion_scale();
    let unit = MotionScale {
        speed: 1.0,
        ..scale
    };
    let twists = &ws.link_twists;
    let zero = scale.rel * scale.speed;
    let (zero2, length2) = (zero * zero, scale.length * scale.length);
    let pitch_tol = 1e-9 * length.max(1e-12);
    let mut first: Option<Vec3> = None;
    for a in 0..n {
        for b in a + 1..n {
            let axis = if ws.free_directions() > 0 {
                crate::axis_table::pair_axis(mech, ws, LinkId(a), LinkId(b)).axis()
            } else {
                let t = twists[b] - twists[a];
                let w2 = t.w.norm_squared();
                if w2 * length2 > zero2 && w2 > 0.0 {
                    // A screw axis (as Isa::of finds it): pitch w.v/|w|^2, direction w/|w|.
                    if t.w.dot(&t.v).abs() > pitch_tol * w2 {
                        return false;
                    }
                    match first {
                        None => first = Some(t.w / w2.sqrt()),
                        Some(d) if d.cross(&t.w).norm_squared() > 1e-18 * w2 => return false,
                        _ => {}
                    }
                    continue;
                }
                if t.velocity_at(scale.centre).norm_squared() > zero2 {
                    continue; // a translation (as Isa::of finds it): no axis to compare
                }
                match Isa::of(&t, &scale) {
                    Isa::Rest => mech
                        .joint_between(LinkId(a), LinkId(b))
                        .map(|j| Isa::of(&ws.screws[mech.joint(j).first_freedom], &unit)),
                    isa => Some(isa),
                }
            };
            if planar_step(axis, length, &mut first) == Some(false) {
                return false;
            }
        }
    }
    first.is_some()
}

/// One entry of [`planar`]: `Some(false)` when `axis` is a screw axis that is not planar
/// with the first one (recorded in `first`).
fn planar_step(axis: Option<Isa>, length: Real, first: &mut Option<Vec3>) -> Option<bool> {
    if let Some(Isa::Screw {
        direction, pitch, ..
    }) = axis
    {
        if pitch.abs() > 1e-9 * length.max(1e-12) {
            return Some(false);
        }
        match *first {
            None => *first = Some(direction),
            Some(d) if d.cross(&direction).norm() > 1e-9 => return Some(false),
            _ => {}
        }
        return Some(true);
    }
    None
}

/// Is every finite axis of the table parallel and pitch-free (a planar instant,
/// `Snapshot::planar`)? `length` is the mechanism's size, the scale of a zero pitch.
pub fn planar(table: &AxisTable<'_>, length: Real) -> bool {
    let mut first: Option<Vec3> = None;
    for p in table.pairs() {
        if planar_step(p.axis(), length, &mut first) == Some(false) {
            return false;
        }
    }
    first.is_some()
}

/// The class of every pair by the geometric engine (thesis method): primary, direct
/// Kennedy, indeterminate, unresolved (found by the velocity analysis only). Falls back
/// to primary/unresolved from the joints if the engine fails, with the reason.
fn kennedy_classes(mech: &Mechanism, ws: &Workspace) -> (Vec<AxisClass>, Option<String>) {
    match crate::kennedy::locate_axes(mech, ws) {
        Ok(table) => (table.pairs.iter().map(|p| p.class).collect(), None),
        Err(e) => {
            let classes = joint_classes(mech);
            (
                classes,
                Some(format!(
                    "geometric engine failed ({e}); axis classes from the joints only"
                )),
            )
        }
    }
}

/// The classes from the joints alone: primary where a joint joins the pair, else
/// unresolved (pair index order).
fn joint_classes(mech: &Mechanism) -> Vec<AxisClass> {
    let n = mech.links().len();
    (0..n)
        .flat_map(|a| (a + 1..n).map(move |b| (a, b)))
        .map(|(a, b)| match mech.joint_between(LinkId(a), LinkId(b)) {
            Some(_) => AxisClass::Primary,
            None => AxisClass::Unresolved,
        })
        .collect()
}

/// An ISA carried by the rigid transform `t_a_b` (from frame b to frame a).
pub fn transform_isa(isa: &Isa, t_a_b: &Iso3) -> Isa {
    match *isa {
        Isa::Screw {
            direction,
            point,
            pitch,
            rate,
        } => {
            let d = t_a_b.rotation * direction;
            let p = t_a_b.transform_point(&point.into()).coords;
            // Foot of the perpendicular from the new origin.
            let foot = p - d * p.dot(&d);
            Isa::Screw {
                direction: d,
                point: foot,
                pitch,
                rate,
            }
        }
        Isa::Translation { direction, speed } => Isa::Translation {
            direction: t_a_b.rotation * direction,
            speed,
        },
        Isa::Rest => Isa::Rest,
    }
}

/// The pairs of `pairs` shown where a display has room for at most `cap` of them (the
/// node's markers and twist topics on a big model: 200 links give 19,900 pairs): first
/// every pair that has the link `base` (the base frame) as one of its links, then the
/// others, each in selection order, until `cap` are taken; `cap` 0 means no limit.
/// `shown[i]` is set for the pairs taken (resized to `pairs.len()`); returns how many
/// were left out. Does not allocate once `shown` has the selection's size.
pub fn shown_pairs<'a, I>(pairs: I, base: &str, cap: usize, shown: &mut Vec<bool>) -> usize
where
    I: ExactSizeIterator<Item = &'a SelectedPair> + Clone,
{
    let n = pairs.len();
    shown.clear();
    shown.resize(n, false);
    if cap == 0 || n <= cap {
        shown.iter_mut().for_each(|s| *s = true);
        return 0;
    }
    let mut taken = 0;
    for on_base in [true, false] {
        for (i, p) in pairs.clone().enumerate() {
            if taken == cap {
                break;
            }
            if (p.a_name == base || p.b_name == base) == on_base && !shown[i] {
                shown[i] = true;
                taken += 1;
            }
        }
    }
    n - taken
}

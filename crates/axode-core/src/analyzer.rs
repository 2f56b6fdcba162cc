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

use crate::axis_table::{axis_table, compute_axis_table, AxisTable, PairAxis};
use crate::isa::{Isa, MotionScale};
use crate::kennedy::AxisClass;
use crate::kinematics::{rotation_vector, KinematicModel};
use crate::math::{Iso3, Real, Vec3};
use crate::mechanism::{pair_index, LinkId, Mechanism};
use crate::position::{PositionError, PositionSolver};
use crate::screw::Twist;
use crate::velocity::{self, Input, VelocityError};
use crate::workspace::Workspace;
use std::collections::HashMap;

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
}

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
    /// Measured joints (model joint index, coordinate, value, last rate), in first-seen order.
    measured: Vec<Measured>,
    slot: HashMap<usize, usize>,
    had_velocity: bool,
    given: Vec<(usize, Real)>,
    inputs: Vec<Input>,
    computed: Option<Computed>,
    nominal_mobility: Option<usize>,
    body_link: Vec<usize>,
    snapshot: Snapshot,
    /// The class of every pair (pair index order) from the geometric engine, found once
    /// per model at the first computed instant (it allocates and takes ~0.2 ms on an
    /// eight-bar, so it is not on the per-update path).
    classes: Option<Vec<AxisClass>>,
    /// Why the geometric engine failed, until [`Analyzer::take_warning`].
    warning: Option<String>,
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
                        .find(|&l| model.body_of(l) == b)
                        .unwrap_or(root)
                })
        })
        .collect();
    let body = |name: &str, pair: &str| -> Result<LinkId, SetupError> {
        let l = model.link_id(name).ok_or_else(|| SetupError::UnknownLink {
            pair: pair.to_string(),
            link: name.to_string(),
        })?;
        Ok(LinkId(model.body_of(l)))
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
            let g = LinkId(model.body_of(base_link));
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

#[derive(Clone, Copy, Debug)]
struct Measured {
    joint: usize,
    coord: usize,
    value: Real,
    rate: Real,
}

impl Analyzer {
    /// Builds the analyzer: the base frame (empty = the URDF root) and the pair selection.
    pub fn new(
        model: KinematicModel,
        base_frame: &str,
        pairs: &PairSelection,
    ) -> Result<Analyzer, SetupError> {
        let s = select(&model, base_frame, pairs)?;
        let solver = PositionSolver::new(&model);
        let ws = Workspace::new(model.mechanism());
        let coords = model.coords();
        let mut a = Analyzer {
            solver,
            ws,
            base_link: 0,
            base_frame: String::new(),
            pairs: Vec::new(),
            measured: Vec::with_capacity(coords),
            slot: HashMap::with_capacity(coords),
            had_velocity: false,
            given: Vec::with_capacity(coords),
            inputs: Vec::with_capacity(coords),
            computed: None,
            nominal_mobility: None,
            body_link: Vec::new(),
            snapshot: Snapshot::default(),
            classes: None,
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

    /// Validates one input (`positions` as long as `names`; `velocities` empty or as long)
    /// and merges it into the measured state.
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
            if names[..i].iter().any(|m| m.as_ref() == name) {
                return Err(Rejected::Duplicate(name.to_string()));
            }
        }
        let mut out = Ingested::default();
        for (i, name) in names.iter().enumerate() {
            let name = name.as_ref();
            let Some(j) = self.model.joint_id(name) else {
                out.unknown.push(name.to_string());
                continue;
            };
            let jt = &self.model.joints()[j];
            if jt.jtype.coords() != 1 {
                out.unknown.push(name.to_string());
                continue;
            }
            let rate = velocities.get(i).copied().unwrap_or(1.0);
            match self.slot.get(&j) {
                Some(&s) => {
                    self.measured[s].value = positions[i];
                    self.measured[s].rate = rate;
                }
                None => {
                    self.slot.insert(j, self.measured.len());
                    self.measured.push(Measured {
                        joint: j,
                        coord: jt.first_coord,
                        value: positions[i],
                        rate,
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

    /// Solves the instant from the measured state and builds its [`Snapshot`].
    pub fn compute(&mut self) -> Result<&Snapshot, ComputeError> {
        if self.measured.is_empty() {
            return Err(ComputeError::NoInput);
        }
        self.given.clear();
        for m in &self.measured {
            if self.model.joints()[m.joint].mimic.is_none() {
                self.given.push((m.coord, m.value));
            }
        }
        let report = self.solver.solve(&self.model, &self.given)?;
        self.solver.write_screws(&self.model, &mut self.ws)?;
        let mech = self.model.mechanism();
        let analysis = velocity::analyse(mech, &mut self.ws, self.nominal_mobility)?;
        if self.nominal_mobility.is_none() {
            self.nominal_mobility = Some(analysis.mobility);
        }
        let mobility = analysis.mobility;
        let mut unit_rate = !self.had_velocity;
        self.inputs.clear();
        for m in &self.measured {
            if self.inputs.len() == mobility {
                break;
            }
            let jt = &self.model.joints()[m.joint];
            if jt.mimic.is_some() {
                continue;
            }
            if let Some(mj) = jt.mech_joint {
                self.inputs.push(Input {
                    joint: mj,
                    freedom: 0,
                    rate: if unit_rate { 1.0 } else { m.rate },
                });
            }
        }
        let mut solved = velocity::solve_rates(mech, &mut self.ws, &self.inputs);
        if solved.is_err() && !unit_rate {
            // Measured rates that do not fit (or a locked input): fall back to unit rates.
            unit_rate = true;
            self.inputs.iter_mut().for_each(|i| i.rate = 1.0);
            solved = velocity::solve_rates(mech, &mut self.ws, &self.inputs);
        }
        if solved.is_err() {
            // A toggle position of the input, or no usable input: the null-space motion.
            unit_rate = true;
            velocity::solve_rates_normalized(mech, &mut self.ws)?;
        }
        compute_axis_table(mech, &mut self.ws);
        if self.classes.is_none() {
            let (classes, warning) = kennedy_classes(mech, &self.ws);
            self.classes = Some(classes);
            self.warning = warning;
        }
        self.computed = Some(Computed {
            mobility,
            unit_rate,
            residual: report.residual,
        });
        self.build_snapshot();
        Ok(&self.snapshot)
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
        let snap = &mut self.snapshot;
        snap.mobility = c.mobility;
        snap.unit_rate = c.unit_rate;
        snap.residual = c.residual;
        for (i, p) in self.pairs.iter().enumerate() {
            let class = pair_class(self.classes.as_deref(), mech, &table, p.a, p.b);
            let s = &mut snap.pairs[i];
            s.axis = pair_in_frame(&table, p.a, p.b, &t, &scale);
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
        snap.planar = planar(&table, snap.length);
    }

    /// The axis table of the last computed instant (URDF root frame).
    pub fn table(&self) -> Option<AxisTable<'_>> {
        self.computed
            .map(|_| axis_table(self.model.mechanism(), &self.ws))
    }

    /// The transform from the URDF root frame to the base frame.
    pub fn t_base_root(&self) -> Iso3 {
        self.solver.poses()[self.base_link].inverse()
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
            let scale = self.base_scale(&t);
            table
                .pairs()
                .iter()
                .map(move |p| pair_in_frame(&table, p.a, p.b, &t, &scale))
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
            Some(t) => pair_class(self.classes.as_deref(), self.model.mechanism(), &t, a, b),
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

/// The motion of `b` relative to `a` (ordered as asked), carried from the table's frame
/// into the frame `t` maps to, its ISA judged on `scale` (the table's, moved alike).
fn pair_in_frame(
    table: &AxisTable<'_>,
    a: LinkId,
    b: LinkId,
    t: &Iso3,
    scale: &MotionScale,
) -> PairAxis {
    let e = *table.axis_between(a, b);
    let twist = table.twist_between(a, b).transformed(t);
    PairAxis {
        a,
        b,
        twist,
        isa: Isa::of(&twist, scale),
        primary: e.primary.map(|i| transform_isa(&i, t)),
    }
}

/// Is every finite axis of the table parallel and pitch-free (a planar instant,
/// `Snapshot::planar`)? `length` is the mechanism's size, the scale of a zero pitch.
pub fn planar(table: &AxisTable<'_>, length: Real) -> bool {
    let mut first: Option<Vec3> = None;
    for p in table.pairs() {
        if let Some(Isa::Screw {
            direction, pitch, ..
        }) = p.axis()
        {
            if pitch.abs() > 1e-9 * length.max(1e-12) {
                return false;
            }
            match first {
                None => first = Some(direction),
                Some(d) if d.cross(&direction).norm() > 1e-9 => return false,
                _ => {}
            }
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
            let n = mech.links().len();
            let classes = (0..n)
                .flat_map(|a| (a + 1..n).map(move |b| (a, b)))
                .map(|(a, b)| match mech.joint_between(LinkId(a), LinkId(b)) {
                    Some(_) => AxisClass::Primary,
                    None => AxisClass::Unresolved,
                })
                .collect();
            (
                classes,
                Some(format!(
                    "geometric engine failed ({e}); axis classes from the joints only"
                )),
            )
        }
    }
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

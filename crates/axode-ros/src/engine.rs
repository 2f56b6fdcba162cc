//! The node's computation, free of DDS: JointState in, axis table out.
//!
//! [`Engine::ingest`] validates a JointState and merges it into the measured state
//! (partial messages are normal: unknown names are ignored and reported, joints not in
//! the message keep their last value). [`Engine::compute`] then solves the position
//! closure from every measured joint (warm-started), the velocities (the measured rates
//! of the first `mobility` measured joints, or a unit rate of them when the message had
//! no velocities), and the axis table; the outputs are read from the engine in the base
//! frame. Ingesting is cheap, so a burst is coalesced by ingesting all of it and computing
//! once.

use super::params::PairSelection;
use axode_core::axis_table::{axis_table, compute_axis_table, AxisTable};
use axode_core::isa::Isa;
use axode_core::kinematics::{rotation_vector, KinematicModel};
use axode_core::math::{Iso3, Real, Vec3};
use axode_core::mechanism::LinkId;
use axode_core::position::PositionSolver;
use axode_core::screw::Twist;
use axode_core::velocity::{self, Input, VelocityError};
use axode_core::workspace::Workspace;
use axode_msg::axode::{ScrewAxis, ScrewAxisArray};
use axode_msg::frame::{
    fill_frame, AxisFrame, FrameError, FrameModel, FrameStamp, PairRecord, FRAME_FLAG_UNIT_RATE,
    MOTION_SCREW, PAIR_FLAG_JOINT_AXIS,
};
use axode_msg::sensor::JointState;
use axode_msg::set_str;
use axode_msg::std::Header;
use std::collections::{BTreeSet, HashMap};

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

/// Why a JointState was rejected (nothing of it is used).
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

/// What [`Engine::ingest`] did with an accepted message.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Ingested {
    /// Joints of the model whose position was updated.
    pub used: usize,
    /// Names that are not one-coordinate joints of the model (ignored).
    pub unknown: Vec<String>,
}

/// Why no axis table could be computed (the last good state is kept).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum ComputeError {
    /// No joint position has been received yet.
    #[error("no joint position received yet")]
    NoInput,
    /// The position closure failed.
    #[error(transparent)]
    Position(#[from] axode_core::position::PositionError),
    /// The velocity analysis failed.
    #[error(transparent)]
    Velocity(#[from] VelocityError),
}

/// Result of a successful [`Engine::compute`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Computed {
    /// Mobility at this instant.
    pub mobility: usize,
    /// Rates are for unit input rates (no measured velocities, or they could not be used).
    pub unit_rate: bool,
    /// Position residual.
    pub residual: Real,
}

/// Errors of building an engine.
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

/// Every per-model state of the node.
#[derive(Debug)]
pub struct Engine {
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
    frame_positions: Vec<Real>,
    /// `ScrewAxis::CLASS_*` of every pair (pair index order) from the geometric engine,
    /// found once per model at the first computed instant (it allocates and takes ~0.2 ms
    /// on an eight-bar, so it is not on the per-update path).
    classes: Option<Vec<u8>>,
}

/// The base link and the selected pairs of a model (what [`Engine::new`] and
/// [`Engine::reselect`] check and set).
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

impl Engine {
    /// Builds the engine: the base frame (empty = the URDF root) and the pair selection.
    pub fn new(
        model: KinematicModel,
        base_frame: &str,
        pairs: &PairSelection,
    ) -> Result<Engine, SetupError> {
        let Selection {
            base_link,
            base_frame,
            pairs: selected,
            body_link,
        } = select(&model, base_frame, pairs)?;
        let solver = PositionSolver::new(&model);
        let ws = Workspace::new(model.mechanism());
        let coords = model.coords();
        Ok(Engine {
            solver,
            ws,
            base_link,
            base_frame,
            pairs: selected,
            measured: Vec::with_capacity(coords),
            slot: HashMap::with_capacity(coords),
            had_velocity: false,
            given: Vec::with_capacity(coords),
            inputs: Vec::with_capacity(coords),
            computed: None,
            nominal_mobility: None,
            body_link,
            frame_positions: Vec::with_capacity(model.mechanism().freedoms()),
            classes: None,
            model,
        })
    }

    /// Changes the base frame and the pair selection of the running engine (the
    /// parameters `base_frame` and `pairs` set at runtime). All or nothing: on an error
    /// the engine is unchanged. The measured state and the last computed instant are
    /// kept (the outputs are read in the base frame, so they follow at once).
    pub fn reselect(&mut self, base_frame: &str, pairs: &PairSelection) -> Result<(), SetupError> {
        let s = select(&self.model, base_frame, pairs)?;
        self.base_link = s.base_link;
        self.base_frame = s.base_frame;
        self.pairs = s.pairs;
        self.body_link = s.body_link;
        Ok(())
    }

    /// Would [`Engine::reselect`] accept this base frame and selection?
    pub fn check_selection(
        &self,
        base_frame: &str,
        pairs: &PairSelection,
    ) -> Result<(), SetupError> {
        select(&self.model, base_frame, pairs).map(|_| ())
    }

    /// The model.
    pub fn model(&self) -> &KinematicModel {
        &self.model
    }

    /// The base frame's name (a URDF link).
    pub fn base_frame(&self) -> &str {
        &self.base_frame
    }

    /// The selected pairs.
    pub fn pairs(&self) -> &[SelectedPair] {
        &self.pairs
    }

    /// The joints that drive the mechanism in the demo: the model's non-mimic
    /// one-coordinate tree joints, in URDF order.
    pub fn actuated_joints(&self) -> Vec<String> {
        self.model
            .joints()
            .iter()
            .filter(|j| !j.closure && j.mimic.is_none() && j.jtype.coords() == 1)
            .map(|j| j.name.clone())
            .collect()
    }

    /// Validates `js` and merges it into the measured state.
    pub fn ingest(&mut self, js: &JointState) -> Result<Ingested, Rejected> {
        let n = js.name.len();
        if js.position.len() != n {
            return Err(Rejected::PositionLength {
                names: n,
                positions: js.position.len(),
            });
        }
        if !js.velocity.is_empty() && js.velocity.len() != n {
            return Err(Rejected::VelocityLength {
                names: n,
                velocities: js.velocity.len(),
            });
        }
        for (i, name) in js.name.iter().enumerate() {
            if !js.position[i].is_finite() {
                return Err(Rejected::NonFinite {
                    what: "position",
                    joint: name.clone(),
                });
            }
            if js.velocity.get(i).is_some_and(|v| !v.is_finite()) {
                return Err(Rejected::NonFinite {
                    what: "velocity",
                    joint: name.clone(),
                });
            }
            if js.name[..i].contains(name) {
                return Err(Rejected::Duplicate(name.clone()));
            }
        }
        let mut out = Ingested::default();
        for (i, name) in js.name.iter().enumerate() {
            let Some(j) = self.model.joint_id(name) else {
                out.unknown.push(name.clone());
                continue;
            };
            let jt = &self.model.joints()[j];
            if jt.jtype.coords() != 1 {
                out.unknown.push(name.clone());
                continue;
            }
            let rate = js.velocity.get(i).copied().unwrap_or(1.0);
            match self.slot.get(&j) {
                Some(&s) => {
                    self.measured[s].value = js.position[i];
                    self.measured[s].rate = rate;
                }
                None => {
                    self.slot.insert(j, self.measured.len());
                    self.measured.push(Measured {
                        joint: j,
                        coord: jt.first_coord,
                        value: js.position[i],
                        rate,
                    });
                }
            }
            out.used += 1;
        }
        if out.used > 0 {
            self.had_velocity = !js.velocity.is_empty();
        }
        Ok(out)
    }

    /// Solves the instant from the measured state.
    pub fn compute(&mut self) -> Result<Computed, ComputeError> {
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
            self.classes = Some(kennedy_classes(mech, &self.ws));
        }
        let c = Computed {
            mobility,
            unit_rate,
            residual: report.residual,
        };
        self.computed = Some(c);
        Ok(c)
    }

    /// The `~/axes` message of the instant `c`: every selected pair's axis, stamped
    /// `header`.
    pub fn axis_array(&self, header: &Header, c: Computed) -> ScrewAxisArray {
        let mut out = ScrewAxisArray::default();
        self.axis_array_into(header, c, &mut out);
        out
    }

    /// [`Engine::axis_array`] into `out`, refilled in place: its strings and axes keep
    /// their buffers (no allocation once they have grown to the instant's size).
    pub fn axis_array_into(&self, header: &Header, c: Computed, out: &mut ScrewAxisArray) {
        out.header.set(header.stamp, &header.frame_id);
        set_str(&mut out.mechanism, self.model().name());
        out.mobility = c.mobility as u32;
        out.unit_rate = c.unit_rate;
        let mut n = 0;
        for p in self.pairs() {
            if n == out.axes.len() {
                out.axes.push(ScrewAxis::default());
            }
            if self.screw_axis_into(p, &mut out.axes[n]) {
                n += 1;
            }
        }
        out.axes.truncate(n);
    }

    /// The last computed instant.
    pub fn computed(&self) -> Option<Computed> {
        self.computed
    }

    /// The axis table of the last computed instant (root frame of the URDF).
    pub fn table(&self) -> Option<AxisTable<'_>> {
        self.computed
            .map(|_| axis_table(self.model.mechanism(), &self.ws))
    }

    /// Pose of the base frame in the URDF root frame at the current configuration.
    fn t_root_base(&self) -> Iso3 {
        self.solver.poses()[self.base_link]
    }

    /// The transform from the URDF root frame to the base frame.
    pub fn t_base_root(&self) -> Iso3 {
        self.t_root_base().inverse()
    }

    /// Origin of the (URDF link of) Mechanism link `l`, in the base frame.
    pub fn link_origin(&self, l: LinkId) -> Vec3 {
        let p = self.solver.poses()[self.body_link[l.0]].translation.vector;
        self.t_base_root().transform_point(&p.into()).coords
    }

    /// The twist of `b` relative to `a` in the base frame, referred to its origin.
    pub fn twist(&self, p: &SelectedPair) -> Option<Twist> {
        let t = self.table()?.twist_between(p.a, p.b);
        Some(t.transformed(&self.t_base_root()))
    }

    /// The axis of a selected pair in the base frame (`None` for a pair at rest with no
    /// joint of its own, or before the first computation).
    pub fn axis(&self, p: &SelectedPair) -> Option<Isa> {
        let e = self.table()?.axis_between(p.a, p.b);
        let isa = e.axis()?;
        Some(transform_isa(&isa, &self.t_base_root()))
    }

    /// The axis array entry of a selected pair, in the base frame, ordered as selected.
    pub fn screw_axis(&self, p: &SelectedPair) -> Option<ScrewAxis> {
        let mut m = ScrewAxis::default();
        self.screw_axis_into(p, &mut m).then_some(m)
    }

    /// [`Engine::screw_axis`] into `m` (its strings reused); false, `m` unchanged, when
    /// there is none.
    pub fn screw_axis_into(&self, p: &SelectedPair, m: &mut ScrewAxis) -> bool {
        let Some(table) = self.table() else {
            return false;
        };
        let e = *table.axis_between(p.a, p.b);
        let t = self.t_base_root();
        let mut e2 = e;
        // Order as selected (b relative to a) and express in the base frame.
        e2.a = p.a;
        e2.b = p.b;
        e2.twist = table.twist_between(p.a, p.b).transformed(&t);
        e2.isa = Isa::of(&e2.twist, &scale_in(self));
        e2.primary = e.primary.map(|i| transform_isa(&i, &t));
        m.set_motion(&e2);
        set_str(&mut m.a, &p.a_name);
        set_str(&mut m.b, &p.b_name);
        m.axis_class = self.pair_class(p.a, p.b);
        true
    }

    /// The class (`ScrewAxis::CLASS_*`) of the axis of a pair: primary when a
    /// one-freedom joint joins it, else secondary. `~/axes` and the iceoryx2 frame
    /// both take it from here.
    pub fn pair_class(&self, a: LinkId, b: LinkId) -> u8 {
        if let (Some(classes), true) = (&self.classes, a != b) {
            let n = self.model.mechanism().links().len();
            return classes[axode_core::mechanism::pair_index(n, a, b)];
        }
        match self.table() {
            Some(t) if t.axis_between(a, b).primary.is_some() => ScrewAxis::CLASS_PRIMARY,
            _ => ScrewAxis::CLASS_SECONDARY,
        }
    }

    /// The frame model of the current mechanism, with `base_frame` as the frame id.
    pub fn frame_model(&self) -> Result<FrameModel, FrameError> {
        FrameModel::new(self.model.mechanism(), &self.base_frame)
    }

    /// Writes the last computed instant into `frame` (no allocation): the stamp, the
    /// joint positions (one per Mechanism freedom: the configuration of each joint,
    /// the rotation vector of a spherical joint, 0 for a virtual helical pair), the
    /// solved rates, and the ISA of every link pair expressed in the base frame, with
    /// the node's class. `model` comes from [`Engine::frame_model`] for this engine.
    pub fn fill_frame(
        &mut self,
        model: &FrameModel,
        stamp: FrameStamp,
        frame: &mut AxisFrame,
    ) -> Result<(), FrameError> {
        let mech = self.model.mechanism();
        self.frame_positions.clear();
        self.frame_positions.resize(mech.freedoms(), 0.0);
        let q = self.solver.q();
        for jt in self.model.joints() {
            let Some(mj) = jt.mech_joint else { continue };
            let mjoint = mech.joint(mj);
            let out = &mut self.frame_positions[mjoint.freedoms()];
            if let Some(s) = jt.sphere {
                let r = rotation_vector(&self.solver.sphere_rotations()[s]);
                if out.len() == 3 {
                    out.copy_from_slice(&[r.x, r.y, r.z]);
                }
            } else if jt.jtype.coords() == out.len() {
                out.copy_from_slice(&q[jt.first_coord..jt.first_coord + out.len()]);
            }
        }
        fill_frame(model, mech, &self.ws, &self.frame_positions, stamp, frame)?;
        frame.flags = match self.computed {
            Some(c) if c.unit_rate => FRAME_FLAG_UNIT_RATE,
            _ => 0,
        };
        let n = frame.pair_count as usize;
        let base_is_root = self.base_link == self.model.root();
        let t = self.t_base_root();
        for k in 0..n {
            let rec = &mut frame.pairs[k];
            rec.class = self.pair_class(LinkId(rec.a as usize), LinkId(rec.b as usize));
            if !base_is_root {
                transform_record(rec, &t);
            }
        }
        Ok(())
    }
}

/// The class of every pair by the geometric engine (thesis method): primary, direct
/// Kennedy, indeterminate; pairs it leaves unresolved are "secondary" (found by the
/// velocity analysis only). Falls back to primary/secondary if the engine fails.
fn kennedy_classes(mech: &axode_core::Mechanism, ws: &Workspace) -> Vec<u8> {
    use axode_core::kennedy::{locate_axes, AxisClass};
    match locate_axes(mech, ws) {
        Ok(table) => table
            .pairs
            .iter()
            .map(|p| match p.class {
                AxisClass::Primary => ScrewAxis::CLASS_PRIMARY,
                AxisClass::Direct => ScrewAxis::CLASS_KENNEDY,
                AxisClass::Indeterminate => ScrewAxis::CLASS_INDETERMINATE,
                AxisClass::Unresolved => ScrewAxis::CLASS_SECONDARY,
            })
            .collect(),
        Err(e) => {
            crate::node_warn!("geometric engine failed ({e}); axis classes from the joints only");
            mech.links()
                .iter()
                .enumerate()
                .flat_map(|(a, _)| (a + 1..mech.links().len()).map(move |b| (a, b)))
                .map(|(a, b)| match mech.joint_between(LinkId(a), LinkId(b)) {
                    Some(_) => ScrewAxis::CLASS_PRIMARY,
                    None => ScrewAxis::CLASS_SECONDARY,
                })
                .collect()
        }
    }
}

/// A frame's pair record carried into another frame by `t_a_b` (as [`transform_isa`]).
fn transform_record(rec: &mut PairRecord, t: &Iso3) {
    let v = |a: [f64; 3]| Vec3::new(a[0], a[1], a[2]);
    let arr = |v: Vec3| [v.x, v.y, v.z];
    let d = t.rotation * v(rec.direction);
    rec.direction = arr(d);
    if rec.pitch.is_finite()
        && (rec.motion == MOTION_SCREW || rec.flags & PAIR_FLAG_JOINT_AXIS != 0)
    {
        let p = t.transform_point(&v(rec.point).into()).coords;
        rec.point = arr(p - d * p.dot(&d));
    }
}

fn scale_in(e: &Engine) -> axode_core::isa::MotionScale {
    // Zero is judged on the same scale as the table, moved to the base frame.
    let mut s = *e.ws.motion_scale();
    s.centre = e.t_base_root().transform_point(&s.centre.into()).coords;
    s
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

/// Names seen in JointStates that are not joints of the model, reported at most once
/// per `period` (a throttled warning).
#[derive(Debug)]
pub struct UnknownNames {
    names: BTreeSet<String>,
    last: Option<std::time::Instant>,
    period: std::time::Duration,
    /// Messages with unknown names since the last report.
    pub count: u64,
}

impl UnknownNames {
    /// Reports at most once per `period`.
    pub fn new(period: std::time::Duration) -> Self {
        UnknownNames {
            names: BTreeSet::new(),
            last: None,
            period,
            count: 0,
        }
    }

    /// Notes the unknown names of one message; returns the warning text when one is due.
    pub fn note(&mut self, unknown: &[String], now: std::time::Instant) -> Option<String> {
        if unknown.is_empty() {
            return None;
        }
        self.count += 1;
        for u in unknown {
            if self.names.len() < 64 {
                self.names.insert(u.clone());
            }
        }
        if self
            .last
            .is_some_and(|t| now.duration_since(t) < self.period)
        {
            return None;
        }
        self.last = Some(now);
        let list: Vec<&str> = self.names.iter().map(String::as_str).collect();
        let msg = format!(
            "ignoring joint names that are not one-coordinate joints of the model: {} ({} message(s))",
            list.join(", "),
            self.count
        );
        self.names.clear();
        self.count = 0;
        Some(msg)
    }
}

//! The immutable kinematic model of a closed chain loaded from URDF: every joint's
//! placement in its parent link frame, its type and axis, the spanning tree and the
//! loop closures, and the [`Mechanism`] (topology) the velocity analysis works on.
//!
//! ## Geometry
//! Each joint `j` joins a parent link `P` and a child link `C`. Its *joint frame* `J`
//! sits at `origin_j` in `P`'s frame; the joint's own motion is `M_j(q_j)`, a rigid
//! motion expressed in `J`:
//!
//! | type | coordinates | `M(q)` |
//! |---|---|---|
//! | revolute, continuous | angle `q0` | `Rot(a, q0)` |
//! | prismatic | length `q0` | `Trans(a q0)` |
//! | helical (pitch h) | angle `q0` | `Rot(a, q0) Trans(h a q0)` |
//! | cylindrical | angle `q0`, length `q1` | `Rot(a, q0) Trans(a q1)` |
//! | universal | angles `q0, q1` | `Rot(a, q0) Rot(a2, q1)` (a2 turns with q0) |
//! | spherical | a rotation `R` | `R` |
//! | fixed | none | identity |
//!
//! For a **tree joint** the child's frame is the joint frame after the motion:
//! `T_0_C = T_0_P origin_j M_j(q_j)`. A **closure** (a `<loop_joint>`, an extra
//! `<joint>` whose child already has a parent, or a sidecar entry) does not place a
//! link; it states that the joint frame seen from `link1 = P` (through the closure's own
//! motion) and from `link2 = C` coincide:
//!
//! `T_a = T_0_P origin_j M_j(q_j)`, `T_b = T_0_C child_origin_j`, and the
//! **closure error** is the twist `xi = log(T_a T_b^-1)` in the base frame (`[w; v_O]`),
//! zero exactly when the loop is closed.
//!
//! ## Screws
//! A change `dq` of a freedom with unit screw `S` (base frame, `[w; v_O]`) moves every
//! link below the joint by `exp(S dq)` from the left, so to first order
//! `xi(q + dq) = xi(q) + sum_f c_lf S_f dq_f`, with `c_lf = +1` for joints on the tree
//! path from the root to `link1` of loop `l` (and the closure itself), `-1` on the path
//! to `link2`, common joints cancelling. This is the loop-closure matrix of the velocity
//! analysis ([`crate::velocity`]): the position solver's Jacobian and the velocity
//! constraints are the same screws. The screw of a one-freedom joint is its axis carried
//! into the base frame, `Ad(T_0_P origin_j) X`, with `X = [a; 0]` (R), `[0; a]` (P) or
//! `[a; h a]` (H); the second axis of a universal joint is carried by
//! `T_0_P origin_j Rot(a, q0)`; a spherical joint has the three rotations about the
//! axes of `T_0_P origin_j` through its centre.
//!
//! ## Index spaces
//! The model numbers what the file declares, with plain `usize` indices:
//!
//! | index | into | e.g. |
//! |---|---|---|
//! | URDF link `l` | [`KinematicModel::links`] (document order) | [`ModelJoint::parent`], [`KinematicModel::root`], [`KinematicModel::link_id`], the `poses` of [`KinematicModel::link_poses`] |
//! | URDF joint `j` | [`KinematicModel::joints`] (declaration order, fixed joints and closures included) | [`KinematicModel::tree`], [`KinematicModel::closures`], [`KinematicModel::joint_id`], [`ModelJoint::mimic`], [`VirtualHelical`] |
//! | coordinate `c` | the configuration vector `q` ([`KinematicModel::coords`]) | [`ModelJoint::first_coord`] |
//! | freedom `f` | all URDF joints' freedoms ([`KinematicModel::freedoms`]) | [`ModelJoint::first_freedom`], [`KinematicModel::freedom_joint`] |
//!
//! The [`Mechanism`]'s typed ids are another space: a [`LinkId`] is a rigid body
//! (URDF link `l` belongs to [`KinematicModel::body_of`]`(l)`; several links joined by
//! fixed joints share one) and a [`JointId`] a non-fixed joint
//! ([`ModelJoint::mech_joint`]; a fixed joint has none) or a virtual helical pair
//! ([`VirtualHelical::mech_joint`]). The Mechanism's freedoms ([`crate::Joint::freedoms`])
//! are numbered apart from the URDF freedoms. Where the model hands out a Mechanism
//! index it is typed; a plain `usize` is always a URDF one.
//!
//! ## Rigid bodies and the Mechanism
//! A URDF `fixed` joint is not a freedom: links joined by fixed joints (tree or closure)
//! form one rigid body, which is one link of the [`Mechanism`], named after its link
//! nearest the root. The Mechanism's joints are the non-fixed URDF joints, with the
//! URDF names. A prismatic joint that mimics an adjacent coaxial revolute
//! (`q_P = m q_R + offset`) is a helical pair of pitch `m` between the outer links; the
//! Mechanism gets an extra helical joint named `<prismatic>+<revolute>` between them,
//! which closes a trivial loop and so adds exactly the mimic constraint to the velocity
//! analysis. Every other mimic (gear pairs, non-coaxial or non-adjacent joints) is a rate
//! [`crate::mechanism::Coupling`] of the Mechanism, one constraint row
//! `qdot_slave = multiplier * qdot_master`.

use crate::joint::JointKind;
use crate::load_error::UrdfError;
use crate::math::{Iso3, Real, Rot3, Vec3};
use crate::mechanism::{JointId, LinkId, Mechanism, MechanismBuilder};
use crate::screw::Twist;
use crate::velocity::VelocityError;
use crate::workspace::Workspace;
use nalgebra::{Translation3, Unit};
use std::collections::HashMap;

/// The loader's name for [`JointKind`], the one joint-type enum (kept so that
/// `kinematics::JointKind::Revolute` and the like still name the same type).
pub type JointType = JointKind;

/// How a joint was declared.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Declared {
    /// A standard `<joint>` (a tree joint, or a closure when its child already has a parent).
    Joint,
    /// A `<loop_joint>`.
    LoopJoint,
    /// An entry of a YAML closure sidecar.
    Sidecar,
}

/// `value = multiplier * value(joint) + offset`.
#[derive(Clone, Debug, PartialEq)]
pub struct MimicSpec {
    /// The master joint.
    pub joint: String,
    /// Multiplier (1 by default).
    pub multiplier: Real,
    /// Offset (0 by default).
    pub offset: Real,
}

/// A link as read from the file.
#[derive(Clone, Debug, PartialEq)]
pub struct LinkSpec {
    /// Its name.
    pub name: String,
    /// True when it has an inertial, visual or collision element (false for dummy frames).
    pub has_geometry: bool,
    /// A frame the loader made between the joints of one body (MJCF's several joints in
    /// one `<body>`): never a body of its own.
    pub frame_only: bool,
}

/// A joint as read from the file (tree joint or closure), before validation.
#[derive(Clone, Debug, PartialEq)]
pub struct JointSpec {
    /// Its name.
    pub name: String,
    /// Its type.
    pub jtype: JointKind,
    /// How it was declared.
    pub declared: Declared,
    /// Parent link (`<parent>`, `link1`).
    pub parent: String,
    /// Child link (`<child>`, `link2`).
    pub child: String,
    /// The joint frame in the parent's frame (`<origin>`, `link1` xyz/rpy).
    pub origin: Iso3,
    /// The joint frame in the child's frame (identity for standard joints; `link2` xyz/rpy).
    pub child_origin: Iso3,
    /// The axis in the joint frame (not yet normalised).
    pub axis: Vec3,
    /// The second axis of a universal joint.
    pub axis2: Option<Vec3>,
    /// A mimic relation.
    pub mimic: Option<MimicSpec>,
}

/// A validated joint of the model.
#[derive(Clone, Debug, PartialEq)]
pub struct ModelJoint {
    /// Its name.
    pub name: String,
    /// Its type.
    pub jtype: JointKind,
    /// How it was declared.
    pub declared: Declared,
    /// Parent link index (`link1` of a closure).
    pub parent: usize,
    /// Child link index (`link2` of a closure).
    pub child: usize,
    /// Joint frame in the parent's frame.
    pub origin: Iso3,
    /// Joint frame in the child's frame (identity for tree joints).
    pub child_origin: Iso3,
    /// Unit axis in the joint frame.
    pub axis: Vec3,
    /// Unit second axis (universal joints; `axis` otherwise).
    pub axis2: Vec3,
    /// True for a closure (not a tree edge).
    pub closure: bool,
    /// Index of its first coordinate in the configuration vector.
    pub first_coord: usize,
    /// Index of its rotation among the spherical joints' rotations.
    pub sphere: Option<usize>,
    /// Index of its first freedom (in the vector of all freedoms).
    pub first_freedom: usize,
    /// `(master joint index, multiplier, offset)`.
    pub mimic: Option<(usize, Real, Real)>,
    /// The Mechanism joint (None for fixed joints).
    pub mech_joint: Option<JointId>,
}

/// A Mechanism joint made from two URDF joints: a prismatic mimicking a coaxial
/// revolute (a helical pair). Its screw is `S_R + m S_P`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct VirtualHelical {
    /// The revolute (master).
    pub revolute: usize,
    /// The prismatic (mimic).
    pub prismatic: usize,
    /// The multiplier m.
    pub multiplier: Real,
    /// Its Mechanism joint.
    pub mech_joint: JointId,
}

/// The immutable kinematic model.
#[derive(Clone, Debug)]
pub struct KinematicModel {
    name: String,
    links: Vec<LinkSpec>,
    joints: Vec<ModelJoint>,
    root: usize,
    tree: Vec<usize>,
    closures: Vec<usize>,
    /// coef[l * njoints + j]: sign of joint j in loop l.
    coef: Vec<Real>,
    /// Mimic dependents of each joint: (joint, multiplier).
    dependents: Vec<Vec<(usize, Real)>>,
    body: Vec<usize>,
    body_names: Vec<String>,
    body_geometry: Vec<bool>,
    /// Bodies that are only intermediate frames of a composed joint (see `build`).
    body_frame_only: Vec<bool>,
    mechanism: Mechanism,
    helical: Vec<VirtualHelical>,
    coords: usize,
    spheres: usize,
    freedoms: usize,
    /// Freedom -> (joint, k).
    freedom_joint: Vec<(usize, usize)>,
    length: Real,
    joint_index: HashMap<String, usize>,
    link_index: HashMap<String, usize>,
}

fn unit_or_err(v: Vec3, joint: &str) -> Result<Vec3, UrdfError> {
    let n = v.norm();
    if !(n.is_finite() && n > 1e-12) {
        return Err(UrdfError::ZeroAxis {
            joint: joint.to_string(),
        });
    }
    Ok(v / n)
}

fn find(set: &mut [usize], i: usize) -> usize {
    let mut r = i;
    let mut guard = 0;
    while set[r] != r && guard < set.len() {
        r = set[r];
        guard += 1;
    }
    r
}

/// Refuses a joint whose placement, pitch or mimic relation holds a non-finite number
/// (`inf`, `NaN` in the file): every loader's joints pass here.
fn check_finite(s: &JointSpec) -> Result<(), UrdfError> {
    let bad = |attribute: &str, value: String| UrdfError::BadNumber {
        item: format!("joint `{}`", s.name),
        attribute: attribute.to_string(),
        value,
        expected: "finite".into(),
    };
    let iso_ok = |t: &Iso3| {
        t.translation.vector.iter().all(|x| x.is_finite())
            && t.rotation.coords.iter().all(|x| x.is_finite())
    };
    if !iso_ok(&s.origin) {
        return Err(bad(
            "origin",
            format!("{:?}", s.origin.translation.vector.as_slice()),
        ));
    }
    if !iso_ok(&s.child_origin) {
        return Err(bad(
            "child origin",
            format!("{:?}", s.child_origin.translation.vector.as_slice()),
        ));
    }
    if let JointKind::Helical { pitch } = s.jtype {
        if !pitch.is_finite() {
            return Err(bad("pitch", pitch.to_string()));
        }
    }
    if let Some(m) = &s.mimic {
        if !(m.multiplier.is_finite() && m.offset.is_finite()) {
            return Err(bad(
                "mimic",
                format!("multiplier {} offset {}", m.multiplier, m.offset),
            ));
        }
    }
    Ok(())
}

impl KinematicModel {
    /// Validates links and joints (in document order) and builds the model.
    ///
    /// Checks, in this order: duplicate link and joint names, joints naming missing
    /// links, zero (or parallel universal) axes, the root (the first link that is no
    /// joint's child), links not reachable from the root through tree joints, closures
    /// between frames of one rigid body, and mimic relations. The first standard joint
    /// naming a child is its tree joint; any later one closes a loop.
    pub fn build(
        name: &str,
        links: Vec<LinkSpec>,
        specs: Vec<JointSpec>,
    ) -> Result<KinematicModel, UrdfError> {
        let mut link_index = HashMap::new();
        for (i, l) in links.iter().enumerate() {
            if link_index.insert(l.name.clone(), i).is_some() {
                return Err(UrdfError::DuplicateLink {
                    name: l.name.clone(),
                });
            }
        }
        let mut joint_index = HashMap::new();
        for (i, j) in specs.iter().enumerate() {
            if joint_index.insert(j.name.clone(), i).is_some() {
                return Err(UrdfError::DuplicateJoint {
                    name: j.name.clone(),
                });
            }
        }
        for s in &specs {
            check_finite(s)?;
        }
        let n = links.len();
        let mut has_parent = vec![None::<usize>; n];
        let mut joints = Vec::with_capacity(specs.len());
        let (mut coords, mut spheres, mut freedoms) = (0, 0, 0);
        let mut freedom_joint = Vec::new();
        for (i, s) in specs.iter().enumerate() {
            let get = |l: &String| {
                link_index
                    .get(l)
                    .copied()
                    .ok_or_else(|| UrdfError::MissingLink {
                        joint: s.name.clone(),
                        link: l.clone(),
                    })
            };
            let (p, c) = (get(&s.parent)?, get(&s.child)?);
            let needs_axis = !matches!(s.jtype, JointKind::Fixed | JointKind::Spherical);
            let axis = if needs_axis {
                unit_or_err(s.axis, &s.name)?
            } else {
                s.axis.try_normalize(1e-12).unwrap_or_else(Vec3::x)
            };
            let axis2 = if s.jtype == JointKind::Universal {
                let a2 = s.axis2.ok_or_else(|| UrdfError::Missing {
                    item: format!("universal joint `{}`", s.name),
                    what: "<axis2 xyz=...>".into(),
                })?;
                let a2 = unit_or_err(a2, &s.name)?;
                if a2.cross(&axis).norm() < 1e-9 {
                    return Err(UrdfError::ParallelAxes {
                        joint: s.name.clone(),
                    });
                }
                a2
            } else {
                axis
            };
            if p == c {
                return Err(UrdfError::ClosureWithinBody {
                    joint: s.name.clone(),
                    link1: s.parent.clone(),
                    link2: s.child.clone(),
                });
            }
            let closure = match s.declared {
                Declared::Joint => has_parent[c].is_some(),
                _ => true,
            };
            if !closure {
                has_parent[c] = Some(i);
            }
            let sphere = (s.jtype == JointKind::Spherical).then(|| {
                spheres += 1;
                spheres - 1
            });
            for k in 0..s.jtype.dof() {
                freedom_joint.push((i, k));
            }
            joints.push(ModelJoint {
                name: s.name.clone(),
                jtype: s.jtype,
                declared: s.declared,
                parent: p,
                child: c,
                origin: s.origin,
                child_origin: if closure {
                    s.child_origin
                } else {
                    Iso3::identity()
                },
                axis,
                axis2,
                closure,
                first_coord: coords,
                sphere,
                first_freedom: freedoms,
                mimic: None,
                mech_joint: None,
            });
            coords += s.jtype.coords();
            freedoms += s.jtype.dof();
        }
        let root = (0..n)
            .find(|&l| has_parent[l].is_none())
            .ok_or(UrdfError::NoRoot)?;
        // Breadth-first tree order from the root.
        let mut children: Vec<Vec<usize>> = vec![Vec::new(); n];
        for (i, j) in joints.iter().enumerate() {
            if !j.closure {
                children[j.parent].push(i);
            }
        }
        let mut reached = vec![false; n];
        reached[root] = true;
        let mut tree = Vec::with_capacity(n);
        let mut queue = std::collections::VecDeque::from([root]);
        while let Some(l) = queue.pop_front() {
            for &j in &children[l] {
                let c = joints[j].child;
                if !reached[c] {
                    reached[c] = true;
                    tree.push(j);
                    queue.push_back(c);
                }
            }
        }
        if tree.len() + 1 != n {
            return Err(UrdfError::NotConnected {
                root: links[root].name.clone(),
                links: (0..n)
                    .filter(|&l| !reached[l])
                    .map(|l| links[l].name.clone())
                    .collect(),
            });
        }
        let closures: Vec<usize> = (0..joints.len()).filter(|&j| joints[j].closure).collect();

        // Rigid bodies: union of links joined by fixed joints.
        let mut set: Vec<usize> = (0..n).collect();
        let mut order_pos = vec![0usize; n];
        order_pos[root] = 0;
        for (k, &j) in tree.iter().enumerate() {
            order_pos[joints[j].child] = k + 1;
        }
        for j in &joints {
            if j.jtype != JointKind::Fixed {
                continue;
            }
            let (a, b) = (find(&mut set, j.parent), find(&mut set, j.child));
            if a == b {
                return Err(UrdfError::ClosureWithinBody {
                    joint: j.name.clone(),
                    link1: links[j.parent].name.clone(),
                    link2: links[j.child].name.clone(),
                });
            }
            // The representative is the link nearest the root.
            if order_pos[a] < order_pos[b] {
                set[b] = a;
            } else {
                set[a] = b;
            }
        }
        let reps: Vec<usize> = (0..n).map(|l| find(&mut set, l)).collect();
        let mut body_of_rep = HashMap::new();
        let mut body_names = Vec::new();
        // Bodies numbered in document order of their links, the root's body first.
        let mut link_order = vec![root];
        link_order.extend((0..n).filter(|&l| l != root));
        for &l in &link_order {
            body_of_rep.entry(reps[l]).or_insert_with(|| {
                body_names.push(links[reps[l]].name.clone());
                body_names.len() - 1
            });
        }
        let body: Vec<usize> = (0..n).map(|l| body_of_rep[&reps[l]]).collect();
        let mut body_geometry = vec![false; body_names.len()];
        for (l, spec) in links.iter().enumerate() {
            body_geometry[body[l]] |= spec.has_geometry;
        }
        for j in &joints {
            if j.jtype != JointKind::Fixed && body[j.parent] == body[j.child] {
                return Err(UrdfError::ClosureWithinBody {
                    joint: j.name.clone(),
                    link1: links[j.parent].name.clone(),
                    link2: links[j.child].name.clone(),
                });
            }
        }

        // Mimic relations.
        let mut dependents = vec![Vec::new(); joints.len()];
        let mut helical_pairs = Vec::new();
        let mut couplings = Vec::new();
        for (i, s) in specs.iter().enumerate() {
            let Some(m) = &s.mimic else { continue };
            let bad = || UrdfError::BadMimic {
                joint: s.name.clone(),
                master: m.joint.clone(),
            };
            let master = *joint_index.get(&m.joint).ok_or_else(bad)?;
            if master == i
                || specs[master].mimic.is_some()
                || joints[master].jtype.coords() != 1
                || joints[i].jtype.coords() != 1
                || joints[i].closure
            {
                return Err(bad());
            }
            joints[i].mimic = Some((master, m.multiplier, m.offset));
            dependents[master].push((i, m.multiplier));
            let (jm, jp) = (&joints[master], &joints[i]);
            let revolute = matches!(jm.jtype, JointKind::Revolute | JointKind::Continuous);
            let adjacent = !jm.closure && (jm.child == jp.parent || jp.child == jm.parent);
            if revolute && jp.jtype == JointKind::Prismatic && adjacent {
                helical_pairs.push((master, i, m.multiplier));
            } else {
                // Any other mimic (gears, couplers): a rate coupling of the Mechanism.
                couplings.push((i, master, m.multiplier));
            }
        }

        let mut model = KinematicModel {
            name: name.to_string(),
            links,
            joints,
            root,
            tree,
            closures,
            coef: Vec::new(),
            dependents,
            body,
            body_names,
            body_geometry,
            body_frame_only: Vec::new(),
            // Replaced below, once the reference poses give the helical pitches.
            mechanism: MechanismBuilder::new(name).link("_").build()?,
            helical: Vec::new(),
            coords,
            spheres,
            freedoms,
            freedom_joint,
            length: 1.0,
            joint_index: HashMap::new(),
            link_index,
        };
        model.joint_index = model
            .joints
            .iter()
            .enumerate()
            .map(|(i, j)| (j.name.clone(), i))
            .collect();

        // Coaxiality of the helical pairs, checked at the reference pose.
        let q0 = vec![0.0; coords];
        let s0 = vec![Rot3::identity(); spheres];
        let mut poses = vec![Iso3::identity(); n];
        model.link_poses(&q0, &s0, &mut poses);
        // A prismatic that is not coaxial with its revolute is a plain rate coupling.
        helical_pairs.retain(|&(r, p, mult)| {
            let fr = poses[model.joints[r].parent] * model.joints[r].origin;
            let fp = poses[model.joints[p].parent] * model.joints[p].origin;
            let (ar, ap) = (
                fr.rotation * model.joints[r].axis,
                fp.rotation * model.joints[p].axis,
            );
            let offset = fp.translation.vector - fr.translation.vector;
            let off_axis = (offset - ar * offset.dot(&ar)).norm();
            let coaxial = ar.cross(&ap).norm() <= 1e-9 && off_axis <= 1e-9 * (1.0 + offset.norm());
            if !coaxial {
                couplings.push((p, r, mult));
            }
            coaxial
        });
        // Characteristic length: spread of the joint frames about their centroid. When
        // the frames (nearly) coincide, as in a spherical mechanism whose axes all pass
        // through one centre (exactly, or to a CAD export's rounding: 0.3 um off), the
        // spread is no size at all, and 1 m is used, the same for the exact and the
        // rounded model.
        let centres: Vec<Vec3> = model
            .joints
            .iter()
            .map(|j| (poses[j.parent] * j.origin).translation.vector)
            .collect();
        if !centres.is_empty() {
            let c = centres.iter().sum::<Vec3>() / centres.len() as Real;
            let l = centres.iter().map(|p| (p - c).norm()).fold(0.0, Real::max);
            model.length = if l > 1e-9 && l > 1e-5 * c.norm() {
                l
            } else {
                1.0
            };
        }
        // Frames that cannot be rigid bodies of their own (not the root's body, no
        // geometry, two or more joints, at the reference pose): the intermediate frames
        // of a composed joint: every joint frame at one point (a universal or spherical
        // joint of revolutes, a free joint of sliders), or every joint along one line (a
        // cylindrical or helical joint). A link with geometry is always a body: the links
        // of a spherical linkage may have every joint frame at its centre.
        let nb = model.body_names.len();
        let mut at: Vec<Vec<(Vec3, Vec3, bool)>> = vec![Vec::new(); nb];
        for (j, jt) in model.joints.iter().enumerate() {
            if jt.jtype == JointKind::Fixed {
                continue;
            }
            let f = poses[jt.parent] * jt.origin;
            let rotational = matches!(
                jt.jtype,
                JointKind::Revolute
                    | JointKind::Continuous
                    | JointKind::Universal
                    | JointKind::Spherical
            );
            let entry = (centres[j], f.rotation * jt.axis, rotational);
            at[model.body[jt.parent]].push(entry);
            at[model.body[jt.child]].push(entry);
        }
        let tol = 1e-6 * model.length;
        let one_line = |js: &[(Vec3, Vec3, bool)]| {
            let (p0, d0, _) = *js.iter().find(|j| j.2).unwrap_or(&js[0]);
            js.iter().all(|&(p, d, kind)| {
                let parallel = d.cross(&d0).norm() <= 1e-6;
                // A prismatic joint's line may be any parallel one; an axis must coincide.
                parallel && (!kind || (p - p0).cross(&d0).norm() <= tol)
            }) && js.iter().any(|&(_, _, rot)| !rot)
                && js.iter().any(|&(_, _, rot)| rot)
        };
        let mut made = vec![false; nb];
        for (l, spec) in model.links.iter().enumerate() {
            made[model.body[l]] |= spec.frame_only;
        }
        model.body_frame_only = (0..nb)
            .map(|b| {
                let js = &at[b];
                b != model.body[model.root]
                    && (made[b]
                        || (!model.body_geometry[b]
                            && js.len() >= 2
                            && (js.iter().all(|&(p, _, _)| (p - js[0].0).norm() <= tol)
                                || one_line(js))))
            })
            .collect();

        // Loop coefficients: +1 on the path to link1, -1 on the path to link2.
        let nj = model.joints.len();
        // The tree joint above each link, walked up per closure (a table of whole paths
        // per link is quadratic in memory for a long chain).
        let mut tree_joint = vec![None::<usize>; n];
        for &j in &model.tree {
            tree_joint[model.joints[j].child] = Some(j);
        }
        let joints_ref = &model.joints;
        let path =
            |l: usize| std::iter::successors(tree_joint[l], |&j| tree_joint[joints_ref[j].parent]);
        let mut coef = vec![0.0; model.closures.len() * nj];
        for (l, &c) in model.closures.iter().enumerate() {
            let row = &mut coef[l * nj..(l + 1) * nj];
            for j in path(model.joints[c].parent) {
                row[j] += 1.0;
            }
            for j in path(model.joints[c].child) {
                row[j] -= 1.0;
            }
            row[c] += 1.0;
        }
        model.coef = coef;

        // The Mechanism: bodies as links, non-fixed joints, virtual helical pairs.
        let mut b = MechanismBuilder::new(name);
        for bn in &model.body_names {
            b.link(bn.clone());
        }
        b.ground(model.body_names[model.body[model.root]].clone());
        let mut count = 0;
        for j in model.joints.iter_mut() {
            if let Some(kind) = j.jtype.mechanism_kind() {
                b.joint(
                    j.name.clone(),
                    kind,
                    model.body_names[model.body[j.parent]].clone(),
                    model.body_names[model.body[j.child]].clone(),
                );
                j.mech_joint = Some(JointId(count));
                count += 1;
            }
        }
        for &(r, p, m) in &helical_pairs {
            let (jr, jp) = (&model.joints[r], &model.joints[p]);
            // Outer links: R = a->b, P = b->c (or P = a->b, R = b->c).
            let (a, c) = if jr.child == jp.parent {
                (jr.parent, jp.child)
            } else {
                (jp.parent, jr.child)
            };
            let fr = poses[jr.parent] * jr.origin;
            let fp = poses[jp.parent] * jp.origin;
            let pitch = m * (fr.rotation * jr.axis).dot(&(fp.rotation * jp.axis));
            b.joint(
                format!("{}+{}", jp.name, jr.name),
                JointKind::Helical { pitch },
                model.body_names[model.body[a]].clone(),
                model.body_names[model.body[c]].clone(),
            );
            model.helical.push(VirtualHelical {
                revolute: r,
                prismatic: p,
                multiplier: m,
                mech_joint: JointId(count),
            });
            count += 1;
        }
        for &(slave, master, mult) in &couplings {
            b.coupling(
                model.joints[slave].name.clone(),
                model.joints[master].name.clone(),
                mult,
            );
        }
        model.mechanism = b.build()?;
        Ok(model)
    }

    /// The model's name (the URDF robot name).
    pub fn name(&self) -> &str {
        &self.name
    }
    /// Every URDF link, in document order.
    pub fn links(&self) -> &[LinkSpec] {
        &self.links
    }
    /// Every joint (tree joints and closures), in declaration order.
    pub fn joints(&self) -> &[ModelJoint] {
        &self.joints
    }
    /// Index of the root link.
    pub fn root(&self) -> usize {
        self.root
    }
    /// Tree joints in breadth-first order (a parent is placed before its child).
    pub fn tree(&self) -> &[usize] {
        &self.tree
    }
    /// The closures (one loop each).
    pub fn closures(&self) -> &[usize] {
        &self.closures
    }
    /// Sign of joint `j` in loop `l` (see the module docs).
    pub fn loop_coef(&self, l: usize, j: usize) -> Real {
        self.coef[l * self.joints.len() + j]
    }
    /// The joints that mimic joint `j`, with their multipliers.
    pub fn dependents(&self, j: usize) -> &[(usize, Real)] {
        &self.dependents[j]
    }
    /// The Mechanism (rigid bodies and non-fixed joints) for the velocity analysis.
    pub fn mechanism(&self) -> &Mechanism {
        &self.mechanism
    }
    /// The helical pairs made from a prismatic mimicking a revolute.
    pub fn virtual_helical(&self) -> &[VirtualHelical] {
        &self.helical
    }
    /// Rigid body (the [`Mechanism`] link) of URDF link `l`.
    pub fn body_of(&self, l: usize) -> LinkId {
        LinkId(self.body[l])
    }
    /// True when some link of body `b` has an inertial, visual or collision element.
    pub fn body_has_geometry(&self, b: LinkId) -> bool {
        self.body_geometry[b.0]
    }
    /// True when body `b` is only an intermediate frame of a composed joint (no geometry,
    /// two or more joints, every joint frame at one point or every joint along one line at
    /// the reference pose, not the root's body): it cannot be a rigid body of its own, so
    /// it is left out of the default selection.
    pub fn body_is_frame_only(&self, b: LinkId) -> bool {
        self.body_frame_only.get(b.0).copied().unwrap_or(false)
    }
    /// Names of the Mechanism links that are rigid bodies of their own (every body but
    /// the intermediate frames of composed joints, [`KinematicModel::body_is_frame_only`];
    /// with or without geometry, the root's body included): the default selection of
    /// the axis table.
    pub fn default_links(&self) -> Vec<String> {
        self.body_names
            .iter()
            .enumerate()
            .filter(|(b, _)| !self.body_is_frame_only(LinkId(*b)))
            .map(|(_, n)| n.clone())
            .collect()
    }
    /// Names of the Mechanism links left out of the default selection (intermediate
    /// frames of composed joints), to be reported.
    pub fn frame_only_links(&self) -> Vec<String> {
        self.body_names
            .iter()
            .enumerate()
            .filter(|(b, _)| self.body_is_frame_only(LinkId(*b)))
            .map(|(_, n)| n.clone())
            .collect()
    }
    /// Length of the configuration vector.
    pub fn coords(&self) -> usize {
        self.coords
    }
    /// Number of spherical joints (rotations kept apart from the configuration vector).
    pub fn spheres(&self) -> usize {
        self.spheres
    }
    /// Number of freedoms of all joints.
    pub fn freedoms(&self) -> usize {
        self.freedoms
    }
    /// Joint and local index of freedom `f`.
    pub fn freedom_joint(&self, f: usize) -> (usize, usize) {
        self.freedom_joint[f]
    }
    /// The characteristic length (m): radius of the joint frames about their centroid
    /// at the reference pose.
    pub fn length(&self) -> Real {
        self.length
    }
    /// Looks a joint up by name.
    pub fn joint_id(&self, name: &str) -> Option<usize> {
        self.joint_index.get(name).copied()
    }
    /// Looks a URDF link up by name.
    pub fn link_id(&self, name: &str) -> Option<usize> {
        self.link_index.get(name).copied()
    }

    /// The motion `M_j(q)` of joint `j` in its joint frame.
    pub fn joint_motion(&self, j: usize, q: &[Real], sph: &[Rot3]) -> Iso3 {
        let jt = &self.joints[j];
        let c = jt.first_coord;
        let ax = Unit::new_unchecked(jt.axis);
        match jt.jtype {
            JointKind::Revolute | JointKind::Continuous => {
                Iso3::from_parts(Translation3::identity(), Rot3::from_axis_angle(&ax, q[c]))
            }
            JointKind::Prismatic => {
                Iso3::from_parts(Translation3::from(jt.axis * q[c]), Rot3::identity())
            }
            JointKind::Helical { pitch } => Iso3::from_parts(
                Translation3::from(jt.axis * (pitch * q[c])),
                Rot3::from_axis_angle(&ax, q[c]),
            ),
            JointKind::Cylindrical => Iso3::from_parts(
                Translation3::from(jt.axis * q[c + 1]),
                Rot3::from_axis_angle(&ax, q[c]),
            ),
            JointKind::Universal => Iso3::from_parts(
                Translation3::identity(),
                Rot3::from_axis_angle(&ax, q[c])
                    * Rot3::from_axis_angle(&Unit::new_unchecked(jt.axis2), q[c + 1]),
            ),
            JointKind::Spherical => {
                Iso3::from_parts(Translation3::identity(), sph[jt.sphere.unwrap_or(0)])
            }
            JointKind::Fixed => Iso3::identity(),
        }
    }

    /// Pose of every URDF link in the root frame (`poses[l] = T_0_l`), down the tree.
    /// No allocation.
    pub fn link_poses(&self, q: &[Real], sph: &[Rot3], poses: &mut [Iso3]) {
        poses[self.root] = Iso3::identity();
        for &j in &self.tree {
            let jt = &self.joints[j];
            poses[jt.child] = poses[jt.parent] * jt.origin * self.joint_motion(j, q, sph);
        }
    }

    /// The closure error `xi = log(T_a T_b^-1)` of loop `l` (base frame, `[w; v_O]`).
    pub fn closure_error(&self, l: usize, q: &[Real], sph: &[Rot3], poses: &[Iso3]) -> Twist {
        let j = self.closures[l];
        let jt = &self.joints[j];
        let ta = poses[jt.parent] * jt.origin * self.joint_motion(j, q, sph);
        let tb = poses[jt.child] * jt.child_origin;
        log_se3(&(ta * tb.inverse()))
    }

    /// The gap of loop `l`: the distance (m) and angle (rad) between the closing joint's
    /// frame seen from its two links.
    pub fn closure_gap(&self, l: usize, q: &[Real], sph: &[Rot3], poses: &[Iso3]) -> (Real, Real) {
        let j = self.closures[l];
        let jt = &self.joints[j];
        let ta = poses[jt.parent] * jt.origin * self.joint_motion(j, q, sph);
        let tb = poses[jt.child] * jt.child_origin;
        let d = (ta.translation.vector - tb.translation.vector).norm();
        let a = (ta.rotation * tb.rotation.inverse()).angle();
        (d, a)
    }

    /// The unit screws of joint `j` (base frame) into `out` (length = its freedoms).
    pub fn joint_screws(&self, j: usize, q: &[Real], poses: &[Iso3], out: &mut [Twist]) {
        let jt = &self.joints[j];
        let f = poses[jt.parent] * jt.origin;
        let a = jt.axis;
        let z = Vec3::zeros();
        match jt.jtype {
            JointKind::Revolute | JointKind::Continuous => {
                out[0] = Twist::new(a, z).transformed(&f)
            }
            JointKind::Prismatic => out[0] = Twist::new(z, a).transformed(&f),
            JointKind::Helical { pitch } => out[0] = Twist::new(a, a * pitch).transformed(&f),
            JointKind::Cylindrical => {
                out[0] = Twist::new(a, z).transformed(&f);
                out[1] = Twist::new(z, a).transformed(&f);
            }
            JointKind::Universal => {
                out[0] = Twist::new(a, z).transformed(&f);
                let r = Rot3::from_axis_angle(&Unit::new_unchecked(a), q[jt.first_coord]);
                out[1] = Twist::new(r * jt.axis2, z).transformed(&f);
            }
            JointKind::Spherical => {
                for (k, o) in out.iter_mut().enumerate().take(3) {
                    let mut e = Vec3::zeros();
                    e[k] = 1.0;
                    *o = Twist::new(e, z).transformed(&f);
                }
            }
            JointKind::Fixed => {}
        }
    }

    /// Computes every Mechanism joint's unit screws at the configuration (q, sph) with
    /// link poses `poses` (from [`KinematicModel::link_poses`]) and writes them into
    /// `ws` with [`Workspace::set_joint_screws`]. No allocation.
    pub fn write_screws(
        &self,
        q: &[Real],
        poses: &[Iso3],
        ws: &mut Workspace,
    ) -> Result<(), VelocityError> {
        let mut buf = [Twist::ZERO; 3];
        for (j, jt) in self.joints.iter().enumerate() {
            let Some(mj) = jt.mech_joint else { continue };
            let nf = jt.jtype.dof();
            self.joint_screws(j, q, poses, &mut buf[..nf]);
            ws.set_joint_screws(&self.mechanism, mj, &buf[..nf])?;
        }
        for h in &self.helical {
            let mut r = [Twist::ZERO];
            let mut p = [Twist::ZERO];
            self.joint_screws(h.revolute, q, poses, &mut r);
            self.joint_screws(h.prismatic, q, poses, &mut p);
            ws.set_joint_screws(&self.mechanism, h.mech_joint, &[r[0] + p[0] * h.multiplier])?;
        }
        Ok(())
    }
}

/// The logarithm of a rigid motion as a twist `[w; v_O]` (the motion is `exp` of it for
/// unit time): `w` is the rotation vector of `R`, and `v = V(w)^-1 p` with
/// `V = I + (1 - cos t)/t^2 [w] + (t - sin t)/t^3 [w]^2`, `t = |w|`, whose inverse is
/// `V^-1 = I - [w]/2 + (1 - t sin t / (2 (1 - cos t)))/t^2 [w]^2` (evaluated as
/// `(1 - (t/2) cot(t/2))/t^2`, and by its series below 0.01 rad).
pub fn log_se3(t: &Iso3) -> Twist {
    let w = rotation_vector(&t.rotation);
    let p = t.translation.vector;
    let th = w.norm();
    let wp = w.cross(&p);
    let wwp = w.cross(&wp);
    // Below 0.01 rad the closed form loses digits to cancellation: use the series.
    let t2 = th * th;
    let c = if th < 1e-2 {
        1.0 / 12.0 + t2 / 720.0 + t2 * t2 / 30240.0
    } else {
        // 1 - t sin t / (2 (1 - cos t)) = 1 - (t/2) cot(t/2): no double cancellation.
        let h = 0.5 * th;
        (1.0 - h / h.tan()) / t2
    };
    Twist::new(w, p - wp * 0.5 + wwp * c)
}

/// The rotation vector of a unit quaternion `(w, u)`: `2 atan2(|u|, w) u/|u|` (with
/// `w >= 0`), precise for small angles (unlike `2 acos(w)`).
pub fn rotation_vector(r: &Rot3) -> Vec3 {
    let q = r.quaternion();
    let (w, u) = if q.w < 0.0 {
        (-q.w, -q.imag())
    } else {
        (q.w, q.imag())
    };
    let n = u.norm();
    if n == 0.0 {
        return Vec3::zeros();
    }
    u * (2.0 * n.atan2(w) / n)
}

/// The rigid motion `exp(xi)` of a twist `[w; v_O]` (inverse of [`log_se3`]).
pub fn exp_se3(xi: &Twist) -> Iso3 {
    let w = xi.w;
    let th = w.norm();
    let t2 = th * th;
    let (a, b) = if th < 1e-2 {
        (
            0.5 - t2 / 24.0 + t2 * t2 / 720.0,
            1.0 / 6.0 - t2 / 120.0 + t2 * t2 / 5040.0,
        )
    } else {
        let s = (0.5 * th).sin();
        (2.0 * s * s / t2, (th - th.sin()) / (t2 * th))
    };
    let wv = w.cross(&xi.v);
    let p = xi.v + wv * a + w.cross(&wv) * b;
    Iso3::from_parts(Translation3::from(p), Rot3::from_scaled_axis(w))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn log_inverts_exp() {
        for xi in [
            Twist::from_array([0.3, -0.2, 0.9, 0.1, 0.5, -0.7]),
            Twist::from_array([0.0, 0.0, 1e-9, 0.1, 0.0, 0.0]),
            Twist::from_array([0.0, 0.0, 3.0, 1.0, 2.0, 0.5]),
            Twist::from_array([3e-6, 0.0, 1e-6, 0.5, 0.2, -0.1]),
            Twist::from_array([0.0, 0.009, 0.002, 0.5, 0.2, -0.1]),
            Twist::from_array([0.0, 0.011, 0.0, 0.5, 0.2, -0.1]),
        ] {
            let back = log_se3(&exp_se3(&xi));
            assert!((back - xi).magnitude(1.0) < 1e-15, "{back:?} vs {xi:?}");
        }
        // A rotation of 1 rad about z through (1, 0, 0): v_O = r x w = (0, -1, 0).
        let t = Iso3::translation(1.0, 0.0, 0.0)
            * Iso3::rotation(Vec3::new(0.0, 0.0, 1.0))
            * Iso3::translation(-1.0, 0.0, 0.0);
        let xi = log_se3(&t);
        assert!((xi.w - Vec3::z()).norm() < 1e-14);
        assert!((xi.v - Vec3::new(0.0, -1.0, 0.0)).norm() < 1e-14);
    }
}

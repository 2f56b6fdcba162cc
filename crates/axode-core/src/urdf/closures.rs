//! A loop closure as written in a `<loop_joint>` or a sidecar entry, and its conversion
//! to a [`JointSpec`] of the kinematic model.
//!
//! ```xml
//! <loop_joint name="J36" type="revolute">
//!   <link1 link="l3" xyz="0.1 0 0" rpy="0 0 0"/>  <!-- the joint frame, in link1's frame -->
//!   <link2 link="l6" xyz="0 0.2 0" rpy="0 0 0"/>  <!-- the same joint frame, in link2's frame -->
//!   <axis xyz="0 0 1"/>                           <!-- in the joint frame (default 1 0 0) -->
//!   <axis2 xyz="0 1 0"/>                          <!-- universal only -->
//!   <pitch value="0.01"/>                         <!-- helical only: metres per radian -->
//! </loop_joint>
//! ```
//! When the loop is closed and the joint's own coordinates are zero, the two frames coincide.

use crate::joint::JointKind;
use crate::kinematics::{Declared, JointSpec, LinkSpec};
use crate::math::{Iso3, Real, Vec3};
use crate::urdf::xml::{GazeboJoint, NamedFrame, SdfAxis, SdfFrame};
use crate::urdf::UrdfError;
use nalgebra::{Translation3, UnitQuaternion};
use std::collections::HashMap;

/// A closure before validation.
#[derive(Clone, Debug, PartialEq)]
pub struct ClosureSpec {
    /// Joint name.
    pub name: String,
    /// Type name (revolute continuous prismatic helical cylindrical universal spherical fixed).
    pub kind: String,
    /// First link and the joint frame in it (xyz, rpy).
    pub link1: (String, [Real; 3], [Real; 3]),
    /// Second link and the joint frame in it.
    pub link2: (String, [Real; 3], [Real; 3]),
    /// Axis in the joint frame (default x).
    pub axis: Option<[Real; 3]>,
    /// Second axis (universal).
    pub axis2: Option<[Real; 3]>,
    /// Pitch (helical), m/rad.
    pub pitch: Option<Real>,
}

/// The URDF pose `xyz`/`rpy` (fixed-axis roll about x, pitch about y, yaw about z:
/// `R = Rz(yaw) Ry(pitch) Rx(roll)`) as a rigid transform.
pub fn pose(xyz: [Real; 3], rpy: [Real; 3]) -> Iso3 {
    Iso3::from_parts(
        Translation3::new(xyz[0], xyz[1], xyz[2]),
        UnitQuaternion::from_euler_angles(rpy[0], rpy[1], rpy[2]),
    )
}

impl ClosureSpec {
    /// Converts to a joint of the model.
    pub fn to_joint(&self, declared: Declared) -> Result<JointSpec, UrdfError> {
        let jtype = JointKind::parse(&self.kind, self.pitch).ok_or_else(|| {
            if self.kind == "helical" || self.kind == "screw" {
                UrdfError::Missing {
                    item: format!("helical loop joint `{}`", self.name),
                    what: "<pitch value=...>".into(),
                }
            } else {
                UrdfError::UnsupportedJointType {
                    joint: self.name.clone(),
                    kind: self.kind.clone(),
                }
            }
        })?;
        if let Some(p) = self.pitch {
            if !p.is_finite() {
                return Err(UrdfError::BadNumber {
                    item: format!("loop joint `{}`", self.name),
                    attribute: "pitch".into(),
                    value: p.to_string(),
                    expected: "a finite number".into(),
                });
            }
        }
        Ok(JointSpec {
            name: self.name.clone(),
            jtype,
            declared,
            parent: self.link1.0.clone(),
            child: self.link2.0.clone(),
            origin: pose(self.link1.1, self.link1.2),
            child_origin: pose(self.link2.1, self.link2.2),
            axis: Vec3::from(self.axis.unwrap_or([1.0, 0.0, 0.0])),
            axis2: self.axis2.map(Vec3::from),
            mimic: None,
        })
    }
}

/// The pose of every link reachable from the root through tree joints at the reference
/// pose (all joint values zero), in the root's frame. The tree joint of a link is the
/// first standard `<joint>` naming it as child (as in [`crate::kinematics::KinematicModel::build`]);
/// the root is the first link that is no joint's child. Links out of reach (an invalid
/// model, reported later by the build) are left out.
pub fn reference_poses(links: &[LinkSpec], joints: &[JointSpec]) -> HashMap<String, Iso3> {
    let mut tree: HashMap<&str, &JointSpec> = HashMap::new();
    for j in joints.iter().filter(|j| j.declared == Declared::Joint) {
        tree.entry(j.child.as_str()).or_insert(j);
    }
    let mut children: HashMap<&str, Vec<&JointSpec>> = HashMap::new();
    for j in tree.values() {
        children.entry(j.parent.as_str()).or_default().push(j);
    }
    let mut poses = HashMap::new();
    let Some(root) = links.iter().find(|l| !tree.contains_key(l.name.as_str())) else {
        return poses;
    };
    poses.insert(root.name.clone(), Iso3::identity());
    let mut stack = vec![root.name.as_str()];
    while let Some(l) = stack.pop() {
        let t = poses[l];
        for j in children.get(l).map(Vec::as_slice).unwrap_or_default() {
            if !poses.contains_key(&j.child) {
                poses.insert(j.child.clone(), t * j.origin);
                stack.push(j.child.as_str());
            }
        }
    }
    poses
}

/// A plain extra `<joint>` closing a loop: its frame is `<origin>` in the parent and, seen
/// from the child, where that frame is at the reference pose (the file is drawn closed,
/// as every exporter writes it), so the child's own frame need not be on the joint. When
/// the child's frame is the joint frame (the URDF reading of a joint) this is the
/// identity, as before.
pub fn place_plain_closures(joints: &mut [JointSpec], poses: &HashMap<String, Iso3>) {
    let mut seen = std::collections::HashSet::new();
    for j in joints.iter_mut().filter(|j| j.declared == Declared::Joint) {
        if !seen.insert(j.child.clone()) {
            if let (Some(tp), Some(tc)) = (poses.get(&j.parent), poses.get(&j.child)) {
                j.child_origin = tc.inverse() * tp * j.origin;
            }
        }
    }
}

fn ref_pose<'a>(
    poses: &'a HashMap<String, Iso3>,
    joint: &str,
    link: &str,
) -> Result<&'a Iso3, UrdfError> {
    poses.get(link).ok_or_else(|| UrdfError::MissingLink {
        joint: joint.to_string(),
        link: link.to_string(),
    })
}

/// An SDF joint of a `<gazebo>` element as a closure: its frame (the pose, in the child
/// link's frame unless `relative_to` says otherwise) is placed in both links at the
/// reference pose; its axis is in the joint frame unless expressed in the model frame
/// (`use_parent_model_frame`, `expressed_in="__model__"`) or a link's.
pub fn gazebo_closure(
    g: &GazeboJoint,
    poses: &HashMap<String, Iso3>,
) -> Result<JointSpec, UrdfError> {
    let jtype = JointKind::parse(&g.kind, g.pitch).ok_or_else(|| {
        if g.kind == "screw" {
            UrdfError::Missing {
                item: format!("gazebo screw joint `{}`", g.name),
                what: "<screw_thread_pitch> (m per revolution)".into(),
            }
        } else {
            UrdfError::UnsupportedJointType {
                joint: g.name.clone(),
                kind: g.kind.clone(),
            }
        }
    })?;
    let frame_pose = |f: &SdfFrame| -> Result<Iso3, UrdfError> {
        match f {
            SdfFrame::Model | SdfFrame::Joint => Ok(Iso3::identity()),
            SdfFrame::Link(l) => ref_pose(poses, &g.name, l).copied(),
        }
    };
    let p = g.pose;
    let t_0_j = frame_pose(&g.relative_to)? * pose([p[0], p[1], p[2]], [p[3], p[4], p[5]]);
    let t_0_p = ref_pose(poses, &g.name, &g.parent)?;
    let t_0_c = ref_pose(poses, &g.name, &g.child)?;
    let axis = |a: &Option<SdfAxis>| -> Result<Option<Vec3>, UrdfError> {
        let Some(a) = a else { return Ok(None) };
        let v = Vec3::from(a.xyz);
        Ok(Some(match &a.frame {
            SdfFrame::Joint => v,
            f => t_0_j.rotation.inverse() * (frame_pose(f)?.rotation * v),
        }))
    };
    Ok(JointSpec {
        name: g.name.clone(),
        jtype,
        declared: Declared::LoopJoint,
        parent: g.parent.clone(),
        child: g.child.clone(),
        origin: t_0_p.inverse() * t_0_j,
        child_origin: t_0_c.inverse() * t_0_j,
        axis: axis(&g.axis)?.unwrap_or_else(Vec3::z),
        axis2: axis(&g.axis2)?,
        mimic: None,
    })
}

/// A closing frame: (its name, its link, its pose in the link).
type ClosingFrame<'a> = (&'a str, &'a str, Iso3);

/// onshape-to-robot's closing frames: links (fixed to a part) or `<frame>`s named
/// `closing_<name>_1` and `closing_<name>_2` are a ball joint `closing_<name>` between
/// their links, at frame 1's origin seen from link 1 and frame 2's origin seen from link 2
/// (they coincide when the loop is closed).
pub fn closing_frames(
    links: &[LinkSpec],
    frames: &[NamedFrame],
    poses: &HashMap<String, Iso3>,
) -> Result<Vec<JointSpec>, UrdfError> {
    let candidates = links
        .iter()
        .map(|l| (l.name.as_str(), l.name.as_str(), Iso3::identity()))
        .chain(
            frames
                .iter()
                .map(|f| (f.name.as_str(), f.link.as_str(), pose(f.xyz, f.rpy))),
        );
    // name -> [frame 1, frame 2], in order of first appearance.
    let mut order: Vec<&str> = Vec::new();
    let mut pairs: HashMap<&str, [Option<ClosingFrame>; 2]> = HashMap::new();
    for (name, link, t) in candidates {
        let Some(rest) = name.strip_prefix("closing_") else {
            continue;
        };
        let (mid, k) = match (rest.strip_suffix("_1"), rest.strip_suffix("_2")) {
            (Some(m), _) => (m, 0),
            (_, Some(m)) => (m, 1),
            _ => continue,
        };
        let e = pairs.entry(mid).or_insert_with(|| {
            order.push(mid);
            [None, None]
        });
        e[k] = Some((name, link, t));
    }
    let mut out = Vec::with_capacity(order.len());
    for mid in order {
        let [a, b] = &pairs[mid];
        let (Some((_, l1, o1)), Some((_, l2, o2))) = (a, b) else {
            let (have, miss) = if a.is_some() { (1, 2) } else { (2, 1) };
            return Err(UrdfError::Missing {
                item: format!("closing frame `closing_{mid}_{have}`"),
                what: format!("its partner frame `closing_{mid}_{miss}`"),
            });
        };
        // The ball's frame seen from link 2: frame 2's origin, turned as frame 1 at the
        // reference pose (any orientation would do; this one makes the reference closed).
        let rot = match (poses.get(*l1), poses.get(*l2)) {
            (Some(t1), Some(t2)) => (t2.inverse() * t1 * o1).rotation,
            _ => o2.rotation,
        };
        out.push(JointSpec {
            name: format!("closing_{mid}"),
            jtype: JointKind::Spherical,
            declared: Declared::LoopJoint,
            parent: l1.to_string(),
            child: l2.to_string(),
            origin: *o1,
            child_origin: Iso3::from_parts(o2.translation, rot),
            axis: Vec3::x(),
            axis2: None,
            mimic: None,
        });
    }
    Ok(out)
}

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

use crate::kinematics::{Declared, JointSpec, JointType};
use crate::math::{Iso3, Real, Vec3};
use crate::urdf::UrdfError;
use nalgebra::{Translation3, UnitQuaternion};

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
        let jtype = JointType::parse(&self.kind, self.pitch).ok_or_else(|| {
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

//! Loading closed-chain mechanisms from URDF (DESIGN.md, "Closed chains in URDF").
//!
//! These forms of loop closure are accepted, in any mix:
//! 1. `<loop_joint>` elements (Isaac-Sim style, with this project's axes and pitch;
//!    see [`closures`]), read by a second XML pass ([`xml`]);
//! 2. a plain extra `<joint>` whose child already has a parent: the first joint naming
//!    a child (in document order) is its tree joint, any later one closes a loop. Its
//!    frame is `<origin>` in the parent; seen from the child it is where that frame is at
//!    the reference pose (all joint values zero): **the file must be drawn closed**, as
//!    exporters write it. So the child's frame need not lie on the joint (no dummy pin
//!    frame is needed); when it is the joint frame, as URDF reads a joint, nothing changes;
//! 3. a YAML sidecar naming closures for a URDF that stays untouched ([`sidecar`]);
//! 4. SDF joints inside `<gazebo>` elements (the way Gazebo closes loops of a URDF):
//!    `<joint name type><parent>L1</parent><child>L2</child><pose>x y z r p y</pose>
//!    <axis><xyz>..</xyz></axis></joint>`, with SDF's semantics: the pose is the joint
//!    frame in the **child** link's frame (or `relative_to` a link or `__model__`), the
//!    axis is in the joint frame unless `<use_parent_model_frame>true` or
//!    `expressed_in` says otherwise; the frame is placed in the parent at the reference
//!    pose. Types: revolute continuous prismatic ball universal (`<axis2>`) fixed screw
//!    (`<screw_thread_pitch>`, m per revolution);
//! 5. onshape-to-robot's closing frames: two links (fixed to parts) or robot-level
//!    `<frame name link xyz rpy>`s named `closing_<name>_1` and `closing_<name>_2` are a
//!    ball joint `closing_<name>` at their common origin.
//!
//! A file whose root element is `<mujoco>` is MJCF and is read by [`crate::mjcf`].
//!
//! The standard part goes through urdf-rs. It silently drops unknown elements, does no
//! graph validation and fills a default inertial in, so the input is first parsed by
//! roxmltree, which refuses DTDs (hence entity expansion) and bounds the node count, and
//! the input size is bounded before anything is parsed. The whole graph is validated
//! in [`KinematicModel::build`] with the named errors of [`UrdfError`].
//!
//! ```
//! let urdf = r#"<robot name="four_bar">
//!   <link name="ground"><visual><geometry><box size="0.4 0.02 0.02"/></geometry></visual></link>
//!   <link name="crank"/> <link name="coupler"/> <link name="rocker"/>
//!   <joint name="crank_joint" type="continuous"><parent link="ground"/><child link="crank"/>
//!     <axis xyz="0 0 1"/></joint>
//!   <joint name="coupler_joint" type="continuous"><parent link="crank"/><child link="coupler"/>
//!     <origin xyz="0 0.1 0"/><axis xyz="0 0 1"/></joint>
//!   <joint name="rocker_joint" type="continuous"><parent link="ground"/><child link="rocker"/>
//!     <origin xyz="0.4 0 0"/><axis xyz="0 0 1"/></joint>
//!   <loop_joint name="pin" type="revolute">
//!     <link1 link="coupler" xyz="0.4 0.2 0"/><link2 link="rocker" xyz="0 0.3 0"/>
//!     <axis xyz="0 0 1"/></loop_joint>
//! </robot>"#;
//! let model = axode_core::urdf::load_str(urdf, "inline", None)?;
//! assert_eq!(model.closures().len(), 1);
//! assert_eq!(model.mechanism().loops().len(), 1);
//! # Ok::<(), axode_core::urdf::UrdfError>(())
//! ```

pub mod closures;
pub mod sidecar;
pub mod xml;

pub use crate::load_error::UrdfError;
pub use sidecar::Sidecar;

use crate::joint::JointKind;
use crate::kinematics::{Declared, JointSpec, KinematicModel, MimicSpec};
use crate::math::Vec3;
use std::path::Path;

/// Largest URDF or sidecar accepted, in bytes (4 MiB).
pub const MAX_INPUT_BYTES: usize = 4 << 20;
/// Largest number of XML nodes accepted.
pub const MAX_XML_NODES: u32 = 200_000;
/// Deepest XML element nesting accepted (`<robot>` is depth 1; a URDF needs about 6:
/// robot, link, visual, geometry, mesh). Checked by the first (iterative) pass, before
/// urdf-rs, whose reader and deserialiser recurse once per level and overflow the stack
/// at some ten thousand levels.
pub const MAX_XML_DEPTH: usize = 256;

/// Loads a URDF text with optional sidecar closures; `origin` names the source in errors.
/// A text whose root element is `<mujoco>` is MJCF and goes to [`crate::mjcf::load_str`].
pub fn load_str(
    text: &str,
    origin: &str,
    sidecar: Option<&Sidecar>,
) -> Result<KinematicModel, UrdfError> {
    if text.len() > MAX_INPUT_BYTES {
        return Err(UrdfError::TooLarge {
            origin: origin.to_string(),
            size: text.len(),
            limit: MAX_INPUT_BYTES,
        });
    }
    if crate::mjcf::is_mjcf(text) {
        return crate::mjcf::load_str(text, origin, sidecar);
    }
    // Second pass first: it refuses DTDs/entities before urdf-rs sees the text.
    let extras = xml::parse_extras(text, origin)?;
    let robot = urdf_rs::read_from_string(text).map_err(|e| UrdfError::Urdf {
        origin: origin.to_string(),
        message: e.to_string(),
    })?;
    let mut joints = Vec::with_capacity(robot.joints.len() + extras.loop_joints.len());
    for j in &robot.joints {
        let jtype = match j.joint_type {
            urdf_rs::JointType::Revolute => JointKind::Revolute,
            urdf_rs::JointType::Continuous => JointKind::Continuous,
            urdf_rs::JointType::Prismatic => JointKind::Prismatic,
            urdf_rs::JointType::Fixed => JointKind::Fixed,
            urdf_rs::JointType::Spherical => JointKind::Spherical,
            ref other => {
                return Err(UrdfError::UnsupportedJointType {
                    joint: j.name.clone(),
                    kind: format!("{other:?}").to_lowercase(),
                })
            }
        };
        joints.push(JointSpec {
            name: j.name.clone(),
            jtype,
            declared: Declared::Joint,
            parent: j.parent.link.clone(),
            child: j.child.link.clone(),
            origin: closures::pose(j.origin.xyz.0, j.origin.rpy.0),
            child_origin: crate::math::Iso3::identity(),
            axis: Vec3::from(j.axis.xyz.0),
            axis2: None,
            mimic: j.mimic.as_ref().map(|m| MimicSpec {
                joint: m.joint.clone(),
                multiplier: m.multiplier.unwrap_or(1.0),
                offset: m.offset.unwrap_or(0.0),
            }),
        });
    }
    // The dialects whose joint frame is known in one link only are placed in the other
    // at the reference pose.
    let poses = closures::reference_poses(&extras.links, &joints);
    closures::place_plain_closures(&mut joints, &poses);
    for g in &extras.gazebo_joints {
        joints.push(closures::gazebo_closure(g, &poses)?);
    }
    joints.extend(closures::closing_frames(
        &extras.links,
        &extras.frames,
        &poses,
    )?);
    for c in &extras.loop_joints {
        joints.push(c.to_joint(Declared::LoopJoint)?);
    }
    if let Some(s) = sidecar {
        for c in &s.closures {
            joints.push(c.to_joint(Declared::Sidecar)?);
        }
    }
    KinematicModel::build(&extras.robot, extras.links, joints)
}

/// Reads a URDF or sidecar file: a regular file of at most [`MAX_INPUT_BYTES`], checked
/// before reading and read with that bound ([`crate::bounded::read_text`]).
pub(crate) fn read(path: &Path) -> Result<String, UrdfError> {
    use crate::bounded::ReadError;
    let shown = || path.display().to_string();
    crate::bounded::read_text(path, MAX_INPUT_BYTES).map_err(|e| match e {
        ReadError::NotAFile { kind } => UrdfError::NotAFile {
            path: shown(),
            kind: kind.to_string(),
        },
        ReadError::TooLarge { size, limit } => UrdfError::TooLarge {
            origin: shown(),
            size: usize::try_from(size).unwrap_or(usize::MAX),
            limit,
        },
        other => UrdfError::Io {
            path: shown(),
            message: other.to_string(),
        },
    })
}

/// Loads a `.urdf` file (or an MJCF `.xml`: any file whose root element is `<mujoco>`),
/// or a `.yaml` sidecar together with the URDF (or MJCF) it names.
pub fn load_file(path: &Path) -> Result<KinematicModel, UrdfError> {
    let origin = path.display().to_string();
    let text = read(path)?;
    if matches!(
        path.extension().and_then(|e| e.to_str()),
        Some("yaml" | "yml")
    ) {
        let sidecar = Sidecar::parse(&text, &origin)?;
        let urdf = sidecar.urdf.as_ref().ok_or_else(|| UrdfError::Missing {
            item: format!("sidecar `{origin}`"),
            what: "key `urdf` naming the URDF file".into(),
        })?;
        let upath = path.parent().unwrap_or(Path::new(".")).join(urdf);
        let utext = read(&upath)?;
        return load_str(&utext, &upath.display().to_string(), Some(&sidecar));
    }
    load_str(&text, &origin, None)
}

/// A URDF model posed by the position solver, frozen at that instant for the velocity
/// analysis and the axis table (what `axode axes FILE.urdf` reports).
#[derive(Clone, Debug)]
pub struct PosedModel {
    /// The kinematic model.
    pub model: KinematicModel,
    /// The solver, holding the configuration (the warm start of the next solve).
    pub solver: crate::position::PositionSolver,
}

impl PosedModel {
    /// The model at its reference configuration (all joint values zero).
    pub fn new(model: KinematicModel) -> Self {
        let solver = crate::position::PositionSolver::new(&model);
        PosedModel { model, solver }
    }

    /// The default input: the first one-coordinate, non-mimic tree joint (a crank).
    pub fn default_driver(&self) -> Option<crate::mechanism::JointId> {
        self.model
            .joints()
            .iter()
            .find(|j| !j.closure && j.mimic.is_none() && j.jtype.dof() == 1)
            .and_then(|j| j.mech_joint)
    }

    /// The Mechanism link names for a list of URDF link names (a link fixed to another
    /// one is a frame of that body); `None` when a name is not a link.
    pub fn body_name(&self, link: &str) -> Option<&str> {
        let l = self.model.link_id(link)?;
        Some(&self.model.mechanism().link(self.model.body_of(l)).name)
    }

    /// Freezes the current configuration: the Mechanism and a workspace holding every
    /// joint's screws, with `driver` as the input.
    pub fn freeze(
        &self,
        driver: Option<crate::mechanism::JointId>,
    ) -> Result<crate::fixture::FrozenInstant, crate::velocity::VelocityError> {
        let mechanism = self.model.mechanism().clone();
        let mut workspace = crate::workspace::Workspace::new(&mechanism);
        self.solver.write_screws(&self.model, &mut workspace)?;
        Ok(crate::fixture::FrozenInstant {
            mechanism,
            workspace,
            driver: driver.map(|d| (d, 1.0)),
            nominal_mobility: None,
        })
    }
}

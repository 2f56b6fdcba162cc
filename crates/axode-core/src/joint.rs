//! Joint types and their screw systems (thesis sec. 2.2 and 7.1: the "Jacobian" `J_ij`
//! of a multi-freedom pair is the span of its unit screws).
//!
//! A joint between links a and b gives the twist of b relative to a as
//! `^aV^b = sum_k qdot_k S_k` over its screws `S_k`.

use crate::math::{Real, Vec3};
use crate::screw::Twist;

/// The type of a joint (kinematic pair): the one joint-type enum of the model, from the
/// URDF / MJCF / fixture loaders ([`crate::kinematics::JointSpec::jtype`]) to the
/// [`crate::Mechanism`]'s joints ([`crate::Joint::kind`]).
///
/// `Continuous` is a revolute without limits (URDF's distinction; the same pair, symbol
/// R) and `Fixed` is no pair at all: the loaders join its two links into one rigid body,
/// and a [`crate::Mechanism`] refuses it ([`crate::ModelError::FixedJoint`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum JointKind {
    /// R: rotation about an axis (1 freedom; limited, in URDF's terms).
    Revolute,
    /// R without limits (URDF `continuous`; 1 freedom).
    Continuous,
    /// P: translation along an axis (1 freedom).
    Prismatic,
    /// H: screw motion of the given pitch (translation per radian) about an axis (1 freedom).
    Helical {
        /// Translation per radian of rotation (m/rad).
        pitch: Real,
    },
    /// C: independent rotation about and translation along one axis (2 freedoms).
    Cylindrical,
    /// U (Cardan / Hooke): rotations about two intersecting axes (2 freedoms).
    Universal,
    /// S (ball): rotations about every line through a centre (3 freedoms).
    Spherical,
    /// No motion: the two links are one rigid body (0 freedoms).
    Fixed,
}

impl JointKind {
    /// Number of freedoms (the dimension of the joint's screw system).
    pub const fn dof(&self) -> usize {
        match self {
            JointKind::Spherical => 3,
            t => t.coords(),
        }
    }

    /// Position coordinates of the joint in a configuration vector
    /// ([`crate::kinematics::KinematicModel::coords`]): its freedoms, but none for a
    /// spherical joint (its rotation is kept apart).
    pub const fn coords(&self) -> usize {
        match self {
            JointKind::Revolute
            | JointKind::Continuous
            | JointKind::Prismatic
            | JointKind::Helical { .. } => 1,
            JointKind::Cylindrical | JointKind::Universal => 2,
            JointKind::Spherical | JointKind::Fixed => 0,
        }
    }

    /// The one-letter symbol of the thesis (R, P, H, C, U, S; R for continuous, F for
    /// fixed).
    pub const fn symbol(&self) -> &'static str {
        match self {
            JointKind::Revolute | JointKind::Continuous => "R",
            JointKind::Prismatic => "P",
            JointKind::Helical { .. } => "H",
            JointKind::Cylindrical => "C",
            JointKind::Universal => "U",
            JointKind::Spherical => "S",
            JointKind::Fixed => "F",
        }
    }

    /// The URDF / `<loop_joint>` type name (`helical` for a helical joint).
    pub const fn name(&self) -> &'static str {
        match self {
            JointKind::Revolute => "revolute",
            JointKind::Continuous => "continuous",
            JointKind::Prismatic => "prismatic",
            JointKind::Helical { .. } => "helical",
            JointKind::Cylindrical => "cylindrical",
            JointKind::Universal => "universal",
            JointKind::Spherical => "spherical",
            JointKind::Fixed => "fixed",
        }
    }

    /// Parses a URDF / `<loop_joint>` type name (`helical` and `screw` need the pitch;
    /// `ball` is spherical).
    pub fn parse(name: &str, pitch: Option<Real>) -> Option<JointKind> {
        Some(match name {
            "revolute" => JointKind::Revolute,
            "continuous" => JointKind::Continuous,
            "prismatic" => JointKind::Prismatic,
            "helical" | "screw" => JointKind::Helical { pitch: pitch? },
            "cylindrical" => JointKind::Cylindrical,
            "universal" => JointKind::Universal,
            "spherical" | "ball" => JointKind::Spherical,
            "fixed" => JointKind::Fixed,
            _ => return None,
        })
    }

    /// The kind of the [`crate::Mechanism`] joint a loaded joint becomes: continuous is
    /// revolute, fixed is none (its links are one body).
    pub const fn mechanism_kind(&self) -> Option<JointKind> {
        match *self {
            JointKind::Continuous => Some(JointKind::Revolute),
            JointKind::Fixed => None,
            k => Some(k),
        }
    }

    /// The joint's unit screws at an instant, from its geometry in the base frame:
    /// `axis` (the axis of R, P, H, C; the first axis of U), a `point` on it (the centre
    /// of U and S) and `axis2` (the second axis of U; ignored otherwise).
    ///
    /// | kind | screws |
    /// |---|---|
    /// | R | `[s; r x s]` |
    /// | P | `[0; s]` |
    /// | H | `[s; r x s + h s]` |
    /// | C | `[s; r x s]`, `[0; s]` |
    /// | U | `[s; r x s]`, `[s2; r x s2]` |
    /// | S | `[e_x; r x e_x]`, `[e_y; r x e_y]`, `[e_z; r x e_z]` |
    /// | fixed | none |
    ///
    /// ```
    /// use axode_core::{JointKind, math::vec3};
    /// let c = JointKind::Cylindrical.screw_system(vec3(0.0, 0.0, 1.0), vec3(1.0, 2.0, 0.0), vec3(1.0, 0.0, 0.0));
    /// assert_eq!(c.len(), 2);
    /// assert_eq!(c.screws()[0].to_array(), [0.0, 0.0, 1.0, 2.0, -1.0, 0.0]);
    /// assert_eq!(c.screws()[1].to_array(), [0.0, 0.0, 0.0, 0.0, 0.0, 1.0]);
    /// ```
    pub fn screw_system(&self, axis: Vec3, point: Vec3, axis2: Vec3) -> ScrewSystem {
        match *self {
            JointKind::Revolute | JointKind::Continuous => {
                ScrewSystem::one(Twist::rotation_about(axis, point))
            }
            JointKind::Prismatic => ScrewSystem::one(Twist::translation_along(axis)),
            JointKind::Helical { pitch } => {
                ScrewSystem::one(Twist::helical_about(axis, point, pitch))
            }
            JointKind::Cylindrical => ScrewSystem::from_slice(&[
                Twist::rotation_about(axis, point),
                Twist::translation_along(axis),
            ]),
            JointKind::Universal => ScrewSystem::from_slice(&[
                Twist::rotation_about(axis, point),
                Twist::rotation_about(axis2, point),
            ]),
            JointKind::Spherical => ScrewSystem::from_slice(&[
                Twist::rotation_about(Vec3::x(), point),
                Twist::rotation_about(Vec3::y(), point),
                Twist::rotation_about(Vec3::z(), point),
            ]),
            JointKind::Fixed => ScrewSystem::EMPTY,
        }
    }
}

/// Up to three unit screws spanning a joint's twist space, stored inline (no heap);
/// none for a fixed joint.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ScrewSystem {
    screws: [Twist; 3],
    len: usize,
}

impl ScrewSystem {
    /// A one-screw system.
    pub fn one(s: Twist) -> Self {
        ScrewSystem::from_slice(&[s])
    }

    /// The empty system of a fixed joint.
    pub const EMPTY: ScrewSystem = ScrewSystem {
        screws: [Twist::ZERO; 3],
        len: 0,
    };

    /// From one to three screws.
    ///
    /// # Panics
    /// If `s` is empty or holds more than three screws.
    pub fn from_slice(s: &[Twist]) -> Self {
        assert!((1..=3).contains(&s.len()), "a joint has 1 to 3 screws");
        let mut screws = [Twist::ZERO; 3];
        screws[..s.len()].copy_from_slice(s);
        ScrewSystem {
            screws,
            len: s.len(),
        }
    }

    /// The screws.
    pub fn screws(&self) -> &[Twist] {
        &self.screws[..self.len]
    }

    /// Number of screws.
    pub fn len(&self) -> usize {
        self.len
    }

    /// True for a fixed joint's (empty) system.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{MechanismBuilder, ModelError};

    #[test]
    fn each_kind_has_its_freedoms_names_and_mechanism_kind() {
        let all = [
            (JointKind::Revolute, 1, 1, "revolute"),
            (JointKind::Continuous, 1, 1, "continuous"),
            (JointKind::Prismatic, 1, 1, "prismatic"),
            (JointKind::Helical { pitch: 0.1 }, 1, 1, "helical"),
            (JointKind::Cylindrical, 2, 2, "cylindrical"),
            (JointKind::Universal, 2, 2, "universal"),
            (JointKind::Spherical, 3, 0, "spherical"),
            (JointKind::Fixed, 0, 0, "fixed"),
        ];
        let (x, o) = (Vec3::x(), Vec3::zeros());
        for (k, dof, coords, name) in all {
            assert_eq!((k.dof(), k.coords(), k.name()), (dof, coords, name));
            assert_eq!(k.screw_system(x, o, Vec3::y()).len(), dof);
            assert_eq!(JointKind::parse(name, Some(0.1)), Some(k));
        }
        assert_eq!(JointKind::parse("helical", None), None);
        assert_eq!(JointKind::Continuous.symbol(), "R");
        assert_eq!(
            JointKind::Continuous.mechanism_kind(),
            Some(JointKind::Revolute)
        );
        assert_eq!(JointKind::Fixed.mechanism_kind(), None);
        let mut b = MechanismBuilder::new("m");
        b.link("a").link("b").joint("w", JointKind::Fixed, "a", "b");
        assert!(matches!(b.build(), Err(ModelError::FixedJoint { .. })));
    }
}

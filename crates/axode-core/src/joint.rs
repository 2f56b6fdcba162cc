//! Joint types and their screw systems (thesis sec. 2.2 and 7.1: the "Jacobian" `J_ij`
//! of a multi-freedom pair is the span of its unit screws).
//!
//! A joint between links a and b gives the twist of b relative to a as
//! `^aV^b = sum_k qdot_k S_k` over its screws `S_k`.

use crate::math::{Real, Vec3};
use crate::screw::Twist;

/// The kind of a joint (kinematic pair).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum JointKind {
    /// R: rotation about an axis (1 freedom).
    Revolute,
    /// P: translation along an axis (1 freedom).
    Prismatic,
    /// H: screw motion of the given pitch (translation per radian) about an axis (1 freedom).
    Helical {
        /// Translation per radian of rotation.
        pitch: Real,
    },
    /// C: independent rotation about and translation along one axis (2 freedoms).
    Cylindrical,
    /// U (Cardan / Hooke): rotations about two intersecting axes (2 freedoms).
    Universal,
    /// S (ball): rotations about every line through a centre (3 freedoms).
    Spherical,
}

impl JointKind {
    /// Number of freedoms (the dimension of the joint's screw system).
    pub const fn dof(&self) -> usize {
        match self {
            JointKind::Revolute | JointKind::Prismatic | JointKind::Helical { .. } => 1,
            JointKind::Cylindrical | JointKind::Universal => 2,
            JointKind::Spherical => 3,
        }
    }

    /// The one-letter symbol of the thesis (R, P, H, C, U, S).
    pub const fn symbol(&self) -> &'static str {
        match self {
            JointKind::Revolute => "R",
            JointKind::Prismatic => "P",
            JointKind::Helical { .. } => "H",
            JointKind::Cylindrical => "C",
            JointKind::Universal => "U",
            JointKind::Spherical => "S",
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
            JointKind::Revolute => ScrewSystem::one(Twist::rotation_about(axis, point)),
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
        }
    }
}

/// Up to three unit screws spanning a joint's twist space, stored inline (no heap).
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

    /// Never true (a system has at least one screw); for clippy's `len_without_is_empty`.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }
}

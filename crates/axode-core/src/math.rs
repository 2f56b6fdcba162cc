//! Aliases so that signatures never spell nalgebra generics (the parry/rapier way).

/// The scalar type of the whole crate.
pub type Real = f64;
/// A 3-vector: a direction, a point, an angular or a linear velocity.
pub type Vec3 = nalgebra::Vector3<Real>;
/// A 3x3 matrix (rotation matrices, cross-product matrices).
pub type Mat3 = nalgebra::Matrix3<Real>;
/// A rigid transform (rotation then translation): `t_a_b` is the pose of frame b in frame a.
pub type Iso3 = nalgebra::Isometry3<Real>;
/// A unit quaternion (rotation).
pub type Rot3 = nalgebra::UnitQuaternion<Real>;

/// Shorthand for building a [`Vec3`].
#[inline]
pub fn vec3(x: Real, y: Real, z: Real) -> Vec3 {
    Vec3::new(x, y, z)
}

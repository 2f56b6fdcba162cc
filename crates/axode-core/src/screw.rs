//! Screw algebra: twists `[w; v_O]`, the Klein and Killing forms, and changes of
//! reference point and frame (thesis ch. 2).
//!
//! A twist (velocity state) of body k seen from body i is `^iV^k = [w; v_O]`: the
//! angular velocity `w` and the velocity `v_O` of the body point that is passing
//! through the origin O at this instant. A unit screw with direction `s` (|s| = 1),
//! a point `r` on its axis and pitch `h` is `S = [s; r x s + h s]` (the thesis's
//! `v_O = r x w + h w`); a pure translation along `u` is `[0; u]`.
//!
//! Both forms below are bilinear and symmetric. The Klein form (the reciprocal
//! product) is non-degenerate on se(3); the Killing form only sees the angular parts.

use crate::math::{Iso3, Real, Vec3};
use std::ops::{Add, AddAssign, Mul, Neg, Sub, SubAssign};

/// A twist `[w; v_O]`: angular velocity first, then the velocity of the body point at
/// the origin. Also used for unit screws (a twist of unit amplitude).
///
/// ```
/// use axode_core::{Twist, math::vec3};
/// // A rotation of 2 rad/s about the z axis through (1, 0, 0):
/// let t = Twist::rotation_about(vec3(0.0, 0.0, 1.0), vec3(1.0, 0.0, 0.0)) * 2.0;
/// assert_eq!(t.w, vec3(0.0, 0.0, 2.0));
/// // The origin lies 1 m from the axis and moves at 2 m/s along -y.
/// assert_eq!(t.v, vec3(0.0, -2.0, 0.0));
/// ```
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Twist {
    /// Angular velocity (rad/s for a twist, unit direction for a unit rotational screw).
    pub w: Vec3,
    /// Velocity of the body point at the origin O.
    pub v: Vec3,
}

impl Twist {
    /// The zero twist (a pair at rest).
    pub const ZERO: Twist = Twist {
        w: Vec3::new(0.0, 0.0, 0.0),
        v: Vec3::new(0.0, 0.0, 0.0),
    };

    /// Builds a twist from its angular part and the velocity of the point at the origin.
    #[inline]
    pub fn new(w: Vec3, v: Vec3) -> Self {
        Twist { w, v }
    }

    /// From an array in this project's order `[wx, wy, wz, vx, vy, vz]`.
    #[inline]
    pub fn from_array(a: [Real; 6]) -> Self {
        Twist::new(Vec3::new(a[0], a[1], a[2]), Vec3::new(a[3], a[4], a[5]))
    }

    /// The array `[wx, wy, wz, vx, vy, vz]`.
    #[inline]
    pub fn to_array(&self) -> [Real; 6] {
        [self.w.x, self.w.y, self.w.z, self.v.x, self.v.y, self.v.z]
    }

    /// The unit screw of a rotation about the line through `point` with direction
    /// `axis` (normalised here): `[s; r x s]` with `r x s = -s x r`, i.e. the velocity
    /// at O of a unit rotation about the line, `v_O = s x (O - r) = r x s`.
    ///
    /// ```
    /// use axode_core::{Twist, math::vec3};
    /// let s = Twist::rotation_about(vec3(0.0, 0.0, 2.0), vec3(224.0, 139.0, 0.0));
    /// assert_eq!(s.to_array(), [0.0, 0.0, 1.0, 139.0, -224.0, 0.0]); // thesis eq. 3.1, J13
    /// ```
    #[inline]
    pub fn rotation_about(axis: Vec3, point: Vec3) -> Self {
        Twist::helical_about(axis, point, 0.0)
    }

    /// The unit screw of a helical motion of pitch `pitch` (translation per radian)
    /// about the line through `point` along `axis`: `[s; r x s + h s]`.
    ///
    /// ```
    /// use axode_core::{Twist, math::vec3};
    /// let s = Twist::helical_about(vec3(0.0, 0.0, 1.0), vec3(0.0, 0.0, 0.0), 5.0);
    /// assert_eq!(s.to_array(), [0.0, 0.0, 1.0, 0.0, 0.0, 5.0]); // thesis 5.5, 1S2
    /// ```
    #[inline]
    pub fn helical_about(axis: Vec3, point: Vec3, pitch: Real) -> Self {
        let s = axis.normalize();
        Twist::new(s, point.cross(&s) + s * pitch)
    }

    /// The unit screw of a translation along `direction` (normalised here): `[0; u]`.
    #[inline]
    pub fn translation_along(direction: Vec3) -> Self {
        Twist::new(Vec3::zeros(), direction.normalize())
    }

    /// Klein form (reciprocal product) `Kl(A, B) = wA.vB + wB.vA` (thesis eq. 2.15).
    /// It is invariant under rigid changes of frame and is zero exactly when the two
    /// screws are reciprocal.
    ///
    /// ```
    /// use axode_core::{Twist, math::vec3};
    /// let a = Twist::rotation_about(vec3(0.0, 0.0, 1.0), vec3(0.0, 0.0, 0.0));
    /// let b = Twist::rotation_about(vec3(1.0, 0.0, 0.0), vec3(0.0, 3.0, 0.0));
    /// // Two perpendicular lines at distance 3: Kl = -d sin(angle) = -3.
    /// assert_eq!(a.klein(&b), -3.0);
    /// ```
    #[inline]
    pub fn klein(&self, other: &Twist) -> Real {
        self.w.dot(&other.v) + other.w.dot(&self.v)
    }

    /// Killing form `Ki(A, B) = wA.wB` (thesis eq. 2.16); degenerate on se(3).
    ///
    /// ```
    /// use axode_core::{Twist, math::vec3};
    /// let a = Twist::new(vec3(1.0, 2.0, 3.0), vec3(9.0, 9.0, 9.0));
    /// let b = Twist::new(vec3(0.0, 1.0, 1.0), vec3(-4.0, 0.0, 1.0));
    /// assert_eq!(a.killing(&b), 5.0);
    /// ```
    #[inline]
    pub fn killing(&self, other: &Twist) -> Real {
        self.w.dot(&other.w)
    }

    /// The same twist with its linear part referred to the point `p` instead of the
    /// origin: the velocity of the body point at `p`, `v_p = v_O + w x p`.
    ///
    /// ```
    /// use axode_core::{Twist, math::vec3};
    /// let t = Twist::rotation_about(vec3(0.0, 0.0, 1.0), vec3(1.0, 0.0, 0.0));
    /// assert_eq!(t.velocity_at(vec3(1.0, 0.0, 0.0)), vec3(0.0, 0.0, 0.0)); // a point on the axis
    /// ```
    #[inline]
    pub fn velocity_at(&self, p: Vec3) -> Vec3 {
        self.v + self.w.cross(&p)
    }

    /// The twist expressed in another frame: if `self` is expressed in frame b and
    /// `t_a_b` is the pose of b in a, the result is the same motion expressed in a
    /// (the adjoint map `Ad(t_a_b)`): `w_a = R w_b`, `v_a = R v_b + p x (R w_b)`.
    ///
    /// ```
    /// use axode_core::{Twist, math::{vec3, Iso3}};
    /// let t_b = Twist::rotation_about(vec3(0.0, 0.0, 1.0), vec3(0.0, 0.0, 0.0));
    /// let t_a_b = Iso3::translation(2.0, 0.0, 0.0);
    /// let t_a = t_b.transformed(&t_a_b);
    /// assert_eq!(t_a, Twist::rotation_about(vec3(0.0, 0.0, 1.0), vec3(2.0, 0.0, 0.0)));
    /// ```
    #[inline]
    pub fn transformed(&self, t_a_b: &Iso3) -> Twist {
        let w = t_a_b.rotation * self.w;
        let v = t_a_b.rotation * self.v + t_a_b.translation.vector.cross(&w);
        Twist::new(w, v)
    }

    /// Largest absolute component, angular and linear parts weighted by a length:
    /// `max(|w| * length, |v|)`. Used to compare twists of one mechanism on one scale.
    #[inline]
    pub fn magnitude(&self, length: Real) -> Real {
        (self.w.norm() * length).max(self.v.norm())
    }

    /// True when every component is finite.
    #[inline]
    pub fn is_finite(&self) -> bool {
        self.w.iter().chain(self.v.iter()).all(|x| x.is_finite())
    }
}

impl Add for Twist {
    type Output = Twist;
    #[inline]
    fn add(self, o: Twist) -> Twist {
        Twist::new(self.w + o.w, self.v + o.v)
    }
}
impl Sub for Twist {
    type Output = Twist;
    #[inline]
    fn sub(self, o: Twist) -> Twist {
        Twist::new(self.w - o.w, self.v - o.v)
    }
}
impl AddAssign for Twist {
    #[inline]
    fn add_assign(&mut self, o: Twist) {
        self.w += o.w;
        self.v += o.v;
    }
}
impl SubAssign for Twist {
    #[inline]
    fn sub_assign(&mut self, o: Twist) {
        self.w -= o.w;
        self.v -= o.v;
    }
}
impl Neg for Twist {
    type Output = Twist;
    #[inline]
    fn neg(self) -> Twist {
        Twist::new(-self.w, -self.v)
    }
}
impl Mul<Real> for Twist {
    type Output = Twist;
    #[inline]
    fn mul(self, k: Real) -> Twist {
        Twist::new(self.w * k, self.v * k)
    }
}

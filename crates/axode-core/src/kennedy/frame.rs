//! A dimensionless frame for rank decisions: screws referred to the mechanism's centre
//! and divided by its size.
//!
//! The Klein form `Kl(A, B) = wA.vB + wB.vA` is invariant under a change of reference
//! point, and scaling every linear part by `1/L` only multiplies it by `1/L`, so the
//! annihilators (and every subspace the engine computes) are the same subspaces
//! expressed in better-conditioned coordinates: `[w; (v_O + w x c) / L]`. Without it a
//! planar linkage measured in millimetres (the thesis's single flyer has coordinates near
//! 900) mixes entries of size 1 and 1000 and every rank threshold becomes unit dependent.

use crate::math::{Real, Vec3};
use crate::screw::Twist;
use nalgebra::SVector;

/// A 6-vector `[w; v_c / L]` in the dimensionless frame.
pub type Vec6 = SVector<Real, 6>;

/// Centre and characteristic length of a mechanism at one instant.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Frame {
    /// Centroid of the foot points of the rotational joint screws.
    pub centre: Vec3,
    /// Largest distance of a rotational joint axis from the centre (1 when the axes
    /// are concurrent, as in spherical linkages).
    pub length: Real,
}

impl Frame {
    /// The frame of a set of joint screws (the same rule as the velocity analysis).
    pub fn of_screws<'a>(screws: impl Iterator<Item = &'a Twist> + Clone) -> Frame {
        let (centre, length) = crate::isa::extent_of_screws(screws);
        Frame { centre, length }
    }

    /// `[w; (v_O + w x c) / L]`, scaled to unit Euclidean norm (only the line of the
    /// vector matters to the engine). Zero stays zero.
    pub fn to_unit(&self, t: &Twist) -> Vec6 {
        let vc = t.velocity_at(self.centre) / self.length;
        let x = Vec6::new(t.w.x, t.w.y, t.w.z, vc.x, vc.y, vc.z);
        let n = x.norm();
        if n > 0.0 {
            x / n
        } else {
            x
        }
    }

    /// Back to a twist referred to the origin: `w`, `v_O = L v' - w x c`.
    pub fn to_twist(&self, x: &Vec6) -> Twist {
        let w = Vec3::new(x[0], x[1], x[2]);
        let vc = Vec3::new(x[3], x[4], x[5]) * self.length;
        Twist::new(w, vc - w.cross(&self.centre))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::vec3;

    #[test]
    fn round_trip_keeps_the_axis() {
        let f = Frame {
            centre: vec3(100.0, 50.0, 0.0),
            length: 300.0,
        };
        let t = Twist::rotation_about(vec3(0.0, 0.0, 1.0), vec3(224.0, 139.0, 0.0));
        let back = f.to_twist(&f.to_unit(&t));
        let k = back.w.z;
        assert!((back - t * k).magnitude(1.0) < 1e-12 * k.abs());
    }
}

//! The instantaneous screw axis (ISA) of a twist, with its three cases
//! (thesis sec. 2.3; DESIGN.md "The mathematics").
//!
//! For a twist `[w; v_O]` with `w != 0` the ISA has direction `w/|w|`, pitch
//! `h = w.v/|w|^2` and foot point `r = w x v/|w|^2` (the point of the axis closest to
//! the origin). With `w = 0` and `v != 0` the motion is a pure translation: the axis is
//! at infinity, the pitch infinite, and only the direction `v/|v|` is left. With both
//! zero the pair is at rest at this instant.
//!
//! "Zero" is judged on the scale of the mechanism, never by an absolute 1e-12: see
//! [`MotionScale`].

use crate::math::{Real, Vec3};
use crate::mechanism::LinkId;
use crate::screw::Twist;

/// The scale on which a twist counts as zero: a characteristic length of the
/// mechanism and a reference speed (the largest link speed at this instant).
///
/// A twist is treated as at rest when `max(|w| * length, |v_c|) <= rel * speed`, and as
/// a pure translation when only `|w| * length <= rel * speed`, where `v_c` is the
/// velocity at the mechanism's centre `centre`. Both tests are independent of where the
/// origin is and of the unit of length.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MotionScale {
    /// Characteristic length of the mechanism (its radius about `centre`).
    pub length: Real,
    /// A point at the middle of the mechanism (centroid of its joint axes).
    pub centre: Vec3,
    /// Reference speed: `max(|w| * length, |v_c|)` over the twists being compared.
    pub speed: Real,
    /// Relative threshold.
    pub rel: Real,
}

impl MotionScale {
    /// Default relative threshold for "zero" twists: 1e-9 of the largest link speed.
    /// Rounding in the velocity analysis leaves about 1e-14 of it.
    pub const DEFAULT_REL: Real = 1e-9;

    /// A scale for unit-size twists around the origin (useful for isolated twists).
    pub fn unit() -> Self {
        MotionScale {
            length: 1.0,
            centre: Vec3::zeros(),
            speed: 1.0,
            rel: Self::DEFAULT_REL,
        }
    }

    /// The size of `t` on this scale: `max(|w| * length, |v at centre|)`.
    #[inline]
    pub fn size_of(&self, t: &Twist) -> Real {
        (t.w.norm() * self.length).max(t.velocity_at(self.centre).norm())
    }

    #[inline]
    fn threshold(&self) -> Real {
        self.rel * self.speed
    }
}

/// Centre and characteristic length of a mechanism from its joint screws: the centroid of
/// the foot points of the rotational screws and their largest distance from it. With
/// concurrent axes (spherical chains) or translations only there is no length: any is
/// right as long as it is not below the rounding of the coordinates, so the length is
/// never below `max(1, 1e-6 |centre|)` in that case. The velocity analysis and the
/// geometric engine both judge rank and zero on this scale.
pub fn extent_of_screws<'a>(screws: impl Iterator<Item = &'a Twist> + Clone) -> (Vec3, Real) {
    let (mut centre, mut count) = (Vec3::zeros(), 0usize);
    for s in screws.clone() {
        let w2 = s.w.norm_squared();
        if w2 > 0.0 {
            centre += s.w.cross(&s.v) / w2;
            count += 1;
        }
    }
    if count > 0 {
        centre /= count as Real;
    }
    let mut length: Real = 0.0;
    for s in screws {
        let w2 = s.w.norm_squared();
        if w2 > 0.0 {
            length = length.max((s.w.cross(&s.v) / w2 - centre).norm());
        }
    }
    let floor = 1e-6 * centre.norm().max(1.0);
    let length = if length > floor && length.is_finite() {
        length
    } else {
        floor.max(1.0)
    };
    (centre, length)
}

/// The kind of relative motion of a pair at an instant.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum MotionKind {
    /// A rotation or screw motion about a finite axis (pitch may be 0).
    Screw,
    /// A pure translation: the axis is at infinity.
    Translation,
    /// No relative motion at this instant.
    Rest,
    /// The inputs do not fix this relative motion (idle freedoms): no axis.
    Undetermined,
}

/// The ISA of a twist.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Isa {
    /// Screw motion about the line through `point` along `direction` (unit).
    Screw {
        /// Unit direction `w/|w|`.
        direction: Vec3,
        /// Foot of the perpendicular from the origin to the axis, `w x v/|w|^2`.
        point: Vec3,
        /// Translation per radian, `w.v/|w|^2`.
        pitch: Real,
        /// Angular speed `|w|` (rad/s), never negative.
        rate: Real,
    },
    /// Pure translation along `direction` (unit) at `speed`.
    Translation {
        /// Unit direction `v/|v|`.
        direction: Vec3,
        /// Speed `|v|`.
        speed: Real,
    },
    /// The twist is zero on the given scale.
    Rest,
}

impl Isa {
    /// Extracts the ISA of `t`, judging zero on `scale`.
    ///
    /// ```
    /// use axode_core::{Isa, MotionScale, Twist, math::vec3};
    /// // 3 rad/s about z through (224, 1920/13), pitch 0 (thesis eq. 3.8, O61).
    /// let t = Twist::rotation_about(vec3(0.0, 0.0, 1.0), vec3(224.0, 1920.0 / 13.0, 0.0)) * 3.0;
    /// match Isa::of(&t, &MotionScale::unit()) {
    ///     Isa::Screw { direction, point, pitch, rate } => {
    ///         assert_eq!(direction, vec3(0.0, 0.0, 1.0));
    ///         assert!((point - vec3(224.0, 147.692307692307693, 0.0)).norm() < 1e-12);
    ///         assert!(pitch.abs() < 1e-15);
    ///         assert_eq!(rate, 3.0);
    ///     }
    ///     other => panic!("{other:?}"),
    /// }
    /// ```
    #[inline]
    pub fn of(t: &Twist, scale: &MotionScale) -> Isa {
        let zero = scale.threshold();
        let nw = t.w.norm();
        if nw * scale.length > zero && nw > 0.0 {
            // One division: the axis table takes an ISA per link pair.
            let inv = 1.0 / nw;
            let inv2 = inv * inv;
            return Isa::Screw {
                direction: t.w * inv,
                point: t.w.cross(&t.v) * inv2,
                pitch: t.w.dot(&t.v) * inv2,
                rate: nw,
            };
        }
        let vc = t.velocity_at(scale.centre);
        let nv = vc.norm();
        if nv > zero && nv > 0.0 {
            // w is negligible: the velocity is (almost) the same at every point.
            Isa::Translation {
                direction: vc / nv,
                speed: nv,
            }
        } else {
            Isa::Rest
        }
    }

    /// The kind of motion.
    pub fn kind(&self) -> MotionKind {
        match self {
            Isa::Screw { .. } => MotionKind::Screw,
            Isa::Translation { .. } => MotionKind::Translation,
            Isa::Rest => MotionKind::Rest,
        }
    }

    /// The twist this ISA describes (inverse of [`Isa::of`] up to rounding):
    /// `rate * [d; r x d + h d]`, `speed * [0; d]` or zero.
    pub fn twist(&self) -> Twist {
        match *self {
            Isa::Screw {
                direction,
                point,
                pitch,
                rate,
            } => Twist::new(direction, point.cross(&direction) + direction * pitch) * rate,
            Isa::Translation { direction, speed } => Twist::new(Vec3::zeros(), direction * speed),
            Isa::Rest => Twist::ZERO,
        }
    }

    /// Unit direction of the axis (of the translation for a pure translation);
    /// `None` at rest.
    pub fn direction(&self) -> Option<Vec3> {
        match *self {
            Isa::Screw { direction, .. } | Isa::Translation { direction, .. } => Some(direction),
            Isa::Rest => None,
        }
    }

    /// Foot point of a finite axis.
    pub fn point(&self) -> Option<Vec3> {
        match *self {
            Isa::Screw { point, .. } => Some(point),
            _ => None,
        }
    }

    /// Pitch of a finite axis (`None` for a translation, whose pitch is infinite, and at rest).
    pub fn pitch(&self) -> Option<Real> {
        match *self {
            Isa::Screw { pitch, .. } => Some(pitch),
            _ => None,
        }
    }
}

/// Distance between two lines given by a point and a unit direction each
/// (parallel lines handled).
pub fn line_distance(p1: Vec3, d1: Vec3, p2: Vec3, d2: Vec3) -> Real {
    let r = p2 - p1;
    let n = d1.cross(&d2);
    let nn = n.norm();
    if nn > 1e-12 {
        (r.dot(&n) / nn).abs()
    } else {
        (r - d1 * r.dot(&d1)).norm()
    }
}

/// One pair's entry of the axis table ([`crate::axis_table`], stored in the
/// [`crate::Workspace`]): the motion of `b` relative to `a`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PairAxis {
    /// First link (the reference).
    pub a: LinkId,
    /// Second link (the moving one).
    pub b: LinkId,
    /// Twist of b relative to a, in the base frame, referred to the origin.
    pub twist: Twist,
    /// The ISA of `twist`.
    pub isa: Isa,
    /// For a pair joined by a one-freedom joint: that joint's axis (unit rate), which is
    /// the pair's ISA even when the joint's rate is zero at this instant.
    pub primary: Option<Isa>,
    /// False when the inputs leave this pair's relative motion free (idle freedoms,
    /// [`crate::velocity::solve_rates_partial`]): `twist` and `isa` are then only the
    /// least-norm completion and must not be shown as the pair's axis.
    pub determined: bool,
}

impl PairAxis {
    pub(crate) fn empty(a: LinkId, b: LinkId) -> Self {
        PairAxis {
            a,
            b,
            twist: Twist::ZERO,
            isa: Isa::Rest,
            primary: None,
            determined: true,
        }
    }

    /// The kind of relative motion ([`MotionKind::Undetermined`] when the inputs do not
    /// fix it).
    pub fn motion(&self) -> MotionKind {
        if self.determined {
            self.isa.kind()
        } else {
            MotionKind::Undetermined
        }
    }

    /// The pair's axis: the ISA of its twist, or the joint's own axis for a
    /// one-freedom pair at rest. `None` for a pair at rest with no such joint, and for
    /// an undetermined pair.
    pub fn axis(&self) -> Option<Isa> {
        if !self.determined {
            return None;
        }
        match (self.isa, self.primary) {
            (Isa::Rest, p) => p,
            (isa, _) => Some(isa),
        }
    }
}

//! Subspaces of se(3) and their Klein annihilators (thesis sec. 2.5, eqs. 2.22-2.25 and
//! 7.1-7.4).
//!
//! Every relative twist the engine knows about is held as a *container*: a subspace of
//! se(3) that is certain to hold the twist. A joint gives its screw system `J_ij`; the
//! theorem of three axes `^iV^k = ^iV^j + ^jV^k` gives, for every intermediate link j,
//! the container `U_j = K(i,j) + K(j,k)`.
//!
//! A subspace U is described by its **Klein annihilator**
//! `U^Kl = {A : Kl(A, X) = A^T Q X = 0 for all X in U}`, `Q = [[0, I], [I, 0]]`, of
//! dimension `6 - dim U` (the Klein form is non-degenerate on se(3)). A twist lies in U
//! exactly when it satisfies the linear equations `A_s^T Q X = 0` of a basis `A_s` of
//! `U^Kl`, so intersecting containers is stacking their equations and taking the null
//! space. The Killing form adds nothing here: its conditions `a.w = 0` are the Klein
//! conditions of the annihilators `[0; a]` (see METHOD_spatial.md), which is also why
//! the spherical planes `n_j . u = 0` of ch. 4 come out of the same equations.
//!
//! Because `Q^2 = I`, `U^Kl = Q U^perp` and the equation rows `A^T Q` are the
//! Euclidean complement `U^perp` itself: the code keeps, for every subspace, one
//! orthonormal basis of se(3) whose first `dim` columns span U and whose others span
//! `U^perp`. All vectors are in the dimensionless [`super::frame::Frame`].

use super::frame::Vec6;
use crate::linalg;
use crate::math::Real;
use nalgebra::{SMatrix, Vector3};

type Mat6 = SMatrix<Real, 6, 6>;

/// Singular values at most this (on unit vectors) count as zero: a rank decision.
pub const RANK_TOL: Real = 1e-8;
/// A unit vector this close to a subspace lies in it (consistency checks).
pub const CONTAIN_TOL: Real = 1e-7;
/// A residual above this (on unit vectors) is a clear new direction: 100 x [`RANK_TOL`].
pub const CLEAR_INDEPENDENT: Real = 1e-6;
/// A residual below this (on unit vectors) is clearly no new direction: [`RANK_TOL`] / 100.
pub const CLEAR_DEPENDENT: Real = 1e-10;

/// True when every unit vector of `xs` lies within `within` of `span(a ∪ b)`, for
/// orthonormal sets `a` and `b`, with every rank decision on the way clear. Gram-Schmidt
/// of `b` against `a` (classical, reorthogonalised when a residual is short) and
/// the residual of each `x`; it answers `true` only when each vector of `b` leaves a
/// residual either above [`CLEAR_INDEPENDENT`] or below [`CLEAR_DEPENDENT`] (far from
/// [`RANK_TOL`]) and each of `xs` a residual below `within`. With `within =`
/// [`CLEAR_DEPENDENT`] a `true` agrees with the pivoted-QR decisions of
/// [`Subspace::sum`] and [`Subspace::intersect`] (no narrowing); with `within =
/// CONTAIN_TOL / 10` with [`Subspace::contains`] on the sum.
pub fn clearly_in_span(a: &[[Real; 6]], b: &[[Real; 6]], xs: &[[Real; 6]], within: Real) -> bool {
    // Sizes known at compile time for the common small cases (the loops unroll).
    match (a.len(), b.len()) {
        (1, 1) => span_kernel::<1, 1>(a, b, xs, within),
        (1, 2) => span_kernel::<1, 2>(a, b, xs, within),
        (2, 1) => span_kernel::<2, 1>(a, b, xs, within),
        (2, 2) => span_kernel::<2, 2>(a, b, xs, within),
        (na, nb) if na + nb <= 6 => span_kernel::<0, 0>(a, b, xs, within),
        _ => false,
    }
}

/// [`clearly_in_span`] for `a.len() == NA` and `b.len() == NB` (both 0: any sizes).
#[inline(always)]
fn span_kernel<const NA: usize, const NB: usize>(
    a: &[[Real; 6]],
    b: &[[Real; 6]],
    xs: &[[Real; 6]],
    within: Real,
) -> bool {
    // Classical Gram-Schmidt steps: the dot products are independent of each other, so
    // they pipeline.
    use dot6 as dot;
    #[inline(always)]
    fn project_out(q: &[[Real; 6]], w: &mut [Real; 6]) {
        let mut d = [0.0; 6];
        for (d, u) in d.iter_mut().zip(q) {
            *d = dot(u, w);
        }
        for (d, u) in d.iter().zip(q) {
            for i in 0..6 {
                w[i] -= d * u[i];
            }
        }
    }
    let (na, nb) = if NA + NB == 0 {
        (a.len(), b.len())
    } else {
        (NA, NB)
    };
    let mut q = [[0.0; 6]; 6];
    q[..na].copy_from_slice(&a[..na]);
    let mut k = na;
    for v in &b[..nb] {
        let mut w = *v;
        project_out(&q[..k], &mut w);
        let mut n2 = dot(&w, &w);
        // One pass leaves w orthogonal to q within eps / |w|: reorthogonalise only when
        // the residual is short (|w| < 1e-2), far below the decisions' scale otherwise.
        if n2 < 1e-4 {
            project_out(&q[..k], &mut w);
            n2 = dot(&w, &w);
        }
        if n2 > CLEAR_INDEPENDENT * CLEAR_INDEPENDENT {
            let r = 1.0 / n2.sqrt();
            w.iter_mut().for_each(|x| *x *= r);
            q[k] = w;
            k += 1;
        } else if n2 >= CLEAR_DEPENDENT * CLEAR_DEPENDENT {
            return false;
        }
    }
    xs.iter().all(|x| {
        let mut w = *x;
        project_out(&q[..k], &mut w);
        dot(&w, &w) < within * within
    })
}

/// The dot product of two 6-vectors, summed pairwise (three independent products).
#[inline(always)]
pub(crate) fn dot6(u: &[Real; 6], w: &[Real; 6]) -> Real {
    (u[0] * w[0] + u[1] * w[1]) + (u[2] * w[2] + u[3] * w[3]) + (u[4] * w[4] + u[5] * w[5])
}

/// The Klein form's matrix `Q = [[0, I], [I, 0]]` applied to a 6-vector.
#[inline]
pub fn q_times(x: &Vec6) -> Vec6 {
    Vec6::new(x[3], x[4], x[5], x[0], x[1], x[2])
}

/// `Kl(A, B) = A^T Q B = wA.vB + wB.vA`.
#[inline]
pub fn klein(a: &Vec6, b: &Vec6) -> Real {
    a.dot(&q_times(b))
}

/// A linear subspace of se(3) (dimensionless coordinates).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Subspace {
    /// Orthonormal basis of R^6: columns `0..dim` span the subspace, the rest its
    /// Euclidean complement (whose image under Q is the Klein annihilator).
    basis: Mat6,
    dim: usize,
}

impl Subspace {
    /// All of se(3): nothing is known.
    pub fn full() -> Self {
        Subspace {
            basis: Mat6::identity(),
            dim: 6,
        }
    }

    /// The dimension.
    pub fn dim(&self) -> usize {
        self.dim
    }

    /// The i-th unit basis vector of the subspace (`i < dim`).
    pub fn vector(&self, i: usize) -> Vec6 {
        debug_assert!(i < self.dim);
        self.basis.column(i).into_owned()
    }

    /// The span of up to 12 vectors (zero vectors ignored; more than 12 are an error in
    /// debug builds and truncated otherwise).
    pub fn span(vectors: &[Vec6]) -> Self {
        debug_assert!(vectors.len() <= 12);
        let mut cols = [Vec6::zeros(); 12];
        let mut k = 0;
        for v in vectors.iter().take(12) {
            let n = v.norm();
            if n > 0.0 && n.is_finite() {
                cols[k] = v / n;
                k += 1;
            }
        }
        Self::from_columns(&cols[..k], false)
    }

    /// Column span (`complement == false`) or orthogonal complement of `cols`
    /// (`complement == true`, the null space of the matrix whose rows they are), from a
    /// Householder QR with column pivoting (rank-revealing; `|R_kk| > RANK_TOL` on unit
    /// columns). The orthogonal factor Q is an orthonormal basis of R^6 whose first
    /// `rank` columns span the columns and whose others span their complement.
    fn from_columns(cols: &[Vec6], complement: bool) -> Self {
        let k = cols.len().min(12);
        let mut a = [0.0; 72];
        for (c, v) in cols.iter().take(k).enumerate() {
            a[6 * c..6 * c + 6].copy_from_slice(v.as_slice());
        }
        let (mut perm, mut tau) = ([0usize; 12], [0.0; 6]);
        let rank = if k == 0 {
            0
        } else {
            linalg::qr_pivoted(
                &mut a[..6 * k],
                6,
                k,
                &mut perm[..k],
                &mut tau[..k.min(6)],
                RANK_TOL,
            )
        };
        // Row i of Q is Q^T e_i.
        let mut q = Mat6::zeros();
        for i in 0..6 {
            let mut e = [0.0; 6];
            e[i] = 1.0;
            linalg::apply_qt(&a[..6 * k.max(1)], 6, rank, &tau, &mut e);
            for (j, x) in e.iter().enumerate() {
                q[(i, j)] = *x;
            }
        }
        if !complement {
            return Subspace {
                basis: q,
                dim: rank,
            };
        }
        let mut basis = Mat6::zeros();
        for (c, j) in (rank..6).chain(0..rank).enumerate() {
            basis.set_column(c, &q.column(j));
        }
        Subspace {
            basis,
            dim: 6 - rank,
        }
    }

    /// A basis of the Klein annihilator `U^Kl` (dimension `6 - dim`).
    pub fn klein_annihilator(&self) -> impl Iterator<Item = Vec6> + '_ {
        (self.dim..6).map(move |i| q_times(&self.basis.column(i).into_owned()))
    }

    /// `U + V`.
    pub fn sum(&self, other: &Subspace) -> Subspace {
        let mut cols = [Vec6::zeros(); 12];
        let own = (0..self.dim).map(|i| self.basis.column(i).into_owned());
        let theirs = (0..other.dim).map(|i| other.basis.column(i).into_owned());
        for (c, v) in cols.iter_mut().zip(own.chain(theirs)) {
            *c = v;
        }
        Self::from_columns(&cols[..self.dim + other.dim], false)
    }

    /// `U ∩ V`: the null space of the stacked Klein equations `A_s^T Q X = 0` of both.
    pub fn intersect(&self, other: &Subspace) -> Subspace {
        let mut cols = [Vec6::zeros(); 12];
        let mut k = 0;
        for a in self.klein_annihilator().chain(other.klein_annihilator()) {
            // The equation row (A^T Q) as a column: Q A.
            cols[k] = q_times(&a);
            k += 1;
        }
        Self::from_columns(&cols[..k], true)
    }

    /// The unit basis vectors of the subspace as arrays (no copy).
    #[inline]
    pub fn columns(&self) -> &[[Real; 6]] {
        &self.basis.data.0[..self.dim]
    }

    /// Distance of the unit vector `x/|x|` from the subspace (0 when it lies in it).
    pub fn distance(&self, x: &Vec6) -> Real {
        let n = x.norm();
        if n == 0.0 {
            return 0.0;
        }
        let x = x / n;
        (self.dim..6)
            .map(|i| self.basis.column(i).dot(&x).powi(2))
            .sum::<Real>()
            .sqrt()
    }

    /// True when `x` lies in the subspace (on the rank tolerance).
    pub fn contains(&self, x: &Vec6) -> bool {
        self.distance(x) <= CONTAIN_TOL
    }

    /// For a 2-dimensional subspace made of the rotations about one line and the
    /// translation along it (the screw system of a cylindrical pair): the element with
    /// the larger angular part, whose line is the common axis (its pitch is arbitrary).
    /// `None` when the subspace is not of that form.
    pub fn common_axis(&self) -> Option<Vec6> {
        if self.dim != 2 {
            return None;
        }
        let (a, b) = (self.vector(0), self.vector(1));
        let wa = Vector3::new(a[0], a[1], a[2]);
        let wb = Vector3::new(b[0], b[1], b[2]);
        // The combination with zero angular part: c = alpha a + beta b.
        let (alpha, beta) = if wa.norm() >= wb.norm() {
            let k = wb.dot(&wa) / wa.norm_squared().max(Real::MIN_POSITIVE);
            (-k, 1.0)
        } else {
            let k = wa.dot(&wb) / wb.norm_squared().max(Real::MIN_POSITIVE);
            (1.0, -k)
        };
        let c = a * alpha + b * beta;
        let wc = Vector3::new(c[0], c[1], c[2]);
        let t = Vector3::new(c[3], c[4], c[5]);
        if c.norm() == 0.0 || wc.norm() > 1e-9 * c.norm() {
            return None;
        }
        // The element with the larger angular part.
        let r = if wa.norm() >= wb.norm() { a } else { b };
        let wr = Vector3::new(r[0], r[1], r[2]);
        if wr.norm() < 1e-9 || wr.normalize().cross(&t.normalize()).norm() > 1e-7 {
            return None;
        }
        Some(r)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn planar(x: Real, y: Real) -> Vec6 {
        Vec6::new(0.0, 0.0, 1.0, y, -x, 0.0)
    }

    #[test]
    fn kennedy_in_the_plane_by_annihilators() {
        // Centres 12 = (0,0), 23 = (0,1): line x = 0; 14 = (2,0), 43 = (2,1.5) ... use
        // lines x = 0 and y = x: they meet at the origin.
        let via2 = Subspace::span(&[planar(0.0, 0.0), planar(0.0, 1.0)]);
        let via4 = Subspace::span(&[planar(1.0, 1.0), planar(2.0, 2.0)]);
        assert_eq!(via2.dim(), 2);
        assert_eq!(via2.klein_annihilator().count(), 4);
        for a in via2.klein_annihilator() {
            assert!(klein(&a, &planar(0.0, 5.0)).abs() < 1e-12);
        }
        let x = via2.intersect(&via4);
        assert_eq!(x.dim(), 1);
        let v = x.vector(0);
        // Rotation about (0, 0): v = [0,0,1, 0,0,0] up to scale.
        assert!((v / v[2] - planar(0.0, 0.0)).norm() < 1e-12);
    }
}

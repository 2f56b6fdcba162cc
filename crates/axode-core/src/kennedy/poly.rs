//! Polynomials in the parameter `lambda` of the thesis's one-parameter process
//! (sec. 3.3, 4.4): exact arithmetic on coefficient vectors (rounding aside), vectors of
//! polynomials with the cross product and the determinant, and the real roots.

use crate::math::Real;
use nalgebra::DMatrix;

/// `c[0] + c[1] l + c[2] l^2 + ...`.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct Poly(pub Vec<Real>);

impl Poly {
    /// A constant.
    pub fn constant(c: Real) -> Poly {
        Poly(vec![c])
    }

    /// The degree, ignoring exact zeros at the top (-1 for the zero polynomial).
    pub fn degree(&self) -> isize {
        self.0
            .iter()
            .rposition(|&c| c != 0.0)
            .map_or(-1, |d| d as isize)
    }

    /// Largest absolute coefficient.
    pub fn size(&self) -> Real {
        self.0.iter().fold(0.0, |m, c| m.max(c.abs()))
    }

    /// Horner evaluation.
    pub fn eval(&self, l: Real) -> Real {
        self.0.iter().rev().fold(0.0, |acc, &c| acc * l + c)
    }

    /// The derivative.
    pub fn derivative(&self) -> Poly {
        Poly(
            self.0
                .iter()
                .enumerate()
                .skip(1)
                .map(|(k, &c)| k as Real * c)
                .collect(),
        )
    }

    /// `self + other`.
    pub fn add(&self, o: &Poly) -> Poly {
        let n = self.0.len().max(o.0.len());
        Poly(
            (0..n)
                .map(|k| self.0.get(k).unwrap_or(&0.0) + o.0.get(k).unwrap_or(&0.0))
                .collect(),
        )
    }

    /// `self - other`.
    pub fn sub(&self, o: &Poly) -> Poly {
        self.add(&o.scale(-1.0))
    }

    /// `k * self`.
    pub fn scale(&self, k: Real) -> Poly {
        Poly(self.0.iter().map(|c| c * k).collect())
    }

    /// `self * other`.
    pub fn mul(&self, o: &Poly) -> Poly {
        if self.0.is_empty() || o.0.is_empty() {
            return Poly::default();
        }
        let mut c = vec![0.0; self.0.len() + o.0.len() - 1];
        for (i, a) in self.0.iter().enumerate() {
            for (j, b) in o.0.iter().enumerate() {
                c[i + j] += a * b;
            }
        }
        Poly(c)
    }

    /// Drops top coefficients below `rel` times the largest one.
    pub fn trimmed(&self, rel: Real) -> Poly {
        let big = self.size();
        let mut c = self.0.clone();
        while c.last().is_some_and(|x| x.abs() <= rel * big) {
            c.pop();
        }
        Poly(c)
    }

    /// The real roots, each polished by Newton's method on the polynomial itself,
    /// sorted and without repeats. Complex pairs are dropped. Coefficients below
    /// `1e-12` of the largest are treated as zero at the top (a root at infinity).
    pub fn real_roots(&self) -> Vec<Real> {
        let p = self.trimmed(1e-12);
        let d = p.0.len().saturating_sub(1);
        if d == 0 {
            return Vec::new();
        }
        let lead = p.0[d];
        let mut candidates = Vec::with_capacity(d);
        if d == 1 {
            candidates.push(-p.0[0] / lead);
        } else {
            // Companion matrix: eigenvalues are the roots.
            let mut m = DMatrix::<Real>::zeros(d, d);
            for i in 1..d {
                m[(i, i - 1)] = 1.0;
            }
            for i in 0..d {
                m[(i, d - 1)] = -p.0[i] / lead;
            }
            for z in m.complex_eigenvalues().iter() {
                if z.re.is_finite() && z.im.abs() <= 1e-6 * (1.0 + z.re.abs()) {
                    candidates.push(z.re);
                }
            }
        }
        let dp = p.derivative();
        let mut roots: Vec<Real> = Vec::with_capacity(candidates.len());
        for mut x in candidates {
            for _ in 0..30 {
                let (f, df) = (p.eval(x), dp.eval(x));
                if df == 0.0 || !df.is_finite() {
                    break;
                }
                let step = f / df;
                if !step.is_finite() {
                    break;
                }
                x -= step;
                if step.abs() <= 1e-16 * (1.0 + x.abs()) {
                    break;
                }
            }
            if x.is_finite()
                && !roots
                    .iter()
                    .any(|r| (r - x).abs() <= 1e-9 * (1.0 + x.abs()))
            {
                roots.push(x);
            }
        }
        roots.sort_by(|a, b| a.total_cmp(b));
        roots
    }
}

/// A 3-vector of polynomials (coordinates in a three-dimensional subalgebra).
pub type PVec3 = [Poly; 3];

/// `a x b`.
pub fn cross(a: &PVec3, b: &PVec3) -> PVec3 {
    [
        a[1].mul(&b[2]).sub(&a[2].mul(&b[1])),
        a[2].mul(&b[0]).sub(&a[0].mul(&b[2])),
        a[0].mul(&b[1]).sub(&a[1].mul(&b[0])),
    ]
}

/// `a . b`.
pub fn dot(a: &PVec3, b: &PVec3) -> Poly {
    a[0].mul(&b[0]).add(&a[1].mul(&b[1])).add(&a[2].mul(&b[2]))
}

/// `det[a, b, c] = a . (b x c)`.
pub fn det(a: &PVec3, b: &PVec3, c: &PVec3) -> Poly {
    dot(a, &cross(b, c))
}

/// Largest coefficient of the three components.
pub fn size(a: &PVec3) -> Real {
    a.iter().map(Poly::size).fold(0.0, Real::max)
}

/// Highest degree of the three components.
pub fn degree(a: &PVec3) -> isize {
    a.iter().map(Poly::degree).max().unwrap_or(-1)
}

/// The vector at `l`.
pub fn eval(a: &PVec3, l: Real) -> nalgebra::Vector3<Real> {
    nalgebra::Vector3::new(a[0].eval(l), a[1].eval(l), a[2].eval(l))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn roots_of_the_thesis_quadratic_3_90() {
        // 5013 (816796 l - 711865)(49073 l - 36400), eq. 3.90.
        let p = Poly(vec![
            129896284518000.0,
            -324164269157085.0,
            200934224731404.0,
        ]);
        let r = p.real_roots();
        assert_eq!(r.len(), 2);
        assert!((r[0] - 36400.0 / 49073.0).abs() < 1e-14);
        assert!((r[1] - 711865.0 / 816796.0).abs() < 1e-14);
    }

    #[test]
    fn cross_of_linear_vectors() {
        let a = [Poly(vec![1.0, 1.0]), Poly(vec![0.0]), Poly(vec![0.0])];
        let b = [Poly(vec![0.0]), Poly(vec![1.0]), Poly(vec![0.0])];
        let c = cross(&a, &b);
        assert_eq!(c[2].eval(2.0), 3.0);
        assert_eq!(
            det(&a, &b, &[Poly(vec![0.0]), Poly(vec![0.0]), Poly(vec![1.0])]).eval(1.0),
            2.0
        );
    }
}

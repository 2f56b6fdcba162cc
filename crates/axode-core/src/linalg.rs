//! Small in-place dense linear algebra on caller-owned buffers (no allocation):
//! Householder QR with column pivoting (Businger–Golub), which reveals the numerical
//! rank, and the null-space basis that follows from it.
//!
//! Matrices are column-major slices: entry (i, j) of an m x n matrix is `a[i + j * m]`.

/// Householder QR with column pivoting of the m x n matrix `a`, in place (LAPACK
/// `geqp3` layout: R in the upper triangle, the Householder vectors below it with
/// `tau` their factors). At step k the remaining column of largest norm is moved to
/// position k; the factorisation stops when that norm is at most `rel_tol` times the
/// first pivot. Returns the numerical rank r: `|R_kk| > rel_tol * |R_00|` for k < r.
///
/// `perm` (length n) receives the column permutation: column k of `A P` is column
/// `perm[k]` of A. `tau` needs length `min(m, n)`.
pub fn qr_pivoted(
    a: &mut [f64],
    m: usize,
    n: usize,
    perm: &mut [usize],
    tau: &mut [f64],
    rel_tol: f64,
) -> usize {
    debug_assert!(a.len() >= m * n && perm.len() >= n && tau.len() >= m.min(n));
    for (j, p) in perm.iter_mut().enumerate().take(n) {
        *p = j;
    }
    let col_norm2 = |a: &[f64], j: usize, from: usize| -> f64 {
        a[j * m + from..j * m + m].iter().map(|x| x * x).sum()
    };
    let mut first = 0.0;
    let steps = m.min(n);
    for k in 0..steps {
        // Pivot: the remaining column of largest norm (recomputed exactly; n is small).
        let (mut best, mut best_n2) = (k, -1.0);
        for j in k..n {
            let n2 = col_norm2(a, j, k);
            if n2 > best_n2 {
                best = j;
                best_n2 = n2;
            }
        }
        let norm = best_n2.max(0.0).sqrt();
        if k == 0 {
            first = norm;
        }
        if norm <= rel_tol * first || norm == 0.0 {
            return k;
        }
        if best != k {
            for i in 0..m {
                a.swap(i + k * m, i + best * m);
            }
            perm.swap(k, best);
        }
        // Householder reflector H = I - tau v v^T with v = [1; x/(a_kk - beta)] that
        // maps column k (rows k..m) to [beta; 0].
        let akk = a[k + k * m];
        let beta = if akk >= 0.0 { -norm } else { norm };
        let denom = akk - beta;
        for i in k + 1..m {
            a[i + k * m] /= denom;
        }
        let t = (beta - akk) / beta;
        tau[k] = t;
        a[k + k * m] = beta;
        for j in k + 1..n {
            let mut s = a[k + j * m];
            for i in k + 1..m {
                s += a[i + k * m] * a[i + j * m];
            }
            s *= t;
            a[k + j * m] -= s;
            for i in k + 1..m {
                a[i + j * m] -= s * a[i + k * m];
            }
        }
    }
    // Every step kept: full rank min(m, n) (or n == 0).
    steps
}

/// Applies `Q^T` of a factorisation by [`qr_pivoted`] (first `rank` reflectors) to `b`
/// (length m) in place.
pub fn apply_qt(a: &[f64], m: usize, rank: usize, tau: &[f64], b: &mut [f64]) {
    for k in 0..rank {
        let mut s = b[k];
        for i in k + 1..m {
            s += a[i + k * m] * b[i];
        }
        s *= tau[k];
        b[k] -= s;
        for i in k + 1..m {
            b[i] -= s * a[i + k * m];
        }
    }
}

/// Solves `R11 x = b` in place for the leading rank x rank upper triangle of a
/// factorisation by [`qr_pivoted`].
pub fn solve_upper(a: &[f64], m: usize, rank: usize, b: &mut [f64]) {
    for k in (0..rank).rev() {
        let mut s = b[k];
        for j in k + 1..rank {
            s -= a[k + j * m] * b[j];
        }
        b[k] = s / a[k + k * m];
    }
}

/// Null-space basis of A from its pivoted QR with rank r: with `A P = Q [R11 R12; 0 0]`,
/// the columns `P [-R11^-1 R12; I]` span the null space. Writes the n - r basis vectors
/// column-major into `null` (n x (n - r)), each scaled to unit max-norm.
/// `tmp` needs length n.
pub fn null_basis(
    a: &[f64],
    m: usize,
    n: usize,
    rank: usize,
    perm: &[usize],
    null: &mut [f64],
    tmp: &mut [f64],
) {
    for f in 0..n - rank {
        let col = rank + f;
        for (k, t) in tmp.iter_mut().enumerate().take(rank) {
            *t = -a[k + col * m];
        }
        solve_upper(a, m, rank, tmp);
        let out = &mut null[f * n..(f + 1) * n];
        out.iter_mut().for_each(|x| *x = 0.0);
        for k in 0..rank {
            out[perm[k]] = tmp[k];
        }
        out[perm[col]] = 1.0;
        let big = out.iter().fold(0.0f64, |acc, x| acc.max(x.abs()));
        out.iter_mut().for_each(|x| *x /= big);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rank_and_null_space_of_a_rank_two_matrix() {
        // Columns c0, c1, c2 = c0 + 2 c1 (3 x 3, rank 2).
        let c0 = [1.0, 2.0, 3.0];
        let c1 = [0.0, 1.0, -1.0];
        let mut a = vec![0.0; 9];
        for i in 0..3 {
            a[i] = c0[i];
            a[i + 3] = c1[i];
            a[i + 6] = c0[i] + 2.0 * c1[i];
        }
        let orig = a.clone();
        let (mut perm, mut tau) = ([0; 3], [0.0; 3]);
        let r = qr_pivoted(&mut a, 3, 3, &mut perm, &mut tau, 1e-12);
        assert_eq!(r, 2);
        let (mut null, mut tmp) = ([0.0; 3], [0.0; 3]);
        null_basis(&a, 3, 3, r, &perm, &mut null, &mut tmp);
        // The null vector is proportional to (1, 2, -1).
        let k = null[0];
        assert!((null[1] - 2.0 * k).abs() < 1e-12 && (null[2] + k).abs() < 1e-12);
        for i in 0..3 {
            let s: f64 = (0..3).map(|j| orig[i + 3 * j] * null[j]).sum();
            assert!(s.abs() < 1e-12);
        }
    }

    #[test]
    fn least_squares_through_qt_and_back_substitution() {
        // Overdetermined consistent system: x = (2, -1).
        let a0 = [1.0, 1.0, 1.0, 0.0, 1.0, 2.0]; // columns (1,1,1), (0,1,2)
        let mut a = a0.to_vec();
        let (mut perm, mut tau) = ([0; 2], [0.0; 2]);
        let r = qr_pivoted(&mut a, 3, 2, &mut perm, &mut tau, 1e-12);
        assert_eq!(r, 2);
        let mut b = [2.0, 1.0, 0.0];
        apply_qt(&a, 3, r, &tau, &mut b);
        assert!(b[2].abs() < 1e-12, "consistent: zero residual");
        solve_upper(&a, 3, r, &mut b);
        let mut x = [0.0; 2];
        x[perm[0]] = b[0];
        x[perm[1]] = b[1];
        assert!((x[0] - 2.0).abs() < 1e-12 && (x[1] + 1.0).abs() < 1e-12);
    }
}

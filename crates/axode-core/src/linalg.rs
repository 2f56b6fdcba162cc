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

/// What [`BandedQr::factor`] found.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BandedFactor {
    /// Columns kept (numerical rank of the unpivoted factorisation).
    pub rank: usize,
    /// Largest column norm of the matrix (the scale of the relative threshold).
    pub first: f64,
    /// Smallest kept pivot `|R_ii|` (infinite when none was kept).
    pub min_kept: f64,
    /// Largest remaining norm of a dropped column (0 when none was dropped).
    pub max_dropped: f64,
}

/// Householder QR of a sparse m x n matrix whose pattern is fixed once, without column
/// pivoting but skipping columns (Heath's rule): a column whose remaining norm is at
/// most `rel_tol` times the largest column norm is *dropped* (it counts as dependent on
/// the kept columns before it) and the factorisation goes on with the next column.
///
/// The columns are ordered by reverse Cuthill–McKee on the graph "two columns share a
/// row" (the pattern of `A^T A`, whose Cholesky factor has the pattern of `R`), the rows
/// by their first column in that order. Then the reflector of column k only touches the
/// rows that have started by column k and the columns those rows reach: for a chain of
/// loops a narrow band, `O(n b^2)` work for a band of width `b` instead of the dense
/// `O(m n^2)`. Values live in a dense column-major m x n buffer of positions (allocated
/// once); only the entries written are cleared between factorisations.
///
/// Unlike the pivoted QR this does not reveal the rank by itself; the caller checks that
/// the decision is clear ([`BandedFactor`], [`BandedQr::sigma_min_estimate`]) and falls
/// back to [`qr_pivoted`] otherwise.
#[derive(Clone, Debug)]
pub struct BandedQr {
    m: usize,
    n: usize,
    /// Original column -> position.
    col_pos: Vec<usize>,
    /// Original row -> position.
    row_pos: Vec<usize>,
    /// Per column position k: number of rows (positions) whose first column is <= k.
    row_end: Vec<usize>,
    /// Per row position: last column position of its pattern.
    col_last: Vec<usize>,
    /// Values (positions), column-major m x n.
    a: Vec<f64>,
    /// Per column position: rows [lo, hi) written since the last clear.
    touched: Vec<(usize, usize)>,
    /// Per row position: last column it reaches with the fill so far (scratch).
    ext: Vec<usize>,
    /// Per R row: its pivot column position and the last column position it reaches.
    pivot_col: Vec<usize>,
    row_last: Vec<usize>,
    /// Per column position: kept or dropped by the last factorisation.
    kept: Vec<bool>,
    /// Per column position: chosen free ([`BandedQr::set_free`]), and those positions.
    forced: Vec<bool>,
    border: Vec<usize>,
    rank: usize,
}

impl BandedQr {
    /// The layout for an m x n matrix whose original row `r` may have nonzeros only in
    /// the original columns `rows[r]` (`rows.len() == m`, every column `< n`).
    pub fn new(m: usize, n: usize, rows: &[Vec<usize>]) -> BandedQr {
        debug_assert_eq!(rows.len(), m);
        let mut adj = vec![Vec::new(); n];
        for cols in rows {
            for &u in cols {
                adj[u].extend(cols.iter().copied().filter(|&v| v != u));
            }
        }
        for l in adj.iter_mut() {
            l.sort_unstable();
            l.dedup();
        }
        let env = crate::envelope::Envelope::new(n, &adj);
        let col_pos: Vec<usize> = (0..n).map(|u| env.pos(u)).collect();
        let span = |r: usize| -> (usize, usize) {
            let it = rows[r].iter().map(|&u| col_pos[u]);
            (it.clone().min().unwrap_or(n), it.max().unwrap_or(0))
        };
        let mut order: Vec<usize> = (0..m).collect();
        order.sort_by_key(|&r| (span(r).0, r));
        let mut row_pos = vec![0; m];
        let mut col_last = vec![0; m];
        let mut row_end = vec![0; n];
        for (i, &r) in order.iter().enumerate() {
            row_pos[r] = i;
            let (lo, hi) = span(r);
            col_last[i] = hi;
            if lo < n {
                row_end[lo] = row_end[lo].max(i + 1);
            }
        }
        for k in 1..n {
            row_end[k] = row_end[k].max(row_end[k - 1]);
        }
        BandedQr {
            m,
            n,
            col_pos,
            row_pos,
            row_end,
            col_last,
            a: vec![0.0; m * n],
            touched: vec![(0, m); n],
            ext: vec![0; m],
            pivot_col: vec![0; m.min(n)],
            row_last: vec![0; m.min(n)],
            kept: vec![false; n],
            forced: vec![false; n],
            border: Vec::with_capacity(n),
            rank: 0,
        }
    }

    /// Clears the values written since the last clear (the whole matrix the first time).
    pub fn clear(&mut self) {
        let m = self.m;
        for (k, t) in self.touched.iter_mut().enumerate() {
            if t.0 < t.1 {
                self.a[k * m + t.0..k * m + t.1].fill(0.0);
            }
            *t = (usize::MAX, 0);
        }
    }

    /// Makes the original columns `cols` free in the next factorisations: dropped without
    /// a test, but with every later reflector applied to them, so that they are exact
    /// columns of `R12`; their remainder below the R rows counts in `max_dropped` (a free
    /// column that is not dependent makes the decision unclear). For the
    /// columns along which the null space is large (see [`BandedQr::free_choice`]).
    /// Replaces the previous choice; an empty list restores the plain rule.
    pub fn set_free(&mut self, cols: &[usize]) {
        self.forced.fill(false);
        self.border.clear();
        for &c in cols.iter().take(self.n) {
            let k = self.col_pos[c];
            if !self.forced[k] {
                self.forced[k] = true;
                self.border.push(k);
            }
        }
        self.border.sort_unstable();
    }

    /// Picks `d` original columns along which the null basis `null` (n x d, column-major,
    /// as [`BandedQr::null_basis`] writes it) is large: Gaussian elimination with full
    /// pivoting on its rows. Writes them into `out[..d]`; `work` needs n * d.
    pub fn free_choice(&self, null: &[f64], d: usize, work: &mut [f64], out: &mut [usize]) {
        let n = self.n;
        work[..n * d].copy_from_slice(&null[..n * d]);
        for b in 0..d {
            // The largest entry among the remaining vectors b..d.
            let (mut bc, mut bv, mut bb) = (0, -1.0, b);
            for v in b..d {
                for c in 0..n {
                    let x = work[v * n + c].abs();
                    if x > bv {
                        (bc, bv, bb) = (c, x, v);
                    }
                }
            }
            if bb != b {
                for c in 0..n {
                    work.swap(b * n + c, bb * n + c);
                }
            }
            out[b] = bc;
            let piv = work[b * n + bc];
            if piv == 0.0 {
                continue;
            }
            for v in b + 1..d {
                let f = work[v * n + bc] / piv;
                for c in 0..n {
                    work[v * n + c] -= f * work[b * n + c];
                }
            }
        }
    }

    fn touch(touched: &mut (usize, usize), lo: usize, hi: usize) {
        touched.0 = touched.0.min(lo);
        touched.1 = touched.1.max(hi);
    }

    /// Adds `value` to entry (row, col) (original indices), which must be in the pattern.
    #[inline]
    pub fn add(&mut self, row: usize, col: usize, value: f64) {
        let (i, k) = (self.row_pos[row], self.col_pos[col]);
        self.a[k * self.m + i] += value;
        Self::touch(&mut self.touched[k], i, i + 1);
    }

    /// Factorises the matrix added since [`BandedQr::clear`] in place (see the type docs):
    /// column k is kept when its remaining norm is above `rel_tol` times the largest
    /// column norm.
    pub fn factor(&mut self, rel_tol: f64) -> BandedFactor {
        let (m, n) = (self.m, self.n);
        let mut first: f64 = 0.0;
        for k in 0..n {
            let (lo, hi) = self.touched[k];
            if lo < hi {
                let s: f64 = self.a[k * m + lo..k * m + hi].iter().map(|x| x * x).sum();
                first = first.max(s.sqrt());
            }
        }
        self.ext.copy_from_slice(&self.col_last);
        let (mut min_kept, mut max_dropped) = (f64::INFINITY, 0.0f64);
        let mut p = 0;
        let mut borders_passed = 0;
        for k in 0..n {
            let e = self.row_end[k];
            if self.forced[k] {
                self.kept[k] = false;
                borders_passed += 1;
                continue;
            }
            let norm = if p < e {
                self.a[k * m + p..k * m + e]
                    .iter()
                    .map(|x| x * x)
                    .sum::<f64>()
                    .sqrt()
            } else {
                0.0
            };
            if norm <= rel_tol * first || norm == 0.0 {
                self.kept[k] = false;
                max_dropped = max_dropped.max(norm);
                continue;
            }
            self.kept[k] = true;
            min_kept = min_kept.min(norm);
            // The rows p..e now share their extent.
            let last = self.ext[p..e].iter().copied().max().unwrap_or(k).max(k);
            self.ext[p..e].iter_mut().for_each(|x| *x = last);
            let col = k * m;
            let akk = self.a[col + p];
            let beta = if akk >= 0.0 { -norm } else { norm };
            let denom = akk - beta;
            for i in p + 1..e {
                self.a[col + i] /= denom;
            }
            let t = (beta - akk) / beta;
            self.a[col + p] = beta;
            Self::touch(&mut self.touched[k], p, e);
            for j in k + 1..=last.min(n - 1) {
                let (left, right) = self.a.split_at_mut(j * m);
                let v = &left[col + p + 1..col + e];
                let cj = &mut right[p..e];
                let mut s = cj[0];
                for (x, y) in v.iter().zip(&cj[1..]) {
                    s += x * y;
                }
                s *= t;
                if s != 0.0 {
                    cj[0] -= s;
                    for (y, x) in cj[1..].iter_mut().zip(v) {
                        *y -= s * x;
                    }
                    Self::touch(&mut self.touched[j], p, e);
                }
            }
            // The border columns passed so far take the reflector too.
            for &d in &self.border[..borders_passed] {
                // d < k: the border positions passed are sorted and before k.
                let (left, right) = self.a.split_at_mut(col);
                let (v, cd) = (&right[p + 1..e], &mut left[d * m + p..d * m + e]);
                let mut s = cd[0];
                for (x, y) in v.iter().zip(&cd[1..]) {
                    s += x * y;
                }
                s *= t;
                if s != 0.0 {
                    cd[0] -= s;
                    for (y, x) in cd[1..].iter_mut().zip(v) {
                        *y -= s * x;
                    }
                    Self::touch(&mut self.touched[d], p, e);
                }
            }
            self.pivot_col[p] = k;
            self.row_last[p] = last;
            p += 1;
        }
        // A free column must be dependent too: its remainder below the R rows counts.
        for &d in &self.border {
            let hi = self.touched[d].1;
            if p < hi {
                let s: f64 = self.a[d * m + p..d * m + hi].iter().map(|x| x * x).sum();
                max_dropped = max_dropped.max(s.sqrt());
            }
        }
        self.rank = p;
        BandedFactor {
            rank: p,
            first,
            min_kept,
            max_dropped,
        }
    }

    /// Null-space basis after [`BandedQr::factor`]: for each dropped column d (in the
    /// order of positions) the vector with 1 at d, 0 at the other dropped columns and
    /// `-R11^-1 R12[:, d]` at the kept ones, in original column order, scaled to unit
    /// max-norm; written column-major into `null` (n x (n - rank)). `x` needs length n.
    pub fn null_basis(&self, null: &mut [f64], x: &mut [f64]) {
        let (m, n, r) = (self.m, self.n, self.rank);
        let mut b = 0;
        for d in 0..n {
            if self.kept[d] {
                continue;
            }
            x[..n].fill(0.0);
            // A border column is a full column of R12 (every row); a dropped one only
            // above the rows that started after it (below them is its small remainder).
            let border = self.forced[d];
            let top = if border {
                r
            } else {
                x[d] = 1.0;
                self.pivot_col[..r].partition_point(|&c| c < d)
            };
            for i in (0..top).rev() {
                let c0 = self.pivot_col[i];
                let mut s = if border { self.a[d * m + i] } else { 0.0 };
                let hi = self.row_last[i].min(n - 1);
                for (c, xc) in x.iter().enumerate().take(hi + 1).skip(c0 + 1) {
                    s += self.a[c * m + i] * xc;
                }
                x[c0] = -s / self.a[c0 * m + i];
            }
            x[d] = 1.0;
            let out = &mut null[b * n..(b + 1) * n];
            let big = x[..n].iter().fold(0.0f64, |acc, v| acc.max(v.abs()));
            for (u, o) in out.iter_mut().enumerate() {
                *o = x[self.col_pos[u]] / big;
            }
            b += 1;
        }
    }

    /// An estimate of the smallest singular value of the kept triangle `R11` by three
    /// steps of inverse iteration on `R11^T R11` (an upper bound that is usually within a
    /// small factor; it catches the rare matrices whose unpivoted pivots all look large
    /// while a column is nearly dependent). `y` and `z` need length n.
    pub fn sigma_min_estimate(&self, y: &mut [f64], z: &mut [f64]) -> f64 {
        let (m, r) = (self.m, self.rank);
        if r == 0 {
            return f64::INFINITY;
        }
        // A fixed start with mixed signs and sizes.
        for (i, v) in z[..r].iter_mut().enumerate() {
            *v = 1.0 + 0.5 * ((i * 7919) % 13) as f64 / 13.0;
            if i % 3 == 1 {
                *v = -*v;
            }
        }
        let mut sigma = f64::INFINITY;
        for _ in 0..3 {
            let zn = z[..r].iter().map(|v| v * v).sum::<f64>().sqrt();
            // R11^T y = z (forward, by columns of R: column of pivot j, rows < j).
            for j in 0..r {
                let c = self.pivot_col[j];
                let lo = self.touched[c].0.min(j);
                let mut s = z[j];
                for (r, yi) in self.a[c * m + lo..c * m + j].iter().zip(&y[lo..j]) {
                    s -= r * yi;
                }
                y[j] = s / self.a[c * m + j];
            }
            // R11 z = y (backward, by rows).
            for i in (0..r).rev() {
                let c0 = self.pivot_col[i];
                let mut s = y[i];
                for (jj, &c) in self.pivot_col[i + 1..r].iter().enumerate() {
                    if c > self.row_last[i] {
                        break;
                    }
                    s -= self.a[c * m + i] * z[i + 1 + jj];
                }
                z[i] = s / self.a[c0 * m + i];
            }
            let xn = z[..r].iter().map(|v| v * v).sum::<f64>().sqrt();
            if !xn.is_finite() || xn == 0.0 {
                return 0.0;
            }
            // |R^-T R^-1 z| / |z| estimates 1 / sigma_min^2.
            sigma = (zn / xn).sqrt();
            z[..r].iter_mut().for_each(|v| *v /= xn);
        }
        sigma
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

    /// A chain of overlapping blocks (a band after reordering) with shuffled labels and
    /// dependent columns: the banded QR finds the dense pivoted QR's rank and a null
    /// space that the matrix annihilates and that spans the dense one's.
    #[test]
    fn banded_qr_matches_the_dense_rank_and_null_space() {
        let blocks = 12;
        let (m, n) = (4 * blocks, 3 * blocks + 3);
        let label = |c: usize| (c * 17) % n; // 17 is prime to n = 39
        let mut seed = 0x2545_f491_4f6c_dd1du64;
        let mut rnd = || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        let mut dense = vec![0.0; m * n];
        let mut rows = vec![Vec::new(); m];
        for b in 0..blocks {
            for r in 4 * b..4 * b + 4 {
                for c in 3 * b..3 * b + 6 {
                    rows[r].push(label(c));
                    dense[r + label(c) * m] = rnd();
                }
            }
        }
        // Two dependent columns: c5 = c3 - 2 c4 (same rows), c20 = 0.5 c18.
        for r in 0..m {
            dense[r + label(5) * m] = dense[r + label(3) * m] - 2.0 * dense[r + label(4) * m];
            dense[r + label(20) * m] = 0.5 * dense[r + label(18) * m];
        }
        let mut qr = BandedQr::new(m, n, &rows);
        for _ in 0..2 {
            // Twice: the clear between runs leaves no stale values.
            qr.clear();
            for (r, cols) in rows.iter().enumerate() {
                for &c in cols {
                    qr.add(r, c, dense[r + c * m]);
                }
            }
            let fac = qr.factor(1e-9);
            let mut a = dense.clone();
            let (mut perm, mut tau) = (vec![0; n], vec![0.0; n]);
            let rank = qr_pivoted(&mut a, m, n, &mut perm, &mut tau, 1e-9);
            assert_eq!(fac.rank, rank);
            assert_eq!(rank, n - 2);
            assert!(fac.max_dropped < 1e-12 && fac.min_kept > 1e-3, "{fac:?}");
            let (mut y, mut z) = (vec![0.0; n], vec![0.0; n]);
            let sigma = qr.sigma_min_estimate(&mut y, &mut z);
            assert!(sigma > 1e-4 && sigma.is_finite(), "{sigma}");
            let mut null = vec![0.0; 2 * n];
            qr.null_basis(&mut null, &mut y);
            let mut dnull = vec![0.0; 2 * n];
            null_basis(&a, m, n, rank, &perm, &mut dnull, &mut y);
            for v in null.chunks(n) {
                for r in 0..m {
                    let s: f64 = (0..n).map(|c| dense[r + c * m] * v[c]).sum();
                    assert!(s.abs() < 1e-12, "row {r}: {s}");
                }
                // In the span of the dense basis: least squares on its two vectors.
                let (d0, d1) = (&dnull[..n], &dnull[n..]);
                let dot = |x: &[f64], y: &[f64]| x.iter().zip(y).map(|(a, b)| a * b).sum::<f64>();
                let (g00, g01, g11) = (dot(d0, d0), dot(d0, d1), dot(d1, d1));
                let (b0, b1) = (dot(d0, v), dot(d1, v));
                let det = g00 * g11 - g01 * g01;
                let (x0, x1) = ((g11 * b0 - g01 * b1) / det, (g00 * b1 - g01 * b0) / det);
                let res: f64 = (0..n)
                    .map(|c| (v[c] - x0 * d0[c] - x1 * d1[c]).powi(2))
                    .sum();
                assert!(res.sqrt() < 1e-10, "{res}");
            }
        }
    }
}

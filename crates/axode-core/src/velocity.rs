//! Velocity analysis of a closed chain at one instant (thesis sec. 2.4; DESIGN.md).
//!
//! Around each independent loop the relative twists add up to zero,
//! `sum_j sign_j sum_k qdot_jk S_jk = 0`: six scalar equations per loop, linear in the
//! joint rates. Stacked, they form the constraint matrix `A` (6L x F, F = all joint
//! freedoms); its null space holds every instantaneous motion the joints allow.
//!
//! **Mobility** is the dimension of that null space, computed numerically (never from
//! Grübler's count, which is wrong for the planar, spherical, y_u and Schönflies chains of
//! the thesis and for the Bennett linkage, whose constraint matrices are rank-deficient).
//!
//! **Numerical rank.** Before factorising, `A` is made dimensionless: linear rows are
//! referred to the mechanism's centre `c` (a row operation, `v_c = v_O + w x c`, which
//! does not change the null space) and divided by its radius `L`, and each column is
//! divided by its largest part (so a prismatic column is multiplied by `L`). The rank is
//! then the number of pivots of a column-pivoted Householder QR with
//! `|R_kk| > RANK_TOL * |R_00|`, `RANK_TOL = 1e-9`. The ratio of the last kept pivot to
//! the first dropped one is reported as [`Analysis::rank_gap`]: near a singular instant
//! it shrinks towards 1 and says how clear-cut the decision was.
//!
//! **Redundant constraints** (`6L - rank`) are reported, not hidden: planar, spherical
//! and other subalgebra chains and overconstrained linkages have them. A mobility above
//! the model's nominal one is an instantaneous singularity ([`Analysis::singular`]).
//!
//! **Structured analysis.** Each loop's rows touch only the freedoms of its cycle's
//! joints, so `A` is sparse; for a chain of loops, banded once its columns are ordered
//! by reverse Cuthill–McKee. From [`STRUCTURED_MIN_FREEDOMS`] freedoms on
//! ([`VelocityMethod::Auto`]) the same dimensionless matrix is factorised by a banded
//! Householder QR without pivoting that drops the columns whose remaining norm is at
//! most `RANK_TOL * (largest column norm)` ([`crate::linalg`]'s `BandedQr`): the same
//! relative threshold on the same scale as the dense pivoted QR. Without pivoting such a
//! decision is only trusted when it is clear on both sides: the estimated smallest
//! singular value of the kept triangle, a lower bound of `sigma_r(A)`, above
//! `STRUCTURED_KEPT_GAP * sqrt(F - r + 1)` times the threshold (every pivot of the dense
//! pivoted QR up to `r` is at least `sigma_r(A) / sqrt(F - r + 1)`, so it keeps those
//! columns too), and the dropped remainders (times `sqrt(F - r)`) below the threshold
//! divided by `STRUCTURED_GAP`. When only the conditioning fails (a long chain
//! whose far end barely moves: the dropped columns are those along which the null
//! space is small) the columns along which it is large are freed and the matrix is
//! factorised again. Otherwise (a near-singular instant) the dense pivoted QR decides
//! ([`VelocityPath::DenseFallback`]).
//! The null basis then differs from the dense one (other free columns) but spans the
//! same space; rates fixed by inputs, the least-norm motion and the span of the free
//! directions do not depend on the basis.
//!
//! **Inputs.** Rates measured at chosen joint freedoms pick one motion out of the null
//! space (`N c = rates` at those freedoms, least squares when over-given). For mobility
//! 1 a unit input rate is enough for the axes: they do not depend on the rate.

use crate::isa::MotionScale;
use crate::linalg;
use crate::math::{Real, Vec3};
use crate::mechanism::{JointId, Mechanism};
use crate::screw::Twist;
use crate::workspace::{ScrewError, Workspace};

pub use crate::constraint::{Analysis, VelocityMethod, VelocityPath, RANK_TOL};

/// Relative threshold under which an input cannot drive the mechanism or inputs conflict.
pub const INPUT_TOL: Real = 1e-9;

/// Errors of the velocity analysis; each names the offending item.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum VelocityError {
    /// The screws given for a joint were refused ([`Workspace::set_joint_screws`]).
    #[error(transparent)]
    Screw(#[from] ScrewError),
    /// The screws of a joint were never set.
    #[error("joint `{joint}` has no screws set for this instant")]
    ScrewsNotSet {
        /// The joint.
        joint: String,
    },
    /// An input names a freedom the joint does not have.
    #[error("joint `{joint}` has {dof} freedom(s); input freedom {freedom} does not exist")]
    UnknownFreedom {
        /// The joint.
        joint: String,
        /// Its number of freedoms.
        dof: usize,
        /// The index asked for.
        freedom: usize,
    },
    /// An input names a joint the mechanism does not have.
    #[error("input names joint index {index}, but the mechanism has {joints} joints")]
    UnknownJoint {
        /// The index given.
        index: usize,
        /// Number of joints.
        joints: usize,
    },
    /// More inputs than joint freedoms (some must repeat).
    #[error("{given} inputs for a mechanism with {freedoms} joint freedoms")]
    TooManyInputs {
        /// Number of inputs given.
        given: usize,
        /// Number of freedoms.
        freedoms: usize,
    },
    /// An input rate is NaN or infinite.
    #[error("input rate of joint `{joint}` is not finite")]
    NonFiniteRate {
        /// The joint.
        joint: String,
    },
    /// The mechanism cannot move at this instant.
    #[error("the mechanism is rigid at this instant (mobility 0, constraint rank {rank})")]
    Rigid {
        /// Rank of the constraint matrix.
        rank: usize,
    },
    /// The inputs do not fix one motion.
    #[error("mobility {mobility} but the inputs fix only {fixed} direction(s) of motion{}", locked_hint(.locked))]
    Underdetermined {
        /// Dimension of the null space.
        mobility: usize,
        /// How many independent directions the inputs determine.
        fixed: usize,
        /// Input joints that cannot move at this instant (e.g. at a toggle position).
        locked: Vec<String>,
    },
    /// More inputs than mobility and they contradict each other.
    #[error(
        "the input rates are inconsistent with the loop closure (relative residual {residual:.3e})"
    )]
    InconsistentInputs {
        /// Relative least-squares residual.
        residual: Real,
    },
}

fn locked_hint(locked: &[String]) -> String {
    if locked.is_empty() {
        String::new()
    } else {
        format!(
            " (input joint(s) {} cannot move at this instant)",
            locked.join(", ")
        )
    }
}

/// A measured rate of one freedom of one joint.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Input {
    /// The joint.
    pub joint: JointId,
    /// Which of its freedoms (0 for a one-freedom joint).
    pub freedom: usize,
    /// The rate (rad/s, m/s).
    pub rate: Real,
}

impl Input {
    /// Unit rate on the first freedom of `joint`.
    pub fn unit(joint: JointId) -> Self {
        Input {
            joint,
            freedom: 0,
            rate: 1.0,
        }
    }
}

/// From this many joint freedoms on, [`VelocityMethod::Auto`] tries the structured
/// factorisation (below it the dense one is as fast; docs/BENCHMARKS.md).
pub const STRUCTURED_MIN_FREEDOMS: usize = 40;

/// Margin of a clear rank decision of the structured path on the dropped side: the
/// dropped columns' remaining norms, times `sqrt(F - r)`, below
/// `tol * first / STRUCTURED_GAP`.
pub const STRUCTURED_GAP: Real = 100.0;

/// Margin on the kept side: every kept (unpivoted) pivot and the estimated smallest
/// singular value of the kept triangle above `STRUCTURED_KEPT_GAP * sqrt(F - r + 1) *
/// tol * first` (the dense pivoted QR's pivots are at least `sigma_r / sqrt(F - r + 1)`;
/// the factor covers the estimate, an inverse iteration of three steps).
pub const STRUCTURED_KEPT_GAP: Real = 2.0;

/// Conditioning guard: the estimated smallest singular value of the kept triangle above
/// `STRUCTURED_COND * first`, so that the null basis from it is accurate to about
/// `1e-16 / STRUCTURED_COND` relative.
pub const STRUCTURED_COND: Real = 1e-6;

/// Assembles the loop-closure constraints from the joint screws in `ws` (plus one row per
/// rate [`crate::mechanism::Coupling`]), finds the
/// numerical rank and the null space. `nominal_mobility`, when known, flags singular
/// instants. No allocation.
///
/// The factorisation follows [`Workspace::set_velocity_method`]; the one used is
/// [`Workspace::velocity_path`]. Both give the same mobility and rank and null spaces
/// that agree to rounding (the bases differ: any basis of the null space serves every
/// consumer, which only uses its span); `rank_gap` is that of the factorisation used.
pub fn analyse(
    mech: &Mechanism,
    ws: &mut Workspace,
    nominal_mobility: Option<usize>,
) -> Result<Analysis, VelocityError> {
    if let Some(j) = ws.unset_joint() {
        return Err(VelocityError::ScrewsNotSet {
            joint: mech.joint(j).name.clone(),
        });
    }
    let f = mech.freedoms();
    // Centre and size of the mechanism (centroid of the joint axes and its radius).
    let (centre, length) = crate::isa::extent_of_screws(ws.screws.iter());
    // Column scales: each scaled column has a largest part of 1.
    for (c, s) in ws.screws.iter().enumerate() {
        let vc = s.velocity_at(centre) / length;
        ws.col_scale[c] = 1.0 / s.w.norm().max(vc.norm());
    }
    let try_structured = match ws.method {
        VelocityMethod::Dense => false,
        VelocityMethod::Auto => f >= STRUCTURED_MIN_FREEDOMS,
        VelocityMethod::Structured => true,
    };
    let found = if try_structured {
        match analyse_structured(mech, ws, centre, length) {
            Some(r) => {
                ws.path = VelocityPath::Structured;
                Some(r)
            }
            None => {
                ws.path = VelocityPath::DenseFallback;
                None
            }
        }
    } else {
        ws.path = VelocityPath::Dense;
        None
    };
    let (rank, rank_gap) = match found {
        Some(r) => r,
        None => analyse_dense(mech, ws, centre, length),
    };
    let mobility = f - rank;
    let analysis = Analysis {
        mobility,
        rank,
        equations: mech.constraint_rows(),
        freedoms: f,
        rank_gap,
        singular: nominal_mobility.is_some_and(|n| mobility > n),
        centre,
        length,
    };
    ws.analysis = analysis;
    ws.analysed = true;
    Ok(analysis)
}

/// The scaled constraint entries of freedom `c` in a loop with `sign`: the screw in
/// dimensionless form, `(w, v_centre / L)`, times `sign * col_scale`.
#[inline]
fn scaled_column(ws: &Workspace, c: usize, sign: Real, centre: Vec3, length: Real) -> [Real; 6] {
    let s = ws.screws[c];
    let vc = s.velocity_at(centre) / length;
    let k = sign * ws.col_scale[c];
    [
        k * s.w[0],
        k * s.w[1],
        k * s.w[2],
        k * vc[0],
        k * vc[1],
        k * vc[2],
    ]
}

/// Coupling row `qdot_s - k qdot_m = 0`, i.e. `c_s y_s - k c_m y_m = 0` in the scaled
/// rates, divided by its largest coefficient: `(column s, coefficient, column m, coefficient)`.
fn coupling_row(mech: &Mechanism, ws: &Workspace, r: usize) -> (usize, Real, usize, Real) {
    let cp = &mech.couplings()[r];
    let (cs, cm) = (
        mech.joint(cp.slave).first_freedom,
        mech.joint(cp.master).first_freedom,
    );
    let (es, em) = (ws.col_scale[cs], -cp.multiplier * ws.col_scale[cm]);
    let big = es.abs().max(em.abs());
    (cs, es / big, cm, em / big)
}

/// The dense reference: pivoted QR of the whole matrix. Returns (rank, rank_gap) and
/// leaves the null basis in `ws.null`.
fn analyse_dense(
    mech: &Mechanism,
    ws: &mut Workspace,
    centre: Vec3,
    length: Real,
) -> (usize, Real) {
    let f = mech.freedoms();
    let loop_rows = 6 * mech.loops().len();
    let m = mech.constraint_rows();
    // Dimensionless constraint matrix, column-major 6L x F.
    ws.a.iter_mut().for_each(|x| *x = 0.0);
    for (l, lp) in mech.loops().iter().enumerate() {
        for &(j, sign) in &lp.joints {
            for c in mech.joint(j).freedoms() {
                let e = scaled_column(ws, c, sign, centre, length);
                let col = &mut ws.a[c * m + 6 * l..c * m + 6 * l + 6];
                for i in 0..6 {
                    col[i] += e[i];
                }
            }
        }
    }
    for r in 0..mech.couplings().len() {
        let (cs, es, cm, em) = coupling_row(mech, ws, r);
        ws.a[cs * m + loop_rows + r] += es;
        ws.a[cm * m + loop_rows + r] += em;
    }
    let rank = linalg::qr_pivoted(&mut ws.a, m, f, &mut ws.perm, &mut ws.tau, ws.rank_tol);
    let pivot = |k: usize| ws.a[k + k * m].abs();
    let rank_gap = if rank == 0 || rank == m.min(f) {
        Real::INFINITY
    } else {
        // The first dropped pivot is the norm of the best remaining column.
        let dropped = (rank..f)
            .map(|j| {
                ws.a[j * m + rank..j * m + m]
                    .iter()
                    .map(|x| x * x)
                    .sum::<Real>()
                    .sqrt()
            })
            .fold(0.0, Real::max);
        if dropped == 0.0 {
            Real::INFINITY
        } else {
            pivot(rank - 1) / dropped
        }
    };
    // The basis stays in the dimensionless rates y (each vector of max-norm 1);
    // physical rates are q = col_scale * y.
    linalg::null_basis(&ws.a, m, f, rank, &ws.perm, &mut ws.null, &mut ws.tmp);
    (rank, rank_gap)
}

/// What one structured factorisation found.
enum Pass {
    /// A clear decision: the rank and the smallest kept measure (pivot or singular value
    /// estimate).
    Clear { rank: usize, kept: Real },
    /// Dropped columns clearly dependent, kept triangle badly conditioned.
    IllConditioned { rank: usize },
    /// Not clear-cut.
    Unclear,
}

/// Assembles the dimensionless matrix into the banded QR and factorises it with the
/// free columns set before; leaves the largest dropped remainder in
/// `ws.sqr_max_dropped`.
fn structured_pass(mech: &Mechanism, ws: &mut Workspace, centre: Vec3, length: Real) -> Pass {
    let loop_rows = 6 * mech.loops().len();
    ws.sqr.clear();
    for (l, lp) in mech.loops().iter().enumerate() {
        for &(j, sign) in &lp.joints {
            for c in mech.joint(j).freedoms() {
                let e = scaled_column(ws, c, sign, centre, length);
                for (i, v) in e.iter().enumerate() {
                    ws.sqr.add(6 * l + i, c, *v);
                }
            }
        }
    }
    for r in 0..mech.couplings().len() {
        let (cs, es, cm, em) = coupling_row(mech, ws, r);
        ws.sqr.add(loop_rows + r, cs, es);
        ws.sqr.add(loop_rows + r, cm, em);
    }
    let fac = ws.sqr.factor(ws.rank_tol);
    ws.sqr_max_dropped = fac.max_dropped;
    let threshold = ws.rank_tol * fac.first;
    if !(fac.first.is_finite() && fac.first > 0.0) || fac.max_dropped * STRUCTURED_GAP > threshold {
        return Pass::Unclear;
    }
    let f = mech.freedoms();
    if fac.rank == 0 {
        return Pass::Clear {
            rank: 0,
            kept: Real::INFINITY,
        };
    }
    // sigma_min(R11) <= sigma_r(A) (interlacing), and every pivot of the dense pivoted
    // QR up to r is at least sigma_r(A) / sqrt(F - r + 1): kept by it too.
    let sigma = ws.sqr.sigma_min_estimate(&mut ws.tmp, &mut ws.tmp2);
    let spread = ((f - fac.rank + 1) as Real).sqrt();
    let kept_clear = fac.min_kept > STRUCTURED_KEPT_GAP * spread * threshold
        && sigma > STRUCTURED_KEPT_GAP * spread * threshold
        && sigma > STRUCTURED_COND * fac.first;
    // The dropped columns are within max_dropped of the kept ones' span: A is within
    // sqrt(F - r) max_dropped of a rank-r matrix.
    let dropped_clear =
        fac.max_dropped * ((f - fac.rank) as Real).sqrt() * STRUCTURED_GAP <= threshold;
    if kept_clear && dropped_clear {
        Pass::Clear {
            rank: fac.rank,
            kept: fac.min_kept.min(sigma),
        }
    } else if dropped_clear || sigma <= STRUCTURED_COND * fac.first {
        Pass::IllConditioned { rank: fac.rank }
    } else {
        Pass::Unclear
    }
}

/// The structured path: the banded QR of the same dimensionless matrix
/// ([`linalg::BandedQr`]). Returns (rank, rank_gap) and the null basis in `ws.null` when
/// the rank decision is clear by [`STRUCTURED_GAP`] on both sides of the threshold;
/// None (nothing decided) otherwise. `rank_gap` is the smaller of the smallest kept pivot
/// and the estimated smallest singular value of the kept triangle, over the largest
/// dropped remainder. When the kept triangle is badly conditioned although the dropped
/// columns are clearly dependent, a second factorisation frees the columns along which
/// the first null space is largest ([`linalg::BandedQr::free_choice`]) and must find the
/// same rank, clearly.
fn analyse_structured(
    mech: &Mechanism,
    ws: &mut Workspace,
    centre: Vec3,
    length: Real,
) -> Option<(usize, Real)> {
    let f = mech.freedoms();
    let m = mech.constraint_rows();
    // The free columns of the last instant first (a warm start: the null space moves
    // little between updates); when they no longer serve, the plain rule, and once more
    // with the columns along which that null space is large.
    let mut free_set = ws.sqr_free > 0;
    let mut found = None;
    for _ in 0..3 {
        match structured_pass(mech, ws, centre, length) {
            Pass::Clear { rank, kept } => {
                found = Some((rank, kept));
                break;
            }
            Pass::Unclear if free_set => {
                ws.sqr.set_free(&[]);
                ws.sqr_free = 0;
                free_set = false;
            }
            Pass::Unclear => break,
            Pass::IllConditioned { rank } => {
                // The dropped columns are clearly dependent, but the kept triangle is
                // badly conditioned: the null space is small along the dropped columns
                // (a long chain whose far end barely moves). Free instead the columns
                // along which it is large.
                let d = f - rank;
                ws.sqr.null_basis(&mut ws.null, &mut ws.tmp);
                ws.sqr
                    .free_choice(&ws.null, d, &mut ws.m, &mut ws.perm_m[..d]);
                ws.sqr.set_free(&ws.perm_m[..d]);
                ws.sqr_free = d;
                free_set = true;
            }
        }
    }
    let (rank, kept) = found?;
    let dropped = ws.sqr_max_dropped;
    let rank_gap = if rank == 0 || rank == m.min(f) || dropped == 0.0 {
        Real::INFINITY
    } else {
        kept / dropped
    };
    ws.sqr.null_basis(&mut ws.null, &mut ws.tmp);
    Some((rank, rank_gap))
}

/// Picks the motion fixed by `inputs` out of the null space found by [`analyse`],
/// and computes every joint rate and every link's twist relative to the ground.
/// Strict: every direction of motion must be fixed and over-given inputs must agree
/// (see [`solve_rates_partial`] for the lenient form). No allocation.
pub fn solve_rates(
    mech: &Mechanism,
    ws: &mut Workspace,
    inputs: &[Input],
) -> Result<(), VelocityError> {
    let solution = solve_rates_partial(mech, ws, inputs)?;
    if solution.free > 0 {
        let f = mech.freedoms();
        let mobility = ws.analysis.mobility;
        let locked = inputs
            .iter()
            .filter(|inp| {
                let c = mech.joint(inp.joint).first_freedom + inp.freedom;
                (0..mobility).all(|b| ws.null[b * f + c].abs() <= INPUT_TOL)
            })
            .map(|inp| mech.joint(inp.joint).name.clone())
            .collect();
        ws.solved = false;
        return Err(VelocityError::Underdetermined {
            mobility,
            fixed: mobility - solution.free,
            locked,
        });
    }
    if solution.residual > 1e-6 {
        ws.solved = false;
        return Err(VelocityError::InconsistentInputs {
            residual: solution.residual,
        });
    }
    Ok(())
}

/// What [`solve_rates_partial`] found.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct RateSolution {
    /// Directions of motion the inputs leave free (idle freedoms): 0 when the inputs fix
    /// the motion.
    pub free: usize,
    /// Relative least-squares residual of over-given inputs (0 when they agree or are
    /// not over-given): `|M c - rates| / |rates|` in dimensionless rates.
    pub residual: Real,
}

/// Like [`solve_rates`], but inputs may fix fewer directions than the mobility (idle
/// freedoms, e.g. the spin of an S-S rod) and over-given inputs may disagree:
/// - the motion is the least-squares fit of the inputs, and of the motions that fit,
///   the one of least norm (dimensionless rates): the free directions get no rate;
/// - the free directions are kept in the workspace: a link pair whose relative twist
///   changes along one of them is *undetermined* ([`crate::axis_table::PairAxis::determined`]).
///
/// No allocation once the workspace has seen this many free directions.
pub fn solve_rates_partial(
    mech: &Mechanism,
    ws: &mut Workspace,
    inputs: &[Input],
) -> Result<RateSolution, VelocityError> {
    debug_assert!(ws.analysed, "call analyse first");
    let f = mech.freedoms();
    let mobility = ws.analysis.mobility;
    ws.solved = false;
    if mobility == 0 {
        return Err(VelocityError::Rigid {
            rank: ws.analysis.rank,
        });
    }
    let k = inputs.len();
    if k > f {
        return Err(VelocityError::TooManyInputs {
            given: k,
            freedoms: f,
        });
    }
    // M (k x mobility): the null-basis rows of the input freedoms.
    for (i, input) in inputs.iter().enumerate() {
        if input.joint.0 >= mech.joints().len() {
            return Err(VelocityError::UnknownJoint {
                index: input.joint.0,
                joints: mech.joints().len(),
            });
        }
        let joint = mech.joint(input.joint);
        if input.freedom >= joint.kind.dof() {
            return Err(VelocityError::UnknownFreedom {
                joint: joint.name.clone(),
                dof: joint.kind.dof(),
                freedom: input.freedom,
            });
        }
        if !input.rate.is_finite() {
            return Err(VelocityError::NonFiniteRate {
                joint: joint.name.clone(),
            });
        }
        let c = joint.first_freedom + input.freedom;
        for b in 0..mobility {
            ws.m[i + b * k] = ws.null[b * f + c];
        }
        ws.rhs[i] = input.rate / ws.col_scale[c];
    }
    let rank = if k == 0 {
        0
    } else {
        linalg::qr_pivoted(
            &mut ws.m[..k * mobility],
            k,
            mobility,
            &mut ws.perm_m,
            &mut ws.tau_m,
            INPUT_TOL,
        )
    };
    // Inputs whose rows are all (nearly) zero cannot move at this instant. The basis
    // vectors have max-norm 1 in dimensionless rates, so |R_00| is a relative measure.
    let rank = if rank > 0 && ws.m[0].abs() <= INPUT_TOL {
        0
    } else {
        rank
    };
    let free = mobility - rank;
    let rhs_norm = ws.rhs[..k].iter().map(|x| x * x).sum::<Real>().sqrt();
    let mut residual = 0.0;
    ws.coef[..mobility].iter_mut().for_each(|c| *c = 0.0);
    if rank > 0 {
        linalg::apply_qt(&ws.m, k, rank, &ws.tau_m, &mut ws.rhs[..k]);
        let r = ws.rhs[rank..k].iter().map(|x| x * x).sum::<Real>().sqrt();
        residual = r / rhs_norm.max(Real::MIN_POSITIVE);
        linalg::solve_upper(&ws.m, k, rank, &mut ws.rhs[..k]);
        for (i, &p) in ws.perm_m[..rank].iter().enumerate() {
            ws.coef[p] = ws.rhs[i];
        }
    }
    // The basic solution's rates y0 = N c.
    for c in 0..f {
        ws.tmp[c] = (0..mobility).map(|b| ws.coef[b] * ws.null[b * f + c]).sum();
    }
    ws.free_dirs = free;
    if free > 0 {
        // Free directions in null coordinates (the null space of M), then as rates
        // u = N t, orthonormalised; the least-norm motion is y0 minus its parts on them.
        if ws.free_rates.len() < free * f {
            ws.free_rates.resize(free * f, 0.0);
            ws.free_twists
                .resize(free * mech.links().len(), Twist::ZERO);
        }
        if rank == 0 {
            for d in 0..free {
                ws.free_coef[..mobility].iter_mut().for_each(|x| *x = 0.0);
                ws.free_coef[d] = 1.0;
                free_rates_of(ws, f, mobility, d);
            }
        } else {
            for d in 0..free {
                let col = rank + d;
                ws.free_coef[..mobility].iter_mut().for_each(|x| *x = 0.0);
                // t_k = -R11^-1 R12[:, d] for the pivoted columns; 1 at the free one.
                for i in 0..rank {
                    ws.rhs[i] = -ws.m[i + col * k];
                }
                linalg::solve_upper(&ws.m, k, rank, &mut ws.rhs[..rank]);
                for i in 0..rank {
                    ws.free_coef[ws.perm_m[i]] = ws.rhs[i];
                }
                ws.free_coef[ws.perm_m[col]] = 1.0;
                free_rates_of(ws, f, mobility, d);
            }
        }
        // Modified Gram-Schmidt on the free rate vectors.
        for d in 0..free {
            for e in 0..d {
                let dot: Real = (0..f)
                    .map(|c| ws.free_rates[d * f + c] * ws.free_rates[e * f + c])
                    .sum();
                for c in 0..f {
                    ws.free_rates[d * f + c] -= dot * ws.free_rates[e * f + c];
                }
            }
            let n = (0..f)
                .map(|c| ws.free_rates[d * f + c].powi(2))
                .sum::<Real>()
                .sqrt()
                .max(Real::MIN_POSITIVE);
            for c in 0..f {
                ws.free_rates[d * f + c] /= n;
            }
            let dot: Real = (0..f).map(|c| ws.free_rates[d * f + c] * ws.tmp[c]).sum();
            for c in 0..f {
                ws.tmp[c] -= dot * ws.free_rates[d * f + c];
            }
        }
    }
    for c in 0..f {
        ws.rates[c] = ws.col_scale[c] * ws.tmp[c];
    }
    link_twists_from_rates(mech, ws);
    // The link twists of each free direction (physical rates col_scale * u).
    let n = mech.links().len();
    for d in 0..free {
        ws.free_twists[d * n + mech.ground().0] = Twist::ZERO;
        for e in mech.tree() {
            let mut t = ws.free_twists[d * n + e.parent.0];
            for c in mech.joint(e.joint).freedoms() {
                t += ws.screws[c] * (e.sign * ws.col_scale[c] * ws.free_rates[d * f + c]);
            }
            ws.free_twists[d * n + e.link.0] = t;
        }
    }
    Ok(RateSolution { free, residual })
}

/// `free_rates[d] = N free_coef` (dimensionless rates of free direction `d`).
fn free_rates_of(ws: &mut Workspace, f: usize, mobility: usize, d: usize) {
    for c in 0..f {
        ws.free_rates[d * f + c] = (0..mobility)
            .map(|b| ws.free_coef[b] * ws.null[b * f + c])
            .sum();
    }
}

/// Uses the null-space motion itself, scaled so its largest dimensionless rate is 1: for
/// instants where no chosen input can drive (mobility 1 only; the axes are the same).
///
/// The sign of that motion depends on the basis; the dense path's is the reference, so
/// after a structured analysis the dense one is run first (such instants are rare).
pub fn solve_rates_normalized(mech: &Mechanism, ws: &mut Workspace) -> Result<(), VelocityError> {
    let f = mech.freedoms();
    if ws.path == VelocityPath::Structured && ws.analysis.mobility == 1 {
        let (centre, length) = (ws.analysis.centre, ws.analysis.length);
        let (rank, rank_gap) = analyse_dense(mech, ws, centre, length);
        ws.path = VelocityPath::DenseFallback;
        ws.analysis.rank = rank;
        ws.analysis.mobility = f - rank;
        ws.analysis.rank_gap = rank_gap;
    }
    match ws.analysis.mobility {
        0 => Err(VelocityError::Rigid {
            rank: ws.analysis.rank,
        }),
        1 => {
            for c in 0..f {
                ws.rates[c] = ws.col_scale[c] * ws.null[c];
            }
            ws.free_dirs = 0;
            link_twists_from_rates(mech, ws);
            Ok(())
        }
        mobility => Err(VelocityError::Underdetermined {
            mobility,
            fixed: 0,
            locked: Vec::new(),
        }),
    }
}

/// Twist of every link relative to the ground from the joint rates, down the tree
/// (a parent is always computed before its child).
fn link_twists_from_rates(mech: &Mechanism, ws: &mut Workspace) {
    ws.link_twists[mech.ground().0] = Twist::ZERO;
    for e in mech.tree() {
        let mut t = ws.link_twists[e.parent.0];
        for c in mech.joint(e.joint).freedoms() {
            t += ws.screws[c] * (e.sign * ws.rates[c]);
        }
        ws.link_twists[e.link.0] = t;
    }
    let scale = MotionScale {
        length: ws.analysis.length,
        centre: ws.analysis.centre,
        speed: 0.0,
        rel: MotionScale::DEFAULT_REL,
    };
    let speed = ws
        .link_twists
        .iter()
        .map(|t| scale.size_of(t))
        .fold(0.0, Real::max);
    ws.scale = MotionScale { speed, ..scale };
    ws.solved = true;
}

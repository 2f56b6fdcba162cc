//! The loop-closure constraint system of a [`Mechanism`] as the per-instant data holds
//! it: the fixed layout of its structured factorisation, the rank threshold, the choice
//! of factorisation and what the analysis found. [`crate::Workspace`] stores these and
//! [`crate::velocity`] computes them (the types are re-exported there); this module
//! depends on neither, so the dependency goes one way: `velocity -> workspace ->
//! constraint`.

use crate::linalg::BandedQr;
use crate::math::{Real, Vec3};
use crate::mechanism::Mechanism;

/// Relative pivot threshold of the numerical rank (see [`crate::velocity`], "Numerical rank").
pub const RANK_TOL: Real = 1e-9;

/// What the analysis found about the instant.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Analysis {
    /// Dimension of the null space of the loop constraints.
    pub mobility: usize,
    /// Numerical rank of the constraint matrix.
    pub rank: usize,
    /// Number of scalar constraint equations: 6 per loop plus one per coupling.
    pub equations: usize,
    /// Number of joint freedoms (columns).
    pub freedoms: usize,
    /// Ratio of the smallest kept pivot to the largest dropped one (infinite when
    /// nothing was dropped or kept): a measure of how clear the rank decision was.
    pub rank_gap: Real,
    /// Mobility above the nominal one of the model: a singular instant.
    pub singular: bool,
    /// Centre of the mechanism (centroid of the joint axes' foot points).
    pub centre: Vec3,
    /// Characteristic length (largest distance of a joint axis from the centre).
    pub length: Real,
}

impl Analysis {
    /// Redundant constraints: equations that repeat others (`equations - rank`).
    pub fn redundant(&self) -> usize {
        self.equations - self.rank
    }
}

/// Which factorisation [`crate::velocity::analyse`] uses (see [`crate::velocity`],
/// "Structured analysis").
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum VelocityMethod {
    /// The structured factorisation from [`crate::velocity::STRUCTURED_MIN_FREEDOMS`]
    /// freedoms on, when its rank decision is clear; else the dense one.
    #[default]
    Auto,
    /// Always the dense pivoted QR (the reference).
    Dense,
    /// The structured factorisation at every size, when its rank decision is clear; else
    /// the dense one (the fallback is never skipped).
    Structured,
}

/// The factorisation the last [`crate::velocity::analyse`] used
/// ([`crate::Workspace::velocity_path`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum VelocityPath {
    /// The dense pivoted QR, chosen (method or size).
    #[default]
    Dense,
    /// The structured (banded) QR.
    Structured,
    /// The dense pivoted QR after the structured one could not decide the rank clearly
    /// (a near-singular instant).
    DenseFallback,
}

/// The fixed layout of the structured factorisation of `mech`'s constraint matrix: row
/// `6 l + i` of loop `l` touches the freedoms of the loop's joints, coupling rows their
/// two freedoms.
pub(crate) fn layout(mech: &Mechanism) -> BandedQr {
    let m = mech.constraint_rows();
    let mut rows: Vec<Vec<usize>> = Vec::with_capacity(m);
    for lp in mech.loops() {
        let cols: Vec<usize> = lp
            .joints
            .iter()
            .flat_map(|&(j, _)| mech.joint(j).freedoms())
            .collect();
        for _ in 0..6 {
            rows.push(cols.clone());
        }
    }
    for cp in mech.couplings() {
        rows.push(vec![
            mech.joint(cp.slave).first_freedom,
            mech.joint(cp.master).first_freedom,
        ]);
    }
    BandedQr::new(m, mech.freedoms(), &rows)
}

//! The reusable per-update buffers of one [`Mechanism`] (Pinocchio's `Data`): built once,
//! then every analysis writes into it without allocating.

use crate::constraint::{self, Analysis, VelocityMethod, VelocityPath};
use crate::isa::{MotionScale, PairAxis};
use crate::linalg::BandedQr;
use crate::mechanism::{JointId, LinkId, Mechanism};
use crate::screw::Twist;

/// Screws refused by [`Workspace::set_joint_screws`]; each names the joint (a
/// [`crate::VelocityError`] converts from it, with the same message).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ScrewError {
    /// A joint was given the wrong number of screws.
    #[error("joint `{joint}` of type {kind} needs {expected} screw(s), got {got}")]
    ScrewCount {
        /// The joint.
        joint: String,
        /// Its type symbol.
        kind: &'static str,
        /// Its number of freedoms.
        expected: usize,
        /// The number given.
        got: usize,
    },
    /// A screw has a non-finite component.
    #[error("joint `{joint}` screw {index} has a non-finite component")]
    NonFiniteScrew {
        /// The joint.
        joint: String,
        /// Which of its screws.
        index: usize,
    },
    /// A screw is zero (a zero axis).
    #[error("joint `{joint}` screw {index} is zero (zero axis)")]
    ZeroScrew {
        /// The joint.
        joint: String,
        /// Which of its screws.
        index: usize,
    },
}

/// Per-instant data of a mechanism: joint screws in the base frame, the constraint
/// factorisation, joint rates, link twists and the axis table.
#[derive(Clone, Debug)]
pub struct Workspace {
    /// Unit screw of every joint freedom in the base frame, referred to the origin.
    pub(crate) screws: Vec<Twist>,
    pub(crate) screw_set: Vec<bool>,
    pub(crate) col_scale: Vec<f64>,
    /// Constraint matrix, then its QR factors (column-major 6L x F).
    pub(crate) a: Vec<f64>,
    pub(crate) perm: Vec<usize>,
    pub(crate) tau: Vec<f64>,
    /// Null-space basis in dimensionless rates (F x mobility, column-major).
    pub(crate) null: Vec<f64>,
    pub(crate) tmp: Vec<f64>,
    /// Input system (k x mobility) and its factors.
    pub(crate) m: Vec<f64>,
    pub(crate) rhs: Vec<f64>,
    pub(crate) perm_m: Vec<usize>,
    pub(crate) tau_m: Vec<f64>,
    pub(crate) coef: Vec<f64>,
    /// Directions of motion the last inputs left free (idle freedoms).
    pub(crate) free_dirs: usize,
    /// Null coordinates of one free direction (scratch).
    pub(crate) free_coef: Vec<f64>,
    /// Orthonormal dimensionless rates of each free direction (F per direction).
    pub(crate) free_rates: Vec<f64>,
    /// Link twists of each free direction (one per link per direction).
    pub(crate) free_twists: Vec<Twist>,
    /// Joint rates (one per freedom).
    pub(crate) rates: Vec<f64>,
    /// Twist of every link relative to the ground.
    pub(crate) link_twists: Vec<Twist>,
    pub(crate) pairs: Vec<PairAxis>,
    pub(crate) analysis: Analysis,
    pub(crate) scale: MotionScale,
    pub(crate) analysed: bool,
    pub(crate) solved: bool,
    /// Relative pivot threshold of the rank decision ([`crate::velocity::RANK_TOL`] by default).
    pub(crate) rank_tol: f64,
    /// The structured factorisation of the constraint matrix (layout fixed for `mech`).
    pub(crate) sqr: BandedQr,
    /// Scratch of length F for the structured path.
    pub(crate) tmp2: Vec<f64>,
    /// Largest dropped remainder of the last structured factorisation.
    pub(crate) sqr_max_dropped: f64,
    /// Number of columns set free in the structured factorisation (kept between updates).
    pub(crate) sqr_free: usize,
    /// Which factorisation [`crate::velocity::analyse`] may use, and which it used.
    pub(crate) method: VelocityMethod,
    pub(crate) path: VelocityPath,
}

impl Workspace {
    /// Buffers sized for `mech`. Inputs beyond the number of freedoms are never needed.
    pub fn new(mech: &Mechanism) -> Self {
        let f = mech.freedoms();
        let m = mech.constraint_rows();
        let n = mech.links().len();
        Workspace {
            screws: vec![Twist::ZERO; f],
            screw_set: vec![false; mech.joints().len()],
            col_scale: vec![1.0; f],
            a: vec![0.0; m * f],
            perm: vec![0; f],
            tau: vec![0.0; m.min(f)],
            null: vec![0.0; f * f],
            tmp: vec![0.0; f],
            m: vec![0.0; f * f],
            rhs: vec![0.0; f],
            perm_m: vec![0; f],
            tau_m: vec![0.0; f],
            coef: vec![0.0; f],
            free_dirs: 0,
            free_coef: vec![0.0; f],
            free_rates: Vec::new(),
            free_twists: Vec::new(),
            rates: vec![0.0; f],
            link_twists: vec![Twist::ZERO; n],
            pairs: (0..n)
                .flat_map(|a| (a + 1..n).map(move |b| PairAxis::empty(LinkId(a), LinkId(b))))
                .collect(),
            analysis: Analysis::default(),
            scale: MotionScale::unit(),
            analysed: false,
            solved: false,
            rank_tol: constraint::RANK_TOL,
            sqr: constraint::layout(mech),
            tmp2: vec![0.0; f],
            sqr_max_dropped: 0.0,
            sqr_free: 0,
            method: VelocityMethod::Auto,
            path: VelocityPath::Dense,
        }
    }

    /// Chooses the factorisation of the velocity analysis ([`VelocityMethod::Auto`] by
    /// default); the next [`crate::velocity::analyse`] uses it.
    pub fn set_velocity_method(&mut self, method: VelocityMethod) {
        self.method = method;
        self.analysed = false;
    }

    /// The factorisation chosen with [`Workspace::set_velocity_method`].
    pub fn velocity_method(&self) -> VelocityMethod {
        self.method
    }

    /// The factorisation the last [`crate::velocity::analyse`] used.
    pub fn velocity_path(&self) -> VelocityPath {
        self.path
    }

    /// Sets the unit screws of `joint` at this instant (base frame, referred to the
    /// origin), after checking their number and that they are finite and non-zero.
    pub fn set_joint_screws(
        &mut self,
        mech: &Mechanism,
        joint: JointId,
        screws: &[Twist],
    ) -> Result<(), ScrewError> {
        let j = mech.joint(joint);
        if screws.len() != j.kind.dof() {
            return Err(ScrewError::ScrewCount {
                joint: j.name.clone(),
                kind: j.kind.symbol(),
                expected: j.kind.dof(),
                got: screws.len(),
            });
        }
        for (i, s) in screws.iter().enumerate() {
            if !s.is_finite() {
                return Err(ScrewError::NonFiniteScrew {
                    joint: j.name.clone(),
                    index: i,
                });
            }
            if s.w.norm() == 0.0 && s.v.norm() == 0.0 {
                return Err(ScrewError::ZeroScrew {
                    joint: j.name.clone(),
                    index: i,
                });
            }
        }
        self.screws[j.freedoms()].copy_from_slice(screws);
        self.screw_set[joint.0] = true;
        self.analysed = false;
        self.solved = false;
        Ok(())
    }

    pub(crate) fn unset_joint(&self) -> Option<JointId> {
        self.screw_set.iter().position(|s| !s).map(JointId)
    }

    /// The screws of `joint` at this instant.
    pub fn joint_screws(&self, mech: &Mechanism, joint: JointId) -> &[Twist] {
        &self.screws[mech.joint(joint).freedoms()]
    }

    /// Sets the relative pivot threshold of the rank decision (pivots at most this times
    /// the largest count as zero); [`crate::velocity::RANK_TOL`] by default.
    pub fn set_rank_tolerance(&mut self, tol: f64) {
        self.rank_tol = tol;
        self.analysed = false;
    }

    /// The relative pivot threshold of the rank decision.
    pub fn rank_tolerance(&self) -> f64 {
        self.rank_tol
    }

    /// True when the screws set have been analysed (the null space is current).
    pub fn analysis_valid(&self) -> bool {
        self.analysed
    }

    /// The result of the last [`crate::velocity::analyse`].
    pub fn analysis(&self) -> &Analysis {
        &self.analysis
    }

    /// Joint rates of the last solved motion, one per freedom (see [`crate::Joint::freedoms`]).
    pub fn rates(&self) -> &[f64] {
        &self.rates
    }

    /// Rate of one freedom of a joint in the last solved motion.
    pub fn rate_of(&self, mech: &Mechanism, joint: JointId, freedom: usize) -> f64 {
        self.rates[mech.joint(joint).first_freedom + freedom]
    }

    /// Twist of `link` relative to the ground in the last solved motion.
    pub fn twist_of(&self, link: LinkId) -> Twist {
        self.link_twists[link.0]
    }

    /// Twist of `b` relative to `a`: `^aV^b = V_b - V_a` (theorem of three axes with the ground
    /// as the intermediate body).
    pub fn twist_between(&self, a: LinkId, b: LinkId) -> Twist {
        self.link_twists[b.0] - self.link_twists[a.0]
    }

    /// Directions of motion the inputs of the last solve left free (idle freedoms; see
    /// [`crate::velocity::solve_rates_partial`]).
    pub fn free_directions(&self) -> usize {
        self.free_dirs
    }

    /// The twist of `link` relative to the ground along free direction `d` (unit
    /// dimensionless rates), `d < free_directions()`.
    pub fn free_twist_of(&self, d: usize, link: LinkId) -> Twist {
        let n = self.link_twists.len();
        self.free_twists[d * n + link.0]
    }

    /// The scale on which twists of this instant count as zero.
    pub fn motion_scale(&self) -> &MotionScale {
        &self.scale
    }

    /// True when a motion has been solved for the current screws.
    pub fn is_solved(&self) -> bool {
        self.solved
    }
}

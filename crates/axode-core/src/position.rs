//! Position analysis of closed chains: given any subset of joint positions (as a ROS
//! `JointState` gives them, by name), solve every other coordinate from the loop-closure
//! equations of a [`KinematicModel`].
//!
//! ## Equations
//! Each closure `l` contributes its 6-D closure error `xi_l(q) = log(T_a T_b^-1)`
//! (see [`crate::kinematics`]), stacked into `r(q)` with the linear parts divided by the
//! model's length `L` so that every row is dimensionless. The unknowns are the freedoms
//! not given (and not mimic-dependent); to first order
//! `r(q + dq) = r(q) + J dq`, where column `f` of `J` is `sum_l c_lf S_f` (the joint's
//! base-frame unit screw, signed by its place in each loop: the constraint matrix of the
//! velocity analysis restricted to the unknown freedoms). A master joint's column also
//! carries `m S_d` of each joint `d` that mimics it with multiplier `m`.
//!
//! ## Solver
//! Levenberg–Marquardt with Marquardt's scaling: the step solves
//! `(J^T J + lambda diag(J^T J)) dq = -J^T r` (Cholesky), accepted when `|r|` decreases
//! (then `lambda /= 10`), else `lambda *= 10` and retried.
//!
//! **Structure.** Each loop touches only the joints on its cycle (`c_lf != 0`), so `J`
//! is built from its nonzero 6-row blocks only and two freedoms are coupled in `J^T J`
//! only when they share a loop. The pattern is fixed per model: [`PositionSolver::new`]
//! orders the freedoms by reverse Cuthill–McKee and lays the normal equations out in
//! envelope (profile) storage, where the Cholesky factor has no fill; a chain of loops
//! becomes a narrow band, so an iteration costs `O(F b^2)` for bandwidth `b` instead of
//! `O(F^3)` (a model whose loops all share joints degrades gracefully to the dense cost).
//! Given freedoms are identity rows of the same layout. With `lambda` tiny this is
//! Gauss–Newton, which converges quadratically near a solution; redundant rows (planar
//! and spherical loops, overconstrained linkages) and idle freedoms are handled by the
//! least-squares form and the damping. A spherical joint's rotation is updated as
//! `R <- exp(dw) R` with `dw` in its joint frame.
//!
//! **Warm start and branches.** Every solve starts from the last solution, with the given
//! coordinates moved to their new values in substeps of at most
//! [`SolverOptions::max_step`] (rad, or `L`-relative for lengths), so a continuously
//! driven mechanism stays on its assembly branch.
//!
//! **All coordinates given.** Then the closure error of the given values is measured and
//! the configuration is projected onto the constraint: the same iteration with every
//! freedom free, whose minimum-norm Gauss–Newton steps move it to a nearby closed
//! configuration ([`SolveReport::projected`]).
//!
//! **Failure.** When the loops cannot be closed (an input out of range), the solver
//! returns [`PositionError::NotConverged`] and keeps the last good configuration.
//!
//! Every buffer is allocated once in [`PositionSolver::new`]: a solve does not allocate.

use crate::envelope::Envelope;
use crate::joint::JointKind;
use crate::kinematics::KinematicModel;
use crate::math::{Iso3, Real, Rot3, Vec3};
use crate::screw::Twist;
use crate::velocity::VelocityError;
use crate::workspace::Workspace;

/// Tuning of the solver.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SolverOptions {
    /// Converged when the dimensionless residual norm is at most this.
    pub tol: Real,
    /// Maximum Levenberg–Marquardt iterations per substep.
    pub max_iter: usize,
    /// Largest change of a given coordinate per substep (rad; lengths relative to L).
    pub max_step: Real,
    /// Maximum number of substeps of one solve.
    pub max_substeps: usize,
}

impl Default for SolverOptions {
    fn default() -> Self {
        SolverOptions {
            tol: 1e-10,
            max_iter: 50,
            max_step: 0.1,
            max_substeps: 256,
        }
    }
}

/// The outcome of a successful solve.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct SolveReport {
    /// True when the residual is within tolerance (always, for `Ok`).
    pub converged: bool,
    /// Final dimensionless residual norm.
    pub residual: Real,
    /// Iterations over all substeps.
    pub iterations: usize,
    /// Substeps used.
    pub substeps: usize,
    /// Residual with the given values before solving (for all-given input: their closure error).
    pub initial_residual: Real,
    /// True when every coordinate was given and the configuration was projected onto
    /// the constraint.
    pub projected: bool,
}

/// Errors of the position analysis.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PositionError {
    /// A given name is not a joint of the model.
    #[error("unknown joint `{name}`")]
    UnknownJoint {
        /// The name.
        name: String,
    },
    /// The joint has no single position coordinate (fixed, spherical, 2-freedom joints).
    #[error("joint `{name}` has no single position coordinate")]
    NotOneCoordinate {
        /// The name.
        name: String,
    },
    /// A given value is NaN or infinite.
    #[error("position of joint `{name}` is not finite")]
    NonFinite {
        /// The name.
        name: String,
    },
    /// The loops could not be closed; the last good configuration is kept.
    #[error("the loops cannot be closed: loop joint `{loop_joint}` stays open by {gap_m:.3e} m and {gap_rad:.3e} rad (residual {residual:.3e} after {iterations} iterations; closure tolerance {tol:.1e}); the last good configuration is kept")]
    NotConverged {
        /// Iterations spent.
        iterations: usize,
        /// The residual reached.
        residual: Real,
        /// The loop (its closing joint) with the largest gap at the best configuration.
        loop_joint: String,
        /// That gap's distance between the joint's two frames (m).
        gap_m: Real,
        /// and their angle (rad).
        gap_rad: Real,
        /// The closure tolerance (dimensionless, lengths / L).
        tol: Real,
    },
}

/// The gap of one loop: how far apart the closing joint's two frames are.
#[derive(Clone, Debug, PartialEq)]
pub struct ClosureGap {
    /// The closing joint.
    pub loop_joint: String,
    /// Distance of the frames' origins (m).
    pub distance: Real,
    /// Angle between the frames (rad).
    pub angle: Real,
    /// The dimensionless gap `max(angle, distance / L)`.
    pub relative: Real,
}

impl std::fmt::Display for ClosureGap {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "loop joint `{}` open by {:.3e} m and {:.3e} rad",
            self.loop_joint, self.distance, self.angle
        )
    }
}

/// The largest gap of the loops at configuration (q, sph) with link poses `poses`
/// (None without loops).
pub fn worst_gap(
    model: &KinematicModel,
    q: &[Real],
    sph: &[Rot3],
    poses: &[Iso3],
) -> Option<ClosureGap> {
    let mut worst: Option<ClosureGap> = None;
    for (l, &j) in model.closures().iter().enumerate() {
        let (distance, angle) = model.closure_gap(l, q, sph, poses);
        let relative = angle.max(distance / model.length());
        if worst.as_ref().map_or(true, |w| relative > w.relative) {
            worst = Some(ClosureGap {
                loop_joint: model.joints()[j].name.clone(),
                distance,
                angle,
                relative,
            });
        }
    }
    worst
}

/// Per-model solver state and buffers (the configuration is the warm start).
#[derive(Clone, Debug)]
pub struct PositionSolver {
    opts: SolverOptions,
    q: Vec<Real>,
    sph: Vec<Rot3>,
    poses: Vec<Iso3>,
    // Work configuration and trial.
    wq: Vec<Real>,
    wsph: Vec<Rot3>,
    tq: Vec<Real>,
    tsph: Vec<Rot3>,
    tposes: Vec<Iso3>,
    // True when `tposes` and `r` are the link poses and the residual of (wq, wsph), so
    // that the next iteration or the commit need not compute them again.
    work_current: bool,
    // Targets.
    given: Vec<bool>,
    target: Vec<Real>,
    start: Vec<Real>,
    free: Vec<usize>,
    screws: Vec<Twist>,
    /// True at the envelope positions of the current solve's unknowns (`free`).
    is_free: Vec<bool>,
    /// The Jacobian's nonzero blocks, loop by loop: loop `l` owns blocks
    /// `blk_ptr[l]..blk_ptr[l + 1]`, block `b` is the 6-row column piece of freedom
    /// `blk_f[b]` (all freedoms, mimic joints excluded), values in `jac[b]`.
    blk_ptr: Vec<usize>,
    blk_f: Vec<usize>,
    /// Envelope position of each block's freedom.
    blk_pos: Vec<usize>,
    jac: Vec<[Real; 6]>,
    /// Envelope layout of `J^T J` over every non-mimic freedom (`unk_of[f]` is the
    /// unknown of freedom `f`, `usize::MAX` for mimic freedoms).
    env: Envelope,
    unk_of: Vec<usize>,
    jtj: Vec<Real>,
    chol: Vec<Real>,
    /// Gradient and step, by envelope position.
    g: Vec<Real>,
    dq: Vec<Real>,
    r: Vec<Real>,
    tr: Vec<Real>,
    ids: Vec<(usize, Real)>,
}

fn norm(v: &[Real]) -> Real {
    v.iter().map(|x| x * x).sum::<Real>().sqrt()
}

impl PositionSolver {
    /// A solver at the model's reference configuration (every coordinate zero).
    pub fn new(model: &KinematicModel) -> Self {
        let (c, s, f) = (model.coords(), model.spheres(), model.freedoms());
        let m = 6 * model.closures().len();
        let nl = model.links().len();
        let (blk_ptr, blk_f, blk_pos, env, unk_of) = structure(model);
        let mut me = PositionSolver {
            opts: SolverOptions::default(),
            q: vec![0.0; c],
            sph: vec![Rot3::identity(); s],
            poses: vec![Iso3::identity(); nl],
            wq: vec![0.0; c],
            wsph: vec![Rot3::identity(); s],
            tq: vec![0.0; c],
            tsph: vec![Rot3::identity(); s],
            tposes: vec![Iso3::identity(); nl],
            work_current: false,
            given: vec![false; c],
            target: vec![0.0; c],
            start: vec![0.0; c],
            free: Vec::with_capacity(f),
            screws: vec![Twist::ZERO; f],
            blk_ptr,
            jac: vec![[0.0; 6]; blk_f.len()],
            blk_f,
            blk_pos,
            is_free: vec![false; env.len()],
            jtj: vec![0.0; env.storage()],
            chol: vec![0.0; env.storage()],
            g: vec![0.0; env.len()],
            dq: vec![0.0; env.len()],
            env,
            unk_of,
            r: vec![0.0; m],
            tr: vec![0.0; m],
            ids: Vec::with_capacity(c),
        };
        model.link_poses(&me.q, &me.sph, &mut me.poses);
        me
    }

    /// The largest loop gap at the current configuration.
    pub fn worst_gap(&self, model: &KinematicModel) -> Option<ClosureGap> {
        worst_gap(model, &self.q, &self.sph, &self.poses)
    }

    /// Changes the solver options.
    pub fn set_options(&mut self, opts: SolverOptions) {
        self.opts = opts;
    }

    /// The configuration vector (one entry per coordinate, see [`crate::kinematics`]).
    pub fn q(&self) -> &[Real] {
        &self.q
    }

    /// The rotations of the spherical joints.
    pub fn sphere_rotations(&self) -> &[Rot3] {
        &self.sph
    }

    /// Pose of every URDF link in the root frame at the current configuration.
    pub fn poses(&self) -> &[Iso3] {
        &self.poses
    }

    /// The position of a one-coordinate joint by name.
    pub fn position(&self, model: &KinematicModel, name: &str) -> Option<Real> {
        let j = model.joint_id(name)?;
        let jt = &model.joints()[j];
        (jt.jtype.coords() == 1).then(|| self.q[jt.first_coord])
    }

    /// Sets the configuration directly (no solve); mimic joints follow their masters.
    pub fn set_configuration(&mut self, model: &KinematicModel, q: &[Real], sph: &[Rot3]) {
        self.q.copy_from_slice(q);
        self.sph.copy_from_slice(sph);
        apply_mimic(model, &mut self.q);
        model.link_poses(&self.q, &self.sph, &mut self.poses);
    }

    /// The stacked dimensionless closure error at the current configuration.
    pub fn residual(&mut self, model: &KinematicModel) -> Real {
        residual_into(model, &self.q, &self.sph, &self.poses, &mut self.r);
        norm(&self.r)
    }

    /// Writes the Mechanism's joint screws at the current configuration into `ws`.
    pub fn write_screws(
        &self,
        model: &KinematicModel,
        ws: &mut Workspace,
    ) -> Result<(), VelocityError> {
        model.write_screws(&self.q, &self.poses, ws)
    }

    /// Solves with the given positions by joint name (radians, metres), like a ROS
    /// `JointState`'s `name` and `position`. A mimic joint's given value is ignored (it
    /// follows its master). No allocation.
    pub fn solve_named(
        &mut self,
        model: &KinematicModel,
        names: &[&str],
        positions: &[Real],
    ) -> Result<SolveReport, PositionError> {
        let mut ids = std::mem::take(&mut self.ids);
        ids.clear();
        for (name, &v) in names.iter().zip(positions) {
            let j = model
                .joint_id(name)
                .ok_or_else(|| PositionError::UnknownJoint {
                    name: name.to_string(),
                })?;
            let jt = &model.joints()[j];
            if jt.jtype.coords() != 1 {
                return Err(PositionError::NotOneCoordinate {
                    name: name.to_string(),
                });
            }
            if !v.is_finite() {
                return Err(PositionError::NonFinite {
                    name: name.to_string(),
                });
            }
            if jt.mimic.is_none() {
                ids.push((jt.first_coord, v));
            }
        }
        let out = self.solve(model, &ids);
        self.ids = ids;
        out
    }

    /// Solves with the given `(coordinate index, value)` pairs. No allocation.
    pub fn solve(
        &mut self,
        model: &KinematicModel,
        given: &[(usize, Real)],
    ) -> Result<SolveReport, PositionError> {
        self.given.iter_mut().for_each(|g| *g = false);
        for &(c, v) in given {
            self.given[c] = true;
            self.target[c] = v;
        }
        // Free freedoms: not given, not mimic-dependent.
        self.free.clear();
        for f in 0..model.freedoms() {
            let (j, k) = model.freedom_joint(f);
            let jt = &model.joints()[j];
            if jt.mimic.is_some() {
                continue;
            }
            if jt.jtype != JointKind::Spherical && self.given[jt.first_coord + k] {
                continue;
            }
            self.free.push(f);
        }
        self.wq.copy_from_slice(&self.q);
        self.wsph.copy_from_slice(&self.sph);
        self.start.copy_from_slice(&self.q);
        let mut report = SolveReport::default();
        let all_given = self.free.is_empty();
        if all_given {
            // Measure the closure error of the given values, then project.
            for &(c, v) in given {
                self.wq[c] = v;
            }
            apply_mimic(model, &mut self.wq);
            self.evaluate_work(model);
            report.initial_residual = norm(&self.r);
            report.substeps = 1;
            if report.initial_residual <= self.opts.tol {
                report.converged = true;
                report.residual = report.initial_residual;
                self.commit(model);
                return Ok(report);
            }
            for f in 0..model.freedoms() {
                if model.joints()[model.freedom_joint(f).0].mimic.is_none() {
                    self.free.push(f);
                }
            }
            report.projected = true;
            return self.iterate_and_commit(model, report);
        }
        // Substeps of the given coordinates from the warm start.
        let mut biggest: Real = 0.0;
        for &(c, v) in given {
            let scale = self.coord_scale(model, c);
            biggest = biggest.max((v - self.start[c]).abs() / scale);
        }
        let n = ((biggest / self.opts.max_step).ceil() as usize).clamp(1, self.opts.max_substeps);
        report.substeps = n;
        for s in 1..=n {
            let t = s as Real / n as Real;
            for &(c, v) in given {
                self.wq[c] = self.start[c] + (v - self.start[c]) * t;
            }
            if s == n {
                for &(c, v) in given {
                    self.wq[c] = v;
                }
            }
            apply_mimic(model, &mut self.wq);
            self.work_current = false;
            if s == 1 {
                self.evaluate_work(model);
                report.initial_residual = norm(&self.r);
            }
            self.iterate_into(model, &mut report)?;
        }
        report.converged = true;
        self.commit(model);
        Ok(report)
    }

    fn iterate_and_commit(
        &mut self,
        model: &KinematicModel,
        mut report: SolveReport,
    ) -> Result<SolveReport, PositionError> {
        self.iterate_into(model, &mut report)?;
        report.converged = true;
        self.commit(model);
        Ok(report)
    }

    /// One Newton/LM run from the working state, accumulated into `report`; an error
    /// (the committed state untouched) when it does not converge.
    fn iterate_into(
        &mut self,
        model: &KinematicModel,
        report: &mut SolveReport,
    ) -> Result<(), PositionError> {
        let (ok, res, it) = self.iterate(model);
        report.iterations += it;
        report.residual = res;
        if ok {
            Ok(())
        } else {
            if !self.work_current {
                self.evaluate_work(model);
            }
            let gap = worst_gap(model, &self.wq, &self.wsph, &self.tposes);
            let (loop_joint, gap_m, gap_rad) = gap.map_or((String::new(), 0.0, 0.0), |g| {
                (g.loop_joint, g.distance, g.angle)
            });
            Err(PositionError::NotConverged {
                iterations: report.iterations,
                residual: res,
                loop_joint,
                gap_m,
                gap_rad,
                tol: self.opts.tol,
            })
        }
    }

    /// The link poses (into `tposes`) and the residual (into `r`) of the work
    /// configuration (wq, wsph).
    fn evaluate_work(&mut self, model: &KinematicModel) {
        model.link_poses(&self.wq, &self.wsph, &mut self.tposes);
        residual_into(model, &self.wq, &self.wsph, &self.tposes, &mut self.r);
        self.work_current = true;
    }

    fn commit(&mut self, model: &KinematicModel) {
        self.q.copy_from_slice(&self.wq);
        self.sph.copy_from_slice(&self.wsph);
        if self.work_current {
            self.poses.copy_from_slice(&self.tposes);
        } else {
            model.link_poses(&self.q, &self.sph, &mut self.poses);
        }
    }

    fn coord_scale(&self, model: &KinematicModel, c: usize) -> Real {
        // Lengths are compared relative to the model's size.
        for jt in model.joints() {
            if c >= jt.first_coord && c < jt.first_coord + jt.jtype.coords() {
                let k = c - jt.first_coord;
                let length = matches!(jt.jtype, JointKind::Prismatic)
                    || (jt.jtype == JointKind::Cylindrical && k == 1);
                return if length { model.length() } else { 1.0 };
            }
        }
        1.0
    }

    /// Levenberg–Marquardt on the work configuration (wq, wsph) with the free freedoms.
    /// Returns (converged, residual, iterations).
    ///
    /// The normal equations are assembled from the Jacobian's nonzero blocks only and
    /// factorised in the envelope of their fixed sparsity pattern (see [`structure`]):
    /// the given freedoms are rows and columns of the identity with a zero right-hand
    /// side, so one layout serves every choice of given coordinates.
    fn iterate(&mut self, model: &KinematicModel) -> (bool, Real, usize) {
        let m = 6 * model.closures().len();
        let nf = self.free.len();
        if !self.work_current {
            self.evaluate_work(model);
        }
        let mut res = norm(&self.r);
        // Iterate well past the tolerance when the loops close exactly (the axes are
        // then exact); a loop that cannot close stops at its least-squares minimum.
        let fine = (self.opts.tol * 1e-3).min(1e-13);
        let mut lambda: Real = 1e-9;
        let mut it = 0;
        if m == 0 || nf == 0 {
            return (res <= self.opts.tol, res, 0);
        }
        let n = self.env.len();
        self.is_free.iter_mut().for_each(|x| *x = false);
        for &f in &self.free {
            self.is_free[self.env.pos(self.unk_of[f])] = true;
        }
        while it < self.opts.max_iter && res > fine {
            it += 1;
            self.build_jacobian(model);
            self.normal_equations(model);
            let mut dmax: Real = 0.0;
            for i in 0..n {
                if self.is_free[i] {
                    dmax = dmax.max(self.jtj[self.env.diag(i)]);
                }
            }
            let mut accepted = false;
            let mut stalled = false;
            let mut tries = 0;
            while tries < 24 {
                tries += 1;
                self.chol.copy_from_slice(&self.jtj);
                for i in 0..n {
                    let di = self.env.diag(i);
                    if self.is_free[i] {
                        let d = self.jtj[di].max(1e-12 * dmax).max(Real::MIN_POSITIVE);
                        self.chol[di] += lambda * d + 1e-14 * dmax;
                    } else {
                        self.chol[di] = 1.0;
                    }
                }
                if !self.env.cholesky(&mut self.chol) {
                    lambda *= 10.0;
                    continue;
                }
                for i in 0..n {
                    self.dq[i] = -self.g[i];
                }
                self.env.solve(&self.chol, &mut self.dq);
                self.trial(model);
                let tres = norm(&self.tr);
                if tres.is_finite() && tres < res {
                    // Within tolerance and no longer improving (a least-squares closure
                    // of rounded geometry, not an exact one): stop here.
                    stalled = tres <= self.opts.tol && tres > 0.5 * res;
                    std::mem::swap(&mut self.wq, &mut self.tq);
                    std::mem::swap(&mut self.wsph, &mut self.tsph);
                    std::mem::swap(&mut self.r, &mut self.tr);
                    self.work_current = true;
                    res = tres;
                    lambda = (lambda * 0.1).max(1e-12);
                    accepted = true;
                    break;
                }
                // tposes holds the rejected trial's poses now.
                self.work_current = false;
                if res <= self.opts.tol {
                    // Converged: a Gauss-Newton step that does not improve is rounding
                    // noise, and more damping would not change that.
                    break;
                }
                lambda *= 10.0;
            }
            if !accepted || stalled {
                break;
            }
            // tposes now holds the poses of the accepted trial, i.e. of wq.
        }
        (res <= self.opts.tol, res, it)
    }

    /// `J^T J` (envelope storage) and `g = J^T r` over the free freedoms, from the blocks.
    fn normal_equations(&mut self, model: &KinematicModel) {
        self.jtj.iter_mut().for_each(|x| *x = 0.0);
        self.g.iter_mut().for_each(|x| *x = 0.0);
        for l in 0..model.closures().len() {
            let (b0, b1) = (self.blk_ptr[l], self.blk_ptr[l + 1]);
            let r = &self.r[6 * l..6 * l + 6];
            for u in b0..b1 {
                let pu = self.blk_pos[u];
                if !self.is_free[pu] {
                    continue;
                }
                let ju = &self.jac[u];
                self.g[pu] += dot6(ju, r);
                for v in b0..b1 {
                    let pv = self.blk_pos[v];
                    if pv <= pu && self.is_free[pv] {
                        self.jtj[self.env.index(pu, pv)] += dot6(ju, &self.jac[v]);
                    }
                }
            }
        }
    }

    /// Applies the step dq to (wq, wsph) into (tq, tsph) and its residual into tr.
    fn trial(&mut self, model: &KinematicModel) {
        self.tq.copy_from_slice(&self.wq);
        self.tsph.copy_from_slice(&self.wsph);
        let step = |f: usize| self.dq[self.env.pos(self.unk_of[f])];
        for &f in &self.free {
            let (j, k) = model.freedom_joint(f);
            let jt = &model.joints()[j];
            match jt.sphere {
                Some(s) => {
                    if k == 0 {
                        let dw = Vec3::new(step(f), step(f + 1), step(f + 2));
                        self.tsph[s] = Rot3::from_scaled_axis(dw) * self.wsph[s];
                    }
                }
                None => self.tq[jt.first_coord + k] += step(f),
            }
        }
        apply_mimic(model, &mut self.tq);
        // tposes is reused: recomputed after acceptance.
        let mut poses = std::mem::take(&mut self.tposes);
        model.link_poses(&self.tq, &self.tsph, &mut poses);
        residual_into(model, &self.tq, &self.tsph, &poses, &mut self.tr);
        self.tposes = poses;
    }

    /// Fills the nonzero blocks of the dimensionless Jacobian at (wq, tposes): block `b`
    /// of loop `l` is `c_lj S_f` (plus `m c_ld S_d` of each mimic `d` of the joint).
    fn build_jacobian(&mut self, model: &KinematicModel) {
        let inv_l = 1.0 / model.length();
        for (j, jt) in model.joints().iter().enumerate() {
            let nf = jt.jtype.dof();
            if nf > 0 {
                let f0 = jt.first_freedom;
                model.joint_screws(j, &self.wq, &self.tposes, &mut self.screws[f0..f0 + nf]);
            }
        }
        for l in 0..model.closures().len() {
            for b in self.blk_ptr[l]..self.blk_ptr[l + 1] {
                if !self.is_free[self.blk_pos[b]] {
                    continue;
                }
                let f = self.blk_f[b];
                let (j, _) = model.freedom_joint(f);
                let mut s = self.screws[f] * model.loop_coef(l, j);
                for &(d, mult) in model.dependents(j) {
                    let sd = self.screws[model.joints()[d].first_freedom];
                    s += sd * (mult * model.loop_coef(l, d));
                }
                self.jac[b] = [
                    s.w.x,
                    s.w.y,
                    s.w.z,
                    s.v.x * inv_l,
                    s.v.y * inv_l,
                    s.v.z * inv_l,
                ];
            }
        }
    }
}

fn dot6(a: &[Real; 6], b: &[Real]) -> Real {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3] + a[4] * b[4] + a[5] * b[5]
}

/// The Jacobian's pattern and the layout of its normal equations, once per model:
/// the unknowns are the freedoms of the joints that mimic no other; freedom `f` of
/// joint `j` has a block in loop `l` when `c_lj != 0` (or a mimic of `j` is in the
/// loop); two unknowns are coupled in `J^T J` when they share a loop. Returns
/// `(blk_ptr, blk_f, blk_pos, env, unk_of)`.
type Structure = (Vec<usize>, Vec<usize>, Vec<usize>, Envelope, Vec<usize>);

fn structure(model: &KinematicModel) -> Structure {
    let f = model.freedoms();
    let nloops = model.closures().len();
    let mut unk_of = vec![usize::MAX; f];
    let mut unk_f = Vec::with_capacity(f);
    for (fr, u) in unk_of.iter_mut().enumerate() {
        let (j, _) = model.freedom_joint(fr);
        if model.joints()[j].mimic.is_none() {
            *u = unk_f.len();
            unk_f.push(fr);
        }
    }
    let mut blk_ptr = Vec::with_capacity(nloops + 1);
    let mut blk_f = Vec::new();
    blk_ptr.push(0);
    for l in 0..nloops {
        for &fr in &unk_f {
            let (j, _) = model.freedom_joint(fr);
            let touches = model.loop_coef(l, j) != 0.0
                || model
                    .dependents(j)
                    .iter()
                    .any(|&(d, mult)| mult != 0.0 && model.loop_coef(l, d) != 0.0);
            if touches {
                blk_f.push(fr);
            }
        }
        blk_ptr.push(blk_f.len());
    }
    let n = unk_f.len();
    let mut adj = vec![Vec::new(); n];
    for l in 0..nloops {
        let blocks = &blk_f[blk_ptr[l]..blk_ptr[l + 1]];
        for &x in blocks {
            for &y in blocks {
                if x != y {
                    adj[unk_of[x]].push(unk_of[y]);
                }
            }
        }
    }
    for a in adj.iter_mut() {
        a.sort_unstable();
        a.dedup();
    }
    let env = Envelope::new(n, &adj);
    let blk_pos = blk_f.iter().map(|&fr| env.pos(unk_of[fr])).collect();
    (blk_ptr, blk_f, blk_pos, env, unk_of)
}

/// q[mimic] = multiplier * q[master] + offset.
fn apply_mimic(model: &KinematicModel, q: &mut [Real]) {
    for jt in model.joints() {
        if let Some((m, mult, off)) = jt.mimic {
            q[jt.first_coord] = mult * q[model.joints()[m].first_coord] + off;
        }
    }
}

/// Stacked dimensionless closure errors `[w; v/L]` of every loop.
fn residual_into(model: &KinematicModel, q: &[Real], sph: &[Rot3], poses: &[Iso3], r: &mut [Real]) {
    let inv_l = 1.0 / model.length();
    for l in 0..model.closures().len() {
        let xi = model.closure_error(l, q, sph, poses);
        for i in 0..3 {
            r[6 * l + i] = xi.w[i];
            r[6 * l + 3 + i] = xi.v[i] * inv_l;
        }
    }
}

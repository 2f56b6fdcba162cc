//! The thesis's one-parameter process for indeterminate planar and spherical linkages
//! (sec. 3.3 for instant centres, sec. 4.4 steps 1-5 for spherical axes;
//! METHOD_planar_indeterminate.md, METHOD_spherical.md).
//!
//! When direct Kennedy stalls, an open pair p whose container is a Kennedy line
//! (planar) or plane (spherical) — a 2-system `span{a, b}` spanned by the two known
//! axes of one triangle i-j-k — gets the one-parameter axis
//! `x(lambda) = lambda a + (1 - lambda) b` (the general rule before eq. 3.64: with
//! unit rotations `a`, `b` the centre is `lambda r_a + (1 - lambda) r_b`). It is marked 0.
//!
//! The process then runs in the coordinates of the three-dimensional subalgebra the
//! joint screws span (se(2), so(3) or y_u): there the Klein annihilator of a 2-system
//! `span{t_1, t_2}` is the single covector `n = t_1 x t_2` and two lines meet in
//! `n_1 x n_2`. Starting from the fixed axes (constants) and the seed (linear in lambda),
//! every level fixes the pairs with two lines through known axes (levels 1, 2, ...)
//! until one pair q has three lines: concurrency of three lines (planes through O) is
//! `det[n_1, n_2, n_3] = 0`, a polynomial in lambda computed exactly (eqs. 3.90,
//! 3.120, 4.81, 4.114: a quadratic after cancelling common factors; here it may
//! carry extra factors).
//!
//! Root choice. A root at which two of the three lines through q coincide satisfies
//! the condition trivially and is rejected (in all four of the thesis's quadratics the
//! rejected root is of that kind). Every other real root is *confirmed by continued
//! propagation*: the seed is fixed at that root and the whole table is propagated; a
//! root that leaves any triangle contradicting a fixed axis is rejected. The thesis
//! compares two processes instead (its "lambda*"); both rules keep the same root.

use super::annihilator::Subspace;
use super::frame::Vec6;
use super::poly::{self, PVec3, Poly};
use super::propagate::{Inputs, State};
use super::AxisClass;
use crate::math::Real;
use crate::mechanism::LinkId;
use nalgebra::Vector3;

/// Why a root of the condition polynomial was not kept.
#[derive(Clone, Debug, PartialEq)]
pub enum Rejection {
    /// Two of the three lines/planes through the over-determined axis are the same
    /// (the concurrency condition holds trivially).
    CoincidentLines {
        /// The intermediates of the two coinciding lines.
        via: [LinkId; 2],
    },
    /// At this root the seed is one of the two known axes of its line (lambda = 1 or
    /// 0): every Kennedy line through the seed and that axis is undefined.
    SeedOnKnownAxis {
        /// The pair whose axis the seed would coincide with.
        pair: (LinkId, LinkId),
    },
    /// Propagating with this root, some triangles contradict a fixed axis.
    Contradiction {
        /// Number of contradicting triangles.
        triangles: usize,
    },
    /// Another root was kept that also propagates consistently and fixes more pairs.
    FewerFixed {
        /// Pairs left open with this root.
        open: usize,
    },
}

/// A rejected root.
#[derive(Clone, Debug, PartialEq)]
pub struct RejectedRoot {
    /// The root.
    pub lambda: Real,
    /// Why.
    pub why: Rejection,
}

/// The certificate of one parameter process.
#[derive(Clone, Debug, PartialEq)]
pub struct ParameterProcess {
    /// The selected pair (marked 0).
    pub seed: (LinkId, LinkId),
    /// `x(lambda) = lambda * axis(between[0]) + (1 - lambda) * axis(between[1])`.
    pub between: [(LinkId, LinkId); 2],
    /// The pair reached by three lines.
    pub overdetermined: (LinkId, LinkId),
    /// The intermediates of those three lines.
    pub lines: [LinkId; 3],
    /// Levels of the symbolic propagation up to the over-determined pair.
    pub levels: usize,
    /// Coefficients of the condition, constant term first, scaled to a largest
    /// coefficient of 1 (in the engine's dimensionless coordinates).
    pub coefficients: Vec<Real>,
    /// Its real roots.
    pub roots: Vec<Real>,
    /// The root kept.
    pub kept: Real,
    /// The others, with the reason.
    pub rejected: Vec<RejectedRoot>,
}

fn coords(e: &[Vec6; 3], x: &Vec6) -> PVec3 {
    [
        Poly::constant(e[0].dot(x)),
        Poly::constant(e[1].dot(x)),
        Poly::constant(e[2].dot(x)),
    ]
}

/// Relative threshold under which a polynomial (vector) counts as identically zero.
const ZERO_REL: Real = 1e-10;
/// Two unit normals with a cross product below this are the same line.
const COINCIDE: Real = 1e-6;

/// Orients `b` like `a` (angular parts, else linear parts, with a non-negative dot).
fn oriented(a: &Vec6, b: &Vec6) -> Vec6 {
    let dw = a.fixed_rows::<3>(0).dot(&b.fixed_rows::<3>(0));
    let d = if dw.abs() > 1e-12 { dw } else { a.dot(b) };
    if d < 0.0 {
        -b
    } else {
        *b
    }
}

/// A requested seed: the open pair `(i, k)` gets
/// `x(lambda) = lambda * axis(via, k) + (1 - lambda) * axis(i, via)` (the thesis's
/// general rule; e.g. the single flyer's `r62 = lambda r32 + (1 - lambda) r63` is
/// `pair (6, 2), via 3`). Joint axes enter with the sign of the joint's screw.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Seed {
    /// The selected pair, ordered.
    pub pair: (LinkId, LinkId),
    /// The intermediate whose two known axes span the pair's line.
    pub via: LinkId,
}

/// `x / |w|` (a unit screw `[s; r x s + h s]`), or `x / |v|` for a translation.
fn thesis_unit(x: &Vec6) -> Vec6 {
    let w = x.fixed_rows::<3>(0).norm();
    if w > 1e-9 * x.norm() {
        x / w
    } else {
        x / x.fixed_rows::<3>(3).norm().max(Real::MIN_POSITIVE)
    }
}

/// Runs the process from the stalled `state` in the subalgebra `g` (dim 3): the
/// requested `seeds` first, then every open pair with a Kennedy line in order, until
/// one gives a single consistent root. Returns the completed state and the certificate.
pub(crate) fn resolve(
    state: &State,
    g: &Subspace,
    process: usize,
    seeds: &[Seed],
) -> Option<(State, ParameterProcess)> {
    if g.dim() != 3 {
        return None;
    }
    let e = [g.vector(0), g.vector(1), g.vector(2)];
    let n = state.n;
    let requested = seeds.iter().filter_map(|s| {
        let (i, k, j) = (s.pair.0 .0, s.pair.1 .0, s.via.0);
        (i < n && k < n && j < n && i != k && j != i && j != k).then_some((i, k, Some(j)))
    });
    let default = (0..state.pairs.len())
        .filter(|&p| {
            let s = &state.pairs[p];
            s.joint.is_none() && !s.fixed() && s.space.dim() == 2
        })
        .map(|p| (state.pairs[p].a.0, state.pairs[p].b.0, None));
    requested
        .chain(default)
        .find_map(|(i, k, j)| attempt(state, &e, (i, k, j), process))
}

fn attempt(
    state: &State,
    e: &[Vec6; 3],
    (i, k, via): (usize, usize, Option<usize>),
    process: usize,
) -> Option<(State, ParameterProcess)> {
    let np = state.pairs.len();
    let p = state.idx(i, k);
    let sp = &state.pairs[p];
    if sp.joint.is_some() || sp.fixed() || sp.space.dim() != 2 {
        return None;
    }
    let one = |q: usize| state.pairs[q].space.dim() == 1 && !state.pairs[q].rest;
    let vector = |q: usize| {
        state.pairs[q]
            .reference
            .unwrap_or_else(|| state.pairs[q].space.vector(0))
    };
    // The triangle i-j-k whose two fixed axes span the seed's line.
    let spans = |j: usize| {
        let (pa, pb) = (state.idx(j, k), state.idx(i, j));
        one(pa)
            && one(pb)
            && sp.space.contains(&vector(pa))
            && sp.space.contains(&vector(pb))
            && Subspace::span(&[vector(pa), vector(pb)]).dim() == 2
    };
    let triangle = match via {
        Some(j) => Some(j).filter(|&j| spans(j)),
        None => (0..state.n)
            .filter(|&j| j != i && j != k)
            .find(|&j| spans(j)),
    };
    if via.is_some() && triangle.is_none() {
        return None;
    }
    let (a6, b6, between) = if let Some(j) = triangle {
        let (pa, pb) = (state.idx(j, k), state.idx(i, j));
        let (a6, b6) = (vector(pa), vector(pb));
        // Keep the joints' own signs; orient a computed axis like the other one.
        let (a6, b6) = match (
            state.pairs[pa].reference.is_some(),
            state.pairs[pb].reference.is_some(),
        ) {
            (true, true) => (a6, b6),
            (false, true) => (oriented(&b6, &a6), b6),
            _ => (a6, oriented(&a6, &b6)),
        };
        // Unit screws in the thesis's sense (unit angular part, else unit translation),
        // so that lambda is the affine parameter of the centre along the line.
        let (a6, b6) = (thesis_unit(&a6), thesis_unit(&b6));
        let ordered = |x: usize, y: usize| (LinkId(x), LinkId(y));
        (a6, b6, [ordered(j, k), ordered(i, j)])
    } else {
        let a6 = sp.space.vector(0);
        (a6, sp.space.vector(1), [(sp.a, sp.b), (sp.a, sp.b)])
    };

    // Symbolic propagation: known axes as polynomial vectors in lambda.
    let mut known: Vec<Option<PVec3>> = state
        .pairs
        .iter()
        .map(|s| (s.space.dim() == 1 && !s.rest).then(|| coords(e, &s.space.vector(0))))
        .collect();
    let (ca, cb) = (coords(e, &a6), coords(e, &b6));
    known[p] = Some(std::array::from_fn(|c| {
        Poly(vec![cb[c].0[0], ca[c].0[0] - cb[c].0[0]])
    }));

    let mut levels = 0;
    let (q, lines, normals, condition) = 'levels: loop {
        levels += 1;
        if levels > np {
            return None;
        }
        let mut best: Option<(usize, [LinkId; 3], [PVec3; 3], Poly)> = None;
        let mut new = Vec::new();
        for (q, s) in state.pairs.iter().enumerate() {
            if known[q].is_some() || s.rest || s.joint.is_some() {
                continue;
            }
            let (a, b) = (s.a.0, s.b.0);
            let mut ns: Vec<(LinkId, PVec3)> = Vec::new();
            for m in (0..state.n).filter(|&m| m != a && m != b) {
                if let (Some(t1), Some(t2)) = (&known[state.idx(a, m)], &known[state.idx(m, b)]) {
                    let n = poly::cross(t1, t2);
                    if poly::size(&n) > ZERO_REL * poly::size(t1) * poly::size(t2) {
                        ns.push((LinkId(m), n));
                    }
                }
            }
            let mut fixed_here = false;
            'triples: for x in 0..ns.len() {
                for y in x + 1..ns.len() {
                    for z in y + 1..ns.len() {
                        let d = poly::det(&ns[x].1, &ns[y].1, &ns[z].1);
                        let scale =
                            poly::size(&ns[x].1) * poly::size(&ns[y].1) * poly::size(&ns[z].1);
                        if d.size() > ZERO_REL * scale {
                            let better = best
                                .as_ref()
                                .map_or(true, |(_, _, _, c)| d.degree() < c.degree());
                            if better {
                                best = Some((
                                    q,
                                    [ns[x].0, ns[y].0, ns[z].0],
                                    [ns[x].1.clone(), ns[y].1.clone(), ns[z].1.clone()],
                                    d,
                                ));
                            }
                            fixed_here = true;
                            break 'triples;
                        }
                    }
                }
            }
            if fixed_here {
                continue;
            }
            'pairs: for x in 0..ns.len() {
                for y in x + 1..ns.len() {
                    let t = poly::cross(&ns[x].1, &ns[y].1);
                    if poly::size(&t) > ZERO_REL * poly::size(&ns[x].1) * poly::size(&ns[y].1) {
                        new.push((q, t));
                        break 'pairs;
                    }
                }
            }
        }
        if let Some((q, lines, normals, d)) = best {
            break 'levels (q, lines, normals, d);
        }
        if new.is_empty() {
            return None;
        }
        for (q, t) in new {
            known[q] = Some(t);
        }
    };

    let big = condition.size();
    let condition = condition.scale(1.0 / big);
    let roots = condition.real_roots();
    let mut rejected = Vec::new();
    let mut candidates: Vec<(Real, State, (usize, usize))> = Vec::new();
    for &l in &roots {
        if between[0] != between[1] {
            let on = [(1.0, between[0]), (0.0, between[1])]
                .into_iter()
                .find(|(at, _)| (l - at).abs() <= 1e-9);
            if let Some((_, pair)) = on {
                rejected.push(RejectedRoot {
                    lambda: l,
                    why: Rejection::SeedOnKnownAxis { pair },
                });
                continue;
            }
        }
        let n: Vec<Vector3<Real>> = normals.iter().map(|v| poly::eval(v, l)).collect();
        let mut coincide = None;
        for (x, y) in [(0, 1), (0, 2), (1, 2)] {
            let (nx, ny) = (n[x].norm(), n[y].norm());
            if nx == 0.0 || ny == 0.0 || (n[x] / nx).cross(&(n[y] / ny)).norm() < COINCIDE {
                coincide = Some([lines[x], lines[y]]);
                break;
            }
        }
        if let Some(via) = coincide {
            rejected.push(RejectedRoot {
                lambda: l,
                why: Rejection::CoincidentLines { via },
            });
            continue;
        }
        let x = a6 * l + b6 * (1.0 - l);
        if x.norm() == 0.0 || !x.norm().is_finite() {
            continue;
        }
        let mut st = state.clone();
        st.seed(p, &(x / x.norm()), process);
        st.run(
            Inputs::All,
            AxisClass::Indeterminate,
            None,
            1,
            Some(process),
        );
        let v: usize = st.violations().iter().sum();
        let open = st.open();
        candidates.push((l, st, (v, open)));
    }
    // The fewest contradictions (a genuine root has none unless some pair is really at
    // rest), then the most pairs fixed.
    let best = candidates.iter().map(|c| c.2).min()?;
    if candidates.iter().filter(|c| c.2 == best).count() > 1 {
        // Two completions equally consistent: this seed cannot decide.
        return None;
    }
    let mut keep = None;
    for (l, st, (v, open)) in candidates {
        if (v, open) == best {
            keep = Some((l, st));
        } else if v > best.0 {
            rejected.push(RejectedRoot {
                lambda: l,
                why: Rejection::Contradiction { triangles: v },
            });
        } else {
            rejected.push(RejectedRoot {
                lambda: l,
                why: Rejection::FewerFixed { open },
            });
        }
    }
    let (kept, st) = keep?;
    let pair = |q: usize| (state.pairs[q].a, state.pairs[q].b);
    Some((
        st,
        ParameterProcess {
            seed: (LinkId(i), LinkId(k)),
            between,
            overdetermined: pair(q),
            lines,
            levels,
            coefficients: condition.0,
            roots,
            kept,
            rejected,
        },
    ))
}

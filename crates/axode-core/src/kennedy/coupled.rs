//! The coupled stage: open pairs' Kennedy lines used as known spaces (thesis 6.4-6.5,
//! METHOD_yu_schoenflies.md section 3).
//!
//! In a Schönflies five-bar every secondary pair has exactly one triangle of two
//! primaries, so direct Kennedy only gives each of them a line `L_ik = span{S_ij, S_jk}`
//! (a 2-system inside the four-dimensional x_u). The thesis writes the other triangles
//! as bilinear equations in the unknown centres and pitches and solves the 20 equations
//! simultaneously (6.5.2). The same information is linear in the containers: for a
//! triangle i-m-k with an open side, `^iV^k = ^iV^m + ^mV^k` still lies in
//! `L_im + K(m,k)`, a 3-system when `K(m,k)` is a joint screw, and in a 4-dimensional
//! algebra a 2-system and a 3-system in general position meet in exactly one screw.
//! So the coupled system is solved by the same propagation with every container as an
//! input ([`Inputs::All`]); everything it fixes is "indeterminate" (not reachable by
//! direct Kennedy). In planar and spherical linkages (dimension 3) a line plus a screw
//! already fills the algebra, so this stage adds nothing and the parameter process
//! ([`super::parameter`]) takes over.

use super::propagate::{Inputs, State};
use super::AxisClass;

/// Propagates with all containers as inputs; marks start at level 0. Returns the number
/// of levels that fixed or narrowed something.
pub(crate) fn run(state: &mut State) -> i32 {
    state.run(Inputs::All, AxisClass::Indeterminate, None, 0, None)
}

//! # axode-core
//!
//! The mathematics of axode, free of ROS, DDS and CDR: the model, the position and
//! velocity analysis, the axis table and the geometric engine (Kennedy).
//!
//!
//! Instantaneous screw axes (ISAs) of every pair of links of a closed-chain mechanism:
//! screw algebra, closed-chain velocity analysis and the axis table, after
//! Valderrama Rodríguez (Universidad de Guanajuato, 2018).
//!
//! The model is immutable ([`Mechanism`]); every per-instant buffer lives in a
//! reusable [`Workspace`] (Pinocchio's Model/Data split), so the steady state does not
//! allocate:
//!
//! ```
//! use axode_core::{JointKind, MechanismBuilder, Workspace, Input, math::vec3, Twist};
//! use axode_core::{velocity, axis_table::compute_axis_table};
//! // A planar four-bar: ground 1, crank 2, coupler 3, rocker 4.
//! let mut b = MechanismBuilder::new("four_bar");
//! for l in ["1", "2", "3", "4"] { b.link(l); }
//! b.joint("J12", JointKind::Revolute, "1", "2")
//!  .joint("J23", JointKind::Revolute, "2", "3")
//!  .joint("J34", JointKind::Revolute, "3", "4")
//!  .joint("J41", JointKind::Revolute, "4", "1");
//! let mech = b.build()?;
//! let mut ws = Workspace::new(&mech);
//! let z = vec3(0.0, 0.0, 1.0);
//! for (j, p) in [(0.0, 0.0), (0.0, 1.0), (2.0, 1.5), (2.0, 0.0)].iter().enumerate() {
//!     ws.set_joint_screws(&mech, axode_core::JointId(j), &[Twist::rotation_about(z, vec3(p.0, p.1, 0.0))])?;
//! }
//! let analysis = velocity::analyse(&mech, &mut ws, Some(1))?;
//! assert_eq!(analysis.mobility, 1);
//! velocity::solve_rates(&mech, &mut ws, &[Input::unit(axode_core::JointId(0))])?;
//! let table = compute_axis_table(&mech, &mut ws);
//! // Instant centre 13 is where line 12-23 meets line 14-34 (here the x = 0 and x = 2 lines
//! // are parallel, so it is at infinity: the coupler translates).
//! let p13 = table.axis_between(mech.link_id("1").unwrap(), mech.link_id("3").unwrap());
//! assert_eq!(p13.motion(), axode_core::MotionKind::Translation);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
//!
//! ## Naming
//! | name | meaning |
//! |---|---|
//! | `t_a_b` | pose of frame b in frame a (`t_a_c = t_a_b * t_b_c`) |
//! | `twist_a_b`, `twist_between(a, b)` | twist of b relative to a, `[w; v_O]`, base frame |
//! | `axis_a_b`, `axis_between(a, b)` | the ISA of that twist |
//! | `twist_of(l)` | twist of link l relative to the ground |
//!
//! Twists are `[w; v]` (angular first) everywhere; a joint's screws give the twist of its
//! second link relative to its first.
#![warn(missing_docs)]
#![forbid(unsafe_code)]

pub mod analyzer;
pub mod axis_table;
pub mod axodes;
pub mod bounded;
mod constraint;
pub mod draw;
mod envelope;
pub mod fixture;
pub mod generate;
pub mod isa;
pub mod joint;
pub mod kennedy;
pub mod kinematics;
mod linalg;
pub mod load_error;
pub mod math;
pub mod mechanism;
pub mod mjcf;
pub mod position;
pub mod report;
pub mod screw;
pub mod urdf;
pub mod velocity;
pub mod workspace;

pub use axis_table::{AxisTable, PairAxis};
pub use isa::{Isa, MotionKind, MotionScale};
pub use joint::{JointKind, ScrewSystem};
pub use mechanism::{Joint, JointId, Link, LinkId, Mechanism, MechanismBuilder, ModelError};
pub use screw::Twist;
pub use velocity::{Analysis, Input, VelocityError};
pub use workspace::{ScrewError, Workspace};

//! `axode check FILE`: what a user needs to know about a model before anything else:
//! its links and joints, the loops and their gap at the pose as written, the mobility
//! with its rank margin, the joints that drive it, idle freedoms, left-out frames and
//! every warning. Exit status 1 when the loops cannot be closed.

use super::instant::{self, PoseArgs};
use super::{CliError, Format};
use axode_core::analyzer::{Analyzer, PairSelection};
use axode_core::math::{Iso3, Rot3};
use serde::Serialize;
use std::fmt::Write as _;
use std::path::PathBuf;

/// Arguments of `axode check`.
#[derive(clap::Args, Debug)]
pub struct CheckArgs {
    /// A model file: URDF (`.urdf`), MJCF (`.xml`) or a YAML closure sidecar (`.yaml`).
    pub file: PathBuf,
    /// Output format.
    #[arg(long, value_enum, default_value_t = Format::Table)]
    pub format: Format,
    /// Pose, rates and tolerances (the check closes the pose as `axes` would).
    #[command(flatten)]
    pub pose: PoseArgs,
}

/// One loop of the model.
#[derive(Debug, Serialize)]
pub struct LoopCheck {
    /// The joint closing it.
    pub joint: String,
    /// Its type.
    pub kind: String,
    /// The gap at the pose as written: distance (m) and angle (rad).
    pub gap_m: f64,
    /// The angle of the gap (rad).
    pub gap_rad: f64,
}

/// The report of `axode check`.
#[derive(Debug, Serialize)]
pub struct CheckReport {
    /// The model's name.
    pub mechanism: String,
    /// The model's size (m), the scale of its tolerances.
    pub length: f64,
    /// URDF links.
    pub links: usize,
    /// Rigid bodies (links joined by fixed joints are one body).
    pub bodies: Vec<String>,
    /// Bodies left out of the default selection (frames of composed joints).
    pub left_out: Vec<String>,
    /// Joints by type (`revolute: 3`, ...).
    pub joints: Vec<(String, usize)>,
    /// Mimic joints (coupled to a master).
    pub mimic: Vec<String>,
    /// The loops and their gaps at the written pose.
    pub loops: Vec<LoopCheck>,
    /// Mobility at the closed pose (None when it could not be closed).
    pub mobility: Option<usize>,
    /// Constraint rank, equations and redundant equations.
    pub rank: Option<(usize, usize, usize)>,
    /// The rank margin (None when nothing was dropped).
    pub rank_margin: Option<f64>,
    /// The joints that drive the pose.
    pub drivers: Vec<String>,
    /// Directions of motion a unit rate of the drivers leaves free.
    pub free_directions: usize,
    /// Links spinning idly at a unit rate of the drivers.
    pub idle_spins: Vec<String>,
    /// Links that can spin idly whatever drives the mechanism (S-S rods).
    pub idle_links: Vec<String>,
    /// Closure residual of the closed pose.
    pub residual: Option<f64>,
    /// Warnings.
    pub warnings: Vec<String>,
    /// Why the pose could not be closed (None when it was).
    pub error: Option<String>,
}

/// Runs `axode check`.
pub fn run(args: CheckArgs) -> Result<(), CliError> {
    let file = args.file.display().to_string();
    if !instant::is_model(&args.file) {
        return Err(CliError::BadArgument {
            message: format!(
                "{file}: check needs a model file (.urdf, MJCF .xml, or a .yaml sidecar)"
            ),
        });
    }
    let model = axode_core::urdf::load_file(&args.file)?;
    let mech = model.mechanism();
    let mut joints: Vec<(String, usize)> = Vec::new();
    for j in model.joints() {
        let kind = j.jtype.name().to_string();
        match joints.iter_mut().find(|(k, _)| *k == kind) {
            Some((_, n)) => *n += 1,
            None => joints.push((kind, 1)),
        }
    }
    // Gaps at the pose as written.
    let q0 = vec![0.0; model.coords()];
    let s0 = vec![Rot3::identity(); model.spheres()];
    let mut poses = vec![Iso3::identity(); model.links().len()];
    model.link_poses(&q0, &s0, &mut poses);
    let loops = model
        .closures()
        .iter()
        .enumerate()
        .map(|(l, &j)| {
            let (gap_m, gap_rad) = model.closure_gap(l, &q0, &s0, &poses);
            LoopCheck {
                joint: model.joints()[j].name.clone(),
                kind: model.joints()[j].jtype.name().to_string(),
                gap_m,
                gap_rad,
            }
        })
        .collect();
    let mut report = CheckReport {
        mechanism: model.name().to_string(),
        length: model.length(),
        links: model.links().len(),
        bodies: mech.links().iter().map(|l| l.name.clone()).collect(),
        left_out: model.frame_only_links(),
        joints,
        mimic: model
            .joints()
            .iter()
            .filter(|j| j.mimic.is_some())
            .map(|j| j.name.clone())
            .collect(),
        loops,
        mobility: None,
        rank: None,
        rank_margin: None,
        drivers: Vec::new(),
        free_directions: 0,
        idle_spins: Vec::new(),
        idle_links: Vec::new(),
        residual: None,
        warnings: Vec::new(),
        error: None,
    };
    if model.closures().is_empty() {
        report
            .warnings
            .push("no loop: an open chain (loops are <loop_joint>s, extra <joint>s to a link that has a parent, a YAML sidecar, or MJCF <equality>)".into());
    }
    let analyzer = Analyzer::new(model, "", &PairSelection::All);
    let closed = match analyzer {
        Err(e) => Err(e.to_string()),
        Ok(_) => instant::model_instant(&args.file, &args.pose, None).map_err(|e| e.to_string()),
    };
    match closed {
        Ok(m) => {
            let a = &m.analyzer;
            let an = a.workspace().analysis();
            let snap = a.snapshot().expect("computed");
            report.mobility = Some(an.mobility);
            report.rank = Some((an.rank, an.equations, an.redundant()));
            report.rank_margin = an.rank_gap.is_finite().then_some(an.rank_gap);
            report.drivers = snap.drivers.clone();
            report.free_directions = snap.free_directions;
            report.idle_spins = snap.idle_spins.clone();
            report.idle_links = a.idle_links_of_mechanism();
            report.residual = Some(snap.residual);
            report.warnings.extend(m.notes.iter().cloned());
            if an.rank_gap.is_finite() && an.rank_gap < 100.0 {
                report.warnings.push(format!(
                    "near-singular pose: rank margin {:.3e}",
                    an.rank_gap
                ));
            }
            if an.mobility == 0 {
                report.warnings.push("rigid: mobility 0".into());
            }
        }
        Err(e) => report.error = Some(e),
    }
    match args.format {
        Format::Json => super::write_stdout(&format!("{}\n", super::json(&report)))?,
        Format::Table => super::write_stdout(&table(&report))?,
    }
    match &report.error {
        Some(e) => Err(CliError::BadArgument {
            message: format!("{file}: {e}"),
        }),
        None => Ok(()),
    }
}

fn list(v: &[String]) -> String {
    if v.is_empty() {
        "none".into()
    } else {
        v.join(", ")
    }
}

fn table(r: &CheckReport) -> String {
    let mut o = String::new();
    let _ = writeln!(o, "mechanism {} (size {:.4} m)", r.mechanism, r.length);
    let _ = writeln!(
        o,
        "links: {} URDF links, {} bodies: {}",
        r.links,
        r.bodies.len(),
        r.bodies.join(", ")
    );
    let _ = writeln!(
        o,
        "left out (frames of composed joints): {}",
        list(&r.left_out)
    );
    let joints: Vec<String> = r.joints.iter().map(|(k, n)| format!("{n} {k}")).collect();
    let _ = writeln!(o, "joints: {}", joints.join(", "));
    if !r.mimic.is_empty() {
        let _ = writeln!(o, "mimic joints: {}", r.mimic.join(", "));
    }
    let _ = writeln!(o, "loops: {}", r.loops.len());
    for l in &r.loops {
        let _ = writeln!(
            o,
            "  {} ({}): gap at the pose as written {:.3e} m, {:.3e} rad",
            l.joint, l.kind, l.gap_m, l.gap_rad
        );
    }
    if let (Some(m), Some((rank, eq, red))) = (r.mobility, r.rank) {
        {
            let _ = writeln!(
                o,
                "mobility: {m} (constraint rank {rank} of {eq} equations, {red} redundant; rank margin {})",
                r.rank_margin
                    .map_or("clear (nothing dropped)".to_string(), |g| format!("{g:.3e}"))
            );
            let _ = writeln!(
                o,
                "closed pose: residual {:.1e}, driven by {}",
                r.residual.unwrap_or(0.0),
                list(&r.drivers)
            );
            let _ = writeln!(o, "links that can spin idly: {}", list(&r.idle_links));
            let _ = writeln!(
                o,
                "free directions at a unit rate of the drivers: {}{}",
                r.free_directions,
                if r.idle_spins.is_empty() {
                    String::new()
                } else {
                    format!(" (idle spin of {})", r.idle_spins.join(", "))
                }
            );
        }
    }
    for w in &r.warnings {
        let _ = writeln!(o, "warning: {w}");
    }
    if let Some(e) = &r.error {
        let _ = writeln!(o, "error: {e}");
    }
    o
}

//! `axode axodes FILE --pair a/b --joint J --from A --to B --steps N --out DIR`: drives
//! one joint over a range (warm-started from step to step, as `axode sweep`), and builds
//! the fixed axode (the ISA of b relative to a in link a's frame) and the moving axode (in
//! link b's frame) of one pair ([`axode_core::axodes`]). Writes into DIR:
//!
//! * `fixed.ply`, `moving.ply`: ASCII PLY triangle meshes of the two ruled surfaces;
//! * `axodes.csv`: per instant the striction points (a's and b's frame), directions,
//!   pitch and distribution parameters (and the centrode points for a planar motion);
//! * `centrodes.svg` (planar motions) or `cones.svg` (spherical ones), with the
//!   mechanism drawn at the first instant, or `axodes.svg` (spatial ones): both ruled
//!   surfaces in a view of link a's frame.
//!
//! Instants that cannot be analysed, or where the pair translates, rests or is
//! undetermined, are reported on stderr and left out (they split the surfaces); the
//! command fails only when none is left.

use super::instant::{self, PoseArgs};
use super::sweep::{Progress, MAX_STEPS};
use super::CliError;
use axode_core::analyzer::PairSelection;
use axode_core::axodes::{AxodeKind, Axodes, Sample, Sketch, Skipped};
use std::io::Write;
use std::path::{Path, PathBuf};

/// Arguments of `axode axodes`.
#[derive(clap::Args, Debug)]
pub struct AxodesArgs {
    /// A model file (URDF, MJCF .xml, or a YAML closure sidecar).
    pub file: PathBuf,
    /// The pair `a/b`: the motion of link b relative to link a (URDF link names).
    #[arg(long)]
    pub pair: String,
    /// The joint to drive (a one-coordinate joint).
    #[arg(long)]
    pub joint: String,
    /// Start value (rad or m).
    #[arg(long, allow_negative_numbers = true)]
    pub from: f64,
    /// End value (rad or m).
    #[arg(long, allow_negative_numbers = true)]
    pub to: f64,
    /// Number of equal steps (N + 1 instants).
    #[arg(long, default_value_t = 200)]
    pub steps: usize,
    /// Output directory (created if missing).
    #[arg(long, default_value = "axodes")]
    pub out: PathBuf,
    /// Rulings farther than this many mechanism sizes from the mechanism are left out of
    /// the meshes (near-translation instants put the axis far away).
    #[arg(long, default_value_t = 10.0)]
    pub reach: f64,
    /// Other joint positions held during the sweep (`--set`), rates and tolerances.
    #[command(flatten)]
    pub pose: PoseArgs,
}

fn bad(message: String) -> CliError {
    CliError::BadArgument { message }
}

/// Runs the sweep and builds the axodes with the mechanism's sketch at the first instant.
pub fn compute(args: &AxodesArgs) -> Result<(Axodes, Option<Sketch>), CliError> {
    let file = args.file.display().to_string();
    if !instant::is_model(&args.file) {
        return Err(bad(format!(
            "{file}: axodes needs a model file (.urdf, MJCF .xml, or a .yaml sidecar)"
        )));
    }
    if args.steps == 0 || args.steps > MAX_STEPS {
        return Err(bad(format!("--steps must be 1 to {MAX_STEPS}")));
    }
    if !(args.from.is_finite() && args.to.is_finite()) {
        return Err(bad("--from and --to must be finite".into()));
    }
    if args.reach.is_nan() || args.reach <= 0.0 {
        return Err(bad("--reach must be positive".into()));
    }
    let (a, b) = args
        .pair
        .split_once('/')
        .filter(|(a, b)| !a.is_empty() && !b.is_empty())
        .ok_or_else(|| bad(format!("--pair `{}`: expected a/b", args.pair)))?;
    // The analyzer, posed at the written pose (checks the file and the arguments), then
    // restricted to the pair.
    let mut written = args.pose.clone();
    written.set.clear();
    let no_links: &[String] = &[];
    let m = instant::model_instant(&args.file, &written, Some(no_links))?;
    for n in m.notes.iter().filter(|n| !n.contains("no link pair")) {
        eprintln!("axode: warning: {n}");
    }
    let mut analyzer = m.analyzer;
    analyzer
        .reselect("", &PairSelection::Explicit(vec![(a.into(), b.into())]))
        .map_err(|e| bad(format!("{file}: --pair: {e}")))?;
    let mut pose = args.pose.clone();
    pose.set.retain(|(n, _)| n != &args.joint);
    let mut names: Vec<String> = vec![args.joint.clone()];
    names.extend(pose.set.iter().map(|(n, _)| n.clone()));
    let mut values: Vec<f64> = vec![args.from];
    values.extend(pose.set.iter().map(|(_, v)| *v));
    // Check the names once.
    let used = analyzer
        .ingest(&names, &values, &[])
        .map_err(|e| bad(format!("--set: {e}")))?;
    if let Some(u) = used.unknown.first() {
        return Err(bad(format!(
            "no joint `{u}` with one position coordinate in {file}"
        )));
    }
    let mut samples = Vec::new();
    let mut skipped = Vec::new();
    let mut sketch = None;
    let mut progress = Progress::new(args.steps + 1);
    for step in 0..=args.steps {
        let value = args.from + (args.to - args.from) * step as f64 / args.steps as f64;
        values[0] = value;
        let r = analyzer
            .ingest(&names, &values, &[])
            .map_err(|e| e.to_string())
            .and_then(|_| analyzer.compute().map(|_| ()).map_err(|e| e.to_string()))
            .and_then(|()| Sample::from_analyzer(&analyzer, 0, step, value));
        if let Some(w) = analyzer.take_warning() {
            eprintln!("axode: warning: step {step}: {w}");
        }
        match r {
            Ok(s) => {
                if sketch.is_none() {
                    sketch = Some(Sketch::capture(&analyzer, &s.t_base_a));
                }
                samples.push(s);
            }
            Err(reason) => {
                eprintln!(
                    "axode: warning: step {step} ({} = {value}): {reason}",
                    args.joint
                );
                skipped.push(Skipped {
                    step,
                    value,
                    reason,
                });
            }
        }
        progress.tick(step + 1);
    }
    if !skipped.is_empty() && !samples.is_empty() {
        eprintln!(
            "axode: warning: {} of {} instants left out",
            skipped.len(),
            args.steps + 1
        );
    }
    let axodes = Axodes::build(a, b, &samples, skipped, args.reach)
        .map_err(|e| bad(format!("{file}: {e}")))?;
    Ok((axodes, sketch))
}

fn write_file(
    path: &Path,
    f: impl FnOnce(&mut std::io::BufWriter<std::fs::File>) -> std::io::Result<()>,
) -> Result<(), CliError> {
    let werr = |source| CliError::Write {
        file: path.display().to_string(),
        source,
    };
    let mut out = std::io::BufWriter::new(std::fs::File::create(path).map_err(werr)?);
    f(&mut out).and_then(|()| out.flush()).map_err(werr)
}

/// Runs `axode axodes`.
pub fn run(args: AxodesArgs) -> Result<(), CliError> {
    let (axodes, sketch) = compute(&args)?;
    let dir = &args.out;
    std::fs::create_dir_all(dir).map_err(|source| CliError::Write {
        file: dir.display().to_string(),
        source,
    })?;
    write_file(&dir.join("fixed.ply"), |w| axodes.write_ply(false, w))?;
    write_file(&dir.join("moving.ply"), |w| axodes.write_ply(true, w))?;
    write_file(&dir.join("axodes.csv"), |w| axodes.write_csv(w))?;
    let sketch = sketch.unwrap_or_default();
    let picture = match axodes.kind {
        AxodeKind::Planar { .. } => Some(("centrodes.svg", axodes.centrodes_svg(&sketch))),
        AxodeKind::Spherical { .. } => Some(("cones.svg", axodes.cones_svg(&sketch))),
        AxodeKind::Spatial => Some(("axodes.svg", Ok(axodes.ruled_svg()))),
    };
    let mut written = vec!["fixed.ply", "moving.ply", "axodes.csv"];
    if let Some((name, svg)) = picture {
        let svg = svg.map_err(|e| bad(e.to_string()))?;
        write_file(&dir.join(name), |w| w.write_all(svg.as_bytes()))?;
        written.push(name);
    }
    let kind = match axodes.kind {
        AxodeKind::Planar { .. } => "planar",
        AxodeKind::Spherical { .. } => "spherical",
        AxodeKind::Spatial => "spatial",
    };
    eprintln!(
        "axode: {kind} axodes of {}: {} rulings; wrote {} in {}",
        args.pair,
        axodes.rulings.len(),
        written.join(", "),
        dir.display()
    );
    Ok(())
}

//! The instant a command analyses: a fixture's given instant, or a model file (URDF,
//! a YAML closure sidecar, MJCF) closed and driven by the core's
//! [`Analyzer`] exactly as the node does (the same input rule, tolerances and checks).
//!
//! A model without `--set` is taken at its pose as written: the first actuated joints
//! (as many independent ones as the mobility) hold their written value and the loops
//! are closed from there; a written pose that leaves a loop open is said so on stderr,
//! and a loop no motion can close is an error naming it and its gap.

use super::CliError;
use axode_core::analyzer::{Analyzer, PairSelection, Tolerances};
use axode_core::fixture::FrozenInstant;
use axode_core::mechanism::Mechanism;
use axode_core::workspace::Workspace;
use std::path::{Path, PathBuf};

/// How a model file is posed and driven (shared by `axes`, `kennedy`, `draw`, `check`).
#[derive(clap::Args, Debug, Clone, Default)]
pub struct PoseArgs {
    /// A joint position (rad, m) the loops are closed with; repeatable. Every joint may be
    /// given (as a simulator publishes them): values that over-determine the pose are
    /// checked and projected onto the closure. A mimic joint drives its master.
    #[arg(long = "set", value_name = "JOINT=VALUE", value_parser = parse_set, allow_negative_numbers = true)]
    pub set: Vec<(String, f64)>,
    /// A joint rate (rad/s, m/s) selecting the motion; repeatable. A multi-freedom joint
    /// takes one per freedom as `JOINT/0`, `JOINT/1`, `JOINT/2` (or `/x`, `/y`, `/z`).
    /// Default: a unit rate of each driving joint. Fewer rates than the mobility leave
    /// idle freedoms: the pairs they move are reported undetermined.
    #[arg(long = "rate", value_name = "JOINT=RATE", value_parser = parse_set, allow_negative_numbers = true)]
    pub rate: Vec<(String, f64)>,
    /// Rates from a JSON or YAML file: a map `{joint: rate, "ball/x": rate, ...}`
    /// (added to `--rate`).
    #[arg(long = "rates", value_name = "FILE")]
    pub rates: Option<PathBuf>,
    /// A tolerance, `NAME=VALUE`, repeatable: `closure` (loop gap, relative to the
    /// mechanism's size; default 1e-5), `rank` (relative pivot; 1e-5), `consistent`,
    /// `warn` and `refuse` (distance of over-given joints from the closure; 1e-9, 1e-3,
    /// 5e-2).
    #[arg(long = "tolerance", value_name = "NAME=VALUE", value_parser = parse_set)]
    pub tolerance: Vec<(String, f64)>,
}

/// Parses `JOINT=VALUE`.
pub fn parse_set(s: &str) -> Result<(String, f64), String> {
    let (name, value) = s
        .split_once('=')
        .ok_or_else(|| format!("`{s}` is not NAME=VALUE"))?;
    let v: f64 = value
        .trim()
        .parse()
        .map_err(|_| format!("`{value}` is not a number"))?;
    if !v.is_finite() || name.trim().is_empty() {
        return Err(format!("`{s}` is not NAME=VALUE with a finite value"));
    }
    Ok((name.trim().to_string(), v))
}

/// The tolerances of `--tolerance` over the defaults.
pub fn tolerances(list: &[(String, f64)]) -> Result<Tolerances, CliError> {
    let mut t = Tolerances::default();
    for (name, v) in list {
        let slot = match name.as_str() {
            "closure" => &mut t.closure,
            "rank" => &mut t.rank,
            "consistent" => &mut t.consistent,
            "warn" => &mut t.warn,
            "refuse" => &mut t.refuse,
            _ => {
                return Err(CliError::BadArgument {
                    message: format!(
                        "--tolerance `{name}`: expected closure, rank, consistent, warn or refuse"
                    ),
                })
            }
        };
        if !(*v > 0.0 && *v < 1.0) {
            return Err(CliError::BadArgument {
                message: format!("--tolerance {name}={v}: must be in (0, 1)"),
            });
        }
        *slot = *v;
    }
    Ok(t)
}

/// Reads a rates file: a JSON or YAML map of names to finite numbers.
pub fn read_rates(path: &Path) -> Result<Vec<(String, f64)>, CliError> {
    let bad = |message: String| CliError::BadArgument {
        message: format!("--rates {}: {message}", path.display()),
    };
    let meta = std::fs::metadata(path).map_err(|e| bad(e.to_string()))?;
    if !meta.is_file() || meta.len() > 1 << 20 {
        return Err(bad("not a regular file of at most 1 MiB".into()));
    }
    let text = std::fs::read_to_string(path).map_err(|e| bad(e.to_string()))?;
    let map: std::collections::BTreeMap<String, f64> = serde_yaml::from_str(&text)
        .map_err(|e| bad(format!("expected a map of joint names to rates ({e})")))?;
    map.into_iter()
        .map(|(k, v)| {
            if v.is_finite() {
                Ok((k, v))
            } else {
                Err(bad(format!("the rate of `{k}` is not finite")))
            }
        })
        .collect()
}

/// True for the model files the analyzer reads (URDF, YAML sidecar, MJCF).
pub fn is_model(path: &Path) -> bool {
    matches!(
        path.extension().and_then(|e| e.to_str()),
        Some("urdf" | "yaml" | "yml" | "xml" | "mjcf")
    )
}

/// A model file, closed and computed by the analyzer.
#[derive(Debug)]
pub struct ModelInstant {
    /// The analyzer, holding the computed instant.
    pub analyzer: Analyzer,
    /// Warnings for stderr (open written pose, left-out frames, projections, ...).
    pub notes: Vec<String>,
}

/// Loads a model file and computes its instant: `selection` of pairs (None: every pair
/// of the links that are bodies of their own), posed by `pose`.
pub fn model_instant(
    path: &Path,
    pose: &PoseArgs,
    links: Option<&[String]>,
) -> Result<ModelInstant, CliError> {
    let file = path.display().to_string();
    let model = axode_core::urdf::load_file(path)?;
    let mut notes = Vec::new();
    let selection = match links {
        Some(ls) => {
            // URDF link names to their rigid bodies, each body once.
            let mut bodies: Vec<String> = Vec::new();
            for l in ls {
                let id = model.link_id(l).ok_or_else(|| CliError::BadArgument {
                    message: format!("--links: `{l}` is not a link of {}", model.name()),
                })?;
                let body = model.mechanism().link(model.body_of(id)).name.clone();
                if !bodies.contains(&body) {
                    bodies.push(body);
                }
            }
            let mut pairs = Vec::new();
            for (i, a) in bodies.iter().enumerate() {
                for b in &bodies[i + 1..] {
                    pairs.push((a.clone(), b.clone()));
                }
            }
            PairSelection::Explicit(pairs)
        }
        None => {
            let left = model.frame_only_links();
            if !left.is_empty() {
                notes.push(format!(
                    "left out {} frame(s) of composed joints (not bodies of their own): {} (ask for them with --links)",
                    left.len(),
                    left.join(", ")
                ));
            }
            PairSelection::All
        }
    };
    let mut analyzer = Analyzer::new(model, "", &selection).map_err(|e| CliError::BadArgument {
        message: format!("{file}: {e}"),
    })?;
    analyzer.set_tolerances(tolerances(&pose.tolerance)?);
    let mut rates = pose.rate.clone();
    if let Some(f) = &pose.rates {
        rates.extend(read_rates(f)?);
    }
    analyzer
        .set_rates(&rates)
        .map_err(|e| CliError::BadArgument {
            message: format!("--rate: {e}"),
        })?;
    let compute_err = |source| CliError::Compute {
        file: file.clone(),
        source,
    };
    if pose.set.is_empty() {
        if let Some(gap) = analyzer.ingest_written_pose().map_err(compute_err)? {
            notes.push(format!(
                "the pose as written does not close: {gap}; closed by the solver"
            ));
        }
    } else {
        let names: Vec<&str> = pose.set.iter().map(|(n, _)| n.as_str()).collect();
        let values: Vec<f64> = pose.set.iter().map(|(_, v)| *v).collect();
        let used = analyzer
            .ingest(&names, &values, &[])
            .map_err(|e| CliError::BadArgument {
                message: format!("--set: {e}"),
            })?;
        if let Some(u) = used.unknown.first() {
            return Err(CliError::BadArgument {
                message: format!("--set: no joint `{u}` with one position coordinate in {file}"),
            });
        }
    }
    analyzer.compute().map_err(compute_err)?;
    if let Some(w) = analyzer.take_warning() {
        notes.push(w);
    }
    if analyzer.pairs().is_empty() {
        notes.push("no link pair is selected".into());
    }
    Ok(ModelInstant { analyzer, notes })
}

/// What a command analyses: a fixture's instant or a computed model.
#[derive(Debug)]
pub enum Instant {
    /// A fixture (or the built-in demo) at its given instant.
    Fixture(Box<FrozenInstant>),
    /// A model file, closed by the analyzer.
    Model(Box<ModelInstant>),
}

impl Instant {
    /// The mechanism and the data of the instant (joint screws, rates, axis table).
    pub fn parts(&self) -> (&Mechanism, &Workspace) {
        match self {
            Instant::Fixture(f) => (&f.mechanism, &f.workspace),
            Instant::Model(m) => (m.analyzer.mechanism(), m.analyzer.workspace()),
        }
    }

    /// Prints the notes of a model instant as warnings on stderr.
    pub fn warn(&self) {
        if let Instant::Model(m) = self {
            for n in &m.notes {
                eprintln!("axode: warning: {n}");
            }
        }
    }
}

/// Loads `file` (the built-in demo when None): a fixture, or a model posed by `pose`.
pub fn load(
    file: Option<&PathBuf>,
    pose: &PoseArgs,
    links: Option<&[String]>,
) -> Result<Instant, CliError> {
    match file {
        Some(path) if is_model(path) => {
            Ok(Instant::Model(Box::new(model_instant(path, pose, links)?)))
        }
        _ => {
            if !pose.set.is_empty() || !pose.tolerance.is_empty() {
                return Err(CliError::BadArgument {
                    message:
                        "--set and --tolerance apply to model files (URDF, MJCF, sidecar) only"
                            .into(),
                });
            }
            let inst = super::load_instant_or_demo(file)?;
            if let Some(ls) = links {
                for l in ls {
                    if inst.mechanism.link_id(l).is_none() {
                        return Err(CliError::BadArgument {
                            message: format!("--links: `{l}` is not a link of the mechanism"),
                        });
                    }
                }
            }
            Ok(Instant::Fixture(Box::new(inst)))
        }
    }
}

//! Reader for the thesis fixtures (`fixtures/SCHEMA.md`): a mechanism frozen
//! at one instant, with every joint's unit screws given in the base frame.

use crate::joint::JointKind;
use crate::math::Real;
use crate::mechanism::{JointId, Mechanism, MechanismBuilder, ModelError};
use crate::screw::Twist;
use crate::velocity::VelocityError;
use crate::workspace::Workspace;
use serde::Deserialize;
use serde_json::Value;
use std::path::Path;

/// Errors reading or building a fixture; each names the offending item.
#[derive(Debug, thiserror::Error)]
pub enum FixtureError {
    /// The file could not be read.
    #[error("cannot read `{path}`: {source}")]
    Io {
        /// The file.
        path: String,
        /// The cause.
        source: std::io::Error,
    },
    /// The path is not a regular file (a device, a FIFO, a directory).
    #[error("cannot read `{path}`: not a regular file (a {kind})")]
    NotAFile {
        /// The file.
        path: String,
        /// What it is.
        kind: &'static str,
    },
    /// The fixture is larger than [`MAX_FIXTURE_BYTES`].
    #[error("`{path}`: fixture of {size} bytes exceeds the limit of {limit} bytes")]
    TooLarge {
        /// The file.
        path: String,
        /// Its size in bytes.
        size: u64,
        /// The limit.
        limit: usize,
    },
    /// The file is not valid fixture JSON.
    #[error("`{path}` is not a valid fixture: {message}")]
    Json {
        /// The file.
        path: String,
        /// What serde_json reported (with line and column).
        message: String,
    },
    /// A link id is neither a number nor a string.
    #[error("{context}: link id {value} is neither a number nor a string")]
    BadLinkId {
        /// Where it was found.
        context: String,
        /// The JSON value.
        value: String,
    },
    /// A joint type other than R P H C U S.
    #[error("joint `{joint}`: unknown joint type `{kind}` (expected R, P, H, C, U or S)")]
    UnknownJointType {
        /// The joint.
        joint: String,
        /// The type given.
        kind: String,
    },
    /// A helical joint without a finite pitch.
    #[error("joint `{joint}`: a helical joint needs a finite numeric pitch")]
    BadPitch {
        /// The joint.
        joint: String,
    },
    /// A joint must name exactly two links.
    #[error("joint `{joint}` names {count} links; a joint joins exactly two")]
    JointLinkCount {
        /// The joint.
        joint: String,
        /// How many it names.
        count: usize,
    },
    /// A screw does not have six components.
    #[error("joint `{joint}` screw {index} has {len} components; a screw has 6")]
    ScrewLength {
        /// The joint.
        joint: String,
        /// Which screw.
        index: usize,
        /// How many components it has.
        len: usize,
    },
    /// The driver names an unknown joint.
    #[error("driver names unknown joint `{joint}`")]
    UnknownDriver {
        /// The name given.
        joint: String,
    },
    /// The topology is invalid.
    #[error(transparent)]
    Model(#[from] ModelError),
    /// The screws are invalid.
    #[error(transparent)]
    Velocity(#[from] VelocityError),
}

/// Largest fixture accepted, in bytes (4 MiB; the thesis fixtures are a few KiB).
pub const MAX_FIXTURE_BYTES: usize = 4 << 20;

/// A pitch as written in a fixture: a number, `"inf"`, or absent/null.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum FixturePitch {
    /// A finite pitch.
    Finite(Real),
    /// `"inf"`: a pure translation.
    Infinite,
    /// `null` or absent: not given.
    Unknown,
}

impl<'de> Deserialize<'de> for FixturePitch {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        match Value::deserialize(d)? {
            Value::Null => Ok(FixturePitch::Unknown),
            Value::Number(n) => Ok(FixturePitch::Finite(n.as_f64().unwrap_or(Real::NAN))),
            Value::String(s) if s.eq_ignore_ascii_case("inf") => Ok(FixturePitch::Infinite),
            other => Err(serde::de::Error::custom(format!(
                "pitch must be a number, \"inf\" or null, not {other}"
            ))),
        }
    }
}

fn unknown_pitch() -> FixturePitch {
    FixturePitch::Unknown
}

/// A joint of a fixture.
#[derive(Clone, Debug, Deserialize)]
pub struct FixtureJoint {
    /// Name, e.g. `J12`.
    pub name: String,
    /// R P H C U S.
    #[serde(rename = "type")]
    pub kind: String,
    /// `[a, b]`: the screws give the twist of b relative to a.
    pub links: Vec<Value>,
    /// Pitch (H), 0 (R), "inf" (P) or null (C).
    #[serde(default = "unknown_pitch")]
    pub pitch: FixturePitch,
    /// Unit screws `[w; v_O]` spanning the joint's twist space.
    pub screws: Vec<Vec<Real>>,
}

/// An ISA reported by the thesis.
#[derive(Clone, Debug, Deserialize)]
pub struct Expected {
    /// `[i, k]`: the ISA of link k relative to link i.
    pub pair: Vec<Value>,
    /// primary | secondary | indeterminate.
    #[serde(default)]
    pub class: String,
    /// Unit direction (sign free).
    pub direction: [Real; 3],
    /// A point on the axis (null for a translation).
    #[serde(default)]
    pub point: Option<[Real; 3]>,
    /// The pitch.
    #[serde(default = "unknown_pitch")]
    pub pitch: FixturePitch,
    /// True when the pair is at rest at this instant.
    #[serde(default)]
    pub at_rest: bool,
}

/// The thesis's input.
#[derive(Clone, Debug, Deserialize)]
pub struct Driver {
    /// The driven joint.
    pub joint: String,
    /// Its rate.
    pub rate: Real,
}

/// A twist printed by the thesis.
#[derive(Clone, Debug, Deserialize)]
pub struct ExpectedVelocity {
    /// `[i, k]`: twist of k relative to i.
    pub pair: Vec<Value>,
    /// Angular velocity.
    pub omega: [Real; 3],
    /// Velocity of the point at the origin.
    #[serde(rename = "v_O")]
    pub v_o: [Real; 3],
}

/// A whole fixture file.
#[derive(Clone, Debug, Deserialize)]
pub struct Fixture {
    /// Unique name.
    pub name: String,
    /// planar | spherical | y_u | schoenflies | spatial.
    #[serde(default)]
    pub subalgebra: String,
    /// Degrees of freedom.
    pub mobility: Option<usize>,
    /// Link ids.
    pub links: Vec<Value>,
    /// The ground link (the first link when absent).
    pub ground: Option<Value>,
    /// The joints.
    pub joints: Vec<FixtureJoint>,
    /// The ISAs the thesis reports.
    #[serde(default)]
    pub expected: Vec<Expected>,
    /// The thesis's input.
    pub driver: Option<Driver>,
    /// Twists printed by the thesis at the driver's rate.
    #[serde(default)]
    pub velocities: Vec<ExpectedVelocity>,
    /// Precision of the printed velocities.
    pub tolerance: Option<Real>,
}

/// A link id as text: fixture link 3 is "3".
pub fn link_name(v: &Value, context: &str) -> Result<String, FixtureError> {
    match v {
        Value::Number(n) => Ok(n.to_string()),
        Value::String(s) => Ok(s.clone()),
        other => Err(FixtureError::BadLinkId {
            context: context.to_string(),
            value: other.to_string(),
        }),
    }
}

/// A mechanism frozen at one instant: the model and a workspace holding its joint screws.
#[derive(Clone, Debug)]
pub struct FrozenInstant {
    /// The model.
    pub mechanism: Mechanism,
    /// A workspace whose joint screws are set.
    pub workspace: Workspace,
    /// The input joint (the fixture's driver, else the first joint) and its rate.
    pub driver: Option<(JointId, Real)>,
    /// The mobility the fixture states.
    pub nominal_mobility: Option<usize>,
}

impl Fixture {
    /// Reads and parses a fixture file.
    pub fn load(path: &Path) -> Result<Fixture, FixtureError> {
        use crate::bounded::ReadError;
        let shown = || path.display().to_string();
        let text = crate::bounded::read_text(path, MAX_FIXTURE_BYTES).map_err(|e| match e {
            ReadError::Io(source) => FixtureError::Io {
                path: shown(),
                source,
            },
            ReadError::NotAFile { kind } => FixtureError::NotAFile {
                path: shown(),
                kind,
            },
            ReadError::TooLarge { size, limit } => FixtureError::TooLarge {
                path: shown(),
                size,
                limit,
            },
            ReadError::NotUtf8 => FixtureError::Io {
                path: shown(),
                source: std::io::Error::new(std::io::ErrorKind::InvalidData, "not UTF-8 text"),
            },
        })?;
        Fixture::parse(&text, &path.display().to_string())
    }

    /// Parses fixture JSON; `origin` names the source in errors.
    pub fn parse(text: &str, origin: &str) -> Result<Fixture, FixtureError> {
        if text.len() > MAX_FIXTURE_BYTES {
            return Err(FixtureError::TooLarge {
                path: origin.to_string(),
                size: text.len() as u64,
                limit: MAX_FIXTURE_BYTES,
            });
        }
        serde_json::from_str(text).map_err(|e| FixtureError::Json {
            path: origin.to_string(),
            message: e.to_string(),
        })
    }

    /// Builds the model and sets the joint screws, validating everything.
    pub fn instantiate(&self) -> Result<FrozenInstant, FixtureError> {
        let mut b = MechanismBuilder::new(&self.name);
        for l in &self.links {
            b.link(link_name(l, "links")?);
        }
        if let Some(g) = &self.ground {
            b.ground(link_name(g, "ground")?);
        }
        let mut screws = Vec::with_capacity(self.joints.len());
        for j in &self.joints {
            let kind = match j.kind.as_str() {
                "R" => JointKind::Revolute,
                "P" => JointKind::Prismatic,
                "H" => match j.pitch {
                    FixturePitch::Finite(p) if p.is_finite() => JointKind::Helical { pitch: p },
                    _ => {
                        return Err(FixtureError::BadPitch {
                            joint: j.name.clone(),
                        })
                    }
                },
                "C" => JointKind::Cylindrical,
                "U" => JointKind::Universal,
                "S" => JointKind::Spherical,
                other => {
                    return Err(FixtureError::UnknownJointType {
                        joint: j.name.clone(),
                        kind: other.to_string(),
                    })
                }
            };
            if j.links.len() != 2 {
                return Err(FixtureError::JointLinkCount {
                    joint: j.name.clone(),
                    count: j.links.len(),
                });
            }
            let ctx = format!("joint `{}`", j.name);
            b.joint(
                &j.name,
                kind,
                link_name(&j.links[0], &ctx)?,
                link_name(&j.links[1], &ctx)?,
            );
            let mut ts = Vec::with_capacity(j.screws.len());
            for (i, s) in j.screws.iter().enumerate() {
                let a: [Real; 6] =
                    s.as_slice()
                        .try_into()
                        .map_err(|_| FixtureError::ScrewLength {
                            joint: j.name.clone(),
                            index: i,
                            len: s.len(),
                        })?;
                ts.push(Twist::from_array(a));
            }
            screws.push(ts);
        }
        let mechanism = b.build()?;
        let mut workspace = Workspace::new(&mechanism);
        for (j, ts) in screws.iter().enumerate() {
            workspace
                .set_joint_screws(&mechanism, JointId(j), ts)
                .map_err(VelocityError::from)?;
        }
        let driver = match &self.driver {
            Some(d) => Some((
                mechanism
                    .joint_id(&d.joint)
                    .ok_or_else(|| FixtureError::UnknownDriver {
                        joint: d.joint.clone(),
                    })?,
                d.rate,
            )),
            None => (!mechanism.joints().is_empty()).then_some((JointId(0), 1.0)),
        };
        Ok(FrozenInstant {
            mechanism,
            workspace,
            driver,
            nominal_mobility: self.mobility,
        })
    }
}

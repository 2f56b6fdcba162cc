//! The node's parameters, each declared once in [`SPECS`]: name, type and default,
//! range, whether it can be set while the node runs, and a one-line description.
//!
//! Everything else is derived from the table: the defaults
//! ([`super::params::defaults`]), the checks of a value at start-up and on a set
//! ([`Spec::check`], [`checked`]: type, then range, with the same messages either
//! way), the descriptors `describe_parameters` returns ([`Spec::constraints`],
//! [`Spec::integer_range`], ...: see [`super::param_services`]) and the parameter list
//! of `--help` ([`super::args::USAGE`]). [`super::params::NodeParams::from_params`]
//! reads the checked values by the table's names (a test asserts that it reads every
//! one), and a test checks config/axode.yaml against the table.
//!
//! What the table does not check is the syntax of `pairs` (checked as it is parsed, by
//! `from_params`) and what only the running model can tell (links, the URDF: see
//! [`super::param_services::Apply`]).

use super::params::{ParamValue, Params};
use super::sched::{MAX_CPUS, MAX_PRIORITY};

/// A parameter's type, with its default value.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Kind {
    /// A bool.
    Bool(bool),
    /// A double (an integer is taken and stored as a double, as on the command line).
    Double(f64),
    /// An integer.
    Integer(i64),
    /// A list of integers (`[]`, which YAML does not type, is an empty one).
    IntegerList(&'static [i64]),
    /// A string.
    String(&'static str),
    /// A string or a string array (`pairs`, `logger.formats`): dynamically typed.
    StringOrList(&'static str),
}

impl Kind {
    /// The default value.
    pub fn default_value(self) -> ParamValue {
        match self {
            Kind::Bool(b) => ParamValue::Bool(b),
            Kind::Double(d) => ParamValue::Double(d),
            Kind::Integer(i) => ParamValue::Integer(i),
            Kind::IntegerList(v) => ParamValue::IntegerArray(v.to_vec()),
            Kind::String(s) | Kind::StringOrList(s) => ParamValue::String(s.to_string()),
        }
    }

    /// `bool`, `double`, `integer`, `integer array`, `string`, `string or string array`.
    pub fn type_name(self) -> &'static str {
        match self {
            Kind::Bool(_) => "bool",
            Kind::Double(_) => "double",
            Kind::Integer(_) => "integer",
            Kind::IntegerList(_) => "integer array",
            Kind::String(_) => "string",
            Kind::StringOrList(_) => "string or string array",
        }
    }

    /// `a bool`, `a double`, ..., `a string or a string array` (for messages).
    pub fn a_type(self) -> &'static str {
        match self {
            Kind::Bool(_) => "a bool",
            Kind::Double(_) => "a double",
            Kind::Integer(_) => "an integer",
            Kind::IntegerList(_) => "an integer array",
            Kind::String(_) => "a string",
            Kind::StringOrList(_) => "a string or a string array",
        }
    }

    /// `v` as a value of this kind (an integer for a double becomes a double; `[]`, which
    /// YAML does not type, becomes an empty array of the kind's type); `None` if it is
    /// not one.
    pub fn coerce(self, v: ParamValue) -> Option<ParamValue> {
        match (self, v) {
            (Kind::Bool(_), v @ ParamValue::Bool(_)) => Some(v),
            (Kind::Double(_), v @ ParamValue::Double(_)) => Some(v),
            (Kind::Double(_), ParamValue::Integer(i)) => Some(ParamValue::Double(i as f64)),
            (Kind::Integer(_), v @ ParamValue::Integer(_)) => Some(v),
            (Kind::IntegerList(_), v @ ParamValue::IntegerArray(_)) => Some(v),
            (Kind::IntegerList(_), ParamValue::BoolArray(a)) if a.is_empty() => {
                Some(ParamValue::IntegerArray(Vec::new()))
            }
            (Kind::String(_), v @ ParamValue::String(_)) => Some(v),
            (Kind::StringOrList(_), v @ (ParamValue::String(_) | ParamValue::StringArray(_))) => {
                Some(v)
            }
            (Kind::StringOrList(_), ParamValue::BoolArray(a)) if a.is_empty() => {
                Some(ParamValue::StringArray(Vec::new()))
            }
            _ => None,
        }
    }
}

/// The values a parameter takes beyond its type.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Range {
    /// Any value of the type.
    Any,
    /// A finite number.
    Finite,
    /// A finite number >= 0.
    NonNegative,
    /// A finite number in `[min, max]`.
    Closed(f64, f64),
    /// A finite number in `(min, max]`.
    OpenClosed(f64, f64),
    /// An integer in `min..=max` (the descriptor's `integer_range`).
    IntegerIn {
        /// Smallest value.
        min: i64,
        /// Largest value.
        max: i64,
    },
    /// Integers, each in `min..=max` (the descriptor's `integer_range`, which ROS 2
    /// applies to each element of an integer array).
    EachIntegerIn {
        /// Smallest element.
        min: i64,
        /// Largest element.
        max: i64,
        /// What they are, for the message (`CPU numbers`).
        what: &'static str,
    },
    /// One of `names` (or of `aliases`, accepted but not advertised).
    OneOf {
        /// The values.
        names: &'static [&'static str],
        /// Other spellings.
        aliases: &'static [&'static str],
    },
    /// A list (or a comma-separated string) of `names`, any number of them.
    EachOf {
        /// What one is, for the message (`format`).
        what: &'static str,
        /// The values.
        names: &'static [&'static str],
    },
}

/// One declared parameter.
#[derive(Clone, Copy, Debug)]
pub struct Spec {
    /// Full dotted name.
    pub name: &'static str,
    /// Type and default.
    pub kind: Kind,
    /// Values beyond the type.
    pub range: Range,
    /// Settable while the node runs (takes effect at once); else read-only.
    pub runtime: bool,
    /// One line for `ros2 param describe` and `--help`.
    pub description: &'static str,
    /// The constraints in words when the range does not say them all (a link of the
    /// URDF, ...); empty = the range's own words. See [`Spec::constraints`].
    pub note: &'static str,
}

/// Settable while the node runs.
const SETTABLE: bool = true;
/// Read at start-up only.
const READ_ONLY: bool = false;

const fn spec(
    name: &'static str,
    kind: Kind,
    range: Range,
    runtime: bool,
    description: &'static str,
) -> Spec {
    Spec {
        name,
        kind,
        range,
        runtime,
        description,
        note: "",
    }
}

impl Spec {
    /// With the constraints in these words (instead of the range's).
    const fn note(self, note: &'static str) -> Spec {
        Spec { note, ..self }
    }
}

/// Every parameter of the node.
#[rustfmt::skip]
pub const SPECS: &[Spec] = &[
    spec("robot_description", Kind::String(""), Range::Any, SETTABLE,
        "URDF text; takes precedence over urdf_path; setting it reloads the model"),
    spec("urdf_path", Kind::String(""), Range::Any, SETTABLE,
        "URDF file, used when robot_description is empty; setting it reloads the model"),
    spec("robot_description_topic", Kind::String("/robot_description"), Range::Any, READ_ONLY,
        "std_msgs/String topic of the URDF (reliable, transient local); empty = not subscribed"),
    spec("base_frame", Kind::String(""), Range::Any, SETTABLE,
        "frame of everything published (a URDF link); empty = the URDF's root link")
        .note("a link of the URDF"),
    spec("pairs", Kind::StringOrList("all"), Range::Any, SETTABLE,
        "pairs published: all, ground, or a list of link_a/link_b (motion of b relative to a)")
        .note("all | ground | [a/b, ...] of links of the URDF"),
    spec("tolerance.closure", Kind::Double(1e-5), Range::OpenClosed(0.0, 0.1), SETTABLE,
        "loop closure: largest gap accepted, relative to the mechanism's size (CAD-rounded loops close to their least-squares minimum)"),
    spec("tolerance.rank", Kind::Double(1e-5), Range::OpenClosed(0.0, 0.1), SETTABLE,
        "rank of the constraints: pivots at most this, relative to the largest, count as zero"),
    spec("tolerance.warn", Kind::Double(1e-3), Range::OpenClosed(0.0, 1.0), SETTABLE,
        "over-given joints farther than this from the closure (rad, lengths / size) are projected with a warning"),
    spec("tolerance.refuse", Kind::Double(5e-2), Range::OpenClosed(0.0, 1.0), SETTABLE,
        "over-given joints farther than this from the closure refuse the JointState"),
    spec("max_rate", Kind::Double(100.0), Range::NonNegative, SETTABLE,
        "highest update rate in Hz (bursts are coalesced); 0 = every message"),
    spec("joint_states_qos", Kind::String("sensor_data"),
        Range::OneOf { names: &["sensor_data", "reliable"], aliases: &["best_effort"] }, READ_ONLY,
        "QoS of the joint_states subscription"),
    spec("thread_priority", Kind::Integer(0),
        Range::IntegerIn { min: 0, max: MAX_PRIORITY as i64 }, READ_ONLY,
        "SCHED_FIFO priority of the node's threads, as chrt -f (needs CAP_SYS_NICE or an rtprio limit); 0 = normal scheduling"),
    spec("cpu_affinity", Kind::IntegerList(&[]),
        Range::EachIntegerIn { min: 0, max: MAX_CPUS as i64 - 1, what: "CPU numbers" }, READ_ONLY,
        "CPUs the node's threads run on, as taskset -c (e.g. [1]); [] = every CPU")
        .note("CPU numbers of this machine"),
    spec("keep_warm_rate", Kind::Double(0.0), Range::Closed(0.0, 10_000.0), READ_ONLY,
        "while no joint state arrives, re-run the analysis of the last instant this often (Hz, nothing published) so that it stays in the CPU's caches; 0 = never"),
    spec("max_twist_topics", Kind::Integer(200), Range::IntegerIn { min: 0, max: 1_000_000 }, READ_ONLY,
        "most ~/twist/<a>/<b> topics (a DDS writer each), the pairs with the base frame first; 0 = one per selected pair (a 200-link model has 19,900); the axis array has every pair"),
    spec("use_sim_time", Kind::Bool(false), Range::Any, SETTABLE,
        "ROS time from /clock (rosgraph_msgs/Clock) instead of the system clock, as rclcpp: stamps the demo's joint states, the parameter events and marker deletions; the outputs carry their input's stamp either way"),
    spec("marker.axis_length", Kind::Double(0.0), Range::NonNegative, SETTABLE,
        "length of each drawn axis segment in m; 0 = twice the mechanism's size"),
    spec("marker.line_width", Kind::Double(0.0), Range::NonNegative, SETTABLE,
        "marker line width in m; 0 = 1% of the mechanism's size"),
    spec("marker.color_by_pitch", Kind::Bool(true), Range::Any, SETTABLE,
        "colour the axes by pitch (blue 0, red positive, green negative), else one colour"),
    spec("marker.labels", Kind::Bool(true), Range::Any, SETTABLE,
        "text labels with the pair and the pitch"),
    spec("marker.instant_centres", Kind::Bool(true), Range::Any, SETTABLE,
        "spheres at the instant centres of planar mechanisms"),
    spec("marker.max_pairs", Kind::Integer(200), Range::IntegerIn { min: 0, max: 1_000_000 }, SETTABLE,
        "most pairs drawn, those with the base frame first (a 200-link model has 19,900 pairs, more than rviz draws at a useful rate); 0 = every selected pair; the axis array always has every pair"),
    spec("axodes.window", Kind::Double(0.0), Range::Closed(0.0, 3600.0), SETTABLE,
        "~/axodes: the fixed axode of each drawn pair (the surface its ISA sweeps in link a's frame) over the last this many seconds of input stamps, as TRIANGLE_LIST markers; 0 = off"),
    spec("axodes.samples", Kind::Integer(200), Range::IntegerIn { min: 2, max: 100_000 }, SETTABLE,
        "~/axodes: most ISA lines kept per pair (the newest)"),
    spec("demo.rate", Kind::Double(50.0), Range::OpenClosed(0.0, 10_000.0), READ_ONLY,
        "--demo: rate of the published joint states in Hz"),
    spec("demo.speed", Kind::Double(1.0), Range::Finite, READ_ONLY,
        "--demo: speed of the driven joint (rad/s or m/s)"),
    spec("demo.joint", Kind::String(""), Range::Any, READ_ONLY,
        "--demo: the driven joint; empty = the first actuated joint"),
    spec("logger_config", Kind::String(""), Range::Any, READ_ONLY,
        "file with the ipc: and logger: sections (config/logger.yaml format); empty = built-in defaults"),
    spec("ipc.enabled", Kind::Bool(true), Range::Any, READ_ONLY,
        "publish one AxisFrame per update on the iceoryx2 service"),
    spec("ipc.service_name", Kind::String(""), Range::Any, READ_ONLY,
        "iceoryx2 service name; empty = the logger_config file's"),
    spec("ipc.root_path", Kind::String(""), Range::Any, READ_ONLY,
        "iceoryx2 root path; empty = the logger_config file's"),
    spec("ipc.prefix", Kind::String(""), Range::Any, READ_ONLY,
        "prefix of the shared-memory objects; empty = the logger_config file's"),
    spec("logger.enabled", Kind::Bool(false), Range::Any, READ_ONLY,
        "run the built-in logger on a thread of the node"),
    spec("logger.output_dir", Kind::String(""), Range::Any, READ_ONLY,
        "built-in logger output directory; empty = the logger_config file's"),
    spec("logger.formats", Kind::StringOrList(""),
        Range::EachOf { what: "format", names: &["rosbag2", "mcap", "csv"] }, READ_ONLY,
        "built-in logger formats; empty = the logger_config file's"),
];

/// A value refused by the table: not of the parameter's type, or out of its range (the
/// same messages at start-up and on a set).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ParamError {
    /// Not of the parameter's type.
    #[error("parameter `{name}` must be {expected}, not {}", article(.got))]
    WrongType {
        /// The parameter.
        name: String,
        /// Its type with an article (`a double`: [`Kind::a_type`]).
        expected: &'static str,
        /// The type of the value (a [`ParamValue::type_name`], or `byte array`).
        got: String,
    },
    /// Not finite ([`Range::Finite`]).
    #[error("parameter `{name}` must be finite")]
    NotFinite {
        /// The parameter.
        name: String,
    },
    /// Negative or not finite ([`Range::NonNegative`]).
    #[error("parameter `{name}` must be >= 0, not {value}")]
    Negative {
        /// The parameter.
        name: String,
        /// The value.
        value: f64,
    },
    /// Outside `[min, max]` ([`Range::Closed`]).
    #[error("parameter `{name}` must be in [{min}, {max}], not {value}")]
    NotInClosed {
        /// The parameter.
        name: String,
        /// Smallest value.
        min: f64,
        /// Largest value.
        max: f64,
        /// The value.
        value: f64,
    },
    /// Outside `(min, max]` ([`Range::OpenClosed`]).
    #[error("parameter `{name}` must be in ({min}, {max}], not {value}")]
    NotInOpenClosed {
        /// The parameter.
        name: String,
        /// The bound above which values start.
        min: f64,
        /// Largest value.
        max: f64,
        /// The value.
        value: f64,
    },
    /// An integer outside `min..=max` ([`Range::IntegerIn`]).
    #[error("parameter `{name}` must be in {min}..={max}, not {value}")]
    IntegerNotIn {
        /// The parameter.
        name: String,
        /// Smallest value.
        min: i64,
        /// Largest value.
        max: i64,
        /// The value.
        value: i64,
    },
    /// An element outside `min..end` ([`Range::EachIntegerIn`]).
    #[error("parameter `{name}` must list {what} in {min}..{end}, not {value}")]
    ElementNotIn {
        /// The parameter.
        name: String,
        /// What the elements are (`CPU numbers`).
        what: &'static str,
        /// Smallest element.
        min: i64,
        /// One past the largest element.
        end: i64,
        /// The first element out of range.
        value: i64,
    },
    /// None of the choices ([`Range::OneOf`]).
    #[error("parameter `{name}` must be {}, not `{value}`", or_list(.choices))]
    NotOneOf {
        /// The parameter.
        name: String,
        /// The advertised choices.
        choices: &'static [&'static str],
        /// The value.
        value: String,
    },
    /// An item that is none of the names ([`Range::EachOf`]).
    #[error("parameter `{name}`: unknown {what} `{item}` ({})", .known.join(", "))]
    UnknownItem {
        /// The parameter.
        name: String,
        /// What an item is (`format`).
        what: &'static str,
        /// The first unknown item.
        item: String,
        /// The known names.
        known: &'static [&'static str],
    },
    /// Not set at all.
    #[error("parameter `{name}` is missing")]
    Missing {
        /// The parameter.
        name: String,
    },
}

/// The spec of a declared parameter.
pub fn spec_of(name: &str) -> Option<&'static Spec> {
    SPECS.iter().find(|s| s.name == name)
}

/// `a string`, `an integer`.
pub fn article(type_name: &str) -> String {
    if type_name.starts_with(['a', 'e', 'i', 'o', 'u']) {
        format!("an {type_name}")
    } else {
        format!("a {type_name}")
    }
}

/// `a or b`, `a, b or c`.
fn or_list(names: &[&str]) -> String {
    match names.split_last() {
        Some((last, rest)) if !rest.is_empty() => format!("{} or {last}", rest.join(", ")),
        _ => names.join(""),
    }
}

/// The items of a list parameter: a string array's elements (trimmed), or a
/// comma-separated string's non-empty items (`"mcap, csv"`).
pub fn items(v: &ParamValue) -> Vec<String> {
    match v {
        ParamValue::String(s) => s
            .split(',')
            .map(str::trim)
            .filter(|x| !x.is_empty())
            .map(str::to_string)
            .collect(),
        ParamValue::StringArray(v) => v.iter().map(|x| x.trim().to_string()).collect(),
        _ => Vec::new(),
    }
}

impl Spec {
    /// The default value.
    pub fn default_value(&self) -> ParamValue {
        self.kind.default_value()
    }

    /// `parameter `name` must be a double, not a string`: a value of type `got` (a
    /// [`ParamValue::type_name`], or `byte array`) is not one of this parameter.
    pub fn type_error(&self, got: &str) -> ParamError {
        ParamError::WrongType {
            name: self.name.to_string(),
            expected: self.kind.a_type(),
            got: got.to_string(),
        }
    }

    /// The descriptor's `additional_constraints`: the note, else the range in words.
    pub fn constraints(&self) -> String {
        if !self.note.is_empty() {
            return self.note.to_string();
        }
        match self.range {
            Range::Any => String::new(),
            Range::Finite => "finite".into(),
            Range::NonNegative => ">= 0".into(),
            Range::Closed(a, b) => format!("[{a}, {b}]"),
            Range::OpenClosed(a, b) => format!("({a}, {b}]"),
            Range::IntegerIn { min, max } | Range::EachIntegerIn { min, max, .. } => {
                format!("{min}..{max}")
            }
            Range::OneOf { names, .. } => names.join(" | "),
            Range::EachOf { names, .. } => names.join(", "),
        }
    }

    /// The descriptor's `integer_range` (`from_value`, `to_value`; step 1).
    pub fn integer_range(&self) -> Option<(i64, i64)> {
        match self.range {
            Range::IntegerIn { min, max } | Range::EachIntegerIn { min, max, .. } => {
                Some((min, max))
            }
            _ => None,
        }
    }

    /// The descriptor's `dynamic_typing`: a string or a string array.
    pub fn dynamic_typing(&self) -> bool {
        matches!(self.kind, Kind::StringOrList(_))
    }

    /// Is `v` (of this parameter's type) in the range? `Err` with the reason.
    fn check_range(&self, v: &ParamValue) -> Result<(), ParamError> {
        let name = || self.name.to_string();
        let number = match v {
            ParamValue::Double(d) => Some(*d),
            _ => None,
        };
        match (self.range, number) {
            (Range::Finite, Some(x)) if !x.is_finite() => {
                Err(ParamError::NotFinite { name: name() })
            }
            (Range::NonNegative, Some(x)) if !(x.is_finite() && x >= 0.0) => {
                Err(ParamError::Negative {
                    name: name(),
                    value: x,
                })
            }
            (Range::Closed(a, b), Some(x)) if !(x.is_finite() && a <= x && x <= b) => {
                Err(ParamError::NotInClosed {
                    name: name(),
                    min: a,
                    max: b,
                    value: x,
                })
            }
            (Range::OpenClosed(a, b), Some(x)) if !(x.is_finite() && a < x && x <= b) => {
                Err(ParamError::NotInOpenClosed {
                    name: name(),
                    min: a,
                    max: b,
                    value: x,
                })
            }
            (Range::IntegerIn { min, max }, _) => match v {
                ParamValue::Integer(i) if !(min..=max).contains(i) => {
                    Err(ParamError::IntegerNotIn {
                        name: name(),
                        min,
                        max,
                        value: *i,
                    })
                }
                _ => Ok(()),
            },
            (Range::EachIntegerIn { min, max, what }, _) => match v {
                ParamValue::IntegerArray(a) => match a.iter().find(|i| !(min..=max).contains(*i)) {
                    Some(i) => Err(ParamError::ElementNotIn {
                        name: name(),
                        what,
                        min,
                        end: max + 1,
                        value: *i,
                    }),
                    None => Ok(()),
                },
                _ => Ok(()),
            },
            (Range::OneOf { names, aliases }, _) => match v {
                ParamValue::String(s)
                    if !names.contains(&s.as_str()) && !aliases.contains(&s.as_str()) =>
                {
                    Err(ParamError::NotOneOf {
                        name: name(),
                        choices: names,
                        value: s.clone(),
                    })
                }
                _ => Ok(()),
            },
            (Range::EachOf { what, names }, _) => {
                match items(v).into_iter().find(|x| !names.contains(&x.as_str())) {
                    Some(x) => Err(ParamError::UnknownItem {
                        name: name(),
                        what,
                        item: x,
                        known: names,
                    }),
                    None => Ok(()),
                }
            }
            _ => Ok(()),
        }
    }

    /// `v` checked against this parameter's type and range, and typed as it is stored
    /// (see [`Kind::coerce`]); `Err` with the reason, the same at start-up and on a set.
    pub fn check(&self, v: &ParamValue) -> Result<ParamValue, ParamError> {
        let typed = self
            .kind
            .coerce(v.clone())
            .ok_or_else(|| self.type_error(v.type_name()))?;
        self.check_range(&typed)?;
        Ok(typed)
    }
}

/// The declared parameters of `p` (others are left out), each checked and typed as
/// [`Spec::check`] does, in the table's order; `Err` for the first one missing or wrong.
pub fn checked(p: &Params) -> Result<Params, ParamError> {
    let mut out = Params::default();
    for s in SPECS {
        let v = p.get(s.name).ok_or_else(|| ParamError::Missing {
            name: s.name.to_string(),
        })?;
        out.set(s.name, s.check(v)?);
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::defaults;

    #[test]
    fn names_are_unique_and_every_default_is_valid() {
        for (i, s) in SPECS.iter().enumerate() {
            assert!(
                SPECS[..i].iter().all(|t| t.name != s.name),
                "{} twice",
                s.name
            );
            assert!(!s.description.is_empty(), "{}", s.name);
            assert_eq!(
                s.check(&s.default_value()),
                Ok(s.default_value()),
                "{}",
                s.name
            );
        }
        assert_eq!(checked(&defaults()), Ok(defaults()));
    }

    /// Each range goes with the type it is written for (else it would check nothing).
    #[test]
    fn ranges_fit_their_kinds() {
        for s in SPECS {
            let fits = match s.range {
                Range::Any => true,
                Range::Finite | Range::NonNegative | Range::Closed(..) | Range::OpenClosed(..) => {
                    matches!(s.kind, Kind::Double(_))
                }
                Range::IntegerIn { .. } => matches!(s.kind, Kind::Integer(_)),
                Range::EachIntegerIn { .. } => matches!(s.kind, Kind::IntegerList(_)),
                Range::OneOf { .. } => matches!(s.kind, Kind::String(_)),
                Range::EachOf { .. } => matches!(s.kind, Kind::StringOrList(_)),
            };
            assert!(fits, "{}: {:?} for {:?}", s.name, s.range, s.kind);
        }
    }

    #[test]
    fn ranges_in_words_and_refusals() {
        let c = |n: &str| spec_of(n).unwrap().constraints();
        assert_eq!(c("max_rate"), ">= 0");
        assert_eq!(c("keep_warm_rate"), "[0, 10000]");
        assert_eq!(c("demo.rate"), "(0, 10000]");
        assert_eq!(c("demo.speed"), "finite");
        assert_eq!(c("thread_priority"), "0..99");
        assert_eq!(c("cpu_affinity"), "CPU numbers of this machine");
        assert_eq!(c("joint_states_qos"), "sensor_data | reliable");
        assert_eq!(c("logger.formats"), "rosbag2, mcap, csv");
        assert_eq!(c("urdf_path"), "");
        let e = |n: &str, v: ParamValue| spec_of(n).unwrap().check(&v).unwrap_err().to_string();
        use ParamValue as V;
        for (got, want) in [
            (
                e("max_rate", V::Double(-1.0)),
                "parameter `max_rate` must be >= 0, not -1",
            ),
            (
                e("max_rate", V::Double(f64::NAN)),
                "parameter `max_rate` must be >= 0, not NaN",
            ),
            (
                e("max_rate", V::String("x".into())),
                "parameter `max_rate` must be a double, not a string",
            ),
            (
                e("keep_warm_rate", V::Double(1e5)),
                "parameter `keep_warm_rate` must be in [0, 10000], not 100000",
            ),
            (
                e("demo.rate", V::Integer(0)),
                "parameter `demo.rate` must be in (0, 10000], not 0",
            ),
            (
                e("demo.speed", V::Double(f64::INFINITY)),
                "parameter `demo.speed` must be finite",
            ),
            (
                e("thread_priority", V::Integer(100)),
                "parameter `thread_priority` must be in 0..=99, not 100",
            ),
            (
                e("thread_priority", V::Double(1.0)),
                "parameter `thread_priority` must be an integer, not a double",
            ),
            (
                e("cpu_affinity", V::IntegerArray(vec![0, 1024])),
                "parameter `cpu_affinity` must list CPU numbers in 0..1024, not 1024",
            ),
            (
                e("cpu_affinity", V::Integer(1)),
                "parameter `cpu_affinity` must be an integer array, not an integer",
            ),
            (
                e("joint_states_qos", V::String("fast".into())),
                "parameter `joint_states_qos` must be sensor_data or reliable, not `fast`",
            ),
            (
                e("logger.formats", V::String("mcap, bag".into())),
                "parameter `logger.formats`: unknown format `bag` (rosbag2, mcap, csv)",
            ),
            (
                e("pairs", V::Integer(3)),
                "parameter `pairs` must be a string or a string array, not an integer",
            ),
            (
                e("marker.labels", V::Integer(1)),
                "parameter `marker.labels` must be a bool, not an integer",
            ),
        ] {
            assert_eq!(got, want);
        }
        let ok = |n: &str, v: ParamValue| spec_of(n).unwrap().check(&v).unwrap();
        assert_eq!(ok("max_rate", V::Integer(3)), V::Double(3.0));
        assert_eq!(
            ok("joint_states_qos", V::String("best_effort".into())),
            V::String("best_effort".into())
        );
        assert_eq!(
            ok("cpu_affinity", V::BoolArray(vec![])),
            V::IntegerArray(vec![])
        );
        assert_eq!(
            ok("logger.formats", V::BoolArray(vec![])),
            V::StringArray(vec![])
        );
    }

    /// config/axode.yaml, the documented params file, against the table: every
    /// parameter in it is one of the table, with its default (of the table's type, as
    /// written: `100.0` for a double); every parameter of the table is in it, except
    /// that an empty list (which a ROS 2 params file cannot type) is left out and shown
    /// as a commented-out example such as `# cpu_affinity: [1]`, which must be valid.
    #[test]
    fn config_file_holds_every_parameter_with_its_default() {
        let text = std::fs::read_to_string(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../config/axode.yaml"
        ))
        .unwrap();
        let mut file = Params::default();
        file.merge_params_file(&text, "/axode").unwrap();
        for (name, v) in file.iter() {
            let Some(s) = spec_of(name) else {
                panic!("config/axode.yaml: `{name}` is not a parameter of the table")
            };
            assert_eq!(
                s.kind.coerce(v.clone()).as_ref(),
                Some(v),
                "config/axode.yaml: `{name}` is {}, not {}",
                article(v.type_name()),
                s.kind.a_type()
            );
            assert_eq!(
                v,
                &s.default_value(),
                "config/axode.yaml: `{name}` is not the default"
            );
        }
        for s in SPECS.iter().filter(|s| file.get(s.name).is_none()) {
            assert!(
                matches!(s.kind, Kind::IntegerList(d) if d.is_empty()),
                "config/axode.yaml lacks `{}`",
                s.name
            );
            let leaf = s.name.rsplit('.').next().unwrap();
            let example = text
                .lines()
                .find_map(|l| {
                    let l = l.trim().strip_prefix('#')?.trim();
                    l.strip_prefix(leaf)?.strip_prefix(':')
                })
                .unwrap_or_else(|| panic!("config/axode.yaml lacks `{}` and its example", s.name));
            let v = ParamValue::parse_cli(example.trim());
            assert!(
                s.check(&v).is_ok(),
                "config/axode.yaml: example {}: {example}: {:?}",
                s.name,
                s.check(&v)
            );
        }
    }
}

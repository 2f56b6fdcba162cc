//! ROS 2 parameters: values as rcl types them, the params-file YAML format
//! (`node_name: {ros__parameters: {...}}`, nested keys joined with `.`, wildcards `/**`
//! and `*`), and the node's typed settings ([`NodeParams`]) read from them. The names,
//! types, defaults and ranges are those of the table in [`super::param_table`].

use super::param_table::{self, spec_of, ParamError, SPECS};
use serde_yaml::Value;
use std::cell::RefCell;
use std::collections::BTreeMap;

/// A parameter value, typed as rcl types YAML scalars and lists.
#[derive(Clone, Debug, PartialEq)]
pub enum ParamValue {
    /// `true` / `false`.
    Bool(bool),
    /// An integer.
    Integer(i64),
    /// A float.
    Double(f64),
    /// A string.
    String(String),
    /// A list of booleans.
    BoolArray(Vec<bool>),
    /// A list of integers.
    IntegerArray(Vec<i64>),
    /// A list of floats (integers in a float list are promoted).
    DoubleArray(Vec<f64>),
    /// A list of strings.
    StringArray(Vec<String>),
}

impl ParamValue {
    /// A `-p name:=value` value: parsed as YAML like rcl does (`1` integer, `1.0`
    /// double, `[a, b]` string array, `true` bool); anything else is a string.
    pub fn parse_cli(text: &str) -> ParamValue {
        match serde_yaml::from_str::<Value>(text) {
            Ok(v) => Self::from_yaml(&v).unwrap_or_else(|| ParamValue::String(text.to_string())),
            Err(_) => ParamValue::String(text.to_string()),
        }
    }

    /// From a YAML value; `None` for maps, nulls and mixed lists.
    pub fn from_yaml(v: &Value) -> Option<ParamValue> {
        Some(match v {
            Value::Bool(b) => ParamValue::Bool(*b),
            Value::Number(n) => match n.as_i64() {
                Some(i) => ParamValue::Integer(i),
                None => ParamValue::Double(n.as_f64()?),
            },
            Value::String(s) => ParamValue::String(s.clone()),
            Value::Sequence(items) => {
                if items.iter().all(Value::is_bool) {
                    ParamValue::BoolArray(items.iter().filter_map(Value::as_bool).collect())
                } else if items.iter().all(|i| i.as_i64().is_some()) && !items.is_empty() {
                    ParamValue::IntegerArray(items.iter().filter_map(Value::as_i64).collect())
                } else if items.iter().all(Value::is_number) && !items.is_empty() {
                    ParamValue::DoubleArray(items.iter().filter_map(Value::as_f64).collect())
                } else if items.iter().all(|i| i.is_string()) {
                    ParamValue::StringArray(
                        items
                            .iter()
                            .filter_map(|i| i.as_str().map(str::to_string))
                            .collect(),
                    )
                } else {
                    return None;
                }
            }
            Value::Tagged(t) => return Self::from_yaml(&t.value),
            Value::Null | Value::Mapping(_) => return None,
        })
    }

    /// `bool`, `integer`, `double`, `string`, `string array`, ...
    pub fn type_name(&self) -> &'static str {
        match self {
            ParamValue::Bool(_) => "bool",
            ParamValue::Integer(_) => "integer",
            ParamValue::Double(_) => "double",
            ParamValue::String(_) => "string",
            ParamValue::BoolArray(_) => "bool array",
            ParamValue::IntegerArray(_) => "integer array",
            ParamValue::DoubleArray(_) => "double array",
            ParamValue::StringArray(_) => "string array",
        }
    }
}

/// Errors of a ROS 2 params file.
#[derive(Debug, thiserror::Error)]
pub enum ParamsFileError {
    /// Not YAML.
    #[error("bad YAML: {source}")]
    Yaml {
        /// The parser's error.
        source: serde_yaml::Error,
    },
    /// The document is not a map.
    #[error("a params file is a map of node names")]
    NotAMap,
    /// A key of the document is not a string.
    #[error("node names must be strings")]
    NodeNameNotString,
    /// A matching node key without `ros__parameters`.
    #[error("`{key}` has no ros__parameters")]
    NoRosParameters {
        /// The node key.
        key: String,
    },
    /// A value that is no parameter value (a null, a mixed list, ...).
    #[error("parameter `{name}`: unsupported value {value:?}")]
    Unsupported {
        /// The parameter.
        name: String,
        /// The YAML value.
        value: Value,
    },
}

/// Errors reading the node's settings from the parameters.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SettingsError {
    /// A value the table refuses.
    #[error(transparent)]
    Param(#[from] ParamError),
    /// A name read that the table does not declare (a bug of the reader).
    #[error("parameter `{name}` is not in the parameter table")]
    NotInTable {
        /// The parameter.
        name: String,
    },
    /// A `pairs` item without a `/`.
    #[error("pair `{pair}` is not `link_a/link_b`")]
    PairSyntax {
        /// The item.
        pair: String,
    },
    /// A `pairs` item that is not two distinct, non-empty links.
    #[error("pair `{pair}` is not `link_a/link_b` of two links")]
    PairLinks {
        /// The item.
        pair: String,
    },
    /// A value the table admits that the reader does not know (a bug of the reader).
    #[error("parameter `{name}`: `{value}` is in the table but not handled")]
    Unhandled {
        /// The parameter.
        name: &'static str,
        /// The value.
        value: String,
    },
    /// A checked integer that does not fit its field (a bug of the table's range).
    #[error("parameter `{name}`: {source}")]
    DoesNotFit {
        /// The parameter.
        name: &'static str,
        /// The conversion's error.
        source: std::num::TryFromIntError,
    },
}

/// A set of parameters by full dotted name.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Params {
    values: BTreeMap<String, ParamValue>,
}

/// Does a params-file node key (`axode`, `/axode`, `/ns/axode`, `/**`, `/**/axode`,
/// `/ns/*`) name the node `fq` (`/ns/axode`)?
pub fn node_key_matches(key: &str, fq: &str) -> bool {
    let key = key.trim();
    let pat: Vec<&str> = key.trim_start_matches('/').split('/').collect();
    let name: Vec<&str> = fq.trim_start_matches('/').split('/').collect();
    if !key.starts_with('/') && pat.len() == 1 && pat[0] != "**" {
        // A bare node name matches the node in any namespace (rcl: relative key).
        return name.last() == Some(&pat[0]) || pat[0] == "*";
    }
    fn m(p: &[&str], n: &[&str]) -> bool {
        match (p.first(), n.first()) {
            (None, None) => true,
            (Some(&"**"), _) => (0..=n.len()).any(|k| m(&p[1..], &n[k..])),
            (Some(&"*"), Some(_)) => m(&p[1..], &n[1..]),
            (Some(a), Some(b)) if a == b => m(&p[1..], &n[1..]),
            _ => false,
        }
    }
    m(&pat, &name)
}

fn flatten(prefix: &str, v: &Value, out: &mut Vec<(String, Value)>) {
    match v {
        Value::Mapping(map) => {
            for (k, v) in map {
                let k = match k {
                    Value::String(s) => s.clone(),
                    other => serde_yaml::to_string(other)
                        .unwrap_or_default()
                        .trim()
                        .to_string(),
                };
                let key = if prefix.is_empty() {
                    k
                } else {
                    format!("{prefix}.{k}")
                };
                flatten(&key, v, out);
            }
        }
        other => out.push((prefix.to_string(), other.clone())),
    }
}

impl Params {
    /// Sets one parameter.
    pub fn set(&mut self, name: &str, v: ParamValue) {
        self.values.insert(name.to_string(), v);
    }

    /// One parameter.
    pub fn get(&self, name: &str) -> Option<&ParamValue> {
        self.values.get(name)
    }

    /// Every parameter.
    pub fn iter(&self) -> impl Iterator<Item = (&String, &ParamValue)> {
        self.values.iter()
    }

    /// Merges the `ros__parameters` of every node key of a ROS 2 params file that
    /// matches `fq_node_name`, in file order.
    pub fn merge_params_file(
        &mut self,
        text: &str,
        fq_node_name: &str,
    ) -> Result<(), ParamsFileError> {
        let doc: Value =
            serde_yaml::from_str(text).map_err(|source| ParamsFileError::Yaml { source })?;
        let Value::Mapping(nodes) = doc else {
            return Err(ParamsFileError::NotAMap);
        };
        for (key, body) in &nodes {
            let key = key.as_str().ok_or(ParamsFileError::NodeNameNotString)?;
            if !node_key_matches(key, fq_node_name) {
                continue;
            }
            let Some(rp) = body.get("ros__parameters") else {
                return Err(ParamsFileError::NoRosParameters {
                    key: key.to_string(),
                });
            };
            let mut flat = Vec::new();
            flatten("", rp, &mut flat);
            for (name, v) in flat {
                let Some(pv) = ParamValue::from_yaml(&v) else {
                    return Err(ParamsFileError::Unsupported { name, value: v });
                };
                self.values.insert(name, pv);
            }
        }
        Ok(())
    }
}

/// Which pairs the node publishes (the core's selection).
pub use axode_core::analyzer::PairSelection;

/// QoS of the joint_states subscription.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum JointStatesQos {
    /// Best effort, volatile, keep last 5 (rclcpp's SensorDataQoS): matches every writer.
    SensorData,
    /// Reliable, volatile, keep last 10: only reliable writers match.
    Reliable,
}

pub use axode_msg::markers::MarkerStyle;

/// The frame fan-out over iceoryx2 (`ipc.*`, `logger_config`).
#[derive(Clone, Debug, PartialEq)]
pub struct IpcParams {
    /// Publish one `AxisFrame` per update on the iceoryx2 service (`ipc.enabled`).
    pub enabled: bool,
    /// A file in the format of config/logger.yaml (`ipc:` and `logger:` sections), the one
    /// `axode_logger --config` reads (`logger_config`); empty = the built-in defaults,
    /// those of `axode_logger` without `--config`. Relative to the working directory.
    pub config_file: String,
    /// Overrides `ipc.service_name` of the file when not empty (`axode_logger --service`).
    pub service_name: String,
    /// Overrides `ipc.root_path` of the file when not empty (`axode_logger --root`).
    pub root_path: String,
    /// Overrides `ipc.prefix` of the file when not empty (`axode_logger --prefix`).
    pub prefix: String,
}

/// The built-in logger thread (`logger.*`); the rest of its settings come from
/// `logger_config`.
#[derive(Clone, Debug, PartialEq)]
pub struct LoggerParams {
    /// Run the logger in-process, on its own thread (`logger.enabled`; needs `ipc.enabled`).
    pub enabled: bool,
    /// Overrides `logger.output_dir` of the file when not empty.
    pub output_dir: String,
    /// Overrides `logger.formats` of the file when not empty (`rosbag2`, `mcap`, `csv`).
    pub formats: Vec<String>,
}

/// The node's settings.
#[derive(Clone, Debug, PartialEq)]
pub struct NodeParams {
    /// URDF text (takes precedence over `urdf_path`).
    pub robot_description: String,
    /// URDF file.
    pub urdf_path: String,
    /// Topic of the URDF (std_msgs/String, reliable, transient local); empty = none.
    pub robot_description_topic: String,
    /// Frame of everything published; empty = the URDF's root link.
    pub base_frame: String,
    /// Pairs published.
    pub pairs: PairSelection,
    /// Tolerances of the analysis (closure, rank, projection warning and refusal).
    pub tolerances: axode_core::analyzer::Tolerances,
    /// Highest update rate (Hz); 0 = every message.
    pub max_rate: f64,
    /// joint_states QoS.
    pub joint_states_qos: JointStatesQos,
    /// SCHED_FIFO priority of the node's threads (1..=99); 0 = normal scheduling.
    pub thread_priority: u8,
    /// CPUs the node's threads run on; empty = every CPU.
    pub cpu_affinity: Vec<usize>,
    /// Keep-warm passes per second while no JointState arrives (see [`super::warm`]);
    /// 0 = none.
    pub keep_warm_rate: f64,
    /// Most `~/twist/<a>/<b>` topics (one DDS writer each), the pairs with the base frame
    /// first ([`axode_core::analyzer::shown_pairs`]); 0 = one per selected pair.
    pub max_twist_topics: usize,
    /// The live axodes on `~/axodes`: window (s; 0 = off) and most lines per pair.
    pub axodes_window: f64,
    /// Most lines kept per pair on `~/axodes`.
    pub axodes_samples: usize,
    /// ROS time from `/clock` instead of the system clock (for what the node stamps
    /// itself; see [`super::clock`]).
    pub use_sim_time: bool,
    /// Marker style.
    pub marker: MarkerStyle,
    /// Demo: rate of the published joint states (Hz).
    pub demo_rate: f64,
    /// Demo: speed of the driven joint (rad/s or m/s).
    pub demo_speed: f64,
    /// Demo: the driven joint; empty = the first actuated joint of the model.
    pub demo_joint: String,
    /// Frame fan-out over iceoryx2.
    pub ipc: IpcParams,
    /// Built-in logger.
    pub logger: LoggerParams,
}

/// The defaults: every parameter of the table with its default value (config/axode.yaml
/// holds the same, a test checks).
pub fn defaults() -> Params {
    let mut p = Params::default();
    for s in SPECS {
        p.set(s.name, s.default_value());
    }
    p
}

/// The checked values (see [`param_table::checked`]), read by the table's names; records
/// which were read (a test asserts that [`NodeParams::from_params`] reads each once).
struct Reader {
    values: Params,
    read: RefCell<Vec<&'static str>>,
}

impl Reader {
    fn new(values: Params) -> Reader {
        Reader {
            values,
            read: RefCell::new(Vec::new()),
        }
    }

    fn get(&self, name: &str) -> Result<&ParamValue, SettingsError> {
        let s = spec_of(name).ok_or_else(|| SettingsError::NotInTable {
            name: name.to_string(),
        })?;
        self.read.borrow_mut().push(s.name);
        self.values.get(name).ok_or_else(|| {
            ParamError::Missing {
                name: name.to_string(),
            }
            .into()
        })
    }

    /// The refusal of a value that is not of the parameter's type (the checked values
    /// are: a getter that does not fit the table's type).
    fn mismatch(name: &str, v: &ParamValue) -> SettingsError {
        spec_of(name).map_or_else(
            || SettingsError::NotInTable {
                name: name.to_string(),
            },
            |s| s.type_error(v.type_name()).into(),
        )
    }

    fn string(&self, name: &str) -> Result<String, SettingsError> {
        match self.get(name)? {
            ParamValue::String(s) => Ok(s.clone()),
            v => Err(Self::mismatch(name, v)),
        }
    }

    fn double(&self, name: &str) -> Result<f64, SettingsError> {
        match self.get(name)? {
            ParamValue::Double(d) => Ok(*d),
            v => Err(Self::mismatch(name, v)),
        }
    }

    fn integer(&self, name: &str) -> Result<i64, SettingsError> {
        match self.get(name)? {
            ParamValue::Integer(i) => Ok(*i),
            v => Err(Self::mismatch(name, v)),
        }
    }

    fn integers(&self, name: &str) -> Result<Vec<i64>, SettingsError> {
        match self.get(name)? {
            ParamValue::IntegerArray(v) => Ok(v.clone()),
            v => Err(Self::mismatch(name, v)),
        }
    }

    fn bool(&self, name: &str) -> Result<bool, SettingsError> {
        match self.get(name)? {
            ParamValue::Bool(b) => Ok(*b),
            v => Err(Self::mismatch(name, v)),
        }
    }

    /// A list parameter's items (a list, or a comma-separated string).
    fn items(&self, name: &str) -> Result<Vec<String>, SettingsError> {
        self.get(name).map(param_table::items)
    }
}

fn parse_pair(s: &str) -> Result<(String, String), SettingsError> {
    let (a, b) = s
        .trim()
        .split_once('/')
        .ok_or_else(|| SettingsError::PairSyntax {
            pair: s.to_string(),
        })?;
    let (a, b) = (a.trim(), b.trim());
    if a.is_empty() || b.is_empty() || b.contains('/') || a == b {
        return Err(SettingsError::PairLinks {
            pair: s.to_string(),
        });
    }
    Ok((a.to_string(), b.to_string()))
}

impl NodeParams {
    /// Reads and checks the settings: every parameter of the table checked against its
    /// type and range ([`param_table::checked`]), then typed; `pairs` is parsed.
    pub fn from_params(p: &Params) -> Result<NodeParams, SettingsError> {
        Self::read(&Reader::new(param_table::checked(p)?))
    }

    fn read(r: &Reader) -> Result<NodeParams, SettingsError> {
        let pairs = match r.get("pairs")? {
            ParamValue::String(s) if s == "all" => PairSelection::All,
            ParamValue::String(s) if s == "ground" => PairSelection::Ground,
            ParamValue::String(s) => PairSelection::Explicit(
                s.split(',')
                    .filter(|x| !x.trim().is_empty())
                    .map(parse_pair)
                    .collect::<Result<_, _>>()?,
            ),
            ParamValue::StringArray(v) => {
                PairSelection::Explicit(v.iter().map(|x| parse_pair(x)).collect::<Result<_, _>>()?)
            }
            v => return Err(Reader::mismatch("pairs", v)),
        };
        let joint_states_qos = match r.string("joint_states_qos")?.as_str() {
            "sensor_data" | "best_effort" => JointStatesQos::SensorData,
            "reliable" => JointStatesQos::Reliable,
            other => {
                return Err(SettingsError::Unhandled {
                    name: "joint_states_qos",
                    value: other.to_string(),
                })
            }
        };
        // In range (the table's): these fit.
        let thread_priority = u8::try_from(r.integer("thread_priority")?).map_err(|source| {
            SettingsError::DoesNotFit {
                name: "thread_priority",
                source,
            }
        })?;
        let cpu_affinity = r
            .integers("cpu_affinity")?
            .into_iter()
            .map(|c| {
                usize::try_from(c).map_err(|source| SettingsError::DoesNotFit {
                    name: "cpu_affinity",
                    source,
                })
            })
            .collect::<Result<Vec<usize>, SettingsError>>()?;
        Ok(NodeParams {
            robot_description: r.string("robot_description")?,
            urdf_path: r.string("urdf_path")?,
            robot_description_topic: r.string("robot_description_topic")?,
            base_frame: r.string("base_frame")?,
            pairs,
            tolerances: axode_core::analyzer::Tolerances {
                closure: r.double("tolerance.closure")?,
                rank: r.double("tolerance.rank")?,
                warn: r.double("tolerance.warn")?,
                refuse: r.double("tolerance.refuse")?,
                ..Default::default()
            },
            max_rate: r.double("max_rate")?,
            joint_states_qos,
            thread_priority,
            cpu_affinity,
            keep_warm_rate: r.double("keep_warm_rate")?,
            max_twist_topics: usize::try_from(r.integer("max_twist_topics")?).unwrap_or(0),
            axodes_window: r.double("axodes.window")?,
            axodes_samples: usize::try_from(r.integer("axodes.samples")?).unwrap_or(2),
            use_sim_time: r.bool("use_sim_time")?,
            marker: MarkerStyle {
                axis_length: r.double("marker.axis_length")?,
                line_width: r.double("marker.line_width")?,
                color_by_pitch: r.bool("marker.color_by_pitch")?,
                labels: r.bool("marker.labels")?,
                instant_centres: r.bool("marker.instant_centres")?,
                max_pairs: usize::try_from(r.integer("marker.max_pairs")?).unwrap_or(0),
            },
            demo_rate: r.double("demo.rate")?,
            demo_speed: r.double("demo.speed")?,
            demo_joint: r.string("demo.joint")?,
            ipc: IpcParams {
                enabled: r.bool("ipc.enabled")?,
                config_file: r.string("logger_config")?,
                service_name: r.string("ipc.service_name")?,
                root_path: r.string("ipc.root_path")?,
                prefix: r.string("ipc.prefix")?,
            },
            logger: LoggerParams {
                enabled: r.bool("logger.enabled")?,
                output_dir: r.string("logger.output_dir")?,
                formats: r.items("logger.formats")?,
            },
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::param_table::{Kind, Range, Spec};

    #[test]
    fn cli_values_typed_as_rcl_types_them() {
        assert_eq!(ParamValue::parse_cli("3"), ParamValue::Integer(3));
        assert_eq!(ParamValue::parse_cli("3.5"), ParamValue::Double(3.5));
        assert_eq!(ParamValue::parse_cli("true"), ParamValue::Bool(true));
        assert_eq!(
            ParamValue::parse_cli("all"),
            ParamValue::String("all".into())
        );
        assert_eq!(
            ParamValue::parse_cli("[1, 2.5]"),
            ParamValue::DoubleArray(vec![1.0, 2.5])
        );
        assert_eq!(
            ParamValue::parse_cli("{a: 1}"),
            ParamValue::String("{a: 1}".into())
        );
    }

    #[test]
    fn node_keys() {
        for (k, fq, want) in [
            ("axode", "/axode", true),
            ("axode", "/r1/axode", true),
            ("/axode", "/axode", true),
            ("/axode", "/r1/axode", false),
            ("/**", "/r1/axode", true),
            ("/**/axode", "/a/b/axode", true),
            ("/r1/*", "/r1/axode", true),
            ("/r2/*", "/r1/axode", false),
            ("other", "/axode", false),
        ] {
            assert_eq!(node_key_matches(k, fq), want, "{k} vs {fq}");
        }
    }

    #[test]
    fn params_file_and_defaults() {
        let mut p = defaults();
        p.merge_params_file(
            "/**:\n  ros__parameters:\n    max_rate: 20\n    marker:\n      labels: false\n\
             other_node:\n  ros__parameters:\n    max_rate: 1.0\n\
             axode:\n  ros__parameters:\n    pairs: [ground/crank, crank/rocker]\n    joint_states_qos: reliable\n",
            "/axode",
        )
        .unwrap();
        let np = NodeParams::from_params(&p).unwrap();
        assert_eq!(np.max_rate, 20.0);
        assert!(!np.marker.labels);
        assert_eq!(np.joint_states_qos, JointStatesQos::Reliable);
        assert_eq!(
            np.pairs,
            PairSelection::Explicit(vec![
                ("ground".into(), "crank".into()),
                ("crank".into(), "rocker".into())
            ])
        );
        // The shipped config/axode.yaml holds exactly the built-in defaults.
        let mut shipped = defaults();
        shipped
            .merge_params_file(
                &std::fs::read_to_string(concat!(
                    env!("CARGO_MANIFEST_DIR"),
                    "/../../config/axode.yaml"
                ))
                .unwrap(),
                "/axode",
            )
            .unwrap();
        assert_eq!(shipped, defaults());
    }

    #[test]
    fn bad_values_are_named() {
        let mut p = defaults();
        p.set("max_rate", ParamValue::String("fast".into()));
        assert!(NodeParams::from_params(&p)
            .unwrap_err()
            .to_string()
            .contains("max_rate"));
        let mut p = defaults();
        p.set("pairs", ParamValue::String("a-b".into()));
        assert!(NodeParams::from_params(&p)
            .unwrap_err()
            .to_string()
            .contains("a-b"));
        let mut p = defaults();
        p.set("joint_states_qos", ParamValue::String("fast".into()));
        assert!(NodeParams::from_params(&p)
            .unwrap_err()
            .to_string()
            .contains("joint_states_qos"));
        assert!(Params::default()
            .merge_params_file("axode: {x: 1}", "/axode")
            .is_err());
    }

    #[test]
    fn thread_priority_is_an_integer_from_0_to_99() {
        assert_eq!(
            NodeParams::from_params(&defaults())
                .unwrap()
                .thread_priority,
            0
        );
        for (v, ok) in [
            (0, Some(0)),
            (1, Some(1)),
            (99, Some(99)),
            (100, None),
            (-1, None),
        ] {
            let mut p = defaults();
            p.set("thread_priority", ParamValue::Integer(v));
            match (NodeParams::from_params(&p), ok) {
                (Ok(np), Some(want)) => assert_eq!(np.thread_priority, want),
                (Err(e), None) => {
                    let e = e.to_string();
                    assert!(e.contains("thread_priority") && e.contains("0..=99"), "{e}")
                }
                (got, want) => panic!("{v}: {got:?}, expected {want:?}"),
            }
        }
        let mut p = defaults();
        p.set("thread_priority", ParamValue::Double(50.0));
        let e = NodeParams::from_params(&p).unwrap_err().to_string();
        assert!(e.contains("must be an integer"), "{e}");
    }

    #[test]
    fn cpu_affinity_is_a_list_of_cpu_numbers() {
        assert!(NodeParams::from_params(&defaults())
            .unwrap()
            .cpu_affinity
            .is_empty());
        for (text, ok) in [
            ("[]", Some(vec![])),
            ("[1]", Some(vec![1])),
            ("[0, 3]", Some(vec![0, 3])),
            ("[-1]", None),
            ("[1024]", None),
        ] {
            let mut p = defaults();
            p.set("cpu_affinity", ParamValue::parse_cli(text));
            match (NodeParams::from_params(&p), ok) {
                (Ok(np), Some(want)) => assert_eq!(np.cpu_affinity, want, "{text}"),
                (Err(e), None) => {
                    let e = e.to_string();
                    assert!(e.contains("cpu_affinity") && e.contains("0..1024"), "{e}")
                }
                (got, want) => panic!("{text}: {got:?}, expected {want:?}"),
            }
        }
        let mut p = defaults();
        p.set("cpu_affinity", ParamValue::Integer(1));
        let e = NodeParams::from_params(&p).unwrap_err().to_string();
        assert!(e.contains("must be an integer array"), "{e}");
    }

    #[test]
    fn from_params_reads_every_parameter_of_the_table_once() {
        let r = Reader::new(param_table::checked(&defaults()).unwrap());
        NodeParams::read(&r).unwrap();
        let mut read = r.read.into_inner();
        read.sort_unstable();
        let mut all: Vec<&str> = SPECS.iter().map(|s| s.name).collect();
        all.sort_unstable();
        assert_eq!(read, all);
        let e = Reader::new(defaults())
            .get("max_rte")
            .unwrap_err()
            .to_string();
        assert_eq!(e, "parameter `max_rte` is not in the parameter table");
    }

    /// Every leaf field of [`NodeParams`] with the parameter it comes from. The
    /// destructuring has no `..`: a new field does not compile until it is named here.
    fn fields(np: &NodeParams) -> Vec<(&'static str, String)> {
        let NodeParams {
            robot_description,
            urdf_path,
            robot_description_topic,
            base_frame,
            pairs,
            tolerances,
            max_rate,
            joint_states_qos,
            thread_priority,
            cpu_affinity,
            keep_warm_rate,
            max_twist_topics,
            axodes_window,
            axodes_samples,
            use_sim_time,
            marker,
            demo_rate,
            demo_speed,
            demo_joint,
            ipc,
            logger,
        } = np;
        let MarkerStyle {
            axis_length,
            line_width,
            color_by_pitch,
            labels,
            instant_centres,
            max_pairs,
        } = marker;
        let IpcParams {
            enabled: ipc_enabled,
            config_file,
            service_name,
            root_path,
            prefix,
        } = ipc;
        let LoggerParams {
            enabled: logger_enabled,
            output_dir,
            formats,
        } = logger;
        macro_rules! fields {
            ($($name:literal: $field:expr,)*) => {
                vec![$(($name, format!("{:?}", $field))),*]
            };
        }
        fields![
            "robot_description": robot_description,
            "urdf_path": urdf_path,
            "robot_description_topic": robot_description_topic,
            "base_frame": base_frame,
            "pairs": pairs,
            "tolerance.closure": tolerances.closure,
            "tolerance.rank": tolerances.rank,
            "tolerance.warn": tolerances.warn,
            "tolerance.refuse": tolerances.refuse,
            "max_rate": max_rate,
            "joint_states_qos": joint_states_qos,
            "thread_priority": thread_priority,
            "cpu_affinity": cpu_affinity,
            "keep_warm_rate": keep_warm_rate,
            "max_twist_topics": max_twist_topics,
            "axodes.window": axodes_window,
            "axodes.samples": axodes_samples,
            "use_sim_time": use_sim_time,
            "marker.axis_length": axis_length,
            "marker.line_width": line_width,
            "marker.color_by_pitch": color_by_pitch,
            "marker.labels": labels,
            "marker.instant_centres": instant_centres,
            "marker.max_pairs": max_pairs,
            "demo.rate": demo_rate,
            "demo.speed": demo_speed,
            "demo.joint": demo_joint,
            "ipc.enabled": ipc_enabled,
            "logger_config": config_file,
            "ipc.service_name": service_name,
            "ipc.root_path": root_path,
            "ipc.prefix": prefix,
            "logger.enabled": logger_enabled,
            "logger.output_dir": output_dir,
            "logger.formats": formats,
        ]
    }

    /// A valid value of `s` other than its default.
    fn another_value(s: &Spec) -> ParamValue {
        match (s.kind, s.range) {
            (Kind::String(d), Range::OneOf { names, .. }) => {
                ParamValue::String(names.iter().find(|n| **n != d).unwrap().to_string())
            }
            (_, Range::EachOf { names, .. }) => ParamValue::StringArray(vec![names[0].into()]),
            (Kind::Bool(b), _) => ParamValue::Bool(!b),
            (Kind::Double(d), Range::OpenClosed(_, max)) => ParamValue::Double((d * 2.0).min(max)),
            (Kind::Double(d), _) => ParamValue::Double(d + 1.0),
            (Kind::Integer(i), _) => ParamValue::Integer(i + 1),
            (Kind::IntegerList(_), _) => ParamValue::IntegerArray(vec![0]),
            (Kind::String(d), _) => ParamValue::String(format!("{d}x")),
            (Kind::StringOrList(_), _) => ParamValue::String("ground".into()),
        }
    }

    /// Each field comes from one parameter of the table and each parameter sets one
    /// field: changing a parameter changes its field and no other.
    #[test]
    fn every_field_comes_from_its_own_parameter() {
        let base = fields(&NodeParams::from_params(&defaults()).unwrap());
        let mut names: Vec<&str> = base.iter().map(|(n, _)| *n).collect();
        names.sort_unstable();
        let mut all: Vec<&str> = SPECS.iter().map(|s| s.name).collect();
        all.sort_unstable();
        assert_eq!(names, all);
        for s in SPECS {
            let v = another_value(s);
            assert!(s.check(&v).is_ok(), "{}: {v:?}", s.name);
            let mut p = defaults();
            p.set(s.name, v);
            let changed: Vec<&str> = fields(&NodeParams::from_params(&p).unwrap())
                .into_iter()
                .zip(&base)
                .filter(|(a, b)| a != *b)
                .map(|(a, _)| a.0)
                .collect();
            assert_eq!(changed, [s.name], "{}", s.name);
        }
    }

    /// Every value a `OneOf` range of the table admits is one `from_params` understands.
    #[test]
    fn every_choice_of_the_table_is_understood() {
        for s in SPECS {
            if let Range::OneOf { names, aliases } = s.range {
                for n in names.iter().chain(aliases) {
                    let mut p = defaults();
                    p.set(s.name, ParamValue::String(n.to_string()));
                    assert!(NodeParams::from_params(&p).is_ok(), "{} = {n}", s.name);
                }
            }
        }
    }
}

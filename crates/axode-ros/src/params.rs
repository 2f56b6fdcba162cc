//! ROS 2 parameters: values as rcl types them, the params-file YAML format
//! (`node_name: {ros__parameters: {...}}`, nested keys joined with `.`, wildcards `/**`
//! and `*`), and the node's typed settings with their defaults (config/axode.yaml holds
//! the same defaults).

use serde_yaml::Value;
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
    pub fn merge_params_file(&mut self, text: &str, fq_node_name: &str) -> Result<(), String> {
        let doc: Value = serde_yaml::from_str(text).map_err(|e| format!("bad YAML: {e}"))?;
        let Value::Mapping(nodes) = doc else {
            return Err("a params file is a map of node names".into());
        };
        for (key, body) in &nodes {
            let key = key.as_str().ok_or("node names must be strings")?;
            if !node_key_matches(key, fq_node_name) {
                continue;
            }
            let Some(rp) = body.get("ros__parameters") else {
                return Err(format!("`{key}` has no ros__parameters"));
            };
            let mut flat = Vec::new();
            flatten("", rp, &mut flat);
            for (name, v) in flat {
                let pv = ParamValue::from_yaml(&v)
                    .ok_or_else(|| format!("parameter `{name}`: unsupported value {v:?}"))?;
                self.values.insert(name, pv);
            }
        }
        Ok(())
    }

    fn string(&self, name: &str) -> Result<String, String> {
        match self.get(name) {
            Some(ParamValue::String(s)) => Ok(s.clone()),
            Some(other) => Err(format!(
                "parameter `{name}` must be a string, not a {}",
                other.type_name()
            )),
            None => Err(format!("parameter `{name}` is missing")),
        }
    }

    fn double(&self, name: &str) -> Result<f64, String> {
        match self.get(name) {
            Some(ParamValue::Double(d)) => Ok(*d),
            Some(ParamValue::Integer(i)) => Ok(*i as f64),
            Some(other) => Err(format!(
                "parameter `{name}` must be a number, not a {}",
                other.type_name()
            )),
            None => Err(format!("parameter `{name}` is missing")),
        }
    }

    fn integer(&self, name: &str) -> Result<i64, String> {
        match self.get(name) {
            Some(ParamValue::Integer(i)) => Ok(*i),
            Some(other) => Err(format!(
                "parameter `{name}` must be an integer, not a {}",
                other.type_name()
            )),
            None => Err(format!("parameter `{name}` is missing")),
        }
    }

    /// An integer array (`[]`, which YAML leaves untyped, is an empty one).
    fn integers(&self, name: &str) -> Result<Vec<i64>, String> {
        match self.get(name) {
            Some(ParamValue::IntegerArray(v)) => Ok(v.clone()),
            Some(ParamValue::BoolArray(v)) if v.is_empty() => Ok(Vec::new()),
            Some(other) => Err(format!(
                "parameter `{name}` must be an integer array, not a {}",
                other.type_name()
            )),
            None => Err(format!("parameter `{name}` is missing")),
        }
    }

    fn bool(&self, name: &str) -> Result<bool, String> {
        match self.get(name) {
            Some(ParamValue::Bool(b)) => Ok(*b),
            Some(other) => Err(format!(
                "parameter `{name}` must be a bool, not a {}",
                other.type_name()
            )),
            None => Err(format!("parameter `{name}` is missing")),
        }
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

/// The defaults, as in config/axode.yaml.
pub fn defaults() -> Params {
    let mut p = Params::default();
    let s = |v: &str| ParamValue::String(v.to_string());
    p.set("robot_description", s(""));
    p.set("urdf_path", s(""));
    p.set("robot_description_topic", s("/robot_description"));
    p.set("base_frame", s(""));
    p.set("pairs", s("all"));
    p.set("max_rate", ParamValue::Double(100.0));
    p.set("joint_states_qos", s("sensor_data"));
    p.set("thread_priority", ParamValue::Integer(0));
    p.set("cpu_affinity", ParamValue::IntegerArray(Vec::new()));
    p.set("use_sim_time", ParamValue::Bool(false));
    p.set("keep_warm_rate", ParamValue::Double(0.0));
    p.set("marker.axis_length", ParamValue::Double(0.0));
    p.set("marker.line_width", ParamValue::Double(0.0));
    p.set("marker.color_by_pitch", ParamValue::Bool(true));
    p.set("marker.labels", ParamValue::Bool(true));
    p.set("marker.instant_centres", ParamValue::Bool(true));
    p.set("demo.rate", ParamValue::Double(50.0));
    p.set("demo.speed", ParamValue::Double(1.0));
    p.set("demo.joint", s(""));
    p.set("logger_config", s(""));
    p.set("ipc.enabled", ParamValue::Bool(true));
    p.set("ipc.service_name", s(""));
    p.set("ipc.root_path", s(""));
    p.set("ipc.prefix", s(""));
    p.set("logger.enabled", ParamValue::Bool(false));
    p.set("logger.output_dir", s(""));
    p.set("logger.formats", s(""));
    p
}

/// `logger.formats`: a list (`[rosbag2, mcap]`) or a comma-separated string; empty =
/// the file's. Only the names are checked here.
fn formats(p: &Params) -> Result<Vec<String>, String> {
    let list: Vec<String> = match p.get("logger.formats") {
        Some(ParamValue::String(s)) => s
            .split(',')
            .map(str::trim)
            .filter(|x| !x.is_empty())
            .map(str::to_string)
            .collect(),
        Some(ParamValue::StringArray(v)) => v.iter().map(|x| x.trim().to_string()).collect(),
        // `[]` in YAML has no element type.
        Some(ParamValue::BoolArray(v)) if v.is_empty() => Vec::new(),
        _ => return Err("parameter `logger.formats` must be a list of rosbag2, mcap, csv".into()),
    };
    for f in &list {
        if !matches!(f.as_str(), "rosbag2" | "mcap" | "csv") {
            return Err(format!(
                "parameter `logger.formats`: unknown format `{f}` (rosbag2, mcap, csv)"
            ));
        }
    }
    Ok(list)
}

fn parse_pair(s: &str) -> Result<(String, String), String> {
    let (a, b) = s
        .trim()
        .split_once('/')
        .ok_or_else(|| format!("pair `{s}` is not `link_a/link_b`"))?;
    let (a, b) = (a.trim(), b.trim());
    if a.is_empty() || b.is_empty() || b.contains('/') || a == b {
        return Err(format!("pair `{s}` is not `link_a/link_b` of two links"));
    }
    Ok((a.to_string(), b.to_string()))
}

impl NodeParams {
    /// Reads and checks the settings.
    pub fn from_params(p: &Params) -> Result<NodeParams, String> {
        let pairs = match p.get("pairs") {
            Some(ParamValue::String(s)) if s == "all" => PairSelection::All,
            Some(ParamValue::String(s)) if s == "ground" => PairSelection::Ground,
            Some(ParamValue::String(s)) => PairSelection::Explicit(
                s.split(',')
                    .filter(|x| !x.trim().is_empty())
                    .map(parse_pair)
                    .collect::<Result<_, _>>()?,
            ),
            Some(ParamValue::StringArray(v)) => {
                PairSelection::Explicit(v.iter().map(|x| parse_pair(x)).collect::<Result<_, _>>()?)
            }
            _ => return Err("parameter `pairs` must be all, ground or a list of a/b".into()),
        };
        let max_rate = p.double("max_rate")?;
        if !(max_rate.is_finite() && max_rate >= 0.0) {
            return Err(format!("parameter `max_rate` must be >= 0, not {max_rate}"));
        }
        let keep_warm_rate = p.double("keep_warm_rate")?;
        if !(keep_warm_rate.is_finite() && (0.0..=10_000.0).contains(&keep_warm_rate)) {
            return Err(format!(
                "parameter `keep_warm_rate` must be in [0, 10000], not {keep_warm_rate}"
            ));
        }
        let joint_states_qos = match p.string("joint_states_qos")?.as_str() {
            "sensor_data" | "best_effort" => JointStatesQos::SensorData,
            "reliable" => JointStatesQos::Reliable,
            other => {
                return Err(format!(
                    "parameter `joint_states_qos` must be sensor_data or reliable, not `{other}`"
                ))
            }
        };
        let thread_priority = p.integer("thread_priority")?;
        let thread_priority = u8::try_from(thread_priority)
            .ok()
            .filter(|x| *x <= super::sched::MAX_PRIORITY)
            .ok_or_else(|| {
                format!(
                    "parameter `thread_priority` must be in 0..={}, not {thread_priority}",
                    super::sched::MAX_PRIORITY
                )
            })?;
        let cpu_affinity = p
            .integers("cpu_affinity")?
            .into_iter()
            .map(|c| {
                usize::try_from(c)
                    .ok()
                    .filter(|c| *c < super::sched::MAX_CPUS)
                    .ok_or_else(|| {
                        format!(
                            "parameter `cpu_affinity` must list CPU numbers in 0..{}, not {c}",
                            super::sched::MAX_CPUS
                        )
                    })
            })
            .collect::<Result<Vec<usize>, String>>()?;
        let nonneg = |name: &str| -> Result<f64, String> {
            let v = p.double(name)?;
            if v.is_finite() && v >= 0.0 {
                Ok(v)
            } else {
                Err(format!("parameter `{name}` must be >= 0, not {v}"))
            }
        };
        let demo_rate = p.double("demo.rate")?;
        if !(demo_rate.is_finite() && demo_rate > 0.0 && demo_rate <= 10_000.0) {
            return Err(format!(
                "parameter `demo.rate` must be in (0, 10000], not {demo_rate}"
            ));
        }
        let demo_speed = p.double("demo.speed")?;
        if !demo_speed.is_finite() {
            return Err("parameter `demo.speed` must be finite".into());
        }
        Ok(NodeParams {
            robot_description: p.string("robot_description")?,
            urdf_path: p.string("urdf_path")?,
            robot_description_topic: p.string("robot_description_topic")?,
            base_frame: p.string("base_frame")?,
            pairs,
            max_rate,
            joint_states_qos,
            thread_priority,
            cpu_affinity,
            keep_warm_rate,
            use_sim_time: p.bool("use_sim_time")?,
            marker: MarkerStyle {
                axis_length: nonneg("marker.axis_length")?,
                line_width: nonneg("marker.line_width")?,
                color_by_pitch: p.bool("marker.color_by_pitch")?,
                labels: p.bool("marker.labels")?,
                instant_centres: p.bool("marker.instant_centres")?,
            },
            demo_rate,
            demo_speed,
            demo_joint: p.string("demo.joint")?,
            ipc: IpcParams {
                enabled: p.bool("ipc.enabled")?,
                config_file: p.string("logger_config")?,
                service_name: p.string("ipc.service_name")?,
                root_path: p.string("ipc.root_path")?,
                prefix: p.string("ipc.prefix")?,
            },
            logger: LoggerParams {
                enabled: p.bool("logger.enabled")?,
                output_dir: p.string("logger.output_dir")?,
                formats: formats(p)?,
            },
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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
            .contains("max_rate"));
        let mut p = defaults();
        p.set("pairs", ParamValue::String("a-b".into()));
        assert!(NodeParams::from_params(&p).unwrap_err().contains("a-b"));
        let mut p = defaults();
        p.set("joint_states_qos", ParamValue::String("fast".into()));
        assert!(NodeParams::from_params(&p)
            .unwrap_err()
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
                    assert!(e.contains("thread_priority") && e.contains("0..=99"), "{e}")
                }
                (got, want) => panic!("{v}: {got:?}, expected {want:?}"),
            }
        }
        let mut p = defaults();
        p.set("thread_priority", ParamValue::Double(50.0));
        let e = NodeParams::from_params(&p).unwrap_err();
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
                    assert!(e.contains("cpu_affinity") && e.contains("0..1024"), "{e}")
                }
                (got, want) => panic!("{text}: {got:?}, expected {want:?}"),
            }
        }
        let mut p = defaults();
        p.set("cpu_affinity", ParamValue::Integer(1));
        let e = NodeParams::from_params(&p).unwrap_err();
        assert!(e.contains("must be an integer array"), "{e}");
    }
}

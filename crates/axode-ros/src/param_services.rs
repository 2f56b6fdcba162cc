//! ROS 2 parameter services of the node, as an rclcpp node offers them: `ros2 param
//! list/get/set/describe/dump /axode` work against `axode_node`.
//!
//! The six standard services of `rcl_interfaces` under the node's fully qualified name
//! (`-r __node:=` / `-r __ns:=` respected, remaps applied as to topics):
//! `~/get_parameters`, `~/get_parameter_types`, `~/set_parameters`,
//! `~/set_parameters_atomically`, `~/list_parameters`, `~/describe_parameters`, with
//! rclcpp's service QoS (reliable, volatile, keep last 10); and
//! `rcl_interfaces/msg/ParameterEvent` on `/parameter_events` (reliable, volatile, keep
//! last 1000, as rclcpp): one event with `new_parameters` at start-up, one with
//! `changed_parameters` after every successful set.
//!
//! **Service mapping.** How a request/reply pair is put on DDS depends on the RMW of the
//! peer: `RMW_IMPLEMENTATION=rmw_cyclonedds_cpp` selects ros2-client's
//! [`ServiceMapping::Cyclone`] (the request header `client_guid, sequence_number` in
//! the payload); anything else, or unset, selects [`ServiceMapping::Enhanced`]
//! (rmw_fastrtps_cpp, the Jazzy default: the request id in the sample's inline QoS).
//! Set the variable as for the ROS 2 tools that will talk to the node.
//!
//! **The store** ([`ParamStore`]) holds the node's own parameters (those of the table
//! [`SPECS`] of [`super::param_table`]; values from the defaults, params files and
//! `-p`), every one listed, typed, gettable and described (the descriptors come from the
//! table). Overrides of names the node does not declare are ignored, as rclcpp does
//! without `allow_undeclared_parameters`. A set is checked like the start-up values (the
//! table's [`Spec::check`], then [`NodeParams::from_params`]): unknown names are refused
//! as undeclared, a wrong type (a double parameter also takes an integer, as on the
//! command line), an out-of-range value or a malformed `pairs` give `successful:
//! false` with the reason, and so does anything the running node cannot apply (an
//! unknown link in `pairs` or `base_frame`, a URDF that does not load): see [`Apply`].
//! Read-only parameters ([`Spec::runtime`] false: QoS, topics, `ipc.*`, `logger.*`,
//! `demo.*`) are refused with the reason `read-only ...`. `set_parameters` sets each
//! parameter on its own (one result and one event per parameter), as rclcpp;
//! `set_parameters_atomically` applies all or none.
//!
//! Unlike rclcpp, `get_parameters` answers an undeclared name with a `NOT_SET` value
//! (as rclpy does) and `describe_parameters` with a `NOT_SET` descriptor, instead of an
//! empty response, so that the answer stays aligned with the request.
//!
//! The servers are polled without blocking from the node's main loop, a few requests
//! per iteration ([`ParamServers::poll`]), so a flood of requests cannot starve the
//! JointState path; ros2-client's own parameter servers (Spinner, async, Enhanced
//! mapping only) are not used.

use super::demo::DemoError;
use super::error::LoadError;
use super::names::Names;
use super::param_table::{checked, ParamError};
use super::params::{NodeParams, ParamValue, Params, SettingsError};
use super::publish::{err, DdsError};
use axode_core::analyzer::SetupError;
use ros2_client::dds::rustdds::mio1::{Interest, Registry, Token};
use ros2_client::parameters::{raw, ParameterValue as RosValue};
use ros2_client::qos::{Durability, History, QosProfile, Reliability, WhenFull};
use ros2_client::rcl_interfaces::{
    DescribeParametersRequest, DescribeParametersResponse, GetParameterTypesRequest,
    GetParameterTypesResponse, GetParametersRequest, GetParametersResponse, ListParametersRequest,
    ListParametersResponse, ListParametersResult, SetParametersAtomicallyResponse,
    SetParametersRequest, SetParametersResponse,
};
use ros2_client::{Message, Name, Node, Publisher, Server, ServiceMapping, ServiceTypeName};

/// The service mapping for an `RMW_IMPLEMENTATION` value: `rmw_cyclonedds_cpp` is
/// [`ServiceMapping::Cyclone`], anything else or unset [`ServiceMapping::Enhanced`]
/// (rmw_fastrtps_cpp, the Jazzy default).
pub fn mapping_for(rmw_implementation: Option<&str>) -> ServiceMapping {
    match rmw_implementation.map(str::trim) {
        Some("rmw_cyclonedds_cpp") => ServiceMapping::Cyclone,
        _ => ServiceMapping::Enhanced,
    }
}

/// The service mapping from the environment (`RMW_IMPLEMENTATION`), see [`mapping_for`].
pub fn mapping_from_env() -> ServiceMapping {
    mapping_for(std::env::var("RMW_IMPLEMENTATION").ok().as_deref())
}

/// rclcpp's service QoS (rmw_qos_profile_services_default): reliable, volatile, keep
/// last 10. A full send window fails rather than blocks the node.
pub fn service_qos() -> QosProfile {
    QosProfile::publisher_default()
        .reliability(Reliability::Reliable {
            when_full: WhenFull::Fail,
        })
        .durability(Durability::Volatile)
        .history(History::KeepLast { depth: 10 })
}

/// rclcpp's `/parameter_events` QoS (rmw_qos_profile_parameter_events): reliable,
/// volatile, keep last 1000.
pub fn parameter_events_qos() -> QosProfile {
    QosProfile::publisher_default()
        .reliability(Reliability::Reliable {
            when_full: WhenFull::Fail,
        })
        .durability(Durability::Volatile)
        .history(History::KeepLast { depth: 1000 })
}

pub use super::param_table::{spec_of, Kind, Range, Spec, SPECS};

/// The rcl type (`rcl_interfaces/msg/ParameterType`) of a value.
pub fn rcl_type(v: &ParamValue) -> u8 {
    match v {
        ParamValue::Bool(_) => raw::ParameterType::BOOL,
        ParamValue::Integer(_) => raw::ParameterType::INTEGER,
        ParamValue::Double(_) => raw::ParameterType::DOUBLE,
        ParamValue::String(_) => raw::ParameterType::STRING,
        ParamValue::BoolArray(_) => raw::ParameterType::BOOL_ARRAY,
        ParamValue::IntegerArray(_) => raw::ParameterType::INTEGER_ARRAY,
        ParamValue::DoubleArray(_) => raw::ParameterType::DOUBLE_ARRAY,
        ParamValue::StringArray(_) => raw::ParameterType::STRING_ARRAY,
    }
}

/// A value as `rcl_interfaces/msg/ParameterValue`.
pub fn to_raw(v: &ParamValue) -> raw::ParameterValue {
    let r = match v.clone() {
        ParamValue::Bool(b) => RosValue::Boolean(b),
        ParamValue::Integer(i) => RosValue::Integer(i),
        ParamValue::Double(d) => RosValue::Double(d),
        ParamValue::String(s) => RosValue::String(s),
        ParamValue::BoolArray(a) => RosValue::BooleanArray(a),
        ParamValue::IntegerArray(a) => RosValue::IntegerArray(a),
        ParamValue::DoubleArray(a) => RosValue::DoubleArray(a),
        ParamValue::StringArray(a) => RosValue::StringArray(a),
    };
    r.into()
}

fn not_set() -> raw::ParameterValue {
    RosValue::NotSet.into()
}

/// A `rcl_interfaces/msg/Parameter`.
pub fn raw_parameter(name: &str, v: &ParamValue) -> raw::Parameter {
    raw::Parameter {
        name: name.to_string(),
        value: to_raw(v),
    }
}

/// What a value from a request is: `Ok(None)` for NOT_SET, `Err` for a type no
/// parameter of the node has (byte arrays).
fn from_raw(v: &raw::ParameterValue) -> Result<Option<ParamValue>, &'static str> {
    Ok(Some(match RosValue::from(v.clone()) {
        RosValue::NotSet => return Ok(None),
        RosValue::Boolean(b) => ParamValue::Bool(b),
        RosValue::Integer(i) => ParamValue::Integer(i),
        RosValue::Double(d) => ParamValue::Double(d),
        RosValue::String(s) => ParamValue::String(s),
        RosValue::ByteArray(_) => return Err("byte array"),
        RosValue::BooleanArray(a) => ParamValue::BoolArray(a),
        RosValue::IntegerArray(a) => ParamValue::IntegerArray(a),
        RosValue::DoubleArray(a) => ParamValue::DoubleArray(a),
        RosValue::StringArray(a) => ParamValue::StringArray(a),
    }))
}

/// A value for the log: `100.0`, `"all"`, `["a/b"]`.
pub fn show(v: &ParamValue) -> String {
    match v {
        ParamValue::Bool(b) => b.to_string(),
        ParamValue::Integer(i) => i.to_string(),
        ParamValue::Double(d) => format!("{d:?}"),
        ParamValue::String(s) => format!("{s:?}"),
        ParamValue::BoolArray(a) => format!("{a:?}"),
        ParamValue::IntegerArray(a) => format!("{a:?}"),
        ParamValue::DoubleArray(a) => format!("{a:?}"),
        ParamValue::StringArray(a) => format!("{a:?}"),
    }
}

/// Applies new settings to the running node. Called after the store has checked a set
/// and before it commits it: an `Err` refuses the whole set (its text is the reason)
/// and must leave the node as it was; `Ok` means the node now runs with `new`.
pub trait Apply {
    /// From `old` to `new` (only the runtime parameters differ).
    fn apply(&mut self, old: &NodeParams, new: &NodeParams) -> Result<(), ApplyError>;

    /// The node's ROS time, which stamps the parameter events (the system clock unless
    /// the node follows `/clock`).
    fn now(&self) -> axode_msg::std::Time {
        axode_msg::std::Time::now()
    }
}

/// Why the running node cannot apply a set ([`Apply::apply`]; the text is the reason of
/// the refusal).
#[derive(Debug, thiserror::Error)]
pub enum ApplyError {
    /// The `/clock` reader for `use_sim_time`.
    #[error(transparent)]
    Clock(#[from] DdsError),
    /// The new model (`robot_description`, `urdf_path`).
    #[error(transparent)]
    Model(#[from] LoadError),
    /// The demo's joint on the new model.
    #[error(transparent)]
    Demo(#[from] DemoError),
    /// `base_frame` or `pairs` on the running model.
    #[error(transparent)]
    Reselect(#[from] SetupError),
}

/// Why a set of parameters is refused (the text is the `reason` of the refusal).
#[derive(Debug, thiserror::Error)]
pub enum SetError {
    /// A name the node does not declare.
    #[error("parameter `{name}` is not declared (this node does not allow undeclared parameters)")]
    NotDeclared {
        /// The parameter.
        name: String,
    },
    /// A set to `NOT_SET` (an undeclare).
    #[error("parameter `{name}` cannot be undeclared (it is statically declared)")]
    CannotUndeclare {
        /// The parameter.
        name: String,
    },
    /// A parameter read at start-up only.
    #[error(
        "read-only: parameter `{name}` is read at start-up only (restart the node to change it)"
    )]
    ReadOnly {
        /// The parameter.
        name: String,
    },
    /// A value the table refuses (type or range).
    #[error(transparent)]
    Param(#[from] ParamError),
    /// Settings that are invalid as a whole (`pairs` syntax, ...).
    #[error(transparent)]
    Settings(#[from] SettingsError),
    /// The running node cannot apply the set.
    #[error(transparent)]
    Apply(#[from] ApplyError),
}

/// Accepts everything (a node without a model to check against).
#[derive(Debug, Default)]
pub struct AcceptAll;

impl Apply for AcceptAll {
    fn apply(&mut self, _old: &NodeParams, _new: &NodeParams) -> Result<(), ApplyError> {
        Ok(())
    }
}

/// The node's parameters and the rules for changing them (no DDS).
#[derive(Clone, Debug)]
pub struct ParamStore {
    values: Params,
    node: NodeParams,
}

/// A checked set, not yet applied.
#[derive(Clone, Debug)]
pub struct Prepared {
    values: Params,
    node: NodeParams,
    set: Vec<(String, ParamValue)>,
}

impl Prepared {
    /// The settings after the set.
    pub fn node_params(&self) -> &NodeParams {
        &self.node
    }
}

impl ParamStore {
    /// The declared parameters with their resolved values (defaults, params files,
    /// `-p`); names the node does not declare are left out.
    pub fn new(resolved: &Params) -> Result<ParamStore, SettingsError> {
        // The table's checks, the same as on a set.
        let values = checked(resolved)?;
        let node = NodeParams::from_params(&values)?;
        Ok(ParamStore { values, node })
    }

    /// The typed settings.
    pub fn node_params(&self) -> &NodeParams {
        &self.node
    }

    /// One value.
    pub fn get(&self, name: &str) -> Option<&ParamValue> {
        self.values.get(name)
    }

    /// Every name, sorted.
    pub fn names(&self) -> Vec<String> {
        self.values.iter().map(|(k, _)| k.clone()).collect()
    }

    /// Every parameter as `rcl_interfaces/msg/Parameter` (the start-up event).
    pub fn all_raw(&self) -> Vec<raw::Parameter> {
        self.values
            .iter()
            .map(|(k, v)| raw_parameter(k, v))
            .collect()
    }

    /// `get_parameters`: one value per name, NOT_SET for an undeclared one.
    pub fn get_values(&self, names: &[String]) -> Vec<raw::ParameterValue> {
        names
            .iter()
            .map(|n| self.get(n).map_or_else(not_set, to_raw))
            .collect()
    }

    /// `get_parameter_types`: one type per name, NOT_SET (0) for an undeclared one.
    pub fn get_types(&self, names: &[String]) -> Vec<u8> {
        names
            .iter()
            .map(|n| self.get(n).map_or(raw::ParameterType::NOT_SET, rcl_type))
            .collect()
    }

    /// `describe_parameters`: one descriptor per name (type NOT_SET and read-only for an
    /// undeclared one).
    pub fn describe(&self, names: &[String]) -> Vec<raw::ParameterDescriptor> {
        names
            .iter()
            .map(|n| match (spec_of(n), self.get(n)) {
                (Some(s), Some(v)) => raw::ParameterDescriptor {
                    name: n.clone(),
                    r#type: rcl_type(v),
                    description: s.description.to_string(),
                    additional_constraints: s.constraints(),
                    read_only: !s.runtime,
                    dynamic_typing: s.dynamic_typing(),
                    floating_point_range: vec![],
                    integer_range: s
                        .integer_range()
                        .map(|(min, max)| raw::IntegerRange {
                            from_value: min,
                            to_value: max,
                            step: 1,
                        })
                        .into_iter()
                        .collect(),
                },
                _ => raw::ParameterDescriptor {
                    name: n.clone(),
                    r#type: raw::ParameterType::NOT_SET,
                    description: "not a parameter of this node".into(),
                    additional_constraints: String::new(),
                    read_only: true,
                    dynamic_typing: false,
                    floating_point_range: vec![],
                    integer_range: vec![],
                },
            })
            .collect()
    }

    /// `list_parameters` as rclcpp answers it: with no prefixes, every name with fewer
    /// than `depth` dots (0 = recursive); else the names equal to a prefix or under it
    /// (`prefix.` + fewer than `depth` more levels); `prefixes` of the result are the
    /// names' parents.
    pub fn list(&self, prefixes: &[String], depth: u64) -> ListParametersResult {
        let dots = |s: &str| s.matches('.').count() as u64;
        let mut out = ListParametersResult {
            names: vec![],
            prefixes: vec![],
        };
        for (name, _) in self.values.iter() {
            let get_all = prefixes.is_empty() && (depth == 0 || dots(name) < depth);
            let prefix_matches = prefixes.iter().any(|p| {
                if name == p {
                    return true;
                }
                match name.strip_prefix(p.as_str()) {
                    Some(rest) if rest.starts_with('.') => depth == 0 || dots(rest) < depth,
                    _ => false,
                }
            });
            if get_all || prefix_matches {
                out.names.push(name.clone());
                if let Some((parent, _)) = name.rsplit_once('.') {
                    if !out.prefixes.iter().any(|p| p == parent) {
                        out.prefixes.push(parent.to_string());
                    }
                }
            }
        }
        out
    }

    /// Checks a set of parameters (all of them, as one): declared, not read-only, of
    /// the right type, and the resulting settings valid by the start-up rules.
    pub fn prepare(&self, params: &[raw::Parameter]) -> Result<Prepared, SetError> {
        let mut values = self.values.clone();
        let mut set: Vec<(String, ParamValue)> = Vec::new();
        for p in params {
            let name = p.name.as_str();
            let Some(s) = spec_of(name) else {
                return Err(SetError::NotDeclared {
                    name: name.to_string(),
                });
            };
            let v = match from_raw(&p.value) {
                Ok(Some(v)) => v,
                Ok(None) => {
                    return Err(SetError::CannotUndeclare {
                        name: name.to_string(),
                    })
                }
                Err(t) => return Err(s.type_error(t).into()),
            };
            if !s.runtime {
                return Err(SetError::ReadOnly {
                    name: name.to_string(),
                });
            }
            // Type and range, as at start-up.
            let v = s.check(&v)?;
            values.set(name, v.clone());
            match set.iter_mut().find(|(n, _)| n == name) {
                Some(slot) => slot.1 = v,
                None => set.push((name.to_string(), v)),
            }
        }
        let node = NodeParams::from_params(&values)?;
        Ok(Prepared { values, node, set })
    }

    /// Stores a prepared set; returns the parameters set (for the ParameterEvent).
    pub fn commit(&mut self, p: Prepared) -> Vec<raw::Parameter> {
        self.values = p.values;
        self.node = p.node;
        p.set.iter().map(|(n, v)| raw_parameter(n, v)).collect()
    }

    /// Checks, applies through `apply` and stores a set: all or none. Returns the
    /// parameters set, or the reason of the refusal.
    pub fn set_atomically(
        &mut self,
        params: &[raw::Parameter],
        apply: &mut dyn Apply,
    ) -> Result<Vec<raw::Parameter>, SetError> {
        let prep = self.prepare(params)?;
        apply.apply(&self.node, &prep.node)?;
        Ok(self.commit(prep))
    }
}

fn ok() -> raw::SetParametersResult {
    raw::SetParametersResult {
        successful: true,
        reason: String::new(),
    }
}

fn refused(reason: String) -> raw::SetParametersResult {
    raw::SetParametersResult {
        successful: false,
        reason,
    }
}

/// The servers and the `/parameter_events` writer.
pub struct ParamServers {
    fq_name: String,
    mapping: ServiceMapping,
    get: Server<GetParametersRequest, GetParametersResponse>,
    types: Server<GetParameterTypesRequest, GetParameterTypesResponse>,
    set: Server<SetParametersRequest, SetParametersResponse>,
    set_atomic: Server<SetParametersRequest, SetParametersAtomicallyResponse>,
    list: Server<ListParametersRequest, ListParametersResponse>,
    describe: Server<DescribeParametersRequest, DescribeParametersResponse>,
    events: Publisher<raw::ParameterEvent>,
}

fn server<Req: Message + Clone + 'static, Resp: Message + 'static>(
    node: &mut Node,
    names: &Names,
    mapping: ServiceMapping,
    service: &str,
    type_name: &str,
) -> Result<Server<Req, Resp>, DdsError> {
    let full = names.resolve(&format!("~/{service}"))?;
    let name = Name::parse(&full).map_err(err("service name"))?;
    node.create_server(
        mapping,
        &name,
        &ServiceTypeName::new("rcl_interfaces", type_name),
        service_qos(),
        service_qos(),
    )
    .map_err(|e| DdsError::Service {
        detail: format!("{e:?}"),
        service: full,
    })
}

/// The six services, in [`ParamServers::register`]'s token order.
pub const SERVICES: [&str; 6] = [
    "get_parameters",
    "get_parameter_types",
    "set_parameters",
    "set_parameters_atomically",
    "list_parameters",
    "describe_parameters",
];

impl ParamServers {
    /// Creates the six services on `node` and the `/parameter_events` writer on
    /// `events_topic` (ros2-client's topic of the context).
    pub fn new(
        node: &mut Node,
        events_topic: &ros2_client::dds::rustdds::Topic,
        names: &Names,
        mapping: ServiceMapping,
    ) -> Result<ParamServers, DdsError> {
        Ok(ParamServers {
            fq_name: names.fully_qualified(),
            mapping,
            get: server(node, names, mapping, SERVICES[0], "GetParameters")?,
            types: server(node, names, mapping, SERVICES[1], "GetParameterTypes")?,
            set: server(node, names, mapping, SERVICES[2], "SetParameters")?,
            set_atomic: server(node, names, mapping, SERVICES[3], "SetParametersAtomically")?,
            list: server(node, names, mapping, SERVICES[4], "ListParameters")?,
            describe: server(node, names, mapping, SERVICES[5], "DescribeParameters")?,
            events: node
                .create_publisher(events_topic, Some(parameter_events_qos()))
                .map_err(err("cannot publish /parameter_events"))?,
        })
    }

    /// The mapping in use.
    pub fn mapping(&self) -> ServiceMapping {
        self.mapping
    }

    /// Registers the request readers with a mio registry (tokens `first..first+6`), so
    /// that a request wakes the node's loop.
    pub fn register(&mut self, registry: &Registry, first: usize) -> Result<(), DdsError> {
        let r = |s: &mut dyn ros2_client::dds::rustdds::mio1::event::Source, k: usize| {
            registry
                .register(s, Token(first + k), Interest::READABLE)
                .map_err(DdsError::from)
        };
        r(&mut self.get, 0)?;
        r(&mut self.types, 1)?;
        r(&mut self.set, 2)?;
        r(&mut self.set_atomic, 3)?;
        r(&mut self.list, 4)?;
        r(&mut self.describe, 5)
    }

    fn event(
        &self,
        stamp: axode_msg::std::Time,
        new: Vec<raw::Parameter>,
        changed: Vec<raw::Parameter>,
    ) {
        let ev = raw::ParameterEvent {
            stamp: ros2_client::builtin_interfaces::Time::new(stamp.sec, stamp.nanosec),
            node: self.fq_name.clone(),
            new_parameters: new,
            changed_parameters: changed,
            deleted_parameters: vec![],
        };
        if let Err(e) = self.events.publish(ev) {
            crate::node_warn!("cannot publish a ParameterEvent: {e:?}");
        }
    }

    /// The start-up event: every parameter in `new_parameters`, as rclcpp publishes
    /// when it declares them.
    pub fn publish_initial(&self, store: &ParamStore, stamp: axode_msg::std::Time) {
        self.event(stamp, store.all_raw(), vec![]);
    }

    fn set_one(
        &self,
        store: &mut ParamStore,
        apply: &mut dyn Apply,
        params: &[raw::Parameter],
    ) -> raw::SetParametersResult {
        let what = params
            .iter()
            .map(|p| p.name.as_str())
            .collect::<Vec<_>>()
            .join(", ");
        match store.set_atomically(params, apply) {
            Ok(set) => {
                let shown: Vec<String> = set
                    .iter()
                    .map(|p| {
                        let v = store.get(&p.name).map(show).unwrap_or_default();
                        format!("{} = {v}", p.name)
                    })
                    .collect();
                crate::node_info!("parameter set: {}", shown.join(", "));
                // Stamped after the set (a set of use_sim_time already takes the new
                // clock).
                self.event(apply.now(), vec![], set);
                ok()
            }
            Err(reason) => {
                crate::node_warn!("refused to set {what}: {reason}");
                refused(reason.to_string())
            }
        }
    }

    /// Answers at most one request of service `k`; true if there was one.
    fn serve(&self, k: usize, store: &mut ParamStore, apply: &mut dyn Apply) -> bool {
        macro_rules! take {
            ($server:expr) => {
                match $server.receive_request() {
                    Ok(Some(r)) => r,
                    Ok(None) => return false,
                    Err(e) => {
                        crate::node_warn!("bad {} request: {e:?}", SERVICES[k]);
                        return true;
                    }
                }
            };
        }
        macro_rules! reply {
            ($server:expr, $id:expr, $resp:expr) => {
                if let Err(e) = $server.send_response($id, $resp) {
                    crate::node_warn!("cannot answer a {} request: {e:?}", SERVICES[k]);
                }
            };
        }
        match k {
            0 => {
                let (id, req) = take!(self.get);
                let values = store.get_values(&req.names);
                reply!(self.get, id, GetParametersResponse { values });
            }
            1 => {
                let (id, req) = take!(self.types);
                let values = store.get_types(&req.names);
                reply!(self.types, id, GetParameterTypesResponse { values });
            }
            2 => {
                let (id, req) = take!(self.set);
                // Each parameter on its own, as rclcpp's set_parameters.
                let results = req
                    .parameter
                    .iter()
                    .map(|p| self.set_one(store, apply, std::slice::from_ref(p)))
                    .collect();
                reply!(self.set, id, SetParametersResponse { results });
            }
            3 => {
                let (id, req) = take!(self.set_atomic);
                let result = if req.parameter.is_empty() {
                    ok()
                } else {
                    self.set_one(store, apply, &req.parameter)
                };
                reply!(
                    self.set_atomic,
                    id,
                    SetParametersAtomicallyResponse { result }
                );
            }
            4 => {
                let (id, req) = take!(self.list);
                let result = store.list(&req.prefixes, req.depth);
                reply!(self.list, id, ListParametersResponse { result });
            }
            _ => {
                let (id, req) = take!(self.describe);
                let values = store.describe(&req.names);
                reply!(self.describe, id, DescribeParametersResponse { values });
            }
        }
        true
    }

    /// Answers pending requests without blocking, at most `budget` of them (round
    /// robin over the services); returns true when the budget was used up (more may be
    /// waiting: poll again soon).
    pub fn poll(&self, store: &mut ParamStore, apply: &mut dyn Apply, budget: usize) -> bool {
        let mut handled = 0;
        loop {
            let mut any = false;
            for k in 0..SERVICES.len() {
                if handled >= budget {
                    return true;
                }
                if self.serve(k, store, apply) {
                    handled += 1;
                    any = true;
                }
            }
            if !any {
                return false;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::engine::Analyzer;
    use crate::params::{defaults, PairSelection};

    fn resolved(cli: &[(&str, &str)]) -> Params {
        let mut p = defaults();
        for (k, v) in cli {
            p.set(k, ParamValue::parse_cli(v));
        }
        p
    }

    fn par(name: &str, v: RosValue) -> raw::Parameter {
        raw::Parameter {
            name: name.into(),
            value: v.into(),
        }
    }

    fn strings(v: &[&str]) -> Vec<String> {
        v.iter().map(|s| s.to_string()).collect()
    }

    #[test]
    fn mapping_follows_rmw_implementation() {
        assert_eq!(
            mapping_for(Some("rmw_cyclonedds_cpp")),
            ServiceMapping::Cyclone
        );
        assert_eq!(
            mapping_for(Some("rmw_fastrtps_cpp")),
            ServiceMapping::Enhanced
        );
        assert_eq!(
            mapping_for(Some("rmw_connextdds")),
            ServiceMapping::Enhanced
        );
        assert_eq!(mapping_for(Some("")), ServiceMapping::Enhanced);
        assert_eq!(mapping_for(None), ServiceMapping::Enhanced);
    }

    #[test]
    fn every_parameter_is_declared_typed_and_described() {
        let d = defaults();
        let names: Vec<&String> = d.iter().map(|(k, _)| k).collect();
        assert_eq!(names.len(), SPECS.len());
        for s in SPECS {
            assert!(d.get(s.name).is_some(), "{} has no default", s.name);
            assert!(!s.description.is_empty());
        }
        let store = ParamStore::new(&d).unwrap();
        let all = store.names();
        assert_eq!(all.len(), SPECS.len());
        let types = store.get_types(&all);
        assert!(types.iter().all(|&t| t != raw::ParameterType::NOT_SET));
        let desc = store.describe(&all);
        for (n, dsc) in all.iter().zip(&desc) {
            let s = spec_of(n).unwrap();
            assert_eq!(&dsc.name, n);
            assert_eq!(dsc.read_only, !s.runtime, "{n}");
            assert_eq!(dsc.r#type, rcl_type(store.get(n).unwrap()));
            assert!(!dsc.description.is_empty());
        }
        // The runtime ones the node promises.
        for n in [
            "max_rate",
            "pairs",
            "base_frame",
            "robot_description",
            "urdf_path",
            "marker.axis_length",
            "marker.line_width",
            "marker.color_by_pitch",
            "marker.labels",
            "marker.instant_centres",
            "marker.max_pairs",
        ] {
            assert!(spec_of(n).unwrap().runtime, "{n}");
        }
        for n in [
            "joint_states_qos",
            "ipc.enabled",
            "logger.enabled",
            "demo.rate",
        ] {
            assert!(!spec_of(n).unwrap().runtime, "{n}");
        }
        assert_eq!(store.all_raw().len(), SPECS.len());
    }

    #[test]
    fn store_holds_the_resolved_values_typed() {
        let p = resolved(&[
            ("max_rate", "30"),
            ("pairs", "[ground/crank, ground/rocker]"),
            ("some_other_node_param", "1"),
        ]);
        let store = ParamStore::new(&p).unwrap();
        // An integer for a double parameter is stored as a double (as the start-up reads it).
        assert_eq!(store.get("max_rate"), Some(&ParamValue::Double(30.0)));
        assert_eq!(store.node_params().max_rate, 30.0);
        assert_eq!(
            store.get("pairs"),
            Some(&ParamValue::StringArray(strings(&[
                "ground/crank",
                "ground/rocker"
            ])))
        );
        // Undeclared overrides are not parameters of the node.
        assert!(store.get("some_other_node_param").is_none());
        let v = store.get_values(&strings(&["max_rate", "pairs", "nope"]));
        assert_eq!(RosValue::from(v[0].clone()), RosValue::Double(30.0));
        assert_eq!(
            RosValue::from(v[1].clone()),
            RosValue::StringArray(strings(&["ground/crank", "ground/rocker"]))
        );
        assert_eq!(v[2].ptype, raw::ParameterType::NOT_SET);
        assert_eq!(
            store.get_types(&strings(&["max_rate", "pairs", "marker.labels", "nope"])),
            vec![3, 9, 1, 0]
        );
        let d = store.describe(&strings(&["pairs", "nope"]));
        assert!(d[0].dynamic_typing && !d[0].read_only);
        assert_eq!(d[1].r#type, 0);
        // The start-up rules and their messages still apply.
        let bad = resolved(&[("max_rate", "-1")]);
        assert!(ParamStore::new(&bad)
            .unwrap_err()
            .to_string()
            .contains("max_rate"));
    }

    #[test]
    fn list_parameters_as_rclcpp() {
        let store = ParamStore::new(&defaults()).unwrap();
        let all = store.list(&[], 0);
        assert_eq!(all.names.len(), SPECS.len());
        assert_eq!(
            all.prefixes,
            strings(&["axodes", "demo", "ipc", "logger", "marker", "tolerance"])
        );
        let top = store.list(&[], 1);
        assert!(top.names.contains(&"max_rate".to_string()));
        assert!(!top.names.iter().any(|n| n.contains('.')));
        let marker = store.list(&strings(&["marker"]), 0);
        assert_eq!(
            marker.names,
            strings(&[
                "marker.axis_length",
                "marker.color_by_pitch",
                "marker.instant_centres",
                "marker.labels",
                "marker.line_width",
                "marker.max_pairs"
            ])
        );
        assert_eq!(marker.prefixes, strings(&["marker"]));
        // `logger` is not a prefix of `logger_config`.
        let logger = store.list(&strings(&["logger"]), 0);
        assert!(logger.names.iter().all(|n| n.starts_with("logger.")));
        let one = store.list(&strings(&["max_rate"]), 0);
        assert_eq!(one.names, strings(&["max_rate"]));
    }

    #[test]
    fn sets_are_checked_like_the_start_up_values() {
        let mut store = ParamStore::new(&defaults()).unwrap();
        let before = store.clone();
        let cases: Vec<(raw::Parameter, &str)> = vec![
            (
                par("max_rate", RosValue::String("fast".into())),
                "must be a double, not a string",
            ),
            (
                par("max_rate", RosValue::Double(-1.0)),
                "max_rate` must be >= 0",
            ),
            (
                par("max_rate", RosValue::Double(f64::NAN)),
                "max_rate` must be >= 0",
            ),
            (
                par("marker.labels", RosValue::Integer(1)),
                "must be a bool, not an integer",
            ),
            (
                par("marker.line_width", RosValue::Double(-0.1)),
                "line_width` must be >= 0",
            ),
            (
                par("pairs", RosValue::String("ground-crank".into())),
                "not `link_a/link_b`",
            ),
            (
                par("pairs", RosValue::StringArray(strings(&["a/a"]))),
                "of two links",
            ),
            (
                par("pairs", RosValue::Integer(3)),
                "must be a string or a string array",
            ),
            (
                par("pairs", RosValue::ByteArray(vec![1])),
                "not a byte array",
            ),
            (
                par("joint_states_qos", RosValue::String("reliable".into())),
                "read-only",
            ),
            (par("ipc.enabled", RosValue::Boolean(false)), "read-only"),
            (par("demo.rate", RosValue::Double(10.0)), "read-only"),
            (
                par("no_such_parameter", RosValue::Double(1.0)),
                "not declared",
            ),
            (par("max_rate", RosValue::NotSet), "cannot be undeclared"),
        ];
        for (p, want) in cases {
            let err = store
                .set_atomically(std::slice::from_ref(&p), &mut AcceptAll)
                .unwrap_err()
                .to_string();
            assert!(err.contains(want), "{}: {err:?} lacks {want:?}", p.name);
            assert!(!err.is_empty());
            assert_eq!(store.values, before.values);
            assert_eq!(store.node, before.node);
        }
        // Valid ones, an integer for a double included.
        let set = store
            .set_atomically(&[par("max_rate", RosValue::Integer(25))], &mut AcceptAll)
            .unwrap();
        assert_eq!(set.len(), 1);
        assert_eq!(RosValue::from(set[0].value.clone()), RosValue::Double(25.0));
        assert_eq!(store.node_params().max_rate, 25.0);
        store
            .set_atomically(
                &[par(
                    "pairs",
                    RosValue::StringArray(strings(&["ground/crank"])),
                )],
                &mut AcceptAll,
            )
            .unwrap();
        assert_eq!(
            store.node_params().pairs,
            PairSelection::Explicit(vec![("ground".into(), "crank".into())])
        );
        store
            .set_atomically(
                &[par("pairs", RosValue::String("ground".into()))],
                &mut AcceptAll,
            )
            .unwrap();
        assert_eq!(store.node_params().pairs, PairSelection::Ground);
        assert_eq!(store.get_types(&strings(&["pairs"])), vec![4]);
    }

    /// Start-up values are refused as a set is, for the same reasons in the same words
    /// (the table's checks). A deliberate change: start-up used to word a wrong type
    /// otherwise (`must be a number, not a string`, `not a integer`; `pairs` and
    /// `logger.formats` had their own messages), and refused `pairs: []`, which a set
    /// took (an empty selection, as `pairs: ""`).
    #[test]
    fn start_up_values_are_refused_as_sets_are() {
        let store = ParamStore::new(&defaults()).unwrap();
        for (name, v) in [
            ("max_rate", ParamValue::String("fast".into())),
            ("max_rate", ParamValue::Double(-1.0)),
            ("marker.line_width", ParamValue::Double(f64::NAN)),
            ("marker.labels", ParamValue::Integer(1)),
            ("base_frame", ParamValue::IntegerArray(vec![1])),
            ("pairs", ParamValue::Integer(3)),
            ("pairs", ParamValue::String("a-b".into())),
        ] {
            let mut p = defaults();
            p.set(name, v.clone());
            let at_start = ParamStore::new(&p).unwrap_err().to_string();
            let on_set = store
                .clone()
                .set_atomically(&[raw_parameter(name, &v)], &mut AcceptAll)
                .unwrap_err()
                .to_string();
            assert_eq!(at_start, on_set, "{name} = {v:?}");
        }
        for (cli, want) in [
            (
                ("max_rate", "fast"),
                "parameter `max_rate` must be a double, not a string",
            ),
            (
                ("cpu_affinity", "1"),
                "parameter `cpu_affinity` must be an integer array, not an integer",
            ),
            (
                ("logger.formats", "1"),
                "parameter `logger.formats` must be a string or a string array, not an integer",
            ),
        ] {
            assert_eq!(
                ParamStore::new(&resolved(&[cli])).unwrap_err().to_string(),
                want
            );
        }
        let empty = ParamStore::new(&resolved(&[("pairs", "[]")])).unwrap();
        assert_eq!(empty.node_params().pairs, PairSelection::Explicit(vec![]));
    }

    #[test]
    fn atomic_sets_are_all_or_nothing() {
        let mut store = ParamStore::new(&defaults()).unwrap();
        let before = store.clone();
        let err = store
            .set_atomically(
                &[
                    par("max_rate", RosValue::Double(10.0)),
                    par("marker.labels", RosValue::Boolean(false)),
                    par("max_rate", RosValue::Double(-3.0)),
                ],
                &mut AcceptAll,
            )
            .unwrap_err()
            .to_string();
        assert!(err.contains("max_rate"));
        assert_eq!(store.values, before.values);
        let err = store
            .set_atomically(
                &[
                    par("marker.labels", RosValue::Boolean(false)),
                    par("ipc.enabled", RosValue::Boolean(false)),
                ],
                &mut AcceptAll,
            )
            .unwrap_err()
            .to_string();
        assert!(err.starts_with("read-only"));
        assert_eq!(store.values, before.values);
        // All valid: every one applied, the last value of a repeated name wins.
        let set = store
            .set_atomically(
                &[
                    par("max_rate", RosValue::Double(10.0)),
                    par("marker.labels", RosValue::Boolean(false)),
                    par("max_rate", RosValue::Double(20.0)),
                ],
                &mut AcceptAll,
            )
            .unwrap();
        assert_eq!(set.len(), 2);
        assert_eq!(store.node_params().max_rate, 20.0);
        assert!(!store.node_params().marker.labels);
    }

    /// The running node's side of a set, without DDS: the engine re-selects.
    struct EngineApply(Analyzer, usize);

    impl Apply for EngineApply {
        fn apply(&mut self, old: &NodeParams, new: &NodeParams) -> Result<(), ApplyError> {
            self.1 += 1;
            if old.pairs != new.pairs || old.base_frame != new.base_frame {
                self.0.reselect(&new.base_frame, &new.pairs)?;
            }
            Ok(())
        }
    }

    #[test]
    fn links_are_checked_against_the_running_model() {
        let path = format!("{}/../../urdf/fourbar.urdf", env!("CARGO_MANIFEST_DIR"));
        let model = axode_core::urdf::load_file(std::path::Path::new(&path)).unwrap();
        let engine = Analyzer::new(model, "", &PairSelection::All).unwrap();
        let all = engine.pairs().len();
        assert_eq!(all, 6);
        let mut live = EngineApply(engine, 0);
        let mut store = ParamStore::new(&defaults()).unwrap();
        let before = store.clone();
        for (p, want) in [
            (
                par(
                    "pairs",
                    RosValue::StringArray(strings(&["ground/crank", "ground/nope"])),
                ),
                "`nope` is not a link",
            ),
            (
                par("base_frame", RosValue::String("nowhere".into())),
                "base_frame `nowhere`",
            ),
        ] {
            let err = store
                .set_atomically(std::slice::from_ref(&p), &mut live)
                .unwrap_err()
                .to_string();
            assert!(err.contains(want), "{err}");
            assert_eq!(store.values, before.values);
            assert_eq!(live.0.pairs().len(), all);
            assert_eq!(live.0.base_frame(), "ground");
        }
        // An atomic set whose second entry the model refuses changes nothing either.
        let err = store
            .set_atomically(
                &[
                    par("max_rate", RosValue::Double(5.0)),
                    par("pairs", RosValue::StringArray(strings(&["ground/ghost"]))),
                ],
                &mut live,
            )
            .unwrap_err()
            .to_string();
        assert!(err.contains("ghost"));
        assert_eq!(store.node_params().max_rate, 100.0);
        store
            .set_atomically(
                &[par(
                    "pairs",
                    RosValue::StringArray(strings(&["ground/crank"])),
                )],
                &mut live,
            )
            .unwrap();
        assert_eq!(live.0.pairs().len(), 1);
        assert_eq!(live.0.pairs()[0].label(), "ground/crank");
        store
            .set_atomically(
                &[
                    par("base_frame", RosValue::String("crank".into())),
                    par("pairs", RosValue::String("ground".into())),
                ],
                &mut live,
            )
            .unwrap();
        assert_eq!(live.0.base_frame(), "crank");
        // `ground` = every link relative to the base frame's body.
        assert!(live.0.pairs().iter().all(|p| p.a_name == "crank"));
        assert_eq!(live.0.pairs().len(), 3);
    }

    /// Both mappings build the six servers and the event writer (no wire test of
    /// Enhanced here: the Python peer speaks Cyclone's).
    #[test]
    fn servers_build_with_either_mapping() {
        use ros2_client::dds::rustdds::DomainParticipantBuilder;
        use ros2_client::{Context, NodeName, NodeOptions};
        use std::net::{IpAddr, Ipv4Addr};
        let dp = DomainParticipantBuilder::new(198)
            .with_only_networks([IpAddr::V4(Ipv4Addr::LOCALHOST)])
            .build()
            .unwrap();
        let ctx = Context::from_domain_participant(dp).unwrap();
        let topic = ctx.get_parameter_events_topic();
        for (node, mapping) in [
            ("axode_enhanced", ServiceMapping::Enhanced),
            ("axode_cyclone", ServiceMapping::Cyclone),
        ] {
            let names = Names::new(node, "/unit", vec![]).unwrap();
            let mut n = ctx
                .new_node(
                    NodeName::new("/unit", node).unwrap(),
                    NodeOptions::new().enable_rosout(false),
                )
                .unwrap();
            let s = ParamServers::new(&mut n, &topic, &names, mapping).unwrap();
            assert_eq!(s.mapping(), mapping);
            let store = ParamStore::new(&defaults()).unwrap();
            // Nothing pending: a poll answers nothing and does not block.
            let t0 = std::time::Instant::now();
            assert!(!s.poll(&mut store.clone(), &mut AcceptAll, 4));
            assert!(t0.elapsed() < std::time::Duration::from_secs(1));
            s.publish_initial(&store, axode_msg::std::Time::now());
        }
    }
}

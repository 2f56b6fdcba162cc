//! The DDS side of the node: the ros2-client context (domain from `ROS_DOMAIN_ID`,
//! loopback only when `ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST` or `ROS_LOCALHOST_ONLY=1`),
//! the subscriptions, the publishers, and the `impl Message` of the message structs.

use super::clock::NodeClock;
use super::engine::Analyzer;
use super::names::{token, Names, NamesError};
use super::params::NodeParams;
use super::qos;
use axode_msg::axode::ScrewAxisArray;
use axode_msg::cdr::Encoded;
use axode_msg::geometry::TwistStamped;
use axode_msg::rosgraph::Clock;
use axode_msg::sensor::JointState;
use axode_msg::std::{RosString, Time};
use axode_msg::visualization::MarkerArray;
use axode_msg::{RosMessage, Shared};
use ros2_client::dds::rustdds::mio1::{Events, Interest, Poll, Token};
use ros2_client::dds::rustdds::DomainParticipantBuilder;
use ros2_client::{
    Context, Gid, MessageTypeName, Name, Node, NodeName, NodeOptions, Publisher, QosProfile,
    Subscription,
};
use std::net::{IpAddr, Ipv4Addr};
use std::time::Duration;

/// Errors creating the node's DDS entities.
#[derive(Debug, thiserror::Error)]
pub enum DdsError {
    /// `ROS_DOMAIN_ID` is not a domain id.
    #[error("ROS_DOMAIN_ID `{value}` is not a domain id (0..232)")]
    DomainId {
        /// The variable's value.
        value: String,
    },
    /// A ros2-client or RustDDS call failed.
    #[error("{what}: {detail}")]
    Call {
        /// What was being done (`cannot create the node`).
        what: &'static str,
        /// The library's error, as its `Debug` shows it.
        detail: String,
    },
    /// A parameter service could not be created.
    #[error("cannot create the service {service}: {detail}")]
    Service {
        /// The service's full name.
        service: String,
        /// The library's error, as its `Debug` shows it.
        detail: String,
    },
    /// The spinner's thread could not be started.
    #[error("cannot start the node's spinner: {source}")]
    Spinner {
        /// The cause.
        source: std::io::Error,
    },
    /// A topic or service name is invalid.
    #[error(transparent)]
    Names(#[from] NamesError),
    /// The poll of the loop (creating it, registering a reader).
    #[error(transparent)]
    Poll(#[from] std::io::Error),
}

/// The [`DdsError::Call`] of a failed call doing `what`.
pub(crate) fn err<E: std::fmt::Debug>(what: &'static str) -> impl FnOnce(E) -> DdsError {
    move |e| DdsError::Call {
        what,
        detail: format!("{e:?}"),
    }
}

fn type_name<M: RosMessage>() -> MessageTypeName {
    MessageTypeName::new(M::PACKAGE, M::NAME)
}

/// ROS_DOMAIN_ID (0 when unset; an error when not a number in 0..=232).
pub fn domain_id() -> Result<u16, DdsError> {
    match std::env::var("ROS_DOMAIN_ID") {
        Err(_) => Ok(0),
        Ok(s) if s.trim().is_empty() => Ok(0),
        Ok(s) => s
            .trim()
            .parse::<u16>()
            .ok()
            .filter(|d| *d <= 232)
            .ok_or_else(|| DdsError::DomainId { value: s.clone() }),
    }
}

/// Should discovery stay on this host? `ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST` (Iron and
/// later) or `ROS_LOCALHOST_ONLY=1` (Humble); `default` when neither is set.
pub fn localhost_only(default: bool) -> bool {
    match std::env::var("ROS_AUTOMATIC_DISCOVERY_RANGE")
        .ok()
        .as_deref()
    {
        Some("LOCALHOST") => return true,
        Some("SUBNET") | Some("SYSTEM_DEFAULT") | Some("OFF") => return false,
        _ => {}
    }
    match std::env::var("ROS_LOCALHOST_ONLY").ok().as_deref() {
        Some("1") => true,
        Some("0") => false,
        _ => default,
    }
}

/// A ros2-client context honouring ROS_DOMAIN_ID and the localhost variables.
pub fn context(localhost_default: bool) -> Result<(Context, u16, bool), DdsError> {
    let domain = domain_id()?;
    let local = localhost_only(localhost_default);
    let mut b = DomainParticipantBuilder::new(domain);
    if local {
        b = b.with_only_networks([IpAddr::V4(Ipv4Addr::LOCALHOST)]);
    }
    let dp = b
        .build()
        .map_err(err("cannot create the DDS participant"))?;
    let ctx =
        Context::from_domain_participant(dp).map_err(err("cannot create the ROS 2 context"))?;
    Ok((ctx, domain, local))
}

const JS: Token = Token(1);
const DESC: Token = Token(2);
/// Tokens of the six parameter services: 16..22.
const PARAMS_FIRST_TOKEN: usize = 16;

/// The writer of one pair's `~/twist/<a>/<b>`, handed encoded twists.
type TwistPublisher = Publisher<Shared<Encoded<TwistStamped>>>;

/// Every DDS entity of the node.
pub struct Dds {
    /// Domain in use.
    pub domain_id: u16,
    /// Bound to 127.0.0.1.
    pub localhost_only: bool,
    /// Resolved joint_states topic.
    pub joint_states_topic: String,
    /// The node receives its own demo joint states over DDS.
    pub self_delivery: bool,
    poll: Poll,
    events: Events,
    js_sub: Subscription<JointState>,
    desc_sub: Option<Subscription<RosString>>,
    /// MarkerArrays, encoded by the node ([`Encoded`]): the hot path of every update.
    markers: Publisher<Shared<Encoded<MarkerArray>>>,
    axes: Publisher<Shared<Encoded<ScrewAxisArray>>>,
    /// `~/axodes`: the live axodes (MarkerArray), when `axodes.window` is on.
    axodes: Publisher<Shared<Encoded<MarkerArray>>>,
    /// Per selected pair, its twist publisher.
    /// Per selected pair: its writer, or none beyond `max_twist_topics`.
    twists: Vec<Option<TwistPublisher>>,
    demo_pub: Option<Publisher<JointState>>,
    demo_gid: Option<Gid>,
    /// ROS time: the system clock, or `/clock` with `use_sim_time`.
    clock: NodeClock,
    /// The node (None only while dropping: it goes first, which stops the spinner).
    node: Option<Node>,
    /// ros2-client's spinner: it keeps the node's record of which remote readers match
    /// each publisher (`Publisher::get_subscription_count`); it ends when `node` is
    /// dropped.
    spinner: Option<std::thread::JoinHandle<()>>,
    // Dropped last.
    _ctx: Context,
}

/// The reader of `/clock` (remappable, `-r /clock:=...`), with rclcpp's clock QoS.
fn clock_subscription(node: &mut Node, names: &Names) -> Result<Subscription<Clock>, DdsError> {
    let full = names.resolve("/clock")?;
    let n = Name::parse(&full).map_err(err("topic name"))?;
    let q = qos::clock();
    let t = node
        .create_topic(&n, type_name::<Clock>(), &q)
        .map_err(err("cannot create the /clock topic"))?;
    node.create_subscription::<Clock>(&t, Some(q))
        .map_err(err("cannot subscribe to /clock"))
}

impl Drop for Dds {
    /// The node first (its spinner then ends: wait for it, bounded), then the rest.
    fn drop(&mut self) {
        drop(self.node.take());
        if let Some(spinner) = self.spinner.take() {
            let t0 = std::time::Instant::now();
            while !spinner.is_finished() && t0.elapsed() < Duration::from_secs(2) {
                std::thread::sleep(Duration::from_millis(5));
            }
        }
    }
}

impl Dds {
    /// The node; present from `new` until the drop.
    fn node(&self) -> &Node {
        self.node
            .as_ref()
            .expect("the node lives until Dds is dropped")
    }

    fn node_mut(&mut self) -> &mut Node {
        self.node
            .as_mut()
            .expect("the node lives until Dds is dropped")
    }

    /// Creates the node, the subscriptions and the fixed publishers.
    pub fn new(names: &Names, p: &NodeParams, demo: bool) -> Result<Dds, DdsError> {
        let (ctx, domain_id, localhost_only) = context(demo)?;
        let node_name = NodeName::new(&names.namespace, &names.node).map_err(err("node name"))?;
        let mut node = ctx
            .new_node(
                node_name,
                NodeOptions::new()
                    .enable_rosout(false)
                    // The node serves its parameters itself (param_services.rs).
                    .start_parameter_services(false),
            )
            .map_err(err("cannot create the node"))?;
        let spinner = node
            .spinner()
            .map_err(err("cannot create the node's spinner"))?;
        let spinner = std::thread::Builder::new()
            .name("axode-spinner".into())
            .spawn(move || {
                if let Err(e) = futures::executor::block_on(spinner.spin()) {
                    crate::node_warn!("the node's spinner stopped: {e:?}");
                }
            })
            .map_err(|source| DdsError::Spinner { source })?;
        let topic = |node: &mut Node, name: &str, ty: MessageTypeName, q: &QosProfile| {
            let full = names.resolve(name)?;
            let n = Name::parse(&full).map_err(err("topic name"))?;
            node.create_topic(&n, ty, q)
                .map_err(err("cannot create a topic"))
                .map(|t| (t, full))
        };
        let js_qos = qos::joint_states(p.joint_states_qos);
        let (js_topic, joint_states_topic) = topic(
            &mut node,
            "joint_states",
            type_name::<JointState>(),
            &js_qos,
        )?;
        let mut js_sub = node
            .create_subscription::<JointState>(&js_topic, Some(js_qos))
            .map_err(err("cannot subscribe to joint_states"))?;
        let poll = Poll::new()?;
        poll.registry()
            .register(&mut js_sub, JS, Interest::READABLE)?;
        let desc_sub = if p.robot_description_topic.is_empty() {
            None
        } else {
            let q = qos::robot_description();
            let (t, _) = topic(
                &mut node,
                &p.robot_description_topic,
                type_name::<RosString>(),
                &q,
            )?;
            let mut s = node
                .create_subscription::<RosString>(&t, Some(q))
                .map_err(err("cannot subscribe to robot_description"))?;
            poll.registry().register(&mut s, DESC, Interest::READABLE)?;
            Some(s)
        };
        let out = qos::output();
        let (mt, _) = topic(&mut node, "~/markers", type_name::<MarkerArray>(), &out)?;
        let markers = node
            .create_publisher(&mt, Some(out.clone()))
            .map_err(err("cannot publish markers"))?;
        let (xt, _) = topic(&mut node, "~/axodes", type_name::<MarkerArray>(), &out)?;
        let axodes = node
            .create_publisher(&xt, Some(out.clone()))
            .map_err(err("cannot publish axodes"))?;
        let (at, _) = topic(&mut node, "~/axes", type_name::<ScrewAxisArray>(), &out)?;
        let axes = node
            .create_publisher(&at, Some(out.clone()))
            .map_err(err("cannot publish axes"))?;
        let demo_pub = if demo {
            let (t, _) = topic(&mut node, "joint_states", type_name::<JointState>(), &out)?;
            Some(
                node.create_publisher::<JointState>(&t, Some(out.clone()))
                    .map_err(err("cannot publish joint_states"))?,
            )
        } else {
            None
        };
        let demo_gid = demo_pub.as_ref().map(|p| p.gid());
        let mut clock = NodeClock::system();
        if p.use_sim_time {
            clock.set_source(Some(clock_subscription(&mut node, names)?));
        }
        Ok(Dds {
            domain_id,
            localhost_only,
            joint_states_topic,
            self_delivery: false,
            poll,
            events: Events::with_capacity(16),
            js_sub,
            desc_sub,
            markers,
            axes,
            axodes,
            twists: Vec::new(),
            demo_pub,
            demo_gid,
            clock,
            node: Some(node),
            spinner: Some(spinner),
            _ctx: ctx,
        })
    }

    /// ROS time now (see [`NodeClock::now`]).
    pub fn now(&self) -> Time {
        self.clock.now()
    }

    /// A `/clock` reader for `use_sim_time` (not yet the clock's source: see
    /// [`Dds::set_clock_source`]).
    pub fn clock_subscription(&mut self, names: &Names) -> Result<Subscription<Clock>, DdsError> {
        clock_subscription(self.node_mut(), names)
    }

    /// The clock's source: `/clock` (`Some`, from [`Dds::clock_subscription`]) or the
    /// system clock (`None`).
    pub fn set_clock_source(&mut self, sub: Option<Subscription<Clock>>) {
        self.clock.set_source(sub);
    }

    /// Creates one TwistStamped publisher per selected pair, `~/twist/<a>/<b>`.
    pub fn set_pairs(&mut self, names: &Names, e: &Analyzer, cap: usize) -> Result<(), DdsError> {
        self.twists.clear();
        let out = qos::output();
        let mut shown = Vec::new();
        axode_core::analyzer::shown_pairs(e.pairs().iter(), e.base_frame(), cap, &mut shown);
        for (p, shown) in e.pairs().iter().zip(shown) {
            if !shown {
                self.twists.push(None);
                continue;
            }
            let name = format!("~/twist/{}/{}", token(&p.a_name), token(&p.b_name));
            let full = names.resolve(&name)?;
            let n = Name::parse(&full).map_err(err("topic name"))?;
            let node = self.node_mut();
            let t = node
                .create_topic(&n, type_name::<TwistStamped>(), &out)
                .map_err(err("cannot create a twist topic"))?;
            let publ = node
                .create_publisher(&t, Some(out.clone()))
                .map_err(err("cannot publish a twist"))?;
            self.twists.push(Some(publ));
        }
        Ok(())
    }

    /// Creates the parameter services and the `/parameter_events` writer on the node
    /// and registers the services with the loop's poll (a request wakes the loop).
    pub fn param_servers(
        &mut self,
        names: &Names,
        mapping: ros2_client::ServiceMapping,
    ) -> Result<super::param_services::ParamServers, DdsError> {
        let topic = self._ctx.get_parameter_events_topic();
        let mut s =
            super::param_services::ParamServers::new(self.node_mut(), &topic, names, mapping)?;
        s.register(self.poll.registry(), PARAMS_FIRST_TOKEN)?;
        Ok(s)
    }

    /// Waits for data or the timeout.
    pub fn wait(&mut self, timeout: Duration) {
        // An interrupted wait (a signal) is fine: the caller checks its flag.
        let _ = self.poll.poll(&mut self.events, Some(timeout));
    }

    /// The newest robot description received, if any.
    pub fn take_description(&mut self) -> Option<String> {
        let sub = self.desc_sub.as_ref()?;
        let mut last = None;
        for _ in 0..1000 {
            match sub.take() {
                Ok(Some((s, _))) => last = Some(s.data),
                Ok(None) => break,
                Err(e) => {
                    crate::node_warn!("bad robot_description sample: {e:?}");
                    break;
                }
            }
        }
        last
    }

    /// Appends up to `max` queued JointStates to `out`; the node's own demo messages are
    /// noted (self-delivery) and left out.
    pub fn take_joint_states(&mut self, out: &mut Vec<JointState>, max: usize) {
        for _ in 0..max {
            match self.js_sub.take() {
                Ok(Some((js, info))) => {
                    if self.demo_gid.is_some_and(|g| info.publisher_gid() == g) {
                        self.self_delivery = true;
                        out.push(js);
                    } else {
                        out.push(js);
                    }
                }
                Ok(None) => break,
                Err(e) => {
                    crate::node_warn!("undecodable JointState: {e:?}");
                }
            }
        }
    }

    /// Publishes a demo JointState.
    pub fn publish_joint_state(&self, js: &JointState) {
        if let Some(p) = &self.demo_pub {
            let _ = p.publish(js.clone());
        }
    }

    /// Publishes a marker array (a full send window drops it).
    pub fn publish_markers(&self, arr: &MarkerArray) {
        let _ = self.markers.publish(Encoded::of(arr).into());
    }

    /// Publishes an encoded marker array the caller keeps: the writer copies its bytes
    /// and drops its clone, so the caller's next [`Shared::reuse`] encodes the next array
    /// into the same buffer.
    pub fn publish_encoded_markers(&self, arr: &Shared<Encoded<MarkerArray>>) {
        let _ = self.markers.publish(arr.clone());
    }

    /// Does anyone subscribe to `~/axodes`?
    pub fn axodes_wanted(&self) -> bool {
        self.axodes.get_subscription_count(self.node()) > 0
    }

    /// Publishes the encoded live axodes the caller keeps (as
    /// [`Dds::publish_encoded_markers`]).
    pub fn publish_encoded_axodes(&self, arr: &Shared<Encoded<MarkerArray>>) {
        let _ = self.axodes.publish(arr.clone());
    }

    /// Does anyone subscribe to `~/markers`? Outputs nobody subscribes to are neither
    /// built nor sent (the rclcpp idiom `get_subscription_count() > 0`; all output topics
    /// are volatile, so a later subscriber misses nothing it could have had).
    pub fn markers_wanted(&self) -> bool {
        self.markers.get_subscription_count(self.node()) > 0
    }
}

impl super::update::OutputSink for Dds {
    fn markers_wanted(&self) -> bool {
        Dds::markers_wanted(self)
    }

    fn send_markers(&mut self, cdr: &Shared<Encoded<MarkerArray>>) {
        self.publish_encoded_markers(cdr);
    }

    fn axes_wanted(&self) -> bool {
        self.axes.get_subscription_count(self.node()) > 0
    }

    fn send_axes(&mut self, cdr: &Shared<Encoded<ScrewAxisArray>>) {
        let _ = self.axes.publish(cdr.clone());
    }

    fn twist_wanted(&self, i: usize) -> bool {
        self.twists
            .get(i)
            .and_then(Option::as_ref)
            .is_some_and(|p| p.get_subscription_count(self.node()) > 0)
    }

    fn send_twist(&mut self, i: usize, cdr: &Shared<Encoded<TwistStamped>>) {
        if let Some(Some(p)) = self.twists.get(i) {
            let _ = p.publish(cdr.clone());
        }
    }
}

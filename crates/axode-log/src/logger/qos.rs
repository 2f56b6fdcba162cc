//! The `offered_qos_profiles` of a recorded topic, as rosbag2 writes it: in a rosbag2
//! bag's `metadata.yaml` (per topic) and in the MCAP channel's metadata (the
//! `rosbag2_storage_mcap` plugin's `offered_qos_profiles` key), the same string: a YAML
//! list of profiles as yaml-cpp dumps rosbag2's `Rosbag2QoS` (rosbag2_storage `qos.cpp`).
//! Metadata version 5 (Humble, the version [`super::sink`] writes) has the policies as
//! the rmw enum numbers; durations as `{sec, nsec}`, the infinite ones as rmw's
//! `RMW_DURATION_INFINITE` (9223372036 s 854775807 ns), as the rmw layers report them.
//!
//! `ros2 bag play` offers each topic with the recorded profile: `/robot_description` is
//! recorded transient local and reliable ([`Profile::LATCHED`], robot_state_publisher's),
//! so the player latches it, and a node started after the player still gets the model.

/// rmw's `RMW_QOS_POLICY_*` numbers (metadata version <= 8).
const KEEP_LAST: u8 = 1;
const RELIABLE: u8 = 1;
const TRANSIENT_LOCAL: u8 = 1;
const VOLATILE: u8 = 2;
const AUTOMATIC: u8 = 1;
/// `RMW_DURATION_INFINITE`.
const INFINITE: (u64, u64) = (9_223_372_036, 854_775_807);

/// One offered profile (the policies a recorder records).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Profile {
    /// Keep-last depth.
    pub depth: u32,
    /// Reliable (else best effort).
    pub reliable: bool,
    /// Transient local (else volatile).
    pub transient_local: bool,
}

impl Profile {
    /// rclcpp's default, what the node's outputs offer (reliable, volatile, keep last 10),
    /// and what a replay of `/joint_states` should offer (reliable on a loopback loses
    /// nothing; the node's best-effort reader matches it as well).
    pub const OUTPUT: Profile = Profile {
        depth: 10,
        reliable: true,
        transient_local: false,
    };

    /// robot_state_publisher's `/robot_description`: reliable, transient local, keep last 1.
    pub const LATCHED: Profile = Profile {
        depth: 1,
        reliable: true,
        transient_local: true,
    };

    /// The profile as one item of rosbag2's `offered_qos_profiles` list (YAML, no
    /// trailing newline), for metadata version 5.
    pub fn yaml(&self) -> String {
        let (s, ns) = INFINITE;
        let t = |name: &str| format!("  {name}:\n    sec: {s}\n    nsec: {ns}\n");
        format!(
            "- history: {KEEP_LAST}\n  depth: {}\n  reliability: {}\n  durability: {}\n{}{}  liveliness: {AUTOMATIC}\n{}  avoid_ros_namespace_conventions: false",
            self.depth,
            if self.reliable { RELIABLE } else { 2 },
            if self.transient_local {
                TRANSIENT_LOCAL
            } else {
                VOLATILE
            },
            t("deadline"),
            t("lifespan"),
            t("liveliness_lease_duration"),
        )
    }
}

/// `s` as a double-quoted YAML scalar (as yaml-cpp writes `offered_qos_profiles` in
/// metadata.yaml: newlines as `\n`).
pub fn quoted(s: &str) -> String {
    let mut out = String::with_capacity(s.len() + 8);
    out.push('"');
    for c in s.chars() {
        match c {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            '\n' => out.push_str("\\n"),
            '\t' => out.push_str("\\t"),
            c if (c as u32) < 0x20 => out.push_str(&format!("\\x{:02x}", c as u32)),
            c => out.push(c),
        }
    }
    out.push('"');
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn profiles_parse_back_as_yaml_with_rmw_numbers() {
        let v: serde_yaml::Value = serde_yaml::from_str(&Profile::LATCHED.yaml()).unwrap();
        let p = &v[0];
        assert_eq!(p["history"], 1);
        assert_eq!(p["depth"], 1);
        assert_eq!(p["reliability"], 1);
        assert_eq!(p["durability"], 1);
        assert_eq!(p["liveliness"], 1);
        assert_eq!(p["deadline"]["sec"], 9_223_372_036u64);
        assert_eq!(p["lifespan"]["nsec"], 854_775_807u64);
        assert_eq!(p["avoid_ros_namespace_conventions"], false);
        let v: serde_yaml::Value = serde_yaml::from_str(&Profile::OUTPUT.yaml()).unwrap();
        assert_eq!(
            (&v[0]["durability"], &v[0]["depth"]),
            (&2.into(), &10.into())
        );
        // Quoted into metadata.yaml, it reads back as the same string.
        let doc = format!(
            "offered_qos_profiles: {}\n",
            quoted(&Profile::OUTPUT.yaml())
        );
        let d: serde_yaml::Value = serde_yaml::from_str(&doc).unwrap();
        assert_eq!(
            d["offered_qos_profiles"].as_str().unwrap(),
            Profile::OUTPUT.yaml()
        );
        let d: serde_yaml::Value =
            serde_yaml::from_str(&format!("k: {}\n", quoted("a\"b\\c\u{1}é"))).unwrap();
        assert_eq!(d["k"].as_str().unwrap(), "a\"b\\c\u{1}é");
    }
}

//! The command line of `axode_node`, with `--ros-args` handled as ROS 2 tools do:
//! `-r/--remap [node:]from:=to` (including `__node:=` and `__ns:=`), `-p/--param name:=value`,
//! `--params-file FILE`, and the flags rcl accepts and this node ignores
//! (`--log-level`, `--enclave`, `-e`, `--disable-rosout-logs`, ...). `--ros-args` runs to a
//! lone `--` or the end; anything before it is the node's own arguments.

use super::params::{ParamValue, Params};
use std::path::PathBuf;

/// A topic remap rule `from:=to`, optionally restricted to one node name.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Remap {
    /// Node name this rule applies to (`node:from:=to`), if any.
    pub node: Option<String>,
    /// Name to replace (as written; resolved against the node's namespace when used).
    pub from: String,
    /// Replacement.
    pub to: String,
}

/// Everything the command line says.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct NodeArgs {
    /// `--demo`: also publish `/joint_states` for the built-in mechanism.
    pub demo: bool,
    /// `--help`.
    pub help: bool,
    /// `--version`.
    pub version: bool,
    /// Seconds after which the node exits by itself (`--exit-after S`, for scripts).
    pub exit_after: Option<f64>,
    /// `-r __node:=NAME`.
    pub node_name: Option<String>,
    /// `-r __ns:=/NS`.
    pub namespace: Option<String>,
    /// Topic remaps in command-line order.
    pub remaps: Vec<Remap>,
    /// `--params-file` files in order (later files win).
    pub params_files: Vec<PathBuf>,
    /// `-p name:=value` in order (they win over files).
    pub params: Vec<(String, ParamValue)>,
    /// `--log-level LEVEL` or `--log-level NAME:=LEVEL`, in order (see `log::level_for`).
    pub log_levels: Vec<String>,
}

/// The usage text before the parameter list.
const USAGE_HEAD: &str = "\
usage: axode_node [--demo] [--exit-after SECONDS] [--ros-args ...]

The ROS 2 node of axode: the instantaneous screw axis of every selected link pair of a
closed-chain mechanism, from /joint_states, published as markers, twists and an axis array.

  --demo                also publish /joint_states, driving the built-in mechanism
  --exit-after SECONDS  stop by itself after this long
  --ros-args ... [--]   ROS 2 arguments: -r from:=to, -r __node:=NAME, -r __ns:=/NS,
                        -p name:=value, --params-file FILE, --log-level LEVEL
Environment: ROS_DOMAIN_ID, ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST or ROS_LOCALHOST_ONLY=1.
Parameters (-p name:=value or a --params-file; config/axode.yaml holds the defaults;
`name: type = default, constraints`; * = settable while the node runs):";

/// Width of the usage text.
const USAGE_WIDTH: usize = 90;

/// The usage text (`--help`): the options, then every parameter of
/// [`super::param_table::SPECS`] with its type, default, constraints and description.
/// Print it with `{}`, or take [`Usage::text`].
#[derive(Clone, Copy, Debug)]
pub struct Usage;

/// The usage text.
pub const USAGE: Usage = Usage;

impl Usage {
    /// The whole text.
    pub fn text(&self) -> String {
        self.to_string()
    }
}

/// `text` in lines of at most `width` characters (a longer word alone), the first after
/// `first`, the others after `rest`.
fn wrap(text: &str, first: &str, rest: &str, width: usize) -> String {
    let mut out = String::from(first);
    let mut indent = first.len();
    let mut len = 0;
    for word in text.split_whitespace() {
        if len > 0 && indent + len + 1 + word.chars().count() > width {
            out.push('\n');
            out.push_str(rest);
            indent = rest.len();
            len = 0;
        }
        if len > 0 {
            out.push(' ');
            len += 1;
        }
        out.push_str(word);
        len += word.chars().count();
    }
    out
}

impl std::fmt::Display for Usage {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(USAGE_HEAD)?;
        for s in super::param_table::SPECS {
            let star = if s.runtime { "*" } else { "" };
            let default = super::param_services::show(&s.default_value());
            let constraints = s.constraints();
            let constraints = if constraints.is_empty() {
                String::new()
            } else {
                format!(", {constraints}")
            };
            let head = format!(
                "{}{star}: {} = {default}{constraints}",
                s.name,
                s.kind.type_name()
            );
            write!(
                f,
                "\n{}\n{}",
                wrap(&head, "  ", "        ", USAGE_WIDTH),
                wrap(s.description, "      ", "      ", USAGE_WIDTH)
            )?;
        }
        Ok(())
    }
}

/// Errors of the command line.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum ArgsError {
    /// An option needs a value.
    #[error("{0} needs a value")]
    MissingValue(String),
    /// A `-r` rule is not `from:=to`.
    #[error("bad remap rule `{0}` (expected from:=to)")]
    BadRemap(String),
    /// A `-p` rule is not `name:=value`.
    #[error("bad parameter rule `{0}` (expected name:=value)")]
    BadParam(String),
    /// An unknown argument.
    #[error("unknown argument `{0}` (see --help)")]
    Unknown(String),
    /// A bad number.
    #[error("bad number `{0}` for {1}")]
    BadNumber(String, String),
}

fn split_rule(rule: &str) -> Option<(&str, &str)> {
    let (a, b) = rule.split_once(":=")?;
    (!a.is_empty()).then_some((a, b))
}

/// Parses the arguments after the program name.
pub fn parse(args: &[String]) -> Result<NodeArgs, ArgsError> {
    let mut out = NodeArgs::default();
    let mut i = 0;
    let mut ros = false;
    let value = |i: &mut usize, opt: &str| -> Result<String, ArgsError> {
        *i += 1;
        args.get(*i)
            .cloned()
            .ok_or_else(|| ArgsError::MissingValue(opt.to_string()))
    };
    while i < args.len() {
        let a = args[i].as_str();
        if ros {
            match a {
                "--" => ros = false,
                "--ros-args" => {}
                "-r" | "--remap" => {
                    let rule = value(&mut i, a)?;
                    let (from, to) =
                        split_rule(&rule).ok_or_else(|| ArgsError::BadRemap(rule.clone()))?;
                    // `node:from` restricts the rule to one node (rcl's syntax).
                    let (node, from) = match from.split_once(':') {
                        Some((n, f)) if !n.is_empty() && !n.starts_with('~') => {
                            (Some(n.to_string()), f)
                        }
                        _ => (None, from),
                    };
                    match from {
                        "__node" | "__name" => out.node_name = Some(to.to_string()),
                        "__ns" => out.namespace = Some(to.to_string()),
                        _ => out.remaps.push(Remap {
                            node,
                            from: from.to_string(),
                            to: to.to_string(),
                        }),
                    }
                }
                "-p" | "--param" => {
                    let rule = value(&mut i, a)?;
                    let (name, v) =
                        split_rule(&rule).ok_or_else(|| ArgsError::BadParam(rule.clone()))?;
                    // rcl accepts `node:name:=value`; this process has one node.
                    let name = name.rsplit_once(':').map_or(name, |(_, n)| n);
                    out.params
                        .push((name.to_string(), ParamValue::parse_cli(v)));
                }
                "--params-file" => out.params_files.push(PathBuf::from(value(&mut i, a)?)),
                "--log-level" => out.log_levels.push(value(&mut i, a)?),
                "--enclave" | "-e" | "--log-config-file" => {
                    value(&mut i, a)?;
                }
                "--disable-rosout-logs"
                | "--enable-rosout-logs"
                | "--disable-stdout-logs"
                | "--enable-stdout-logs"
                | "--disable-external-lib-logs"
                | "--enable-external-lib-logs" => {}
                other => return Err(ArgsError::Unknown(other.to_string())),
            }
        } else {
            match a {
                "--ros-args" => ros = true,
                "--demo" => out.demo = true,
                "-h" | "--help" => out.help = true,
                "-V" | "--version" => out.version = true,
                "--exit-after" => {
                    let v = value(&mut i, a)?;
                    let s: f64 = v
                        .parse()
                        .ok()
                        .filter(|s: &f64| s.is_finite() && *s >= 0.0)
                        .ok_or_else(|| ArgsError::BadNumber(v.clone(), a.to_string()))?;
                    out.exit_after = Some(s);
                }
                other => return Err(ArgsError::Unknown(other.to_string())),
            }
        }
        i += 1;
    }
    Ok(out)
}

/// Errors reading the `--params-file` files.
#[derive(Debug, thiserror::Error)]
pub enum ParamsFilesError {
    /// A file could not be read.
    #[error("cannot read params file {}: {source}", .path.display())]
    Read {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// A file is not a valid params file.
    #[error("{}: {source}", .path.display())]
    Parse {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: crate::params::ParamsFileError,
    },
}

impl NodeArgs {
    /// The parameters: `defaults`, then each params file, then `-p` rules, for the node
    /// `fq_node_name` (e.g. `/axode` or `/robot1/axode`).
    pub fn resolve_params(
        &self,
        defaults: Params,
        fq_node_name: &str,
    ) -> Result<Params, ParamsFilesError> {
        let mut p = defaults;
        for f in &self.params_files {
            let text = std::fs::read_to_string(f).map_err(|source| ParamsFilesError::Read {
                path: f.clone(),
                source,
            })?;
            p.merge_params_file(&text, fq_node_name)
                .map_err(|source| ParamsFilesError::Parse {
                    path: f.clone(),
                    source,
                })?;
        }
        for (k, v) in &self.params {
            p.set(k, v.clone());
        }
        Ok(p)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn s(v: &[&str]) -> Vec<String> {
        v.iter().map(|x| x.to_string()).collect()
    }

    #[test]
    fn ros_args_as_rcl_reads_them() {
        let a = parse(&s(&[
            "--demo",
            "--ros-args",
            "-r",
            "__node:=isa",
            "-r",
            "__ns:=/robot1",
            "-r",
            "joint_states:=/arm/joint_states",
            "--remap",
            "isa:~/markers:=/viz",
            "-p",
            "max_rate:=30.5",
            "--param",
            "pairs:=[link2/link5, link3/link6]",
            "-p",
            "axode:base_frame:=world",
            "--params-file",
            "/tmp/p.yaml",
            "--log-level",
            "debug",
            "--",
            "--exit-after",
            "2",
        ]))
        .unwrap();
        assert!(a.demo);
        assert_eq!(a.exit_after, Some(2.0));
        assert_eq!(a.node_name.as_deref(), Some("isa"));
        assert_eq!(a.namespace.as_deref(), Some("/robot1"));
        assert_eq!(
            a.remaps,
            vec![
                Remap {
                    node: None,
                    from: "joint_states".into(),
                    to: "/arm/joint_states".into()
                },
                Remap {
                    node: Some("isa".into()),
                    from: "~/markers".into(),
                    to: "/viz".into()
                }
            ]
        );
        assert_eq!(a.params[0], ("max_rate".into(), ParamValue::Double(30.5)));
        assert_eq!(
            a.params[1].1,
            ParamValue::StringArray(vec!["link2/link5".into(), "link3/link6".into()])
        );
        assert_eq!(
            a.params[2],
            ("base_frame".into(), ParamValue::String("world".into()))
        );
        assert_eq!(a.params_files, vec![PathBuf::from("/tmp/p.yaml")]);
    }

    #[test]
    fn help_lists_every_parameter_of_the_table() {
        use crate::param_services::show;
        use crate::param_table::SPECS;
        let text = USAGE.to_string();
        assert_eq!(text, USAGE.text());
        assert!(text.starts_with("usage: axode_node [--demo]"), "{text}");
        let list = &text[USAGE_HEAD.len()..];
        assert!(
            list.lines().all(|l| l.chars().count() <= USAGE_WIDTH),
            "{list}"
        );
        let words = |t: &str| t.split_whitespace().collect::<Vec<_>>().join(" ");
        let flat = words(&text);
        for s in SPECS {
            let star = if s.runtime { "*" } else { "" };
            let head = format!(
                "  {}{star}: {} = {}",
                s.name,
                s.kind.type_name(),
                show(&s.default_value())
            );
            assert!(text.lines().any(|l| l.starts_with(&head)), "{head}");
            assert!(flat.contains(&words(s.description)), "{}", s.name);
            assert!(flat.contains(&words(&s.constraints())), "{}", s.name);
        }
        for lines in [
            "  max_rate*: double = 100.0, >= 0\n      highest update rate in Hz (bursts are coalesced); 0 = every message\n",
            "  joint_states_qos: string = \"sensor_data\", sensor_data | reliable\n",
            "  cpu_affinity: integer array = [], CPU numbers of this machine\n",
            "  logger.formats: string or string array = \"\", rosbag2, mcap, csv\n",
        ] {
            assert!(text.contains(lines), "{lines:?} not in\n{text}");
        }
    }

    #[test]
    fn wrapped_at_words() {
        assert_eq!(
            wrap("a bb ccc dddd", "> ", "  ", 7),
            "> a bb\n  ccc\n  dddd"
        );
        assert_eq!(wrap("abcdefghij k", "", "", 4), "abcdefghij\nk");
        assert_eq!(wrap("", "  ", "  ", 4), "  ");
    }

    #[test]
    fn bad_rules_are_named() {
        assert_eq!(
            parse(&s(&["--ros-args", "-r", "nothing"])),
            Err(ArgsError::BadRemap("nothing".into()))
        );
        assert_eq!(
            parse(&s(&["--ros-args", "-p", ":=1"])),
            Err(ArgsError::BadParam(":=1".into()))
        );
        assert_eq!(
            parse(&s(&["--ros-args", "-p"])),
            Err(ArgsError::MissingValue("-p".into()))
        );
        assert_eq!(
            parse(&s(&["--bogus"])),
            Err(ArgsError::Unknown("--bogus".into()))
        );
        assert!(parse(&s(&["--exit-after", "-1"])).is_err());
    }
}

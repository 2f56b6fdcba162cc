//! ROS 2 name resolution and remapping, as rcl does it for topic names:
//! absolute `/a/b`, relative `a/b` (under the node's namespace), private `~/a` (under the
//! node's fully qualified name), then the first matching `-r from:=to` rule.

use super::args::Remap;

/// A node's identity and remap rules.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Names {
    /// Node name (`axode`).
    pub node: String,
    /// Namespace, absolute, without a trailing slash except for the root (`/`).
    pub namespace: String,
    remaps: Vec<Remap>,
}

/// Is `s` a valid ROS 2 name token (letters, digits, underscores, not starting with a digit)?
pub fn valid_token(s: &str) -> bool {
    !s.is_empty()
        && !s.starts_with(|c: char| c.is_ascii_digit())
        && s.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
}

pub use axode_msg::name_token as token;

/// Errors of ROS 2 names.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum NamesError {
    /// The node name is not a valid token.
    #[error("invalid node name `{node}`")]
    NodeName {
        /// The node name given.
        node: String,
    },
    /// A part of the namespace is not a valid token.
    #[error("invalid namespace `{namespace}`")]
    Namespace {
        /// The namespace given.
        namespace: String,
    },
    /// The resolved (and remapped) topic name is not valid.
    #[error("invalid topic name `{resolved}` (from `{name}`)")]
    TopicName {
        /// The name after expansion and remapping.
        resolved: String,
        /// The name asked for.
        name: String,
    },
}

impl Names {
    /// Checks the node name and namespace.
    pub fn new(node: &str, namespace: &str, remaps: Vec<Remap>) -> Result<Names, NamesError> {
        if !valid_token(node) {
            return Err(NamesError::NodeName {
                node: node.to_string(),
            });
        }
        let ns = if namespace.starts_with('/') {
            namespace.to_string()
        } else {
            format!("/{namespace}")
        };
        let ns = ns.trim_end_matches('/');
        let ns = if ns.is_empty() { "/" } else { ns };
        if ns != "/" && !ns[1..].split('/').all(valid_token) {
            return Err(NamesError::Namespace {
                namespace: namespace.to_string(),
            });
        }
        Ok(Names {
            node: node.to_string(),
            namespace: ns.to_string(),
            remaps,
        })
    }

    /// `/ns/node`.
    pub fn fully_qualified(&self) -> String {
        if self.namespace == "/" {
            format!("/{}", self.node)
        } else {
            format!("{}/{}", self.namespace, self.node)
        }
    }

    fn expand(&self, name: &str) -> String {
        if name.starts_with('/') {
            name.to_string()
        } else if name == "~" {
            self.fully_qualified()
        } else if let Some(rest) = name.strip_prefix("~/") {
            format!("{}/{rest}", self.fully_qualified())
        } else if self.namespace == "/" {
            format!("/{name}")
        } else {
            format!("{}/{name}", self.namespace)
        }
    }

    /// The full topic name of `name` after remapping; errors on invalid names.
    pub fn resolve(&self, name: &str) -> Result<String, NamesError> {
        let full = self.expand(name);
        let mut out = full.clone();
        for r in &self.remaps {
            if r.node.as_deref().is_some_and(|n| n != self.node) {
                continue;
            }
            if self.expand(&r.from) == full {
                out = self.expand(&r.to);
                break;
            }
        }
        if out.len() < 2 || !out[1..].split('/').all(valid_token) {
            return Err(NamesError::TopicName {
                resolved: out,
                name: name.to_string(),
            });
        }
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn resolution_and_remaps() {
        let r = |from: &str, to: &str, node: Option<&str>| Remap {
            node: node.map(str::to_string),
            from: from.into(),
            to: to.into(),
        };
        let n = Names::new(
            "axode",
            "/robot1",
            vec![
                r("joint_states", "/arm/joint_states", None),
                r("~/markers", "viz", Some("axode")),
                r("~/axes", "/nope", Some("other")),
            ],
        )
        .unwrap();
        assert_eq!(n.fully_qualified(), "/robot1/axode");
        assert_eq!(n.resolve("joint_states").unwrap(), "/arm/joint_states");
        assert_eq!(n.resolve("/joint_states").unwrap(), "/joint_states");
        assert_eq!(n.resolve("~/markers").unwrap(), "/robot1/viz");
        assert_eq!(n.resolve("~/axes").unwrap(), "/robot1/axode/axes");
        assert_eq!(n.resolve("~/twist/a/b").unwrap(), "/robot1/axode/twist/a/b");
        let root = Names::new("axode", "", vec![]).unwrap();
        assert_eq!(root.resolve("joint_states").unwrap(), "/joint_states");
        assert_eq!(root.resolve("~/markers").unwrap(), "/axode/markers");
        assert!(root.resolve("bad-name").is_err());
        assert!(Names::new("9x", "/", vec![]).is_err());
        assert_eq!(token("link-2"), "link_2");
        assert_eq!(token("1"), "_1");
    }
}

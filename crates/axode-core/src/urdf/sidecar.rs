//! YAML sidecar naming the loop closures of a URDF that must stay untouched
//! (kept in `config/`):
//!
//! ```yaml
//! urdf: ../urdf/fourbar_open.urdf      # relative to this file
//! closures:
//!   - name: rocker_pin
//!     type: revolute                   # as for <loop_joint>
//!     link1: {link: coupler, xyz: [0.35, 0, 0], rpy: [0, 0, 0]}
//!     link2: {link: rocker, xyz: [0.3, 0, 0]}
//!     axis: [0, 0, 1]                  # axis2 (universal) and pitch (helical) likewise
//! ```

use super::closures::ClosureSpec;
use super::UrdfError;
use crate::math::Real;
use serde::Deserialize;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct FrameYaml {
    link: String,
    #[serde(default)]
    xyz: [Real; 3],
    #[serde(default)]
    rpy: [Real; 3],
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ClosureYaml {
    name: String,
    #[serde(rename = "type")]
    kind: String,
    link1: FrameYaml,
    link2: FrameYaml,
    axis: Option<[Real; 3]>,
    axis2: Option<[Real; 3]>,
    pitch: Option<Real>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct SidecarYaml {
    urdf: Option<String>,
    #[serde(default)]
    closures: Vec<ClosureYaml>,
}

/// A parsed sidecar.
#[derive(Clone, Debug, PartialEq)]
pub struct Sidecar {
    /// The URDF it applies to (relative to the sidecar's folder), if it names one.
    pub urdf: Option<String>,
    /// The closures.
    pub closures: Vec<ClosureSpec>,
}

impl Sidecar {
    /// Parses sidecar YAML; `origin` names the source in errors.
    pub fn parse(text: &str, origin: &str) -> Result<Sidecar, UrdfError> {
        if text.len() > super::MAX_INPUT_BYTES {
            return Err(UrdfError::TooLarge {
                origin: origin.to_string(),
                size: text.len(),
                limit: super::MAX_INPUT_BYTES,
            });
        }
        let y: SidecarYaml = serde_yaml::from_str(text).map_err(|e| UrdfError::Sidecar {
            origin: origin.to_string(),
            message: e.to_string(),
        })?;
        Ok(Sidecar {
            urdf: y.urdf,
            closures: y
                .closures
                .into_iter()
                .map(|c| ClosureSpec {
                    name: c.name,
                    kind: c.kind,
                    link1: (c.link1.link, c.link1.xyz, c.link1.rpy),
                    link2: (c.link2.link, c.link2.xyz, c.link2.rpy),
                    axis: c.axis,
                    axis2: c.axis2,
                    pitch: c.pitch,
                })
                .collect(),
        })
    }
}

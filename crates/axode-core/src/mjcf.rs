//! Loading closed-chain mechanisms from MuJoCo MJCF (`<mujoco>` files): the body tree of
//! `<worldbody>` with its joints, and the loop closures of `<equality>`, into the same
//! [`KinematicModel`] the URDF loader builds. [`crate::urdf::load_str`] and
//! [`crate::urdf::load_file`] hand any input whose root element is `<mujoco>` over to
//! [`load_str`], so every entry point (CLI, node) takes MJCF as it takes URDF.
//!
//! ## What is read
//! - `<compiler angle="degree|radian" eulerseq="xyz">` (MJCF's default is **degree**;
//!   lower-case sequence letters rotate with the frame, upper-case ones are fixed axes).
//!   `coordinate="global"` (removed from MuJoCo) is refused.
//! - `<default>` classes (nested, inheriting), for the `<joint>` attributes `type pos axis
//!   range limited` and the `<site>` pose, selected by `class` or the nearest `childclass`
//!   of an enclosing body or frame.
//! - `<worldbody>`: every `<body name pos quat|axisangle|euler|xyaxes|zaxis>` (nested),
//!   `<frame>` (a pose applied to what it holds), `<site>` (for equalities), and whether a
//!   body has a `<geom>` (a body without one is a dummy frame, left out of the default link
//!   selection; the world is always a link of it).
//! - `<joint type="hinge|slide|ball|free" pos axis>` and `<freejoint/>`: `pos` is a point
//!   on the axis in the body frame, `axis` is in the body frame; several joints of one
//!   body compose in document order, each in the frame moved by the ones before it
//!   (MuJoCo's convention). A body without joints is welded to its parent.
//! - `<equality>`: `<connect body1 body2 anchor>` (a spherical closure: the anchor, in
//!   body1's frame, stays where body2 had it at the reference pose), `<connect site1
//!   site2>` (the two sites' positions coincide), `<weld body1 body2 relpose>` and `<weld
//!   site1 site2>` (a fixed closure; without relpose the reference relative pose),
//!   `<joint joint1 joint2 polycoef>` (a mimic `q1 = c0 + c1 q2`; a non-linear polynomial
//!   is refused; without joint2, joint1 is locked at `c0`). `active="false"` ones are
//!   skipped; `<tendon>`, `<flex>` and `<distance>` equalities are refused (they constrain
//!   the motion, so ignoring them would be wrong).
//!
//! Everything else (meshes, geoms' shapes, inertia, tendons, actuators, sensors, contact,
//! options, assets, joint ranges, `ref`, `springref`) is ignored. `<include>`,
//! `<replicate>`, `<attach>`, `<composite>` and `<flexcomp>` are refused with the element's
//! line. The reference pose (all joint values zero) is the pose the file is written in,
//! i.e. `qpos = qpos0` when no joint has a `ref`; a joint's value here is `qpos - ref`.
//!
//! ## Model produced
//! Links are the MJCF bodies with their names; unnamed ones are `body<id>` and joints
//! `joint<id>`, with MuJoCo's ids (bodies in depth-first document order, the world 0;
//! joints in body order); the world is `world`, the model's ground. Joints keep their
//! names. A body with `n > 1` joints gets `n - 1` intermediate links `<body>.<joint>`
//! (dummy frames) between them; a free joint is three prismatic joints `<joint>.x`,
//! `.y`, `.z` (the parent's axes, through dummy links `<body>.<joint>.x` ...) and a
//! spherical `<joint>`. Any nesting depth is read without recursion. A body welded to its parent
//! has a fixed joint `<body>.fixed`. Closures are named after their `<equality>`
//! (`equality<id>` when unnamed). A hinge (or ball) puts its link's frame on the joint
//! (a point of the axis), so a link's frame is its body's frame moved by the last joint's
//! `pos`; ISAs and twists are frame independent (base frame = MJCF world).
//!
//! A YAML sidecar's closures (for an MJCF that stays untouched) name bodies and give
//! frames in the MJCF body frames.
//!
//! ```
//! let mjcf = r#"<mujoco model="four_bar">
//!   <compiler angle="radian"/>
//!   <worldbody>
//!     <geom type="box" size="0.2 0.01 0.01" pos="0.2 0 0"/>
//!     <body name="crank"><joint name="crank_joint" axis="0 0 1"/><geom size="0.01"/>
//!       <body name="coupler" pos="0 0.1 0"><joint name="coupler_joint" axis="0 0 1"/>
//!         <geom size="0.01"/></body></body>
//!     <body name="rocker" pos="0.4 0 0"><joint name="rocker_joint" axis="0 0 1"/>
//!       <geom size="0.01"/></body>
//!   </worldbody>
//!   <equality><connect name="pin" body1="coupler" body2="rocker" anchor="0.4 0.2 0"/></equality>
//! </mujoco>"#;
//! let model = axode_core::urdf::load_str(mjcf, "inline", None)?;
//! assert_eq!(model.closures().len(), 1);
//! assert_eq!(model.mechanism().loops().len(), 1);
//! # Ok::<(), axode_core::urdf::UrdfError>(())
//! ```

use crate::joint::JointKind;
use crate::kinematics::{Declared, JointSpec, KinematicModel, LinkSpec, MimicSpec};
use crate::load_error::UrdfError;
use crate::math::{Iso3, Mat3, Real, Rot3, Vec3};
use crate::urdf::{xml, Sidecar, MAX_INPUT_BYTES};
use nalgebra::{Translation3, Unit};
use std::collections::HashMap;

/// True when the first element of `text` is `<mujoco` (after an XML declaration,
/// comments and white space): the input is MJCF, not URDF. A DTD or anything else
/// answers false (the URDF reader then refuses or reads it).
pub fn is_mjcf(text: &str) -> bool {
    let mut s = text.trim_start_matches('\u{feff}');
    loop {
        s = s.trim_start();
        if let Some(rest) = s.strip_prefix("<?") {
            match rest.find("?>") {
                Some(i) => s = &rest[i + 2..],
                None => return false,
            }
        } else if let Some(rest) = s.strip_prefix("<!--") {
            match rest.find("-->") {
                Some(i) => s = &rest[i + 3..],
                None => return false,
            }
        } else {
            break;
        }
    }
    s.strip_prefix("<mujoco")
        .and_then(|r| r.chars().next())
        .is_some_and(|c| c.is_whitespace() || c == '>' || c == '/')
}

/// Attributes of one element kind (`joint`, `site`) in a default class.
type Attrs = HashMap<String, String>;
/// A default class: element kind -> attributes.
type Class = HashMap<String, Attrs>;

/// Where an MJCF body ended up in the model.
#[derive(Clone, Debug)]
struct BodyInfo {
    /// Its model link (the link after its last joint).
    link: String,
    /// The MJCF body frame in its link's frame.
    t_link_body: Iso3,
    /// The MJCF body frame in the world at the reference pose.
    t_0_body: Iso3,
}

/// A pending element of the body tree walk.
struct Item<'a> {
    node: roxmltree::Node<'a, 'a>,
    /// A body, the worldbody or a frame whose contents are read (else a body to place).
    container: bool,
    /// The body it belongs to (a body to place: its parent).
    body: String,
    /// The pose of enclosing frames in that body's frame.
    frame: Iso3,
    /// The class its contents inherit.
    childclass: String,
}

/// A registered MJCF joint: its model joint and its MJCF type.
#[derive(Clone, Debug)]
struct JointInfo {
    spec: usize,
    kind: &'static str,
}

struct Loader {
    degree: bool,
    eulerseq: [u8; 3],
    classes: HashMap<String, Class>,
    links: Vec<LinkSpec>,
    joints: Vec<JointSpec>,
    bodies: HashMap<String, BodyInfo>,
    sites: HashMap<String, (String, Iso3)>,
    mj_joints: HashMap<String, JointInfo>,
    nbody: usize,
    njoint: usize,
}

/// `<tag name="..."> (line N)`: how errors name an element.
fn describe(node: roxmltree::Node) -> String {
    let line = node.document().text_pos_at(node.range().start).row;
    match node.attribute("name") {
        Some(n) => format!("<{} name=\"{n}\"> (line {line})", node.tag_name().name()),
        None => format!("<{}> (line {line})", node.tag_name().name()),
    }
}

fn floats(item: &str, attribute: &str, text: &str, n: usize) -> Result<Vec<Real>, UrdfError> {
    let bad = || UrdfError::BadNumber {
        item: item.to_string(),
        attribute: attribute.to_string(),
        value: text.to_string(),
        expected: format!("{n} finite number(s)"),
    };
    let v: Vec<Real> = text
        .split_whitespace()
        .map(|t| t.parse::<Real>().ok().filter(|x| x.is_finite()))
        .collect::<Option<_>>()
        .ok_or_else(bad)?;
    if v.len() != n {
        return Err(bad());
    }
    Ok(v)
}

fn vec3(v: &[Real]) -> Vec3 {
    Vec3::new(v[0], v[1], v[2])
}

fn unknown(node: roxmltree::Node, attribute: &str, kind: &str, name: &str) -> UrdfError {
    UrdfError::MjcfUnknown {
        element: describe(node),
        attribute: attribute.to_string(),
        kind: kind.to_string(),
        name: name.to_string(),
    }
}

fn unsupported(node: roxmltree::Node, what: impl Into<String>) -> UrdfError {
    UrdfError::MjcfUnsupported {
        element: describe(node),
        what: what.into(),
    }
}

/// Elements whose `<default>` attributes are read.
const DEFAULTED: [&str; 2] = ["joint", "site"];
/// The attributes read from defaults.
const DEFAULTED_ATTRS: [&str; 10] = [
    "type",
    "pos",
    "axis",
    "range",
    "limited",
    "quat",
    "axisangle",
    "euler",
    "xyaxes",
    "zaxis",
];

/// Elements that generate bodies or pull other files in: refused.
const REFUSED: [&str; 5] = ["include", "replicate", "attach", "composite", "flexcomp"];

impl Loader {
    /// An attribute of `node`, else of its class's defaults for `kind` elements.
    fn attr<'a>(
        &'a self,
        node: roxmltree::Node<'a, 'a>,
        class: &str,
        kind: &str,
        name: &str,
    ) -> Option<&'a str> {
        node.attribute(name).or_else(|| {
            self.classes
                .get(class)
                .and_then(|c| c.get(kind))
                .and_then(|a| a.get(name))
                .map(String::as_str)
        })
    }

    /// The class of an element: its `class`, else the inherited `childclass`.
    fn class_of<'a>(
        &self,
        node: roxmltree::Node<'a, 'a>,
        inherited: &'a str,
    ) -> Result<&'a str, UrdfError> {
        match node.attribute("class") {
            Some(c) if self.classes.contains_key(c) => Ok(c),
            Some(c) => Err(unknown(node, "class", "default class", c)),
            None => Ok(inherited),
        }
    }

    fn childclass<'a>(
        &self,
        node: roxmltree::Node<'a, 'a>,
        inherited: &'a str,
    ) -> Result<&'a str, UrdfError> {
        match node.attribute("childclass") {
            Some(c) if self.classes.contains_key(c) => Ok(c),
            Some(c) => Err(unknown(node, "childclass", "default class", c)),
            None => Ok(inherited),
        }
    }

    /// Reads a top-level `<default>` element and the ones nested in it (each on top of
    /// its parent class; no recursion). Only the attributes this loader reads are kept.
    fn defaults(&mut self, top: roxmltree::Node) -> Result<(), UrdfError> {
        let mut stack = vec![(top, "main".to_string())];
        while let Some((node, parent)) = stack.pop() {
            let name = if node == top {
                node.attribute("class").unwrap_or("main").to_string()
            } else {
                node.attribute("class")
                    .ok_or_else(|| UrdfError::Missing {
                        item: describe(node),
                        what: "attribute `class` of a nested <default>".into(),
                    })?
                    .to_string()
            };
            let mut class = match self.classes.get(&name) {
                Some(c) => c.clone(),
                None => self.classes.get(&parent).cloned().unwrap_or_default(),
            };
            for c in node.children().filter(|c| c.is_element()) {
                let tag = c.tag_name().name();
                if !DEFAULTED.contains(&tag) {
                    continue;
                }
                let entry = class.entry(tag.to_string()).or_default();
                for a in c
                    .attributes()
                    .filter(|a| DEFAULTED_ATTRS.contains(&a.name()))
                {
                    entry.insert(a.name().to_string(), a.value().to_string());
                }
            }
            self.classes.insert(name.clone(), class);
            for c in node.children().filter(|c| c.has_tag_name("default")) {
                stack.push((c, name.clone()));
            }
        }
        Ok(())
    }

    fn angle(&self, v: Real) -> Real {
        if self.degree {
            v.to_radians()
        } else {
            v
        }
    }

    /// The orientation of a frame-like element (quat, axisangle, euler, xyaxes, zaxis).
    fn orientation(
        &self,
        node: roxmltree::Node,
        get: &dyn Fn(&str) -> Option<String>,
    ) -> Result<Rot3, UrdfError> {
        let item = describe(node);
        let given: Vec<&str> = ["quat", "axisangle", "euler", "xyaxes", "zaxis"]
            .into_iter()
            .filter(|k| get(k).is_some())
            .collect();
        if given.len() > 1 {
            return Err(unsupported(
                node,
                format!("more than one orientation ({})", given.join(", ")),
            ));
        }
        let Some(&key) = given.first() else {
            return Ok(Rot3::identity());
        };
        let text = get(key).unwrap_or_default();
        let bad = |expected: &str| UrdfError::BadNumber {
            item: item.clone(),
            attribute: key.to_string(),
            value: text.clone(),
            expected: expected.to_string(),
        };
        Ok(match key {
            "quat" => {
                let q = floats(&item, key, &text, 4)?;
                let q = nalgebra::Quaternion::new(q[0], q[1], q[2], q[3]);
                if q.norm() < 1e-12 {
                    return Err(bad("a non-zero quaternion (w x y z)"));
                }
                Rot3::from_quaternion(q)
            }
            "axisangle" => {
                let v = floats(&item, key, &text, 4)?;
                let a = Unit::try_new(vec3(&v), 1e-12).ok_or_else(|| bad("a non-zero axis"))?;
                Rot3::from_axis_angle(&a, self.angle(v[3]))
            }
            "euler" => {
                let v = floats(&item, key, &text, 3)?;
                let mut r = Rot3::identity();
                for (k, &c) in self.eulerseq.iter().enumerate() {
                    let axis = match c.to_ascii_lowercase() {
                        b'x' => Vec3::x_axis(),
                        b'y' => Vec3::y_axis(),
                        _ => Vec3::z_axis(),
                    };
                    let rk = Rot3::from_axis_angle(&axis, self.angle(v[k]));
                    r = if c.is_ascii_lowercase() {
                        r * rk
                    } else {
                        rk * r
                    };
                }
                r
            }
            "xyaxes" => {
                let v = floats(&item, key, &text, 6)?;
                let x = vec3(&v[..3])
                    .try_normalize(1e-12)
                    .ok_or_else(|| bad("two non-parallel axes"))?;
                let y = vec3(&v[3..]);
                let y = (y - x * x.dot(&y))
                    .try_normalize(1e-12)
                    .ok_or_else(|| bad("two non-parallel axes"))?;
                let m = Mat3::from_columns(&[x, y, x.cross(&y)]);
                Rot3::from_rotation_matrix(&nalgebra::Rotation3::from_matrix_unchecked(m))
            }
            _ => {
                let z = floats(&item, key, &text, 3)?;
                let z = vec3(&z)
                    .try_normalize(1e-12)
                    .ok_or_else(|| bad("a non-zero axis"))?;
                Rot3::rotation_between(&Vec3::z(), &z)
                    .unwrap_or_else(|| Rot3::from_axis_angle(&Vec3::x_axis(), std::f64::consts::PI))
            }
        })
    }

    /// The pose of a body, frame or site (with `kind` defaults when not empty).
    fn pose(&self, node: roxmltree::Node, class: &str, kind: &str) -> Result<Iso3, UrdfError> {
        let get = |k: &str| -> Option<String> {
            if kind.is_empty() {
                node.attribute(k).map(str::to_string)
            } else {
                self.attr(node, class, kind, k).map(str::to_string)
            }
        };
        let pos = match get("pos") {
            Some(t) => vec3(&floats(&describe(node), "pos", &t, 3)?),
            None => Vec3::zeros(),
        };
        let rot = self.orientation(node, &get)?;
        Ok(Iso3::from_parts(Translation3::from(pos), rot))
    }

    fn add_link(&mut self, name: String, has_geometry: bool, frame_only: bool) {
        self.links.push(LinkSpec {
            name,
            has_geometry,
            frame_only,
        });
    }

    /// The body tree under `<worldbody>`, depth first in document order (MuJoCo's body
    /// ids), with an explicit stack: any nesting depth, no recursion.
    fn walk<'a>(&mut self, worldbody: roxmltree::Node<'a, 'a>) -> Result<(), UrdfError> {
        let mut stack = vec![Item {
            node: worldbody,
            container: true,
            body: "world".to_string(),
            frame: Iso3::identity(),
            childclass: "main".to_string(),
        }];
        let mut pending = Vec::new();
        while let Some(it) = stack.pop() {
            if !it.container {
                // A body: its joints now, then its contents (before its later siblings).
                let (name, cc) = self.body(it.node, &it.body, it.frame, &it.childclass)?;
                stack.push(Item {
                    node: it.node,
                    container: true,
                    body: name,
                    frame: Iso3::identity(),
                    childclass: cc,
                });
                continue;
            }
            // Sites, child bodies and frames of a body, the worldbody or a frame.
            for c in it.node.children().filter(|c| c.is_element()) {
                match c.tag_name().name() {
                    "body" => pending.push(Item {
                        node: c,
                        container: false,
                        body: it.body.clone(),
                        frame: it.frame,
                        childclass: it.childclass.clone(),
                    }),
                    "frame" => {
                        if c.children()
                            .any(|j| j.has_tag_name("joint") || j.has_tag_name("freejoint"))
                        {
                            return Err(unsupported(c, "a joint inside a <frame>"));
                        }
                        pending.push(Item {
                            node: c,
                            container: true,
                            body: it.body.clone(),
                            frame: it.frame * self.pose(c, "", "")?,
                            childclass: self.childclass(c, &it.childclass)?.to_string(),
                        });
                    }
                    "site" => {
                        let class = self.class_of(c, &it.childclass)?;
                        let t = it.frame * self.pose(c, class, "site")?;
                        if let Some(name) = c.attribute("name") {
                            self.sites.insert(name.to_string(), (it.body.clone(), t));
                        }
                    }
                    t if REFUSED.contains(&t) => return Err(unsupported(c, format!("<{t}>"))),
                    _ => {}
                }
            }
            stack.extend(pending.drain(..).rev());
        }
        Ok(())
    }

    /// True when `node` has a `<geom>`, directly or in its `<frame>`s.
    fn has_geom(node: roxmltree::Node) -> bool {
        let mut stack = vec![node];
        while let Some(n) = stack.pop() {
            for c in n.children() {
                if c.has_tag_name("geom") {
                    return true;
                }
                if c.has_tag_name("frame") {
                    stack.push(c);
                }
            }
        }
        false
    }

    /// One `<body>` under `parent` (not its children): its links and joints; `frame` is
    /// the pose of enclosing `<frame>`s in the parent's body frame. Returns its name and
    /// the class its contents inherit.
    fn body(
        &mut self,
        node: roxmltree::Node,
        parent: &str,
        frame: Iso3,
        childclass: &str,
    ) -> Result<(String, String), UrdfError> {
        self.nbody += 1;
        let name = node
            .attribute("name")
            .map_or_else(|| format!("body{}", self.nbody), str::to_string);
        let cc = self.childclass(node, childclass)?.to_string();
        let t_pb = frame * self.pose(node, "", "")?;
        let pinfo = self.bodies[parent].clone();
        let t_0_body = pinfo.t_0_body * t_pb;
        // The reference body frame in the frame of the link being extended.
        let mut pre = pinfo.t_link_body * t_pb;
        let mut cur = pinfo.link.clone();
        let joints: Vec<roxmltree::Node> = node
            .children()
            .filter(|c| c.has_tag_name("joint") || c.has_tag_name("freejoint"))
            .collect();
        let geometry = Self::has_geom(node);
        if joints.is_empty() {
            self.add_link(name.clone(), geometry, false);
            self.joints.push(JointSpec {
                name: format!("{name}.fixed"),
                jtype: JointKind::Fixed,
                declared: Declared::Joint,
                parent: cur.clone(),
                child: name.clone(),
                origin: pre,
                child_origin: Iso3::identity(),
                axis: Vec3::x(),
                axis2: None,
                mimic: None,
            });
            pre = Iso3::identity();
        }
        for (k, j) in joints.iter().enumerate() {
            let jid = self.njoint;
            self.njoint += 1;
            let item = describe(*j);
            let jname = j
                .attribute("name")
                .map_or_else(|| format!("joint{jid}"), str::to_string);
            let last = k + 1 == joints.len();
            let link = if last {
                name.clone()
            } else {
                format!("{name}.{jname}")
            };
            self.add_link(link.clone(), last && geometry, !last);
            let class = self.class_of(*j, &cc)?.to_string();
            let kind = if j.has_tag_name("freejoint") {
                "free"
            } else {
                match self.attr(*j, &class, "joint", "type").unwrap_or("hinge") {
                    "hinge" => "hinge",
                    "slide" => "slide",
                    "ball" => "ball",
                    "free" => "free",
                    other => {
                        return Err(UrdfError::UnsupportedJointType {
                            joint: jname,
                            kind: other.to_string(),
                        })
                    }
                }
            };
            let get3 = |attr: &str, default: [Real; 3]| -> Result<Vec3, UrdfError> {
                match self.attr(*j, &class, "joint", attr) {
                    Some(t) if kind != "free" => Ok(vec3(&floats(&item, attr, t, 3)?)),
                    _ => Ok(Vec3::from(default)),
                }
            };
            let pos = get3("pos", [0.0; 3])?;
            let axis = get3("axis", [0.0, 0.0, 1.0])?;
            let spec =
                |jname: String, jtype, parent: String, child: String, origin, axis| JointSpec {
                    name: jname,
                    jtype,
                    declared: Declared::Joint,
                    parent,
                    child,
                    origin,
                    child_origin: Iso3::identity(),
                    axis,
                    axis2: None,
                    mimic: None,
                };
            match kind {
                "hinge" | "ball" => {
                    let jtype = if kind == "ball" {
                        JointKind::Spherical
                    } else {
                        let limited = self.attr(*j, &class, "joint", "limited");
                        let range = self.attr(*j, &class, "joint", "range").is_some();
                        match (limited, range) {
                            (Some("true"), _) | (None | Some("auto"), true) => JointKind::Revolute,
                            _ => JointKind::Continuous,
                        }
                    };
                    let origin = pre * Iso3::translation(pos.x, pos.y, pos.z);
                    self.joints
                        .push(spec(jname.clone(), jtype, cur, link.clone(), origin, axis));
                    pre = Iso3::translation(-pos.x, -pos.y, -pos.z);
                }
                "slide" => {
                    self.joints.push(spec(
                        jname.clone(),
                        JointKind::Prismatic,
                        cur,
                        link.clone(),
                        pre,
                        axis,
                    ));
                    pre = Iso3::identity();
                }
                _ => {
                    // Free: translations along the parent link's axes, then a ball joint
                    // about the body's origin.
                    let mut from = cur;
                    let mut origin = Iso3::from_parts(
                        Translation3::from(pre.translation.vector),
                        Rot3::identity(),
                    );
                    for (c, a) in [("x", Vec3::x()), ("y", Vec3::y()), ("z", Vec3::z())] {
                        let l = format!("{name}.{jname}.{c}");
                        self.links.insert(
                            self.links.len() - 1,
                            LinkSpec {
                                name: l.clone(),
                                has_geometry: false,
                                frame_only: true,
                            },
                        );
                        self.joints.push(spec(
                            format!("{jname}.{c}"),
                            JointKind::Prismatic,
                            from,
                            l.clone(),
                            origin,
                            a,
                        ));
                        from = l;
                        origin = Iso3::identity();
                    }
                    let origin = Iso3::from_parts(Translation3::identity(), pre.rotation);
                    self.joints.push(spec(
                        jname.clone(),
                        JointKind::Spherical,
                        from,
                        link.clone(),
                        origin,
                        Vec3::x(),
                    ));
                    pre = Iso3::identity();
                }
            }
            self.mj_joints.insert(
                jname,
                JointInfo {
                    spec: self.joints.len() - 1,
                    kind,
                },
            );
            cur = link;
        }
        self.bodies.insert(
            name.clone(),
            BodyInfo {
                link: name.clone(),
                t_link_body: pre,
                t_0_body,
            },
        );
        Ok((name, cc))
    }

    fn body_ref(&self, node: roxmltree::Node, attr: &str) -> Result<BodyInfo, UrdfError> {
        let name = node.attribute(attr).unwrap_or("world");
        self.bodies
            .get(name)
            .cloned()
            .ok_or_else(|| unknown(node, attr, "body", name))
    }

    /// A site named by `attr`: its body and its frame in the body's link frame.
    fn site_ref(&self, node: roxmltree::Node, attr: &str) -> Result<(BodyInfo, Iso3), UrdfError> {
        let name = node.attribute(attr).ok_or_else(|| UrdfError::Missing {
            item: describe(node),
            what: format!("attribute `{attr}`"),
        })?;
        let (body, t) = self
            .sites
            .get(name)
            .ok_or_else(|| unknown(node, attr, "site", name))?;
        let b = self.bodies[body].clone();
        let t = b.t_link_body * t;
        Ok((b, t))
    }

    fn closure(
        &mut self,
        name: String,
        jtype: JointKind,
        b1: &BodyInfo,
        o1: Iso3,
        b2: &BodyInfo,
        o2: Iso3,
    ) {
        self.joints.push(JointSpec {
            name,
            jtype,
            declared: Declared::LoopJoint,
            parent: b1.link.clone(),
            child: b2.link.clone(),
            origin: o1,
            child_origin: o2,
            axis: Vec3::x(),
            axis2: None,
            mimic: None,
        });
    }

    fn equality(&mut self, node: roxmltree::Node, id: usize) -> Result<(), UrdfError> {
        if node.attribute("active") == Some("false") {
            return Ok(());
        }
        let item = describe(node);
        let name = node
            .attribute("name")
            .map_or_else(|| format!("equality{id}"), str::to_string);
        let t_0_link = |b: &BodyInfo| b.t_0_body * b.t_link_body.inverse();
        match node.tag_name().name() {
            "connect" => {
                let (b1, o1, b2, p2) = if node.attribute("site1").is_some() {
                    let (b1, o1) = self.site_ref(node, "site1")?;
                    let (b2, o2) = self.site_ref(node, "site2")?;
                    (b1, o1, b2, Some(o2.translation))
                } else {
                    if node.attribute("body1").is_none() {
                        return Err(UrdfError::Missing {
                            item,
                            what: "attribute `body1` (or `site1` and `site2`)".into(),
                        });
                    }
                    let b1 = self.body_ref(node, "body1")?;
                    let anchor = match node.attribute("anchor") {
                        Some(t) => vec3(&floats(&item, "anchor", t, 3)?),
                        None => Vec3::zeros(),
                    };
                    let o1 = b1.t_link_body * Iso3::translation(anchor.x, anchor.y, anchor.z);
                    (b1, o1, self.body_ref(node, "body2")?, None)
                };
                // The joint frame seen from link2 at the reference pose; with sites, the
                // position is site2's and only the orientation comes from the reference.
                let mut o2 = t_0_link(&b2).inverse() * t_0_link(&b1) * o1;
                if let Some(p) = p2 {
                    o2.translation = p;
                }
                self.closure(name, JointKind::Spherical, &b1, o1, &b2, o2);
            }
            "weld" => {
                let (b1, o1, b2, o2) = if node.attribute("site1").is_some() {
                    let (b1, o1) = self.site_ref(node, "site1")?;
                    let (b2, o2) = self.site_ref(node, "site2")?;
                    (b1, o1, b2, o2)
                } else {
                    if node.attribute("body1").is_none() {
                        return Err(UrdfError::Missing {
                            item,
                            what: "attribute `body1` (or `site1` and `site2`)".into(),
                        });
                    }
                    let b1 = self.body_ref(node, "body1")?;
                    let b2 = self.body_ref(node, "body2")?;
                    let rel = match node.attribute("relpose") {
                        Some(t) => Some(floats(&item, "relpose", t, 7)?),
                        None => None,
                    };
                    // relpose = pose of body2 in body1 (pos, quat w x y z); a zero
                    // quaternion (MuJoCo's default) means the reference relative pose.
                    let t12 = match rel {
                        Some(v) if v[3..].iter().any(|x| *x != 0.0) => Iso3::from_parts(
                            Translation3::new(v[0], v[1], v[2]),
                            Rot3::from_quaternion(nalgebra::Quaternion::new(
                                v[3], v[4], v[5], v[6],
                            )),
                        ),
                        _ => b1.t_0_body.inverse() * b2.t_0_body,
                    };
                    let o1 = b1.t_link_body * t12;
                    let o2 = b2.t_link_body;
                    (b1, o1, b2, o2)
                };
                self.closure(name, JointKind::Fixed, &b1, o1, &b2, o2);
            }
            "joint" => {
                let jref = |attr: &str| -> Result<Option<JointInfo>, UrdfError> {
                    match node.attribute(attr) {
                        None => Ok(None),
                        Some(n) => {
                            let j = self
                                .mj_joints
                                .get(n)
                                .cloned()
                                .ok_or_else(|| unknown(node, attr, "joint", n))?;
                            if !matches!(j.kind, "hinge" | "slide") {
                                return Err(unsupported(
                                    node,
                                    format!("a coupling of {} joint `{n}`", j.kind),
                                ));
                            }
                            Ok(Some(j))
                        }
                    }
                };
                let j1 = jref("joint1")?.ok_or_else(|| UrdfError::Missing {
                    item: item.clone(),
                    what: "attribute `joint1`".into(),
                })?;
                let j2 = jref("joint2")?;
                let text = node.attribute("polycoef").unwrap_or("0 1 0 0 0");
                let c = floats(&item, "polycoef", text, 5)?;
                if c[2..].iter().any(|x| *x != 0.0) {
                    return Err(UrdfError::MjcfNonlinearCoupling {
                        element: item,
                        polycoef: text.to_string(),
                    });
                }
                let s1 = &mut self.joints[j1.spec];
                if s1.mimic.is_some() || s1.jtype == JointKind::Fixed {
                    return Err(unsupported(
                        node,
                        format!("a second equality on joint `{}`", s1.name),
                    ));
                }
                match j2 {
                    Some(j2) => {
                        let master = self.joints[j2.spec].name.clone();
                        self.joints[j1.spec].mimic = Some(MimicSpec {
                            joint: master,
                            multiplier: c[1],
                            offset: c[0],
                        });
                    }
                    None => {
                        // Locked at c0.
                        let s1 = &mut self.joints[j1.spec];
                        let a =
                            s1.axis
                                .try_normalize(1e-12)
                                .ok_or_else(|| UrdfError::ZeroAxis {
                                    joint: s1.name.clone(),
                                })?;
                        let m = if j1.kind == "hinge" {
                            Iso3::from_parts(
                                Translation3::identity(),
                                Rot3::from_axis_angle(&Unit::new_unchecked(a), c[0]),
                            )
                        } else {
                            Iso3::translation(a.x * c[0], a.y * c[0], a.z * c[0])
                        };
                        s1.origin *= m;
                        s1.jtype = JointKind::Fixed;
                    }
                }
            }
            other => {
                return Err(unsupported(node, format!("the `{other}` equality")));
            }
        }
        Ok(())
    }
}

/// Loads an MJCF text (root `<mujoco>`), with optional sidecar closures; `origin` names
/// the source in errors.
pub fn load_str(
    text: &str,
    origin: &str,
    sidecar: Option<&Sidecar>,
) -> Result<KinematicModel, UrdfError> {
    if text.len() > MAX_INPUT_BYTES {
        return Err(UrdfError::TooLarge {
            origin: origin.to_string(),
            size: text.len(),
            limit: MAX_INPUT_BYTES,
        });
    }
    let doc = xml::parse_document(text, origin)?;
    let root = doc.root_element();
    if root.tag_name().name() != "mujoco" {
        return Err(UrdfError::Xml {
            origin: origin.to_string(),
            message: format!(
                "the root element is <{}>, not <mujoco>",
                root.tag_name().name()
            ),
        });
    }
    let mut l = Loader {
        degree: true,
        eulerseq: *b"xyz",
        classes: HashMap::from([("main".to_string(), Class::new())]),
        links: vec![LinkSpec {
            name: "world".into(),
            has_geometry: true,
            frame_only: false,
        }],
        joints: Vec::new(),
        bodies: HashMap::from([(
            "world".to_string(),
            BodyInfo {
                link: "world".into(),
                t_link_body: Iso3::identity(),
                t_0_body: Iso3::identity(),
            },
        )]),
        sites: HashMap::new(),
        mj_joints: HashMap::new(),
        nbody: 0,
        njoint: 0,
    };
    let top: Vec<roxmltree::Node> = root.children().filter(|c| c.is_element()).collect();
    for c in &top {
        match c.tag_name().name() {
            "compiler" => {
                match c.attribute("angle") {
                    Some("degree") => l.degree = true,
                    Some("radian") => l.degree = false,
                    Some(other) => return Err(unsupported(*c, format!("angle=\"{other}\""))),
                    None => {}
                }
                if let Some(seq) = c.attribute("eulerseq") {
                    let b = seq.as_bytes();
                    if b.len() != 3 || !b.iter().all(|c| b"xyzXYZ".contains(c)) {
                        return Err(UrdfError::BadNumber {
                            item: describe(*c),
                            attribute: "eulerseq".into(),
                            value: seq.to_string(),
                            expected: "three letters of xyzXYZ".into(),
                        });
                    }
                    l.eulerseq = [b[0], b[1], b[2]];
                }
                if c.attribute("coordinate") == Some("global") {
                    return Err(unsupported(*c, "coordinate=\"global\""));
                }
            }
            "default" => l.defaults(*c)?,
            t if REFUSED.contains(&t) => return Err(unsupported(*c, format!("<{t}>"))),
            _ => {}
        }
    }
    for c in top.iter().filter(|c| c.has_tag_name("worldbody")) {
        if let Some(j) = c
            .children()
            .find(|j| j.has_tag_name("joint") || j.has_tag_name("freejoint"))
        {
            return Err(unsupported(j, "a joint of the world body"));
        }
        l.walk(*c)?;
    }
    let mut id = 0;
    for c in top.iter().filter(|c| c.has_tag_name("equality")) {
        for e in c.children().filter(|e| e.is_element()) {
            l.equality(e, id)?;
            id += 1;
        }
    }
    if let Some(s) = sidecar {
        for c in &s.closures {
            let mut j = c.to_joint(Declared::Sidecar)?;
            // Frames given in MJCF body frames: into the bodies' link frames.
            if let Some(b) = l.bodies.get(&j.parent) {
                j.origin = b.t_link_body * j.origin;
                j.parent = b.link.clone();
            }
            if let Some(b) = l.bodies.get(&j.child) {
                j.child_origin = b.t_link_body * j.child_origin;
                j.child = b.link.clone();
            }
            l.joints.push(j);
        }
    }
    let name = root.attribute("model").unwrap_or("MuJoCo Model");
    KinematicModel::build(name, l.links, l.joints)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn load(text: &str) -> Result<KinematicModel, UrdfError> {
        load_str(text, "test", None)
    }

    #[test]
    fn sniffs_the_root_element() {
        assert!(is_mjcf("<mujoco/>"));
        assert!(is_mjcf(
            "\u{feff}<?xml version=\"1.0\"?>\n<!-- c -->\n <mujoco model=\"m\">"
        ));
        assert!(!is_mjcf("<robot name=\"r\"/>"));
        assert!(!is_mjcf("<mujocox/>"));
        assert!(!is_mjcf("<!DOCTYPE mujoco><mujoco/>"));
    }

    #[test]
    fn degrees_by_default_and_euler_sequences() {
        let m = |compiler: &str, orient: &str| {
            let text = format!(
                "<mujoco>{compiler}<worldbody><body name=\"b\" {orient}><geom size=\"1\"/></body></worldbody></mujoco>"
            );
            let model = load(&text).unwrap();
            let j = &model.joints()[0];
            j.origin
        };
        let a = m("", "euler=\"0 0 90\"");
        assert!((a.rotation * Vec3::x() - Vec3::y()).norm() < 1e-15);
        let b = m(
            "<compiler angle=\"radian\"/>",
            "axisangle=\"0 0 1 1.5707963267948966\"",
        );
        assert!((b.rotation * Vec3::x() - Vec3::y()).norm() < 1e-15);
        // Intrinsic xyz: x 90 then (new) y 90; extrinsic XYZ differs.
        let i = m("", "euler=\"90 90 0\"");
        let e = m("<compiler eulerseq=\"XYZ\"/>", "euler=\"90 90 0\"");
        let rx = Rot3::from_axis_angle(&Vec3::x_axis(), std::f64::consts::FRAC_PI_2);
        let ry = Rot3::from_axis_angle(&Vec3::y_axis(), std::f64::consts::FRAC_PI_2);
        assert!(
            (i.rotation.to_rotation_matrix().matrix() - (rx * ry).to_rotation_matrix().matrix())
                .norm()
                < 1e-15
        );
        assert!(
            (e.rotation.to_rotation_matrix().matrix() - (ry * rx).to_rotation_matrix().matrix())
                .norm()
                < 1e-15
        );
        let x = m("", "xyaxes=\"0 1 0 -1 0 0\"");
        assert!((x.rotation * Vec3::x() - Vec3::y()).norm() < 1e-15);
        let z = m("", "zaxis=\"1 0 0\"");
        assert!((z.rotation * Vec3::z() - Vec3::x()).norm() < 1e-15);
        let q = m("", "quat=\"2 0 0 0\"");
        assert!(q.rotation.angle() < 1e-15);
    }

    #[test]
    fn joints_compose_and_defaults_apply() {
        let text = r#"<mujoco model="m">
          <default><joint axis="0 1 0"/>
            <default class="slider"><joint type="slide" axis="1 0 0"/></default></default>
          <worldbody>
            <body name="a" pos="1 0 0" childclass="slider">
              <joint name="s"/><joint name="h" class="main" pos="0 0 1"/>
              <geom size="1"/>
              <body><joint/><geom size="1"/></body>
            </body>
            <body><freejoint/></body>
          </worldbody></mujoco>"#;
        let model = load(text).unwrap();
        let names: Vec<&str> = model.joints().iter().map(|j| j.name.as_str()).collect();
        assert_eq!(
            names,
            ["s", "h", "joint2", "joint3.x", "joint3.y", "joint3.z", "joint3"]
        );
        let j = |n: &str| &model.joints()[model.joint_id(n).unwrap()];
        assert_eq!(j("s").jtype, JointKind::Prismatic);
        assert_eq!(j("s").axis, Vec3::x());
        assert_eq!(j("h").jtype, JointKind::Continuous);
        assert_eq!(j("h").axis, Vec3::y());
        assert_eq!(j("joint2").jtype, JointKind::Prismatic);
        assert_eq!(j("joint3").jtype, JointKind::Spherical);
        // The hinge's link frame is on its axis: (1, 0, 1) at the reference pose.
        let h = j("h");
        assert!((h.origin.translation.vector - Vec3::new(0.0, 0.0, 1.0)).norm() < 1e-15);
        // The child body2 sits at a's frame: its joint frame is (0, 0, -1) in h's link.
        let c = j("joint2");
        assert!((c.origin.translation.vector - Vec3::new(0.0, 0.0, -1.0)).norm() < 1e-15);
        let links: Vec<&str> = model.links().iter().map(|l| l.name.as_str()).collect();
        assert_eq!(
            links,
            [
                "world",
                "a.s",
                "a",
                "body2",
                "body3.joint3.x",
                "body3.joint3.y",
                "body3.joint3.z",
                "body3"
            ]
        );
        // A body without geometry is a body (issue 16 item 5); the frames made between
        // the joints of one body are not.
        assert_eq!(model.default_links(), ["world", "a", "body2", "body3"]);
        assert_eq!(model.mechanism().loops().len(), 0);
    }

    #[test]
    fn equalities_close_loops_and_couple_joints() {
        let text = r#"<mujoco><compiler angle="radian"/>
          <worldbody><site name="w" pos="0.4 0.3 0"/>
            <body name="crank"><joint name="c" axis="0 0 1"/><geom size="1"/>
              <body name="coupler" pos="0 0.1 0"><joint name="k" axis="0 0 1" pos="0 0 0"/>
                <site name="tip" pos="0.4 0.2 0"/><geom size="1"/></body></body>
            <body name="rocker" pos="0.4 0 0"><joint name="r" axis="0 0 1" pos="0 0 0.5"/><geom size="1"/></body>
            <body name="other" pos="0.4 0 0"><joint name="o" axis="0 0 1"/><geom size="1"/></body>
          </worldbody>
          <equality>
            <connect name="pin" body1="coupler" body2="rocker" anchor="0.4 0 0"/>
            <connect site1="tip" site2="w" active="false"/>
            <joint joint1="o" joint2="r" polycoef="0.1 2 0 0 0"/>
          </equality></mujoco>"#;
        let model = load(text).unwrap();
        assert_eq!(model.closures().len(), 1);
        let pin = &model.joints()[model.closures()[0]];
        assert_eq!(pin.name, "pin");
        assert_eq!(pin.jtype, JointKind::Spherical);
        // The anchor (0.4, 0.1, 0) in the world is (0, 0.1, -0.5) in the rocker's link frame.
        assert!((pin.child_origin.translation.vector - Vec3::new(0.0, 0.1, -0.5)).norm() < 1e-15);
        let o = &model.joints()[model.joint_id("o").unwrap()];
        assert_eq!(o.mimic, Some((model.joint_id("r").unwrap(), 2.0, 0.1)));
        let mut solver = crate::position::PositionSolver::new(&model);
        assert!(solver.residual(&model) < 1e-15);
    }

    #[test]
    fn deep_nesting_is_no_stack_overflow() {
        // No recursion: a chain of 2000 bodies (and of 5000 defaults) loads on a 2 MiB
        // test thread.
        let n = 2000;
        let text = format!(
            "<mujoco><worldbody>{}{}</worldbody></mujoco>",
            "<body><joint/><geom size=\"1\"/>".repeat(n),
            "</body>".repeat(n)
        );
        let model = load(&text).unwrap();
        assert_eq!(model.links().len(), n + 1);
        assert_eq!(model.links()[n].name, format!("body{n}"));
        let d = 5000;
        let text = format!(
            "<mujoco><default>{}<joint type=\"slide\"/>{}</default><worldbody><body><joint class=\"c{}\"/></body></worldbody></mujoco>",
            (0..d).map(|k| format!("<default class=\"c{k}\">")).collect::<String>(),
            "</default>".repeat(d),
            d - 1
        );
        let model = load(&text).unwrap();
        assert_eq!(model.joints()[0].jtype, JointKind::Prismatic);
    }

    #[test]
    fn frames_sites_and_welds() {
        let text = r#"<mujoco><compiler angle="radian"/>
          <default class="main"><default class="s"><site pos="0 0 0.5"/></default></default>
          <worldbody>
            <frame pos="1 0 0" euler="0 0 1.5707963267948966">
              <body name="a" pos="1 0 0"><joint name="ja" axis="0 0 1"/><geom size="1"/>
                <frame pos="0 1 0"><site name="sa" class="s"/></frame></body>
            </frame>
            <body name="b" pos="2 2 0"><joint name="jb" axis="0 0 1" pos="0 -1 0"/><geom size="1"/>
              <site name="sb" pos="0 -1 0.5"/></body>
          </worldbody>
          <equality>
            <weld name="w1" body1="a" body2="b" relpose="1 0 0 1 0 0 0"/>
          </equality></mujoco>"#;
        let model = load(text).unwrap();
        let other = load(&text.replace(
            r#"<weld name="w1" body1="a" body2="b" relpose="1 0 0 1 0 0 0"/>"#,
            r#"<weld name="w2" site1="sa" site2="sb"/>"#,
        ))
        .unwrap();
        let j = |n: &str| {
            let m = if n == "w2" { &other } else { &model };
            &m.joints()[m.joint_id(n).unwrap()]
        };
        // a: (1, 0, 0) + Rz(90) (1, 0, 0) = (1, 1, 0), turned 90 deg.
        let ja = j("ja");
        assert!((ja.origin.translation.vector - Vec3::new(1.0, 1.0, 0.0)).norm() < 1e-15);
        assert!((ja.origin.rotation * Vec3::x() - Vec3::y()).norm() < 1e-15);
        // w1: body b at (1, 0, 0) of a's frame; b's link frame is 1 below its body frame.
        let w1 = j("w1");
        assert_eq!(w1.jtype, JointKind::Fixed);
        assert!((w1.origin.translation.vector - Vec3::new(1.0, 0.0, 0.0)).norm() < 1e-15);
        assert!((w1.child_origin.translation.vector - Vec3::new(0.0, 1.0, 0.0)).norm() < 1e-15);
        // w2: the sites: (0, 1, 0.5) in a; (0, -1, 0.5) in b's body, which is on b's hinge:
        // (0, 0, 0.5) in b's link.
        let w2 = j("w2");
        assert!((w2.origin.translation.vector - Vec3::new(0.0, 1.0, 0.5)).norm() < 1e-15);
        assert!((w2.child_origin.translation.vector - Vec3::new(0.0, 0.0, 0.5)).norm() < 1e-15);
        // b's body sits at (2, 2, 0) but relpose puts it at a + Rz(90) (1, 0, 0) = (1, 2, 0):
        // w1 is open at the reference pose (the solver closes it).
        let mut solver = crate::position::PositionSolver::new(&model);
        assert!(solver.residual(&model) > 0.5);
    }

    #[test]
    fn errors_name_the_element() {
        let e = load("<mujoco><worldbody><body><joint type=\"hinge\"/></body></worldbody><equality><joint joint1=\"joint0\" polycoef=\"0 1 1 0 0\"/></equality></mujoco>").unwrap_err();
        assert!(
            matches!(e, UrdfError::MjcfNonlinearCoupling { ref element, .. } if element.contains("<joint> (line 1)")),
            "{e}"
        );
        let e = load("<mujoco><worldbody/><equality><connect body1=\"nope\"/></equality></mujoco>")
            .unwrap_err();
        assert_eq!(
            e,
            UrdfError::MjcfUnknown {
                element: "<connect> (line 1)".into(),
                attribute: "body1".into(),
                kind: "body".into(),
                name: "nope".into()
            }
        );
        let e = load("<mujoco>\n<include file=\"x.xml\"/></mujoco>").unwrap_err();
        assert_eq!(
            e.to_string(),
            "MJCF <include> (line 2): <include> is not supported"
        );
        let e = load("<mujoco><worldbody><body><joint class=\"x\"/></body></worldbody></mujoco>")
            .unwrap_err();
        assert!(matches!(e, UrdfError::MjcfUnknown { ref kind, .. } if kind == "default class"));
        let e = load("<mujoco><worldbody><body euler=\"0 0\"/></worldbody></mujoco>").unwrap_err();
        assert!(matches!(e, UrdfError::BadNumber { ref attribute, .. } if attribute == "euler"));
        let e =
            load("<mujoco><worldbody><body><joint type=\"hinge2\"/></body></worldbody></mujoco>")
                .unwrap_err();
        assert!(matches!(e, UrdfError::UnsupportedJointType { .. }));
        let e = load("<!DOCTYPE x [<!ENTITY a \"b\">]><mujoco/>").unwrap_err();
        assert!(matches!(e, UrdfError::EntityExpansion { .. }));
        let e = load("<mujoco><equality><tendon tendon1=\"t\"/></equality></mujoco>").unwrap_err();
        assert!(matches!(e, UrdfError::MjcfUnsupported { .. }));
    }
}

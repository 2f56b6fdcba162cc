//! Pictures of the geometric method's result, as hand-written SVG (no dependency).
//!
//! * Planar linkages (and y_u / Schönflies ones, whose axes are all parallel: their
//!   projection along that direction): every link as a polygon (a bar for a binary link) through its
//!   joints, the joints as rings, every instant centre as a labelled dot ("13" is the
//!   centre of links 1 and 3; colour by class), and the Kennedy lines the engine used
//!   (through the two known centres of each triangle and the centre found). Centres far
//!   outside the linkage are listed in the legend instead of stretching the picture;
//!   centres at infinity (translations) are listed with their direction.
//! * Spherical linkages: the unit sphere in orthographic projection seen along the
//!   view axis; every axis as the point where it pierces the near hemisphere, the links
//!   as great-circle arcs between their joint axes, and the Kennedy planes as great
//!   circles.

use crate::kennedy::{AxisClass, KennedyAxis, KennedyPair, KennedyTable};
use crate::math::{Real, Vec3};
use crate::mechanism::{JointId, LinkId, Mechanism};
use crate::workspace::Workspace;
use std::fmt::Write as _;

/// Errors of the drawing.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DrawError {
    /// The linkage is neither planar nor spherical.
    #[error("cannot draw `{mechanism}`: {reason}")]
    Unsupported {
        /// The mechanism.
        mechanism: String,
        /// Why.
        reason: String,
    },
    /// A coordinate of the picture is NaN or infinite (screws or axes so large that the
    /// projection overflows): no SVG with `NaN`/`inf` coordinates is written.
    #[error("cannot draw `{mechanism}`: non-finite coordinate in {what}")]
    NonFiniteOutput {
        /// The mechanism.
        mechanism: String,
        /// The SVG element and attribute.
        what: String,
    },
}

/// Refuses an SVG with a non-finite number in a tag: every number is written into an
/// attribute, and text (link names) is escaped, so a tag holding `NaN` or `inf` holds a
/// non-finite coordinate.
fn check_finite(mech: &Mechanism, svg: String) -> Result<String, DrawError> {
    for tag in svg.split('<').skip(1) {
        let tag = tag.split('>').next().unwrap_or("");
        let bad = tag.split('"').skip(1).step_by(2).position(|value| {
            value
                .split(|c: char| !c.is_ascii_alphabetic())
                .any(|w| w == "NaN" || w == "inf")
        });
        if let Some(k) = bad {
            let name = tag.split_whitespace().next().unwrap_or("");
            let attribute = tag
                .split('"')
                .nth(2 * k)
                .and_then(|a| a.trim().strip_suffix('='))
                .unwrap_or("");
            return Err(DrawError::NonFiniteOutput {
                mechanism: mech.name().to_string(),
                what: format!("<{name} {attribute}>"),
            });
        }
    }
    Ok(svg)
}

/// What kind of picture suits the linkage.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum View {
    /// Every joint axis is parallel to `normal`: draw the plane.
    Planar {
        /// The common axis direction.
        normal: Vec3,
    },
    /// Every joint axis passes through `centre`: draw the sphere.
    Spherical {
        /// The common point.
        centre: Vec3,
    },
}

const PALETTE: [&str; 8] = [
    "#4e79a7", "#f28e2b", "#59a14f", "#b07aa1", "#76b7b2", "#edc948", "#9c755f", "#e15759",
];

fn joint_axis(mech: &Mechanism, ws: &Workspace, j: JointId) -> Option<(Vec3, Vec3)> {
    let s = ws.joint_screws(mech, j).first()?;
    let nw = s.w.norm();
    (nw > 0.0).then(|| (s.w / nw, s.w.cross(&s.v) / (nw * nw)))
}

/// Decides between a planar and a spherical picture from the joints' axes.
pub fn view_of(mech: &Mechanism, ws: &Workspace) -> Result<View, DrawError> {
    let axes: Vec<(Vec3, Vec3)> = (0..mech.joints().len())
        .filter_map(|j| joint_axis(mech, ws, JointId(j)))
        .collect();
    let unsupported = |reason: &str| DrawError::Unsupported {
        mechanism: mech.name().to_string(),
        reason: reason.to_string(),
    };
    let Some(&(d0, _)) = axes.first() else {
        return Err(unsupported("no rotational joint"));
    };
    if axes.iter().all(|(d, _)| d.cross(&d0).norm() < 1e-9) {
        return Ok(View::Planar { normal: d0 });
    }
    // Least-squares common point of all axes: sum (I - d d^T) x = sum (I - d d^T) p.
    let mut m = crate::math::Mat3::zeros();
    let mut rhs = Vec3::zeros();
    for (d, p) in &axes {
        let proj = crate::math::Mat3::identity() - d * d.transpose();
        m += proj;
        rhs += proj * p;
    }
    let centre = m
        .try_inverse()
        .map(|inv| inv * rhs)
        .ok_or_else(|| unsupported("the joint axes are neither parallel nor concurrent"))?;
    let size = axes
        .iter()
        .map(|(_, p)| (p - centre).norm())
        .fold(1.0, Real::max);
    let concurrent = axes.iter().all(|(d, p)| {
        let r = centre - p;
        (r - d * r.dot(d)).norm() < 1e-9 * size
    });
    if concurrent {
        Ok(View::Spherical { centre })
    } else {
        Err(unsupported(
            "the joint axes are neither parallel (planar) nor concurrent (spherical)",
        ))
    }
}

/// The SVG picture of `table` (from [`crate::kennedy::locate_axes`] on `ws`).
pub fn svg(mech: &Mechanism, ws: &Workspace, table: &KennedyTable) -> Result<String, DrawError> {
    match view_of(mech, ws)? {
        View::Planar { normal } => check_finite(mech, planar(mech, ws, table, normal)),
        View::Spherical { centre } => check_finite(mech, spherical(mech, ws, table, centre)),
    }
}

fn label(mech: &Mechanism, a: LinkId, b: LinkId) -> String {
    let (x, y) = (&mech.link(a).name, &mech.link(b).name);
    if x.chars().count() == 1 && y.chars().count() == 1 {
        format!("{x}{y}")
    } else {
        format!("{x}-{y}")
    }
}

fn class_colour(c: AxisClass) -> &'static str {
    match c {
        AxisClass::Primary => "#222222",
        AxisClass::Direct => "#1f5fbf",
        AxisClass::Indeterminate => "#d1401f",
        AxisClass::Unresolved => "#999999",
    }
}

/// Orthonormal e1, e2 perpendicular to n (e1 = x, e2 = y when n = z).
fn plane_basis(n: Vec3) -> (Vec3, Vec3) {
    let n = n.normalize();
    let n = if n.z < 0.0 { -n } else { n };
    let e1 = (Vec3::x() - n * n.x)
        .try_normalize(1e-9)
        .unwrap_or_else(|| (Vec3::y() - n * n.y).normalize());
    (e1, n.cross(&e1))
}

fn centre_of(p: &KennedyPair) -> Option<Vec3> {
    match p.axis? {
        KennedyAxis::Screw { point, .. } => Some(point),
        KennedyAxis::Translation { .. } => None,
    }
}

/// Points of a link's joints, ordered around their centroid (a simple polygon).
fn link_polygon(pts: &mut [(Real, Real)]) {
    let n = pts.len() as Real;
    let (cx, cy) = pts
        .iter()
        .fold((0.0, 0.0), |(x, y), p| (x + p.0 / n, y + p.1 / n));
    pts.sort_by(|a, b| {
        (a.1 - cy)
            .atan2(a.0 - cx)
            .total_cmp(&(b.1 - cy).atan2(b.0 - cx))
    });
}

fn planar(mech: &Mechanism, ws: &Workspace, table: &KennedyTable, normal: Vec3) -> String {
    let (e1, e2) = plane_basis(normal);
    let to2 = |p: Vec3| (p.dot(&e1), p.dot(&e2));
    // Joint positions and the bounding box of the linkage.
    let mut link_pts: Vec<Vec<(Real, Real)>> = vec![Vec::new(); mech.links().len()];
    let mut joints2 = Vec::new();
    for (j, joint) in mech.joints().iter().enumerate() {
        if let Some((_, p)) = joint_axis(mech, ws, JointId(j)) {
            let q = to2(p);
            for l in joint.links {
                link_pts[l.0].push(q);
            }
            joints2.push((q, joint.links));
        }
    }
    let (mut x0, mut y0, mut x1, mut y1) = (Real::MAX, Real::MAX, Real::MIN, Real::MIN);
    for &((x, y), _) in &joints2 {
        x0 = x0.min(x);
        y0 = y0.min(y);
        x1 = x1.max(x);
        y1 = y1.max(y);
    }
    let size = (x1 - x0).max(y1 - y0).max(1e-9);
    let (cx, cy) = ((x0 + x1) / 2.0, (y0 + y1) / 2.0);
    // Centres within 2.5 sizes of the middle are drawn; the others go to the legend.
    let reach = 2.5 * size;
    let mut far = Vec::new();
    let mut centres = Vec::new();
    for p in &table.pairs {
        match (p.axis, centre_of(p)) {
            (Some(_), Some(c)) => {
                let q = to2(c);
                if (q.0 - cx).abs() <= reach && (q.1 - cy).abs() <= reach {
                    x0 = x0.min(q.0);
                    y0 = y0.min(q.1);
                    x1 = x1.max(q.0);
                    y1 = y1.max(q.1);
                    centres.push((p, q));
                } else {
                    far.push(format!(
                        "O{} at ({:.1}, {:.1})",
                        label(mech, p.a, p.b),
                        q.0,
                        q.1
                    ));
                }
            }
            (Some(KennedyAxis::Translation { direction }), None) => {
                let d = to2(direction);
                far.push(format!(
                    "O{} at infinity, direction ({:.3}, {:.3})",
                    label(mech, p.a, p.b),
                    d.0,
                    d.1
                ));
            }
            _ if p.at_rest => far.push(format!("{} at rest", label(mech, p.a, p.b))),
            _ => far.push(format!("O{} unresolved", label(mech, p.a, p.b))),
        }
    }
    let pad = 0.08 * (x1 - x0).max(y1 - y0).max(1e-9);
    let (vx0, vy0) = (x0 - pad, y0 - pad);
    let (w, h) = (x1 - x0 + 2.0 * pad, y1 - y0 + 2.0 * pad);
    let font = w.max(h) / 55.0;
    let screw_axes = table.pairs.iter().any(|p| {
        matches!(p.axis, Some(KennedyAxis::Screw { pitch: Some(h), .. }) if h.abs() > 1e-9 * table.frame.length)
            || matches!(p.axis, Some(KennedyAxis::Screw { pitch: None, .. }))
    });
    let chars = (w / (0.55 * font * 0.9)) as usize;
    let mut legend = wrap(
        &format!(
            "{}: instant centres by the theorem of three axes{}. Ring: joint (primary); blue: direct Kennedy; red: indeterminate (parameter process or coupled system); dashed: the Kennedy lines used.",
            mech.name(),
            if screw_axes { " (projection along the common axis direction; pitches not shown)" } else { "" }
        ),
        chars.max(20),
    );
    legend.extend(far.iter().cloned());
    let legend_h = font * 1.3 * (legend.len() + 1) as Real;
    // SVG y grows downwards: y_svg = -y.
    let sy = |y: Real| -y;
    let mut s = String::new();
    let _ = writeln!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" viewBox="{:.4} {:.4} {:.4} {:.4}" width="1000" height="{:.0}" font-family="sans-serif">"#,
        vx0,
        sy(vy0 + h),
        w,
        h + legend_h,
        1000.0 * (h + legend_h) / w
    );
    let _ = writeln!(
        s,
        r#"<rect x="{:.4}" y="{:.4}" width="{:.4}" height="{:.4}" fill="white"/>"#,
        vx0,
        sy(vy0 + h),
        w,
        h + legend_h
    );
    // White halos keep labels readable over links and lines.
    let _ = writeln!(
        s,
        "<style>text {{ paint-order: stroke; stroke: #fff; stroke-width: {:.4}px; stroke-linejoin: round; }}</style>",
        font * 0.25
    );
    let line_w = font * 0.12;
    // Kennedy lines: through the two known centres of each triangle used, and the found one.
    let _ = writeln!(
        s,
        r##"<g stroke="#9a9a9a" stroke-width="{:.4}" stroke-dasharray="{:.4} {:.4}" fill="none">"##,
        line_w,
        font * 0.5,
        font * 0.3
    );
    for p in &table.pairs {
        if !matches!(p.class, AxisClass::Direct | AxisClass::Indeterminate) {
            continue;
        }
        let Some(c) = centre_of(p).map(to2) else {
            continue;
        };
        for &j in p.via.iter().take(2) {
            let side1 = table.pair(p.a, j);
            let side2 = table.pair(j, p.b);
            let pts: Vec<(Real, Real)> = [centre_of(side1), centre_of(side2)]
                .into_iter()
                .flatten()
                .map(to2)
                .chain([c])
                .collect();
            // The extreme pair of the (collinear) points.
            let mut best = (pts[0], pts[0], 0.0);
            for a in &pts {
                for b in &pts {
                    let d = (a.0 - b.0).hypot(a.1 - b.1);
                    if d > best.2 {
                        best = (*a, *b, d);
                    }
                }
            }
            let (a, b, _) = best;
            let Some((a, b)) = clip(a, b, [vx0, vx0 + w, vy0, vy0 + h]) else {
                continue;
            };
            let _ = writeln!(
                s,
                r#"<line x1="{:.4}" y1="{:.4}" x2="{:.4}" y2="{:.4}"{}/>"#,
                a.0,
                sy(a.1),
                b.0,
                sy(b.1),
                if p.class == AxisClass::Indeterminate {
                    r#" stroke-opacity="0.45""#
                } else {
                    ""
                }
            );
        }
    }
    let _ = writeln!(s, "</g>");
    // Links (their names are placed with the centres' labels).
    let mut link_names = Vec::new();
    for (l, pts) in link_pts.iter_mut().enumerate() {
        let colour = PALETTE[l % PALETTE.len()];
        let ground = LinkId(l) == mech.ground();
        if pts.len() >= 3 {
            link_polygon(pts);
            let d: Vec<String> = pts
                .iter()
                .map(|p| format!("{:.4},{:.4}", p.0, sy(p.1)))
                .collect();
            let _ = writeln!(
                s,
                r#"<polygon points="{}" fill="{colour}" fill-opacity="0.25" stroke="{colour}" stroke-width="{:.4}"/>"#,
                d.join(" "),
                line_w * 3.0
            );
        } else if pts.len() == 2 {
            let _ = writeln!(
                s,
                r#"<line x1="{:.4}" y1="{:.4}" x2="{:.4}" y2="{:.4}" stroke="{colour}" stroke-width="{:.4}" stroke-linecap="round"/>"#,
                pts[0].0,
                sy(pts[0].1),
                pts[1].0,
                sy(pts[1].1),
                line_w * if ground { 2.0 } else { 5.0 }
            );
        }
        if !pts.is_empty() {
            let n = pts.len() as Real;
            let (mx, my) = pts
                .iter()
                .fold((0.0, 0.0), |(x, y), p| (x + p.0 / n, y + p.1 / n));
            let name = &mech.link(LinkId(l)).name;
            let text = if ground {
                format!("{name} (ground)")
            } else {
                name.clone()
            };
            link_names.push(((mx, sy(my)), text, colour));
        }
    }
    // Ground marks: small hatched triangles under the ground joints.
    for &((x, y), links) in &joints2 {
        if links.contains(&mech.ground()) {
            let r = font * 0.9;
            let _ = writeln!(
                s,
                r##"<path d="M {:.4} {:.4} l {:.4} {:.4} l {:.4} 0 z" fill="none" stroke="#444" stroke-width="{:.4}"/>"##,
                x,
                sy(y),
                -r * 0.6,
                r,
                r * 1.2,
                line_w
            );
        }
    }
    // Centres: every dot first, then the labels placed around them.
    let radius = |p: &KennedyPair| {
        if p.class == AxisClass::Primary {
            font * 0.45
        } else {
            font * 0.3
        }
    };
    let dots: Vec<(Real, Real, Real)> = centres
        .iter()
        .map(|(p, q)| (q.0, sy(q.1), radius(p)))
        .collect();
    for ((p, _), &(x, y, r)) in centres.iter().zip(&dots) {
        let colour = class_colour(p.class);
        let fill = if p.class == AxisClass::Primary {
            "white"
        } else {
            colour
        };
        let _ = writeln!(
            s,
            r#"<circle cx="{x:.4}" cy="{y:.4}" r="{r:.4}" fill="{fill}" stroke="{colour}" stroke-width="{:.4}"/>"#,
            line_w * 1.5
        );
    }
    let mut labels = Labels::new(&dots);
    for ((p, _), &(x, y, r)) in centres.iter().zip(&dots) {
        let text = label(mech, p.a, p.b) + if p.at_rest { " (at rest)" } else { "" };
        let Placed {
            x: tx,
            y: ty,
            leader,
        } = labels.place(x, y, r, &text, font);
        leader_line(&mut s, leader, line_w);
        let _ = writeln!(
            s,
            r#"<text x="{tx:.4}" y="{ty:.4}" font-size="{font:.4}" fill="{}">{}</text>"#,
            class_colour(p.class),
            xml(&text)
        );
    }
    for ((x, y), text, colour) in link_names {
        let Placed {
            x: tx,
            y: ty,
            leader,
        } = labels.place(x, y, font * 0.2, &text, font * 1.1);
        leader_line(&mut s, leader, line_w);
        let _ = writeln!(
            s,
            r#"<text x="{tx:.4}" y="{ty:.4}" font-size="{:.4}" fill="{colour}" font-weight="bold">{}</text>"#,
            font * 1.1,
            xml(&text)
        );
    }
    // Legend.
    let mut ly = sy(vy0) + font * 1.6;
    let lx = vx0 + font;
    for (k, line) in legend.iter().enumerate() {
        if k > 0 {
            ly += font * 1.3;
        }
        let _ = writeln!(
            s,
            r##"<text x="{lx:.4}" y="{ly:.4}" font-size="{:.4}" fill="#333">{}</text>"##,
            font * 0.9,
            xml(line)
        );
    }
    s.push_str("</svg>\n");
    s
}

fn xml(t: &str) -> String {
    t.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

/// Greedy label placement: each label goes to the position around its point that
/// overlaps least with the labels and points placed before it: eight positions next to
/// the point first, then the same directions on rings farther out (a crowd of centres,
/// e.g. 23, 26 and 36 of a six-bar within a label's width), each ring costing a little
/// more than the one inside it, so a label leaves its point only to avoid an overlap.
/// A label placed off the first ring gets a leader line to its point ([`Placed::leader`]).
struct Labels {
    boxes: Vec<[Real; 4]>,
}

/// Where [`Labels::place`] put a label.
struct Placed {
    /// Baseline start of the text (SVG coordinates).
    x: Real,
    y: Real,
    /// From the point's edge to the label's nearest corner or side, when the label sits
    /// off the first ring.
    leader: Option<((Real, Real), (Real, Real))>,
}

/// Rings of candidate positions around a point, the first next to it.
const LABEL_RINGS: usize = 5;

impl Labels {
    fn new(points: &[(Real, Real, Real)]) -> Self {
        Labels {
            boxes: points
                .iter()
                .map(|&(x, y, r)| [x - r, y - r, x + r, y + r])
                .collect(),
        }
    }

    /// Position of `text` of size `font` next to the point (x, y) of radius r (SVG
    /// coordinates, y down). Its box is kept, so later labels avoid it.
    fn place(&mut self, x: Real, y: Real, r: Real, text: &str, font: Real) -> Placed {
        let w = 0.62 * font * text.chars().count() as Real;
        let h = 0.8 * font;
        let overlap = |b: &[Real; 4], c: &[Real; 4]| {
            let dx = (b[2].min(c[2]) - b[0].max(c[0])).max(0.0);
            let dy = (b[3].min(c[3]) - b[1].max(c[1])).max(0.0);
            dx * dy
        };
        let mut best = (Real::MAX, (x + r, y), 0);
        for ring in 0..LABEL_RINGS {
            // The gap between the point and the label's box on this ring.
            let g = r * 1.2 + ring as Real * 1.1 * h;
            let candidates = [
                (x + g, y - g),
                (x + g, y + g + h),
                (x - g - w, y - g),
                (x - g - w, y + g + h),
                (x - w / 2.0, y - g - 0.2 * h),
                (x - w / 2.0, y + g + h),
                (x + g, y + h / 2.0),
                (x - g - w, y + h / 2.0),
            ];
            for (k, &(tx, ty)) in candidates.iter().enumerate() {
                let bx = [tx, ty - h, tx + w, ty];
                let cost: Real = self.boxes.iter().map(|b| overlap(b, &bx)).sum::<Real>()
                    + (ring as Real * 0.05 + k as Real * 1e-6) * w * h;
                if cost < best.0 {
                    best = (cost, (tx, ty), ring);
                }
            }
        }
        let ((tx, ty), ring) = (best.1, best.2);
        let bx = [tx, ty - h, tx + w, ty];
        self.boxes.push(bx);
        let leader = (ring > 0).then(|| {
            // The box point nearest the dot, and the dot's edge towards it.
            let (nx, ny) = (x.clamp(bx[0], bx[2]), y.clamp(bx[1], bx[3]));
            let (dx, dy) = (nx - x, ny - y);
            let d = (dx * dx + dy * dy).sqrt().max(Real::MIN_POSITIVE);
            ((x + dx / d * r, y + dy / d * r), (nx, ny))
        });
        Placed {
            x: tx,
            y: ty,
            leader,
        }
    }
}

/// A thin grey line from a point to its label placed away from it.
fn leader_line(s: &mut String, leader: Option<((Real, Real), (Real, Real))>, width: Real) {
    if let Some(((x1, y1), (x2, y2))) = leader {
        let _ = writeln!(
            s,
            r##"<line x1="{x1:.4}" y1="{y1:.4}" x2="{x2:.4}" y2="{y2:.4}" stroke="#999" stroke-width="{width:.4}"/>"##
        );
    }
}

/// Liang–Barsky clipping of the segment a-b to the box [x0, x1] x [y0, y1].
fn clip(a: (Real, Real), b: (Real, Real), bx: [Real; 4]) -> Option<((Real, Real), (Real, Real))> {
    let (dx, dy) = (b.0 - a.0, b.1 - a.1);
    let (mut t0, mut t1) = (0.0, 1.0);
    for (p, q) in [
        (-dx, a.0 - bx[0]),
        (dx, bx[1] - a.0),
        (-dy, a.1 - bx[2]),
        (dy, bx[3] - a.1),
    ] {
        if p == 0.0 {
            if q < 0.0 {
                return None;
            }
        } else {
            let t = q / p;
            if p < 0.0 {
                t0 = Real::max(t0, t);
            } else {
                t1 = Real::min(t1, t);
            }
        }
    }
    (t0 <= t1).then_some((
        (a.0 + t0 * dx, a.1 + t0 * dy),
        (a.0 + t1 * dx, a.1 + t1 * dy),
    ))
}

/// Splits a legend text into lines of at most `width` characters.
fn wrap(text: &str, width: usize) -> Vec<String> {
    let mut lines = vec![String::new()];
    for word in text.split(' ') {
        let last = lines.last_mut().expect("one line");
        if !last.is_empty() && last.chars().count() + word.chars().count() + 1 > width {
            lines.push(word.to_string());
        } else {
            if !last.is_empty() {
                last.push(' ');
            }
            last.push_str(word);
        }
    }
    lines
}

fn spherical(mech: &Mechanism, ws: &Workspace, table: &KennedyTable, centre: Vec3) -> String {
    // Orthographic view of the unit sphere (radius R in picture units) along a slightly
    // tilted direction, so that axes along the coordinate axes do not overlap.
    const R: Real = 400.0;
    let view = Vec3::new(0.3, 0.2, 1.0).normalize();
    let (e1, e2) = plane_basis(view);
    let front = |u: Vec3| if u.dot(&view) < 0.0 { -u } else { u };
    let proj = |u: Vec3| (R * u.dot(&e1), -R * u.dot(&e2));
    let font = R / 22.0;
    let dir_of = |p: &KennedyPair| p.axis.map(|a| a.direction());
    let mut notes = Vec::new();
    for p in &table.pairs {
        match p.axis {
            None => notes.push(format!(
                "{} {}",
                label(mech, p.a, p.b),
                if p.at_rest { "at rest" } else { "unresolved" }
            )),
            Some(KennedyAxis::Screw { point, .. })
                if (point - centre).norm() > 1e-6 * centre.norm().max(1.0) =>
            {
                notes.push(format!("{} misses the centre", label(mech, p.a, p.b)))
            }
            _ => {}
        }
    }
    let mut legend = wrap(
        &format!(
            "{}: axes through the centre, orthographic view of the unit sphere (each axis drawn where it pierces the near hemisphere). Ring: joint; blue: direct Kennedy; red: indeterminate; dashed: the Kennedy planes used.",
            mech.name()
        ),
        95,
    );
    legend.extend(notes);
    let top = -R - 2.0 * font;
    let height = 2.0 * R + 4.0 * font + font * 1.3 * legend.len() as Real;
    let width = 2.0 * R + 4.0 * font;
    let mut s = String::new();
    let _ = writeln!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" viewBox="{:.1} {top:.1} {width:.1} {height:.1}" width="900" height="{:.0}" font-family="sans-serif">"#,
        -width / 2.0,
        900.0 * height / width
    );
    let _ = writeln!(
        s,
        r#"<rect x="{:.1}" y="{top:.1}" width="{width:.1}" height="{height:.1}" fill="white"/>"#,
        -width / 2.0
    );
    let _ = writeln!(
        s,
        r##"<circle cx="0" cy="0" r="{R}" fill="#f4f6fa" stroke="#333" stroke-width="2"/>"##
    );
    let _ = writeln!(
        s,
        "<style>text {{ paint-order: stroke; stroke: #fff; stroke-width: {:.1}px; stroke-linejoin: round; }}</style>",
        font * 0.25
    );
    // The shorter great-circle arc from u to v, sampled.
    let arc = |s: &mut String, u: Vec3, v: Vec3, style: &str| {
        let ang = u.angle(&v);
        let steps = 40;
        let mut d = String::new();
        for k in 0..=steps {
            let t = k as Real / steps as Real;
            let p = if ang < 1e-9 {
                u
            } else {
                (u * ((1.0 - t) * ang).sin() + v * (t * ang).sin()) / ang.sin()
            };
            let (x, y) = proj(p);
            let _ = write!(d, "{}{x:.2} {y:.2} ", if k == 0 { "M " } else { "L " });
        }
        let _ = writeln!(s, r#"<path d="{}" fill="none" {style}/>"#, d.trim_end());
    };
    // Kennedy planes used: the arc through the two known axes of each triangle and the
    // axis found (all three lie on one great circle).
    for p in &table.pairs {
        if !matches!(p.class, AxisClass::Direct | AxisClass::Indeterminate) {
            continue;
        }
        let Some(u) = dir_of(p) else { continue };
        for &j in p.via.iter().take(2) {
            let pts: Vec<Vec3> = [
                dir_of(table.pair(p.a, j)),
                dir_of(table.pair(j, p.b)),
                Some(u),
            ]
            .into_iter()
            .flatten()
            .map(front)
            .collect();
            let mut best = (pts[0], pts[0], -1.0);
            for a in &pts {
                for b in &pts {
                    let ang = a.angle(b);
                    if ang > best.2 {
                        best = (*a, *b, ang);
                    }
                }
            }
            let opacity = if p.class == AxisClass::Indeterminate {
                0.5
            } else {
                1.0
            };
            arc(
                &mut s,
                best.0,
                best.1,
                &format!(
                    r##"stroke="#8a8a8a" stroke-opacity="{opacity}" stroke-width="1.5" stroke-dasharray="8 5""##
                ),
            );
        }
    }
    // Links: arcs between their joint axes (near hemisphere).
    let mut link_axes: Vec<Vec<Vec3>> = vec![Vec::new(); mech.links().len()];
    for (j, joint) in mech.joints().iter().enumerate() {
        if let Some((d, _)) = joint_axis(mech, ws, JointId(j)) {
            for l in joint.links {
                link_axes[l.0].push(front(d));
            }
        }
    }
    let mut names = Vec::new();
    for (l, axes) in link_axes.iter().enumerate() {
        let colour = PALETTE[l % PALETTE.len()];
        let ground = LinkId(l) == mech.ground();
        let width = if ground { 3.0 } else { 7.0 };
        let n = axes.len();
        for i in 0..n {
            for k in i + 1..n {
                if n <= 3 || k == i + 1 || (i == 0 && k == n - 1) {
                    arc(
                        &mut s,
                        axes[i],
                        axes[k],
                        &format!(
                            r#"stroke="{colour}" stroke-width="{width}" stroke-opacity="0.8" stroke-linecap="round""#
                        ),
                    );
                }
            }
        }
        if let Some(m) = axes
            .iter()
            .fold(Vec3::zeros(), |acc, a| acc + a)
            .try_normalize(1e-9)
        {
            let name = &mech.link(LinkId(l)).name;
            let text = if ground {
                format!("{name} (ground)")
            } else {
                name.clone()
            };
            names.push((proj(m), text, colour));
        }
    }
    // Axes: dots, then labels.
    let mut dots = Vec::new();
    for p in &table.pairs {
        if let Some(u) = dir_of(p) {
            let (x, y) = proj(front(u));
            let r = if p.class == AxisClass::Primary {
                9.0
            } else {
                6.0
            };
            dots.push((p, (x, y, r)));
        }
    }
    for (p, (x, y, r)) in &dots {
        let colour = class_colour(p.class);
        let fill = if p.class == AxisClass::Primary {
            "white"
        } else {
            colour
        };
        let _ = writeln!(
            s,
            r#"<circle cx="{x:.2}" cy="{y:.2}" r="{r}" fill="{fill}" stroke="{colour}" stroke-width="2.5"/>"#
        );
    }
    let mut labels = Labels::new(&dots.iter().map(|d| d.1).collect::<Vec<_>>());
    for (p, (x, y, r)) in &dots {
        let text = label(mech, p.a, p.b) + if p.at_rest { " (at rest)" } else { "" };
        let Placed {
            x: tx,
            y: ty,
            leader,
        } = labels.place(*x, *y, *r, &text, font);
        leader_line(&mut s, leader, 1.0);
        let _ = writeln!(
            s,
            r#"<text x="{tx:.2}" y="{ty:.2}" font-size="{font:.1}" fill="{}">{}</text>"#,
            class_colour(p.class),
            xml(&text)
        );
    }
    for ((x, y), text, colour) in names {
        let Placed {
            x: tx,
            y: ty,
            leader,
        } = labels.place(x, y, 2.0, &text, font * 1.1);
        leader_line(&mut s, leader, 1.0);
        let _ = writeln!(
            s,
            r#"<text x="{tx:.2}" y="{ty:.2}" font-size="{:.1}" font-weight="bold" fill="{colour}">{}</text>"#,
            font * 1.1,
            xml(&text)
        );
    }
    let mut ly = R + 2.5 * font;
    for line in legend {
        let _ = writeln!(
            s,
            r##"<text x="{:.1}" y="{ly:.1}" font-size="{:.1}" fill="#333">{}</text>"##,
            -width / 2.0 + font,
            font * 0.8,
            xml(&line)
        );
        ly += font * 1.2;
    }
    s.push_str("</svg>\n");
    s
}

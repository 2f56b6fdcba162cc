//! The axodes of a link pair over a motion: the ruled surfaces its instantaneous screw
//! axis (ISA) sweeps in each of the two links.
//!
//! For the motion of link b relative to link a, sampled at a sequence of instants, the
//! **fixed axode** is the surface of the ISA lines expressed in link a's frame and the
//! **moving axode** that of the same lines expressed in link b's frame. The moving axode
//! rolls and slides on the fixed one, touching it along the ISA of each instant.
//!
//! Along each axode (a ruled surface `x(t, u) = c(t) + u d(t)`, `|d| = 1`) the module finds
//! the classical descriptors, by second-order finite differences over the samples (the
//! parameter is the step number; both descriptors are independent of the parameter):
//!
//! * the **striction point** `c - (c'.d' / d'.d') d`: the point of the ruling nearest the
//!   neighbouring rulings (the limit of the foot of their common perpendicular);
//! * the **distribution parameter** `c'.(d x d') / d'.d'`: the limit of the distance over the
//!   angle between neighbouring rulings (0 on a cone or any developable surface);
//! * the **pitch** of the ISA (the same in both frames).
//!
//! The two axodes are tangent along every ruling, so their striction points are the same
//! point of space and their distribution parameters agree (both are computed, from each
//! axode's own lines, so that the agreement checks the discretisation).
//!
//! Special cases:
//! * **Planar** motions (every instant planar): the rulings are parallel and the striction
//!   point is undefined; each ruling is represented by its instant centre (where it pierces
//!   the plane of the mechanism's link origins) and the curves of these points are the
//!   **fixed and moving centrodes** ([`Axodes::centrodes`]).
//! * **Spherical** motions (every ruling through one point): the axodes are cones with
//!   apex at that point, their striction points are the apex, and their directions trace
//!   the **axode cones** on the unit sphere ([`Axodes::cones`]).
//!
//! Writers: [`Axodes::write_ply`] (an ASCII PLY triangle mesh of either axode, each
//! ruling a segment of length `2 L` centred on its striction point, L the mechanism's
//! size), [`Axodes::write_csv`] (the descriptors per instant), [`Axodes::centrodes_svg`]
//! and [`Axodes::cones_svg`] (with the mechanism drawn at the first instant), and
//! [`Axodes::ruled_svg`] (both surfaces in a view of link a's frame: a spatial pair's
//! picture).

use crate::analyzer::{transform_isa, Analyzer};
use crate::isa::Isa;
use crate::math::{Iso3, Mat3, Real, Vec3};
use crate::mechanism::JointId;
use std::fmt::Write as _;
use std::io::Write;

/// Vertices per ruling in the meshes (odd: the middle one is the striction point).
pub const RULING_VERTICES: usize = 9;

/// One analysed instant of the pair.
#[derive(Clone, Debug, PartialEq)]
pub struct Sample {
    /// Step number of the motion (consecutive steps are neighbours).
    pub step: usize,
    /// The value of the driven joint.
    pub value: Real,
    /// The ISA of b relative to a, in the base frame.
    pub isa: Isa,
    /// Pose of link a in the base frame.
    pub t_base_a: Iso3,
    /// Pose of link b in the base frame.
    pub t_base_b: Iso3,
    /// The mechanism's centre (mean of the link origins), base frame.
    pub centre: Vec3,
    /// The mechanism's size (m).
    pub length: Real,
    /// The instant is planar.
    pub planar: bool,
}

impl Sample {
    /// The sample of selected pair `pair` (index into the snapshot's pairs) at the
    /// analyzer's last computed instant; an error says why the instant has no finite axis.
    pub fn from_analyzer(
        analyzer: &Analyzer,
        pair: usize,
        step: usize,
        value: Real,
    ) -> Result<Sample, String> {
        let snap = analyzer
            .snapshot()
            .ok_or_else(|| "no instant computed".to_string())?;
        let p = snap
            .pairs
            .get(pair)
            .ok_or_else(|| format!("no selected pair {pair}"))?;
        let label = p.pair.label();
        if !p.axis.determined {
            return Err(format!(
                "the motion of {label} is undetermined (idle freedoms)"
            ));
        }
        let isa = match p.axis.axis() {
            Some(isa @ Isa::Screw { .. }) => isa,
            Some(Isa::Translation { .. }) => {
                return Err(format!("{label} translates: its axis is at infinity"))
            }
            _ => return Err(format!("{label} is at rest")),
        };
        let pose = |name: &str| {
            analyzer
                .link_pose(name)
                .ok_or_else(|| format!("no pose of link `{name}`"))
        };
        let n = snap.link_origins.len().max(1) as Real;
        let centre = snap.link_origins.iter().fold(Vec3::zeros(), |s, o| s + o) / n;
        Ok(Sample {
            step,
            value,
            isa,
            t_base_a: pose(&p.pair.a_name)?,
            t_base_b: pose(&p.pair.b_name)?,
            centre,
            length: snap.length,
            planar: snap.planar,
        })
    }
}

/// What kind of axodes the motion has.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum AxodeKind {
    /// General ruled surfaces.
    Spatial,
    /// Planar motion: cylinders over the centrodes; the plane normals in a's and b's frame.
    Planar {
        /// Plane normal (the ISA direction) in a's frame.
        normal_a: Vec3,
        /// Plane normal in b's frame.
        normal_b: Vec3,
    },
    /// Spherical motion: cones with a common apex.
    Spherical {
        /// The apex in a's frame.
        centre_a: Vec3,
        /// The apex in b's frame.
        centre_b: Vec3,
    },
}

/// One ruling of one axode, in that axode's link frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RulingLine {
    /// Unit direction (oriented continuously along the motion).
    pub direction: Vec3,
    /// Striction point (planar: the instant centre; spherical: the apex).
    pub striction: Vec3,
    /// Distribution parameter (m/rad); `None` where the rulings do not turn (planar).
    pub distribution: Option<Real>,
    /// The centre of the drawn segment: the striction point, moved along the ruling to
    /// within L of the point nearest the mechanism's centre.
    pub mesh_centre: Vec3,
    /// The ruling passes within the drawing reach of the mechanism's centre.
    pub near: bool,
}

/// One instant of both axodes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ruling {
    /// Step number.
    pub step: usize,
    /// Driven value.
    pub value: Real,
    /// Index of the run of consecutive steps this ruling belongs to.
    pub segment: usize,
    /// Pitch of the ISA (m/rad).
    pub pitch: Real,
    /// The ruling of the fixed axode (a's frame).
    pub fixed: RulingLine,
    /// The ruling of the moving axode (b's frame).
    pub moving: RulingLine,
}

/// A skipped instant and why.
#[derive(Clone, Debug, PartialEq)]
pub struct Skipped {
    /// Step number.
    pub step: usize,
    /// Driven value.
    pub value: Real,
    /// Why.
    pub reason: String,
}

/// The mechanism at one instant, for the pictures: every link's joint axes in a's frame.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Sketch {
    /// Each link's name and its joints' (point, unit direction), a's frame.
    pub links: Vec<(String, Vec<(Vec3, Vec3)>)>,
    /// Index of the ground link in `links`.
    pub ground: usize,
}

impl Sketch {
    /// The mechanism at the analyzer's last instant, seen from the frame `t_base_a`.
    pub fn capture(analyzer: &Analyzer, t_base_a: &Iso3) -> Sketch {
        let mech = analyzer.mechanism();
        let t = t_base_a.inverse() * analyzer.t_base_root();
        let mut links: Vec<(String, Vec<(Vec3, Vec3)>)> = mech
            .links()
            .iter()
            .map(|l| (l.name.clone(), Vec::new()))
            .collect();
        for (j, joint) in mech.joints().iter().enumerate() {
            let Some(s) = analyzer.workspace().joint_screws(mech, JointId(j)).first() else {
                continue;
            };
            let nw = s.w.norm();
            if nw == 0.0 {
                continue;
            }
            let d = s.w / nw;
            let p = s.w.cross(&s.v) / (nw * nw);
            let (p, d) = (t.transform_point(&p.into()).coords, t.rotation * d);
            for l in joint.links {
                links[l.0].1.push((p, d));
            }
        }
        Sketch {
            links,
            ground: mech.ground().0,
        }
    }
}

/// The fixed and moving centrodes of a planar motion, as 2-D curves.
#[derive(Clone, Debug, PartialEq)]
pub struct Centrodes {
    /// Instant centres in a's plane coordinates, one per ruling.
    pub fixed: Vec<[Real; 2]>,
    /// Instant centres in b's plane coordinates, one per ruling.
    pub moving: Vec<[Real; 2]>,
    /// The segment of each point.
    pub segment: Vec<usize>,
}

/// The axode cones of a spherical motion, as curves on the unit sphere.
#[derive(Clone, Debug, PartialEq)]
pub struct Cones {
    /// Unit ISA directions in a's frame.
    pub fixed: Vec<Vec3>,
    /// Unit ISA directions in b's frame.
    pub moving: Vec<Vec3>,
    /// The segment of each point.
    pub segment: Vec<usize>,
}

/// Errors of building or drawing axodes.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum AxodeError {
    /// No instant had a finite axis.
    #[error("pair {pair}: none of the {tried} instants has a finite axis")]
    Empty {
        /// The pair.
        pair: String,
        /// Instants tried.
        tried: usize,
    },
    /// The picture asked for does not fit the motion.
    #[error("pair {pair}: the motion is not {what}")]
    NotKind {
        /// The pair.
        pair: String,
        /// planar or spherical.
        what: &'static str,
    },
}

/// The fixed and moving axodes of one pair over a motion.
#[derive(Clone, Debug, PartialEq)]
pub struct Axodes {
    /// Reference link (the fixed axode's frame).
    pub a: String,
    /// Moving link (the moving axode's frame).
    pub b: String,
    /// Spatial, planar or spherical.
    pub kind: AxodeKind,
    /// The mechanism's size (m): the half-length of the drawn rulings.
    pub length: Real,
    /// Every instant with a finite axis, in step order.
    pub rulings: Vec<Ruling>,
    /// The instants left out.
    pub skipped: Vec<Skipped>,
    /// Pose of b in a at the first ruling (to draw the moving curves touching the fixed).
    pub t_a_b0: Iso3,
}

/// Derivative at `t` of the quadratic through three (t, f) points.
fn deriv3(t: [Real; 3], f: [Vec3; 3], at: Real) -> Vec3 {
    let l0 = ((at - t[1]) + (at - t[2])) / ((t[0] - t[1]) * (t[0] - t[2]));
    let l1 = ((at - t[0]) + (at - t[2])) / ((t[1] - t[0]) * (t[1] - t[2]));
    let l2 = ((at - t[0]) + (at - t[1])) / ((t[2] - t[0]) * (t[2] - t[1]));
    f[0] * l0 + f[1] * l1 + f[2] * l2
}

/// A line as (unit direction, foot point from the frame's origin).
type Line = (Vec3, Vec3);

fn line_in(isa: &Isa, t_x_base: &Iso3) -> Option<Line> {
    match transform_isa(isa, t_x_base) {
        Isa::Screw {
            direction, point, ..
        } => Some((direction, point)),
        _ => None,
    }
}

/// Least-squares common point of lines and the largest distance of a line from it.
fn common_point(lines: &[Line]) -> Option<(Vec3, Real)> {
    let mut m = Mat3::zeros();
    let mut rhs = Vec3::zeros();
    for (d, p) in lines {
        let proj = Mat3::identity() - d * d.transpose();
        m += proj;
        rhs += proj * p;
    }
    let c = m.try_inverse()? * rhs;
    let worst = lines
        .iter()
        .map(|(d, p)| {
            let r = c - p;
            (r - d * r.dot(d)).norm()
        })
        .fold(0.0, Real::max);
    Some((c, worst))
}

/// Descriptors of one axode along one segment of lines; `refs` are the reference points
/// (mechanism's centre in this frame) of each instant.
fn describe(
    lines: &[Line],
    steps: &[Real],
    refs: &[Vec3],
    planar: bool,
    length: Real,
    reach: Real,
) -> Vec<RulingLine> {
    let n = lines.len();
    (0..n)
        .map(|i| {
            let (d, p) = lines[i];
            let foot = |q: Vec3| p + d * (q - p).dot(&d);
            let reference = foot(refs[i]);
            let mut striction = reference;
            let mut distribution = None;
            if !planar && n >= 2 {
                let (c1, dd) = if n == 2 {
                    let h = steps[1] - steps[0];
                    ((lines[1].1 - lines[0].1) / h, (lines[1].0 - lines[0].0) / h)
                } else {
                    let k = i.clamp(1, n - 2) - 1;
                    let t = [steps[k], steps[k + 1], steps[k + 2]];
                    (
                        deriv3(t, [lines[k].1, lines[k + 1].1, lines[k + 2].1], steps[i]),
                        deriv3(t, [lines[k].0, lines[k + 1].0, lines[k + 2].0], steps[i]),
                    )
                };
                let dd = dd - d * d.dot(&dd);
                let dd2 = dd.norm_squared();
                if dd2.sqrt() > 1e-10 {
                    striction = p - d * (c1.dot(&dd) / dd2);
                    distribution = Some(c1.dot(&d.cross(&dd)) / dd2);
                }
            }
            let off = (striction - reference).dot(&d);
            let mesh_centre = if off.abs() > length {
                reference + d * length * off.signum()
            } else {
                striction
            };
            RulingLine {
                direction: d,
                striction,
                distribution,
                mesh_centre,
                near: (reference - refs[i]).norm() <= reach * length,
            }
        })
        .collect()
}

impl Axodes {
    /// Builds both axodes from the analysed instants (in step order; a missing step
    /// starts a new segment) and the skipped ones. `reach`: rulings farther than
    /// `reach` sizes from the mechanism's centre are left out of the meshes.
    pub fn build(
        a: &str,
        b: &str,
        samples: &[Sample],
        skipped: Vec<Skipped>,
        reach: Real,
    ) -> Result<Axodes, AxodeError> {
        let pair = format!("{a}/{b}");
        let Some(first) = samples.first() else {
            return Err(AxodeError::Empty {
                pair,
                tried: skipped.len(),
            });
        };
        let length = samples.iter().map(|s| s.length).fold(0.0, Real::max);
        let planar = samples.iter().all(|s| s.planar);
        // Lines in both frames, oriented continuously.
        let mut fixed: Vec<Line> = Vec::with_capacity(samples.len());
        let mut moving: Vec<Line> = Vec::with_capacity(samples.len());
        let mut refs_a = Vec::with_capacity(samples.len());
        let mut refs_b = Vec::with_capacity(samples.len());
        let mut segment = Vec::with_capacity(samples.len());
        let mut pitch = Vec::with_capacity(samples.len());
        let mut seg = 0usize;
        for (i, s) in samples.iter().enumerate() {
            let (ia, ib) = (s.t_base_a.inverse(), s.t_base_b.inverse());
            let (Some(mut la), Some(mut lb)) = (line_in(&s.isa, &ia), line_in(&s.isa, &ib)) else {
                continue;
            };
            if i > 0 && s.step != samples[i - 1].step + 1 {
                seg += 1;
            }
            let flip = match fixed.last() {
                Some(prev) if segment.last() == Some(&seg) => prev.0.dot(&la.0) < 0.0,
                _ => false,
            };
            if flip {
                la.0 = -la.0;
                lb.0 = -lb.0;
            }
            fixed.push(la);
            moving.push(lb);
            refs_a.push(ia.transform_point(&s.centre.into()).coords);
            refs_b.push(ib.transform_point(&s.centre.into()).coords);
            segment.push(seg);
            pitch.push(match s.isa {
                Isa::Screw { pitch, .. } => pitch,
                _ => 0.0,
            });
        }
        let spherical = (!planar)
            .then(|| common_point(&fixed).zip(common_point(&moving)))
            .flatten()
            .filter(|((_, wa), (_, wb))| wa.max(*wb) <= 1e-6 * length.max(1e-12));
        let kind = if planar {
            AxodeKind::Planar {
                normal_a: fixed[0].0,
                normal_b: moving[0].0,
            }
        } else if let Some(((ca, _), (cb, _))) = spherical {
            AxodeKind::Spherical {
                centre_a: ca,
                centre_b: cb,
            }
        } else {
            AxodeKind::Spatial
        };
        let mut rulings = Vec::with_capacity(fixed.len());
        let mut start = 0;
        let mut used = samples
            .iter()
            .filter(|s| matches!(s.isa, Isa::Screw { .. }));
        while start < fixed.len() {
            let mut end = start + 1;
            while end < fixed.len() && segment[end] == segment[start] {
                end += 1;
            }
            let steps: Vec<Real> = (start..end)
                .map(|i| i as Real) // consecutive within a segment
                .collect();
            let f = describe(
                &fixed[start..end],
                &steps,
                &refs_a[start..end],
                planar,
                length,
                reach,
            );
            let m = describe(
                &moving[start..end],
                &steps,
                &refs_b[start..end],
                planar,
                length,
                reach,
            );
            for (k, (f, m)) in f.into_iter().zip(m).enumerate() {
                let s = used.next().expect("one sample per line");
                let (f, m) = match kind {
                    AxodeKind::Spherical { centre_a, centre_b } => (
                        RulingLine {
                            striction: centre_a,
                            mesh_centre: centre_a,
                            distribution: Some(0.0),
                            ..f
                        },
                        RulingLine {
                            striction: centre_b,
                            mesh_centre: centre_b,
                            distribution: Some(0.0),
                            ..m
                        },
                    ),
                    _ => (f, m),
                };
                rulings.push(Ruling {
                    step: s.step,
                    value: s.value,
                    segment: segment[start + k],
                    pitch: pitch[start + k],
                    fixed: f,
                    moving: m,
                });
            }
            start = end;
        }
        Ok(Axodes {
            a: a.to_string(),
            b: b.to_string(),
            kind,
            length,
            rulings,
            skipped,
            t_a_b0: first.t_base_a.inverse() * first.t_base_b,
        })
    }

    /// The mesh of the fixed (`moving = false`) or moving axode: vertices and triangles.
    /// Each ruling is [`RULING_VERTICES`] points over `2 L` centred on its mesh centre;
    /// neighbouring near rulings of one segment are joined by a strip of triangles.
    pub fn mesh(&self, moving: bool) -> (Vec<Vec3>, Vec<[usize; 3]>) {
        let k = RULING_VERTICES;
        let mut verts = Vec::with_capacity(k * self.rulings.len());
        let mut faces = Vec::new();
        let mut prev: Option<(usize, usize)> = None; // (segment, first vertex)
        for r in &self.rulings {
            let l = if moving { &r.moving } else { &r.fixed };
            if !l.near {
                prev = None;
                continue;
            }
            let base = verts.len();
            for j in 0..k {
                let u = self.length * (2.0 * j as Real / (k - 1) as Real - 1.0);
                verts.push(l.mesh_centre + l.direction * u);
            }
            if let Some((seg, p)) = prev {
                if seg == r.segment {
                    for j in 0..k - 1 {
                        faces.push([p + j, p + j + 1, base + j + 1]);
                        faces.push([p + j, base + j + 1, base + j]);
                    }
                }
            }
            prev = Some((r.segment, base));
        }
        (verts, faces)
    }

    /// Writes the mesh of one axode as ASCII PLY (vertices coloured from blue at the
    /// first instant to red at the last).
    pub fn write_ply<W: Write>(&self, moving: bool, out: &mut W) -> std::io::Result<()> {
        let (verts, faces) = self.mesh(moving);
        writeln!(out, "ply\nformat ascii 1.0")?;
        writeln!(
            out,
            "comment axode: {} axode of {}/{} (frame {}), rulings of length {} m centred on the striction points",
            if moving { "moving" } else { "fixed" },
            self.a,
            self.b,
            if moving { &self.b } else { &self.a },
            2.0 * self.length
        )?;
        writeln!(out, "element vertex {}", verts.len())?;
        writeln!(out, "property float x\nproperty float y\nproperty float z")?;
        writeln!(
            out,
            "property uchar red\nproperty uchar green\nproperty uchar blue"
        )?;
        writeln!(out, "element face {}", faces.len())?;
        writeln!(out, "property list uchar int vertex_indices\nend_header")?;
        let n = (verts.len() / RULING_VERTICES).max(2) - 1;
        for (i, v) in verts.iter().enumerate() {
            let t = (i / RULING_VERTICES) as Real / n as Real;
            let (r, g, b) = (
                (40.0 + 200.0 * t) as u8,
                (90.0 + 60.0 * (1.0 - (2.0 * t - 1.0).abs())) as u8,
                (230.0 - 190.0 * t) as u8,
            );
            writeln!(out, "{} {} {} {r} {g} {b}", v.x, v.y, v.z)?;
        }
        for f in &faces {
            writeln!(out, "3 {} {} {}", f[0], f[1], f[2])?;
        }
        Ok(())
    }

    /// The plane basis (e1, e2) of a frame for a planar motion with that normal.
    fn plane(normal: Vec3) -> (Vec3, Vec3) {
        let n = if normal.z < 0.0 { -normal } else { normal };
        let e1 = (Vec3::x() - n * n.x)
            .try_normalize(1e-9)
            .unwrap_or_else(|| (Vec3::y() - n * n.y).normalize());
        (e1, n.cross(&e1))
    }

    /// The fixed and moving centrodes (planar motions only).
    pub fn centrodes(&self) -> Option<Centrodes> {
        let AxodeKind::Planar { normal_a, normal_b } = self.kind else {
            return None;
        };
        let (a1, a2) = Self::plane(normal_a);
        let (b1, b2) = Self::plane(normal_b);
        Some(Centrodes {
            fixed: self
                .rulings
                .iter()
                .map(|r| [r.fixed.striction.dot(&a1), r.fixed.striction.dot(&a2)])
                .collect(),
            moving: self
                .rulings
                .iter()
                .map(|r| [r.moving.striction.dot(&b1), r.moving.striction.dot(&b2)])
                .collect(),
            segment: self.rulings.iter().map(|r| r.segment).collect(),
        })
    }

    /// The axode cones on the unit sphere (spherical motions only).
    pub fn cones(&self) -> Option<Cones> {
        let AxodeKind::Spherical { .. } = self.kind else {
            return None;
        };
        Some(Cones {
            fixed: self.rulings.iter().map(|r| r.fixed.direction).collect(),
            moving: self.rulings.iter().map(|r| r.moving.direction).collect(),
            segment: self.rulings.iter().map(|r| r.segment).collect(),
        })
    }

    /// Writes the descriptors, one row per ruling: step, driven value, segment, striction
    /// point in a's frame and in b's frame, direction in a's and b's frame, pitch,
    /// distribution parameter of the fixed and of the moving axode, and for a planar
    /// motion the centrode points in plane coordinates of a and b.
    pub fn write_csv<W: Write>(&self, out: &mut W) -> std::io::Result<()> {
        writeln!(
            out,
            "step,value,segment,sx_a,sy_a,sz_a,sx_b,sy_b,sz_b,dx_a,dy_a,dz_a,dx_b,dy_b,dz_b,pitch,distribution,distribution_moving,cx_a,cy_a,cx_b,cy_b"
        )?;
        let cen = self.centrodes();
        let opt = |o: Option<Real>| o.map_or(String::new(), |v| v.to_string());
        for (i, r) in self.rulings.iter().enumerate() {
            let (f, m) = (&r.fixed, &r.moving);
            let c = cen.as_ref().map_or(",,,".to_string(), |c| {
                format!(
                    "{},{},{},{}",
                    c.fixed[i][0], c.fixed[i][1], c.moving[i][0], c.moving[i][1]
                )
            });
            writeln!(
                out,
                "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{c}",
                r.step,
                r.value,
                r.segment,
                f.striction.x,
                f.striction.y,
                f.striction.z,
                m.striction.x,
                m.striction.y,
                m.striction.z,
                f.direction.x,
                f.direction.y,
                f.direction.z,
                m.direction.x,
                m.direction.y,
                m.direction.z,
                r.pitch,
                opt(f.distribution),
                opt(m.distribution),
            )?;
        }
        Ok(())
    }

    /// The SVG of the fixed centrode (in a's frame) and the moving centrode placed at the
    /// first instant (touching it there), with the mechanism drawn at that instant.
    pub fn centrodes_svg(&self, sketch: &Sketch) -> Result<String, AxodeError> {
        let AxodeKind::Planar { normal_a, .. } = self.kind else {
            return Err(AxodeError::NotKind {
                pair: format!("{}/{}", self.a, self.b),
                what: "planar",
            });
        };
        let (e1, e2) = Self::plane(normal_a);
        let to2 = |p: Vec3| (p.dot(&e1), p.dot(&e2));
        let fixed: Vec<(Real, Real)> = self
            .rulings
            .iter()
            .map(|r| to2(r.fixed.striction))
            .collect();
        let moving: Vec<(Real, Real)> = self
            .rulings
            .iter()
            .map(|r| {
                to2(self
                    .t_a_b0
                    .transform_point(&r.moving.striction.into())
                    .coords)
            })
            .collect();
        // The view: the mechanism, and the centrodes within 2.5 sizes of it.
        let joints: Vec<(Real, Real)> = sketch
            .links
            .iter()
            .flat_map(|(_, js)| js.iter().map(|(p, _)| to2(*p)))
            .collect();
        fn grow(bx: &mut [Real; 4], q: (Real, Real)) {
            *bx = [
                bx[0].min(q.0),
                bx[1].min(q.1),
                bx[2].max(q.0),
                bx[3].max(q.1),
            ];
        }
        let mut bx = [Real::MAX, Real::MAX, Real::MIN, Real::MIN];
        joints.iter().for_each(|&q| grow(&mut bx, q));
        if joints.is_empty() {
            grow(&mut bx, fixed[0]);
        }
        let size = (bx[2] - bx[0]).max(bx[3] - bx[1]).max(1e-9);
        let (cx, cy) = ((bx[0] + bx[2]) / 2.0, (bx[1] + bx[3]) / 2.0);
        let reach = 2.5 * size;
        let inside = |q: &(Real, Real)| (q.0 - cx).abs() <= reach && (q.1 - cy).abs() <= reach;
        for q in fixed.iter().chain(&moving).filter(|q| inside(q)) {
            grow(&mut bx, *q);
        }
        let pad = 0.08 * (bx[2] - bx[0]).max(bx[3] - bx[1]).max(1e-9);
        let (x0, y0) = (bx[0] - pad, bx[1] - pad);
        let (w, h) = (bx[2] - bx[0] + 2.0 * pad, bx[3] - bx[1] + 2.0 * pad);
        let font = w.max(h) / 55.0;
        let lw = font * 0.12;
        let chars = (((w - 2.0 * font) / (0.6 * font * 0.8)) as usize).max(20);
        let legend = wrap(
            &format!(
                "Centrodes of {} relative to {}: the fixed centrode (in {}, blue) and the moving centrode (in {}, orange) placed at the first instant, where they touch (red dot); {} instants, driven value {} to {}; the mechanism at the first instant.",
                self.b,
                self.a,
                self.a,
                self.b,
                self.rulings.len(),
                self.rulings[0].value,
                self.rulings[self.rulings.len() - 1].value
            ),
            chars,
        );
        let legend_h = font * 1.3 * (legend.len() + 1) as Real;
        let mut s = String::new();
        let _ = writeln!(
            s,
            r#"<svg xmlns="http://www.w3.org/2000/svg" viewBox="{:.4} {:.4} {:.4} {:.4}" width="1000" height="{:.0}" font-family="sans-serif">"#,
            x0,
            -(y0 + h),
            w,
            h + legend_h,
            1000.0 * (h + legend_h) / w
        );
        let _ = writeln!(
            s,
            r#"<rect x="{:.4}" y="{:.4}" width="{w:.4}" height="{:.4}" fill="white"/>"#,
            x0,
            -(y0 + h),
            h + legend_h
        );
        let _ = writeln!(
            s,
            r#"<clipPath id="view"><rect x="{x0:.4}" y="{:.4}" width="{w:.4}" height="{h:.4}"/></clipPath>"#,
            -(y0 + h)
        );
        // Polylines per segment, broken where a point leaves a wide box.
        let far = 20.0 * size;
        let curve = |s: &mut String, pts: &[(Real, Real)], colour: &str| {
            let mut d = String::new();
            let mut pen = false;
            for (i, q) in pts.iter().enumerate() {
                let ok = (q.0 - cx).abs() <= far && (q.1 - cy).abs() <= far;
                let cont = i > 0 && self.rulings[i].segment == self.rulings[i - 1].segment;
                if !ok {
                    pen = false;
                    continue;
                }
                let _ = write!(
                    d,
                    "{}{:.5} {:.5} ",
                    if pen && cont { "L " } else { "M " },
                    q.0,
                    -q.1
                );
                pen = true;
            }
            let _ = writeln!(
                s,
                r#"<path d="{}" fill="none" stroke="{colour}" stroke-width="{:.4}" stroke-linejoin="round" clip-path="url(#view)"/>"#,
                d.trim_end(),
                lw * 3.0
            );
        };
        curve(&mut s, &fixed, "#4e79a7");
        curve(&mut s, &moving, "#f28e2b");
        // The mechanism.
        for (l, (name, js)) in sketch.links.iter().enumerate() {
            let colour = if l == sketch.ground {
                "#555555"
            } else {
                "#59a14f"
            };
            let pts: Vec<(Real, Real)> = js.iter().map(|(p, _)| to2(*p)).collect();
            if pts.len() >= 2 {
                let d: Vec<String> = pts
                    .iter()
                    .map(|q| format!("{:.5},{:.5}", q.0, -q.1))
                    .collect();
                let _ = writeln!(
                    s,
                    r#"<polygon points="{}" fill="{colour}" fill-opacity="0.15" stroke="{colour}" stroke-width="{:.4}" stroke-linejoin="round"/>"#,
                    d.join(" "),
                    lw * if l == sketch.ground { 2.0 } else { 4.0 }
                );
                let n = pts.len() as Real;
                let (mx, my) = pts
                    .iter()
                    .fold((0.0, 0.0), |(x, y), q| (x + q.0 / n, y + q.1 / n));
                let _ = writeln!(
                    s,
                    r#"<text x="{:.5}" y="{:.5}" font-size="{font:.4}" fill="{colour}" font-weight="bold">{}</text>"#,
                    mx + font * 0.3,
                    -my - font * 0.3,
                    xml(name)
                );
            }
        }
        let mut drawn: Vec<(Real, Real)> = Vec::new();
        for q in &joints {
            if drawn
                .iter()
                .any(|d| (d.0 - q.0).hypot(d.1 - q.1) < 1e-9 * size)
            {
                continue;
            }
            drawn.push(*q);
            let _ = writeln!(
                s,
                r##"<circle cx="{:.5}" cy="{:.5}" r="{:.4}" fill="white" stroke="#222" stroke-width="{:.4}"/>"##,
                q.0,
                -q.1,
                font * 0.35,
                lw * 1.5
            );
        }
        if inside(&fixed[0]) {
            let _ = writeln!(
                s,
                r##"<circle cx="{:.5}" cy="{:.5}" r="{:.4}" fill="#d1401f"/>"##,
                fixed[0].0,
                -fixed[0].1,
                font * 0.4
            );
        }
        let mut ly = -y0 + font * 1.6;
        for line in &legend {
            let _ = writeln!(
                s,
                r##"<text x="{:.4}" y="{ly:.4}" font-size="{:.4}" fill="#333">{}</text>"##,
                x0 + font,
                font * 0.8,
                xml(line)
            );
            ly += font * 1.3;
        }
        s.push_str("</svg>\n");
        Ok(s)
    }

    /// The SVG of both ruled surfaces (any motion; the picture of a spatial one):
    /// an orthographic view of link a's frame, looking across the mean ruling direction
    /// from 30 degrees above it, with the fixed axode's rulings (blue) and the moving
    /// axode's placed at the first instant (orange), each ruling the segment of length
    /// `2 L` the meshes use, their striction curves drawn thick, and the contact ruling
    /// of the first instant (the ISA both axodes share then) in red. At most 80 rulings
    /// of each are drawn, evenly spread.
    pub fn ruled_svg(&self) -> String {
        const W: Real = 900.0;
        let near: Vec<&Ruling> = self.rulings.iter().filter(|r| r.fixed.near).collect();
        let mean = near
            .iter()
            .fold(Vec3::zeros(), |s, r| s + r.fixed.direction)
            .try_normalize(1e-9)
            .unwrap_or_else(Vec3::z);
        // Look across the rulings: perpendicular to the mean, tilted 30 degrees along it.
        let across = mean
            .cross(&Vec3::z())
            .try_normalize(1e-6)
            .unwrap_or_else(|| mean.cross(&Vec3::x()).normalize());
        let view =
            (across * 30f64.to_radians().cos() + mean * 30f64.to_radians().sin()).normalize();
        let e2 = (mean - view * mean.dot(&view)).normalize();
        let e1 = e2.cross(&view);
        let to_a = self.t_a_b0;
        let l = self.length;
        let seg = |line: &RulingLine, moving: bool| {
            let (c, d) = if moving {
                (
                    to_a.transform_point(&line.mesh_centre.into()).coords,
                    to_a.rotation * line.direction,
                )
            } else {
                (line.mesh_centre, line.direction)
            };
            (c - d * l, c + d * l)
        };
        let every = near.len().div_ceil(80).max(1);
        let mut lines: Vec<(Vec3, Vec3, &str, Real)> = Vec::new();
        for (i, r) in near.iter().enumerate() {
            if i % every == 0 {
                let (p, q) = seg(&r.fixed, false);
                lines.push((p, q, "#4e79a7", 1.2));
                let (p, q) = seg(&r.moving, true);
                lines.push((p, q, "#f28e2b", 1.2));
            }
        }
        if let Some(r) = near.first() {
            let (p, q) = seg(&r.fixed, false);
            lines.push((p, q, "#d1401f", 3.0));
        }
        let striction = |moving: bool| -> Vec<Vec3> {
            near.iter()
                .map(|r| {
                    if moving {
                        to_a.transform_point(&r.moving.striction.into()).coords
                    } else {
                        r.fixed.striction
                    }
                })
                .collect()
        };
        let curves = [(striction(false), "#1f4e79"), (striction(true), "#b35806")];
        let flat = |p: Vec3| (p.dot(&e1), -p.dot(&e2));
        let pts = lines
            .iter()
            .flat_map(|(p, q, _, _)| [*p, *q])
            .chain(curves.iter().flat_map(|(c, _)| c.iter().copied()));
        let (mut x0, mut y0, mut x1, mut y1) = (Real::MAX, Real::MAX, Real::MIN, Real::MIN);
        for p in pts {
            let (x, y) = flat(p);
            if x.is_finite() && y.is_finite() {
                (x0, y0, x1, y1) = (x0.min(x), y0.min(y), x1.max(x), y1.max(y));
            }
        }
        if x0 > x1 {
            (x0, y0, x1, y1) = (-1.0, -1.0, 1.0, 1.0);
        }
        let scale = (W - 60.0) / (x1 - x0).max(y1 - y0).max(1e-12);
        let to_px = |p: Vec3| {
            let (x, y) = flat(p);
            (30.0 + (x - x0) * scale, 30.0 + (y - y0) * scale)
        };
        let font = 15.0;
        let legend = wrap(
            &format!(
                "Axodes of {} relative to {} (orthographic view of {}'s frame, across the mean ruling): fixed axode (in {}, blue) and moving axode (in {}, orange) placed at the first instant, rulings of length 2 L = {:.3} m; thick: the striction curves; red: the ruling both share at the first instant.",
                self.b, self.a, self.a, self.a, self.b, 2.0 * l
            ),
            100,
        );
        let h = 60.0 + (y1 - y0) * scale + font * 1.3 * (legend.len() + 1) as Real;
        let mut s = String::new();
        let _ = writeln!(
            s,
            r#"<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 {W:.0} {h:.1}" width="{W:.0}" height="{h:.0}" font-family="sans-serif">"#
        );
        let _ = writeln!(s, r#"<rect width="{W:.0}" height="{h:.1}" fill="white"/>"#);
        for (p, q, colour, width) in &lines {
            let ((x1, y1), (x2, y2)) = (to_px(*p), to_px(*q));
            let _ = writeln!(
                s,
                r#"<line x1="{x1:.2}" y1="{y1:.2}" x2="{x2:.2}" y2="{y2:.2}" stroke="{colour}" stroke-width="{width}" stroke-opacity="0.8"/>"#
            );
        }
        for (curve, colour) in &curves {
            let d: Vec<String> = curve
                .iter()
                .map(|p| {
                    let (x, y) = to_px(*p);
                    format!("{x:.2} {y:.2}")
                })
                .collect();
            if !d.is_empty() {
                let _ = writeln!(
                    s,
                    r#"<path d="M {}" fill="none" stroke="{colour}" stroke-width="3.5"/>"#,
                    d.join(" L ")
                );
            }
        }
        let mut ly = 60.0 + (y1 - y0) * scale + font;
        for line in legend {
            let _ = writeln!(
                s,
                r##"<text x="20" y="{ly:.1}" font-size="{font}" fill="#333">{}</text>"##,
                xml(&line)
            );
            ly += font * 1.3;
        }
        s.push_str("</svg>\n");
        s
    }

    /// The SVG of the axode cones on the unit sphere (orthographic view along the mean
    /// fixed direction): the fixed cone's curve (a's frame) and the moving one placed at
    /// the first instant, near hemisphere solid and far dashed, with the mechanism's
    /// joint axes and links at the first instant.
    pub fn cones_svg(&self, sketch: &Sketch) -> Result<String, AxodeError> {
        let cones = self.cones().ok_or_else(|| AxodeError::NotKind {
            pair: format!("{}/{}", self.a, self.b),
            what: "spherical",
        })?;
        const R: Real = 400.0;
        let mean = cones.fixed.iter().fold(Vec3::zeros(), |s, d| s + d);
        let view = (mean.try_normalize(1e-6).unwrap_or_else(Vec3::z) + Vec3::new(0.15, 0.1, 0.0))
            .normalize();
        let (e1, e2) = Self::plane(view);
        let (e1, e2) = if view.z < 0.0 { (e2, e1) } else { (e1, e2) };
        let proj = |u: Vec3| (R * u.dot(&e1), -R * u.dot(&e2));
        let font = R / 22.0;
        let rot = self.t_a_b0.rotation;
        let moving: Vec<Vec3> = cones.moving.iter().map(|d| rot * d).collect();
        let legend = wrap(
            &format!(
                "Axode cones of {} relative to {} on the unit sphere (orthographic view; near hemisphere solid, far dashed): fixed cone (in {}, blue), moving cone (in {}, orange) at the first instant, touching along its ISA (dot); grey: the joint axes and links at the first instant.",
                self.b, self.a, self.a, self.b
            ),
            95,
        );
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
        let curve = |s: &mut String, pts: &[Vec3], colour: &str| {
            for near in [false, true] {
                let mut d = String::new();
                let mut pen = false;
                for (i, u) in pts.iter().enumerate() {
                    let cont = i > 0 && cones.segment[i] == cones.segment[i - 1];
                    if (u.dot(&view) >= 0.0) != near {
                        pen = false;
                        continue;
                    }
                    let (x, y) = proj(*u);
                    let _ = write!(d, "{}{x:.2} {y:.2} ", if pen && cont { "L " } else { "M " });
                    pen = true;
                }
                if !d.is_empty() {
                    let _ = writeln!(
                        s,
                        r#"<path d="{}" fill="none" stroke="{colour}" stroke-width="{}"{}/>"#,
                        d.trim_end(),
                        if near { 4 } else { 2 },
                        if near {
                            ""
                        } else {
                            r#" stroke-dasharray="8 5""#
                        }
                    );
                }
            }
        };
        // The mechanism: joint axes (near-hemisphere piercing points) and link arcs.
        let front = |u: Vec3| if u.dot(&view) < 0.0 { -u } else { u };
        for (l, (name, js)) in sketch.links.iter().enumerate() {
            let axes: Vec<Vec3> = js.iter().map(|(_, d)| front(*d)).collect();
            for w in axes.windows(2) {
                let ang = w[0].angle(&w[1]);
                let pts: Vec<Vec3> = (0..=30)
                    .map(|k| {
                        let t = k as Real / 30.0;
                        if ang < 1e-9 {
                            w[0]
                        } else {
                            (w[0] * ((1.0 - t) * ang).sin() + w[1] * (t * ang).sin()) / ang.sin()
                        }
                    })
                    .collect();
                let d: Vec<String> = pts
                    .iter()
                    .map(|u| {
                        let (x, y) = proj(*u);
                        format!("{x:.2} {y:.2}")
                    })
                    .collect();
                let _ = writeln!(
                    s,
                    r##"<path d="M {}" fill="none" stroke="#9a9a9a" stroke-width="{}" stroke-linecap="round"/>"##,
                    d.join(" L "),
                    if l == sketch.ground { 3 } else { 6 }
                );
            }
            if let Some(m) = axes
                .iter()
                .fold(Vec3::zeros(), |a, u| a + u)
                .try_normalize(1e-9)
            {
                let (x, y) = proj(m);
                let _ = writeln!(
                    s,
                    r##"<text x="{:.2}" y="{:.2}" font-size="{:.1}" fill="#777">{}</text>"##,
                    x + 6.0,
                    y - 6.0,
                    font * 0.9,
                    xml(name)
                );
            }
        }
        curve(&mut s, &cones.fixed, "#4e79a7");
        curve(&mut s, &moving, "#f28e2b");
        for (_, js) in &sketch.links {
            for (_, d) in js {
                let (x, y) = proj(front(*d));
                let _ = writeln!(
                    s,
                    r##"<circle cx="{x:.2}" cy="{y:.2}" r="7" fill="white" stroke="#222" stroke-width="2"/>"##
                );
            }
        }
        let (x, y) = proj(cones.fixed[0]);
        let _ = writeln!(
            s,
            r##"<circle cx="{x:.2}" cy="{y:.2}" r="8" fill="#d1401f"/>"##
        );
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
        Ok(s)
    }
}

fn xml(t: &str) -> String {
    t.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::vec3;

    /// A helicoid-like ruled surface: lines along (cos t, sin t, 0) through (0, 0, k t),
    /// pitch-free. Its striction line is the z axis and its distribution parameter is k.
    #[test]
    fn axodes_helicoid_descriptors() {
        let k = 0.05;
        let samples: Vec<Sample> = (0..=40)
            .map(|i| {
                let t = i as Real * 0.02;
                let d = vec3(t.cos(), t.sin(), 0.0);
                let p = vec3(0.0, 0.0, k * t);
                Sample {
                    step: i,
                    value: t,
                    isa: Isa::Screw {
                        direction: d,
                        point: p,
                        pitch: 0.0,
                        rate: 1.0,
                    },
                    t_base_a: Iso3::identity(),
                    t_base_b: Iso3::translation(0.1, 0.0, 0.0),
                    centre: Vec3::zeros(),
                    length: 0.5,
                    planar: false,
                }
            })
            .collect();
        let ax = Axodes::build("a", "b", &samples, Vec::new(), 10.0).unwrap();
        assert_eq!(ax.kind, AxodeKind::Spatial);
        for r in &ax.rulings {
            let t = r.value;
            assert!((r.fixed.striction - vec3(0.0, 0.0, k * t)).norm() < 1e-9);
            assert!((r.fixed.distribution.unwrap() - k).abs() < 2e-5);
            assert!((r.moving.distribution.unwrap() - k).abs() < 2e-5);
            // In b's frame the foot points are no longer linear in t: second-order error.
            assert!((r.moving.striction - vec3(-0.1, 0.0, k * t)).norm() < 1e-4);
        }
        let (v, f) = ax.mesh(false);
        assert_eq!(v.len(), 41 * RULING_VERTICES);
        assert_eq!(f.len(), 40 * 2 * (RULING_VERTICES - 1));
    }
}

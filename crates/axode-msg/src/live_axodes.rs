//! The node's live axodes (issue 17 item 4): over a sliding time window, the fixed axode
//! of each selected pair, the ruled surface its ISA sweeps in link a's frame, drawn as
//! one `TRIANGLE_LIST` marker per pair on `~/axodes` (namespace `axodes/<a>/<b>`).
//!
//! Every update [`LiveAxodes::push`] appends, for each drawn pair with a finite axis,
//! its ISA line expressed in link a's frame (so the surface stays attached to link a as
//! the mechanism moves) to a ring of at most [`LiveAxodesSettings::samples`] lines, and
//! drops the lines older than the window. [`LiveAxodes::build`] draws each ring in the
//! base frame with a's current pose: consecutive lines (oriented continuously) are
//! joined by a quad of two triangles, each line a segment of length `2 L` (L the
//! mechanism's size) centred on its point nearest the mechanism's centre, the same
//! rulings as `axode axodes` meshes. A pair whose axis is at infinity, at rest or
//! undetermined adds no line (the strip breaks there).
//!
//! The pairs drawn are those the markers draw ([`crate::markers::MarkerStyle::max_pairs`],
//! base pairs first). Every buffer is sized when the selection changes: pushing and
//! building allocate nothing after the first arrays.

use crate::geometry::Point;
use crate::std::{ColorRGBA, Header};
use crate::visualization::{Marker, MarkerArray};
use axode_core::analyzer::{shown_pairs, Analyzer};
use axode_core::isa::Isa;
use axode_core::math::{Iso3, Real, Vec3};

/// What the live axodes keep: the node's `axodes.*` parameters.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LiveAxodesSettings {
    /// Length of the window (s); 0 = off.
    pub window: f64,
    /// Most lines kept per pair (the newest).
    pub samples: usize,
    /// Most pairs drawn (0 = every selected pair), as the markers.
    pub max_pairs: usize,
}

impl Default for LiveAxodesSettings {
    fn default() -> Self {
        LiveAxodesSettings {
            window: 0.0,
            samples: 200,
            max_pairs: 200,
        }
    }
}

/// One pair's lines, oldest first, in a ring.
#[derive(Clone, Debug, Default)]
struct Ring {
    /// (time in s, point, unit direction), in link a's frame.
    lines: Vec<(f64, Vec3, Vec3)>,
    /// Index of the oldest line.
    head: usize,
    /// Lines held.
    len: usize,
    /// The newest line breaks the strip (a gap before it).
    breaks: Vec<bool>,
}

impl Ring {
    fn at(&self, k: usize) -> usize {
        (self.head + k) % self.lines.len()
    }

    fn newest(&self) -> Option<&(f64, Vec3, Vec3)> {
        (self.len > 0).then(|| &self.lines[self.at(self.len - 1)])
    }

    /// Appends a line; one at the time of the newest replaces it (a repeated stamp is
    /// the same instant).
    fn push(&mut self, line: (f64, Vec3, Vec3), gap: bool) {
        let cap = self.lines.len();
        if cap == 0 {
            return;
        }
        if self.newest().is_some_and(|n| n.0 == line.0) {
            let i = self.at(self.len - 1);
            self.lines[i] = (line.0, line.1, line.2);
            return;
        }
        if self.len < cap {
            let i = self.at(self.len);
            self.lines[i] = line;
            self.breaks[i] = gap;
            self.len += 1;
        } else {
            let i = self.head;
            self.lines[i] = line;
            self.breaks[i] = gap;
            self.head = (self.head + 1) % cap;
        }
    }

    fn expire(&mut self, before: f64) {
        while self.len > 0 && self.lines[self.head].0 < before {
            self.head = (self.head + 1) % self.lines.len();
            self.len -= 1;
        }
    }
}

/// The live axodes of the selected pairs (see the module docs).
#[derive(Debug, Default)]
pub struct LiveAxodes {
    settings: LiveAxodesSettings,
    /// The selection the rings were sized for: (a, b) names per pair.
    selection: Vec<(String, String)>,
    shown: Vec<bool>,
    rings: Vec<Ring>,
    /// The pair had no line at the last push (the next line starts a new strip).
    gap: Vec<bool>,
    arr: MarkerArray,
    /// Namespaces drawn by the last build (for DELETE when they empty).
    drawn: Vec<bool>,
}

impl LiveAxodes {
    /// Live axodes with these settings (nothing is kept while the window is 0).
    pub fn new(settings: LiveAxodesSettings) -> Self {
        LiveAxodes {
            settings,
            ..LiveAxodes::default()
        }
    }

    /// On: a window above zero.
    pub fn enabled(&self) -> bool {
        self.settings.window > 0.0 && self.settings.samples > 1
    }

    /// Sizes the rings for the analyzer's selection (when it changed): every ring empty.
    fn fit(&mut self, an: &Analyzer) {
        let pairs = an.pairs();
        let same = self.selection.len() == pairs.len()
            && self
                .selection
                .iter()
                .zip(pairs)
                .all(|((a, b), p)| *a == p.a_name && *b == p.b_name);
        if same {
            return;
        }
        self.selection = pairs
            .iter()
            .map(|p| (p.a_name.clone(), p.b_name.clone()))
            .collect();
        shown_pairs(
            pairs.iter(),
            an.base_frame(),
            self.settings.max_pairs,
            &mut self.shown,
        );
        let n = self.settings.samples.max(2);
        self.rings = self
            .shown
            .iter()
            .map(|&s| {
                let cap = if s { n } else { 0 };
                Ring {
                    lines: vec![(0.0, Vec3::zeros(), Vec3::z()); cap],
                    breaks: vec![false; cap],
                    head: 0,
                    len: 0,
                }
            })
            .collect();
        self.gap = vec![true; pairs.len()];
        self.drawn = vec![false; pairs.len()];
    }

    /// Records the analyzer's last computed instant at time `t` (s, the input's stamp):
    /// each drawn pair's ISA in link a's frame; lines older than the window are dropped.
    pub fn push(&mut self, an: &Analyzer, t: f64) {
        if !self.enabled() {
            return;
        }
        self.fit(an);
        let Some(snap) = an.snapshot() else {
            return;
        };
        for (i, p) in snap.pairs.iter().enumerate() {
            let Some(ring) = self.rings.get_mut(i).filter(|r| !r.lines.is_empty()) else {
                continue;
            };
            ring.expire(t - self.settings.window);
            let line = match (
                p.axis.determined,
                p.axis.axis(),
                an.link_pose(&p.pair.a_name),
            ) {
                (
                    true,
                    Some(Isa::Screw {
                        point, direction, ..
                    }),
                    Some(t_base_a),
                ) => {
                    let inv = t_base_a.inverse();
                    Some((
                        inv.transform_point(&point.into()).coords,
                        inv.rotation * direction,
                    ))
                }
                _ => None,
            };
            match line {
                Some((pt, mut d)) => {
                    // Oriented as the line before (not the one a repeated stamp replaces).
                    let before = if ring.newest().is_some_and(|n| n.0 == t) {
                        ring.len.checked_sub(2).map(|k| &ring.lines[ring.at(k)])
                    } else {
                        ring.newest()
                    };
                    if let Some(prev) = before {
                        if prev.2.dot(&d) < 0.0 {
                            d = -d;
                        }
                    }
                    ring.push((t, pt, d), self.gap[i]);
                    self.gap[i] = false;
                }
                None => self.gap[i] = true,
            }
        }
    }

    /// The `~/axodes` array of the kept lines, stamped `header` (base frame): one
    /// TRIANGLE_LIST per drawn pair with two lines or more, a DELETE for a pair drawn
    /// before that has fewer now.
    pub fn build(&mut self, an: &Analyzer, header: &Header) -> &MarkerArray {
        let mut used = 0;
        let Some(snap) = an.snapshot() else {
            self.arr.markers.truncate(0);
            return &self.arr;
        };
        let l = snap.length.max(1e-6);
        let centre = if snap.link_origins.is_empty() {
            Vec3::zeros()
        } else {
            snap.link_origins.iter().sum::<Vec3>() / snap.link_origins.len() as Real
        };
        for (i, p) in snap.pairs.iter().enumerate() {
            let Some(ring) = self.rings.get(i) else {
                continue;
            };
            let pose = an.link_pose(&p.pair.a_name);
            let draw = ring.len >= 2 && pose.is_some();
            if !draw && !self.drawn.get(i).copied().unwrap_or(false) {
                continue;
            }
            if used == self.arr.markers.len() {
                self.arr.markers.push(Marker::default());
            }
            let m = &mut self.arr.markers[used];
            used += 1;
            m.reset();
            m.header.set(header.stamp, &header.frame_id);
            m.ns.push_str("axodes/");
            m.ns.push_str(&p.pair.a_name);
            m.ns.push('/');
            m.ns.push_str(&p.pair.b_name);
            if !draw {
                m.action = Marker::DELETE;
                self.drawn[i] = false;
                continue;
            }
            self.drawn[i] = true;
            m.type_ = Marker::TRIANGLE_LIST;
            m.action = Marker::ADD;
            m.pose.orientation.w = 1.0;
            m.scale.x = 1.0;
            m.scale.y = 1.0;
            m.scale.z = 1.0;
            m.color = pair_colour(i);
            let t_base_a = pose.expect("checked");
            quads(ring, &t_base_a, centre, l, &mut m.points);
        }
        self.arr.markers.truncate(used);
        &self.arr
    }
}

/// The segment of the line (p, d) in the base frame: length 2 l centred on its point
/// nearest `centre`.
fn ruling(t: &Iso3, p: Vec3, d: Vec3, centre: Vec3, l: Real) -> (Vec3, Vec3) {
    let (p, d) = (t.transform_point(&p.into()).coords, t.rotation * d);
    let c = p + d * (centre - p).dot(&d);
    (c - d * l, c + d * l)
}

/// Two triangles per pair of consecutive lines of `ring` (none across a break).
fn quads(ring: &Ring, t: &Iso3, centre: Vec3, l: Real, out: &mut Vec<Point>) {
    let pt = |v: Vec3| Point {
        x: v.x,
        y: v.y,
        z: v.z,
    };
    let mut prev: Option<(Vec3, Vec3)> = None;
    for k in 0..ring.len {
        let i = ring.at(k);
        let (_, p, d) = ring.lines[i];
        let seg = ruling(t, p, d, centre, l);
        if let (Some((a0, a1)), false) = (prev, ring.breaks[i]) {
            let (b0, b1) = seg;
            out.extend_from_slice(&[pt(a0), pt(a1), pt(b1), pt(a0), pt(b1), pt(b0)]);
        }
        prev = Some(seg);
    }
}

/// A colour per pair, half transparent.
fn pair_colour(i: usize) -> ColorRGBA {
    const PALETTE: [(f32, f32, f32); 6] = [
        (0.31, 0.47, 0.65),
        (0.95, 0.56, 0.17),
        (0.35, 0.63, 0.31),
        (0.88, 0.34, 0.35),
        (0.46, 0.72, 0.70),
        (0.69, 0.48, 0.63),
    ];
    let (r, g, b) = PALETTE[i % PALETTE.len()];
    ColorRGBA { r, g, b, a: 0.5 }
}

#[cfg(test)]
mod tests {
    use super::*;
    use axode_core::analyzer::PairSelection;

    fn fourbar() -> Analyzer {
        let text = std::fs::read_to_string(
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../urdf/fourbar.urdf"),
        )
        .unwrap();
        let model = axode_core::urdf::load_str(&text, "fourbar.urdf", None).unwrap();
        Analyzer::new(model, "", &PairSelection::Ground).unwrap()
    }

    #[test]
    fn the_coupler_trail_is_the_fixed_centrode_swept_along_the_normal() {
        // Planar: the coupler's ISA is the normal through its instant centre, so every
        // triangle's vertices lie on normals through the instant centres of two
        // consecutive instants (in the ground's frame, the fixed centrode).
        let mut an = fourbar();
        let mut live = LiveAxodes::new(LiveAxodesSettings {
            window: 1.0,
            samples: 8,
            max_pairs: 0,
        });
        let mut centres = Vec::new();
        for k in 0..12 {
            an.ingest(&["crank_joint"], &[0.1 * k as f64], &[]).unwrap();
            let snap = an.compute().unwrap();
            let p = snap
                .pairs
                .iter()
                .find(|p| p.pair.b_name == "coupler")
                .unwrap();
            if let Some(Isa::Screw { point, .. }) = p.axis.axis() {
                centres.push(point);
            }
            live.push(&an, 0.1 * k as f64);
        }
        let header = Header::default();
        let arr = live.build(&an, &header);
        let m = arr
            .markers
            .iter()
            .find(|m| m.ns.ends_with("/coupler"))
            .expect("the coupler's axode");
        // 8 lines kept (the window holds 11 instants, the ring 8): 7 quads.
        assert_eq!(m.type_, Marker::TRIANGLE_LIST);
        assert_eq!(m.points.len(), 7 * 6);
        let kept = &centres[centres.len() - 8..];
        for (q, pts) in m.points.chunks(6).enumerate() {
            for (v, pt) in pts.iter().enumerate() {
                // Vertices 0, 1, 3 on the older line, 2, 4, 5 on the newer.
                let c = if [0, 1, 3].contains(&v) {
                    kept[q]
                } else {
                    kept[q + 1]
                };
                let off = ((pt.x - c.x).powi(2) + (pt.y - c.y).powi(2)).sqrt();
                assert!(off < 1e-9, "quad {q} vertex {v}: {off}");
            }
        }
        // The window: 0.25 s keeps the instants at 0.9, 1.0 and 1.1 s.
        let mut short = LiveAxodes::new(LiveAxodesSettings {
            window: 0.25,
            samples: 8,
            max_pairs: 0,
        });
        for k in 0..12 {
            an.ingest(&["crank_joint"], &[0.1 * k as f64], &[]).unwrap();
            an.compute().unwrap();
            short.push(&an, 0.1 * k as f64);
        }
        let arr = short.build(&an, &header);
        let m = arr
            .markers
            .iter()
            .find(|m| m.ns.ends_with("/coupler"))
            .unwrap();
        assert_eq!(m.points.len(), 2 * 6);
        // Off: nothing kept.
        let mut off = LiveAxodes::new(LiveAxodesSettings::default());
        off.push(&an, 0.0);
        assert!(off.build(&an, &header).markers.is_empty());
    }
}

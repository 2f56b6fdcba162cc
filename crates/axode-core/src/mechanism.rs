//! The immutable mechanism model: links, joints, the ground link, a spanning tree and
//! an independent set of loops (Pinocchio's `Model`; per-update data lives in
//! [`crate::Workspace`]).
//!
//! The topology is a graph with links as vertices and joints as edges. A breadth-first
//! spanning tree from the ground orders the links so that `parent(i)` comes before `i`.
//! A connected mechanism with `n` links and `j` joints has `j - n + 1` independent loops
//! (multi-loop mechanisms included): the loops kept are a basis of short cycles (see
//! [`Mechanism::loops`]), not the fundamental cycles of the tree, whose length grows with
//! the tree's depth. Parallel joints between the same two links are allowed: each extra
//! one closes a two-link loop.

use crate::joint::JointKind;
use std::collections::{HashMap, VecDeque};

/// Index of a link in its [`Mechanism`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct LinkId(pub usize);

/// Index of a joint in its [`Mechanism`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct JointId(pub usize);

/// A rigid link.
#[derive(Clone, Debug, PartialEq)]
pub struct Link {
    /// Unique name (a URDF link name, or the thesis's link number as text).
    pub name: String,
}

/// A joint: its screws give the twist of `links[1]` relative to `links[0]`.
#[derive(Clone, Debug, PartialEq)]
pub struct Joint {
    /// Unique name.
    pub name: String,
    /// Its type (never [`JointKind::Fixed`]: the builder refuses it).
    pub kind: JointKind,
    /// `[a, b]`: the joint's twist is that of b relative to a.
    pub links: [LinkId; 2],
    /// Index of the joint's first freedom in the vector of all joint rates.
    pub first_freedom: usize,
}

impl Joint {
    /// The range of this joint's freedoms in the vector of all joint rates.
    pub fn freedoms(&self) -> std::ops::Range<usize> {
        self.first_freedom..self.first_freedom + self.kind.dof()
    }
}

/// One edge of the spanning tree: `link` hangs from `parent` through `joint`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TreeEdge {
    /// The child link.
    pub link: LinkId,
    /// Its parent, closer to the ground.
    pub parent: LinkId,
    /// The joint between them.
    pub joint: JointId,
    /// +1 when the joint's twist is `link` relative to `parent`, -1 when reversed.
    pub sign: f64,
}

/// An independent loop: the signed joints of one cycle of the mechanism's graph.
/// Going around the loop, `sum(sign * twist of joint) = 0`, the sign being +1 where the
/// cycle goes through the joint from its `links[0]` to its `links[1]`.
#[derive(Clone, Debug, PartialEq)]
pub struct Loop {
    /// Every joint of the cycle with its sign, sorted by joint.
    pub joints: Vec<(JointId, f64)>,
}

/// A linear coupling of two one-freedom joints, `qdot_slave = multiplier * qdot_master`
/// (a URDF mimic joint: `q_slave = multiplier * q_master + offset`; a gear pair).
/// Each adds one scalar row to the velocity constraints.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Coupling {
    /// The dependent joint.
    pub slave: JointId,
    /// The joint it follows.
    pub master: JointId,
    /// Rate ratio.
    pub multiplier: f64,
}

/// Errors found while building a mechanism; each names the offending item.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ModelError {
    /// The mechanism has no links.
    #[error("the mechanism has no links")]
    NoLinks,
    /// Two links share a name.
    #[error("duplicate link name `{name}`")]
    DuplicateLink {
        /// The repeated name.
        name: String,
    },
    /// Two joints share a name.
    #[error("duplicate joint name `{name}`")]
    DuplicateJoint {
        /// The repeated name.
        name: String,
    },
    /// A joint names a link that does not exist.
    #[error("joint `{joint}` names unknown link `{link}`")]
    UnknownLink {
        /// The joint.
        joint: String,
        /// The missing link.
        link: String,
    },
    /// The ground is not a link of the mechanism.
    #[error("ground link `{link}` is not a link of the mechanism")]
    UnknownGround {
        /// The name given.
        link: String,
    },
    /// A joint connects a link to itself.
    #[error("joint `{joint}` connects link `{link}` to itself")]
    SelfJoint {
        /// The joint.
        joint: String,
        /// The link.
        link: String,
    },
    /// A joint is of kind [`JointKind::Fixed`]: no pair (join its two links into one).
    #[error("joint `{joint}` is fixed: its links `{link1}` and `{link2}` are one link")]
    FixedJoint {
        /// The joint.
        joint: String,
        /// Its first link.
        link1: String,
        /// Its second link.
        link2: String,
    },
    /// A coupling names a joint that does not exist.
    #[error("coupling of `{slave}` names unknown joint `{joint}`")]
    UnknownCouplingJoint {
        /// The dependent joint of the coupling.
        slave: String,
        /// The missing joint.
        joint: String,
    },
    /// A coupling joins a joint that has more than one freedom, or a joint to itself.
    #[error(
        "joint `{slave}` cannot be coupled to `{master}`: both must be distinct one-freedom joints"
    )]
    BadCoupling {
        /// The dependent joint.
        slave: String,
        /// The joint it follows.
        master: String,
    },
    /// A coupling multiplier is not finite.
    #[error("coupling of `{slave}` has a non-finite multiplier")]
    NonFiniteCoupling {
        /// The dependent joint.
        slave: String,
    },
    /// Some links cannot be reached from the ground through joints.
    #[error("links not connected to the ground `{ground}`: {}", links.join(", "))]
    Disconnected {
        /// The ground link.
        ground: String,
        /// The unreachable links.
        links: Vec<String>,
    },
}

/// Builds a [`Mechanism`] link by link and joint by joint.
#[derive(Clone, Debug, Default)]
pub struct MechanismBuilder {
    name: String,
    links: Vec<String>,
    joints: Vec<(String, JointKind, String, String)>,
    couplings: Vec<(String, String, f64)>,
    ground: Option<String>,
}

impl MechanismBuilder {
    /// A new, empty mechanism called `name`.
    pub fn new(name: impl Into<String>) -> Self {
        MechanismBuilder {
            name: name.into(),
            ..Default::default()
        }
    }

    /// Adds a link.
    pub fn link(&mut self, name: impl Into<String>) -> &mut Self {
        self.links.push(name.into());
        self
    }

    /// Adds a joint whose twist is that of link `b` relative to link `a`.
    pub fn joint(
        &mut self,
        name: impl Into<String>,
        kind: JointKind,
        a: impl Into<String>,
        b: impl Into<String>,
    ) -> &mut Self {
        self.joints.push((name.into(), kind, a.into(), b.into()));
        self
    }

    /// Couples joint `slave` to joint `master`: `qdot_slave = multiplier * qdot_master`.
    pub fn coupling(
        &mut self,
        slave: impl Into<String>,
        master: impl Into<String>,
        multiplier: f64,
    ) -> &mut Self {
        self.couplings
            .push((slave.into(), master.into(), multiplier));
        self
    }

    /// Sets the ground (base) link; the first link by default.
    pub fn ground(&mut self, name: impl Into<String>) -> &mut Self {
        self.ground = Some(name.into());
        self
    }

    /// Validates the graph and builds the immutable model.
    pub fn build(&self) -> Result<Mechanism, ModelError> {
        if self.links.is_empty() {
            return Err(ModelError::NoLinks);
        }
        let mut link_index = HashMap::new();
        for (i, name) in self.links.iter().enumerate() {
            if link_index.insert(name.clone(), LinkId(i)).is_some() {
                return Err(ModelError::DuplicateLink { name: name.clone() });
            }
        }
        let mut joint_index = HashMap::new();
        let mut joints = Vec::with_capacity(self.joints.len());
        let mut first_freedom = 0;
        for (i, (name, kind, a, b)) in self.joints.iter().enumerate() {
            if joint_index.insert(name.clone(), JointId(i)).is_some() {
                return Err(ModelError::DuplicateJoint { name: name.clone() });
            }
            let find = |l: &String| {
                link_index
                    .get(l)
                    .copied()
                    .ok_or_else(|| ModelError::UnknownLink {
                        joint: name.clone(),
                        link: l.clone(),
                    })
            };
            let (la, lb) = (find(a)?, find(b)?);
            if la == lb {
                return Err(ModelError::SelfJoint {
                    joint: name.clone(),
                    link: a.clone(),
                });
            }
            if *kind == JointKind::Fixed {
                return Err(ModelError::FixedJoint {
                    joint: name.clone(),
                    link1: a.clone(),
                    link2: b.clone(),
                });
            }
            joints.push(Joint {
                name: name.clone(),
                kind: *kind,
                links: [la, lb],
                first_freedom,
            });
            first_freedom += kind.dof();
        }
        let ground = match &self.ground {
            None => LinkId(0),
            Some(g) => *link_index
                .get(g)
                .ok_or_else(|| ModelError::UnknownGround { link: g.clone() })?,
        };
        let links: Vec<Link> = self
            .links
            .iter()
            .map(|n| Link { name: n.clone() })
            .collect();
        let n = links.len();

        // Breadth-first spanning tree from the ground.
        let mut adjacency: Vec<Vec<(JointId, LinkId, f64)>> = vec![Vec::new(); n];
        for (j, joint) in joints.iter().enumerate() {
            let [a, b] = joint.links;
            adjacency[a.0].push((JointId(j), b, 1.0));
            adjacency[b.0].push((JointId(j), a, -1.0));
        }
        let mut parent_edge: Vec<Option<TreeEdge>> = vec![None; n];
        let mut reached = vec![false; n];
        let mut in_tree = vec![false; joints.len()];
        let mut order = vec![ground];
        reached[ground.0] = true;
        let mut queue = VecDeque::from([ground]);
        let mut tree = Vec::with_capacity(n.saturating_sub(1));
        while let Some(l) = queue.pop_front() {
            for &(j, other, sign) in &adjacency[l.0] {
                if !reached[other.0] {
                    reached[other.0] = true;
                    in_tree[j.0] = true;
                    let edge = TreeEdge {
                        link: other,
                        parent: l,
                        joint: j,
                        sign,
                    };
                    parent_edge[other.0] = Some(edge);
                    tree.push(edge);
                    order.push(other);
                    queue.push_back(other);
                }
            }
        }
        if order.len() != n {
            return Err(ModelError::Disconnected {
                ground: links[ground.0].name.clone(),
                links: (0..n)
                    .filter(|&i| !reached[i])
                    .map(|i| links[i].name.clone())
                    .collect(),
            });
        }

        let loops = short_cycle_basis(&adjacency, &joints, &in_tree, &parent_edge);

        // The one-freedom joint (if any) of each pair, for primary axes.
        // Sorted by pair index, the first joint of each pair kept: as many entries as
        // joints (a dense table of all n(n-1)/2 pairs took 800 MB for 10,000 links).
        let mut pair_joint: Vec<(usize, JointId)> = joints
            .iter()
            .enumerate()
            .filter(|(_, joint)| joint.kind.dof() == 1)
            .map(|(j, joint)| (pair_index(n, joint.links[0], joint.links[1]), JointId(j)))
            .collect();
        pair_joint.sort_by_key(|&(k, j)| (k, j));
        pair_joint.dedup_by_key(|&mut (k, _)| k);

        let mut couplings = Vec::with_capacity(self.couplings.len());
        for (slave, master, multiplier) in &self.couplings {
            let find = |j: &String| {
                joint_index
                    .get(j)
                    .copied()
                    .ok_or_else(|| ModelError::UnknownCouplingJoint {
                        slave: slave.clone(),
                        joint: j.clone(),
                    })
            };
            let (js, jm) = (find(slave)?, find(master)?);
            if js == jm || joints[js.0].kind.dof() != 1 || joints[jm.0].kind.dof() != 1 {
                return Err(ModelError::BadCoupling {
                    slave: slave.clone(),
                    master: master.clone(),
                });
            }
            if !multiplier.is_finite() {
                return Err(ModelError::NonFiniteCoupling {
                    slave: slave.clone(),
                });
            }
            couplings.push(Coupling {
                slave: js,
                master: jm,
                multiplier: *multiplier,
            });
        }

        Ok(Mechanism {
            name: self.name.clone(),
            couplings,
            links,
            joints,
            ground,
            tree,
            parent_edge,
            loops,
            link_index,
            joint_index,
            freedoms: first_freedom,
            pair_joint,
        })
    }
}

/// A basis of short cycles (see [`Mechanism::loops`]). `adjacency[l]` lists
/// `(joint, other link, sign)`, sign +1 when the joint goes from `l` to `other`.
fn short_cycle_basis(
    adjacency: &[Vec<(JointId, LinkId, f64)>],
    joints: &[Joint],
    in_tree: &[bool],
    parent_edge: &[Option<TreeEdge>],
) -> Vec<Loop> {
    let n = adjacency.len();
    let m = joints.len();
    let wanted = (m + 1).saturating_sub(n);
    if wanted == 0 {
        return Vec::new();
    }
    // Candidate cycles as signed joint lists (unsorted). First the fundamental cycles:
    // chord a -> b, then the tree path b -> ground -> a. A joint on none of them is a
    // bridge (on no cycle at all).
    let mut candidates: Vec<Vec<(JointId, f64)>> = Vec::with_capacity(m + wanted);
    let path_to_ground = |l: LinkId| {
        std::iter::successors(parent_edge[l.0].as_ref(), |e| {
            parent_edge[e.parent.0].as_ref()
        })
        .map(|e| (e.joint, e.sign))
    };
    let mut on_cycle = vec![false; m];
    for (j, joint) in joints.iter().enumerate() {
        if in_tree[j] {
            continue;
        }
        let [a, b] = joint.links;
        let mut coef: HashMap<JointId, f64> = HashMap::new();
        *coef.entry(JointId(j)).or_default() += 1.0;
        for (jj, s) in path_to_ground(b) {
            *coef.entry(jj).or_default() -= s;
        }
        for (jj, s) in path_to_ground(a) {
            *coef.entry(jj).or_default() += s;
        }
        let cycle: Vec<(JointId, f64)> = coef.into_iter().filter(|&(_, s)| s != 0.0).collect();
        cycle.iter().for_each(|&(jj, _)| on_cycle[jj.0] = true);
        candidates.push(cycle);
    }
    // The shortest cycle through each joint on a cycle: the joint from a to b, then a
    // breadth-first path b -> a avoiding it (it stops at a: a ball of the cycle's radius).
    let mut from: Vec<Option<(JointId, LinkId, f64)>> = vec![None; n];
    let mut seen = vec![false; n];
    let mut touched: Vec<LinkId> = Vec::with_capacity(n);
    let mut queue = VecDeque::with_capacity(n);
    for (j, joint) in joints.iter().enumerate() {
        if !on_cycle[j] {
            continue;
        }
        let [a, b] = joint.links;
        for l in touched.drain(..) {
            seen[l.0] = false;
            from[l.0] = None;
        }
        queue.clear();
        seen[b.0] = true;
        touched.push(b);
        queue.push_back(b);
        while let Some(l) = queue.pop_front() {
            if l == a {
                break;
            }
            for &(jj, other, sign) in &adjacency[l.0] {
                if jj.0 != j && !seen[other.0] {
                    seen[other.0] = true;
                    touched.push(other);
                    from[other.0] = Some((jj, l, sign));
                    queue.push_back(other);
                }
            }
        }
        if !seen[a.0] {
            continue;
        }
        let mut cycle = vec![(JointId(j), 1.0)];
        let mut l = a;
        while let Some((jj, prev, sign)) = from[l.0] {
            cycle.push((jj, sign)); // prev -> l
            l = prev;
        }
        candidates.push(cycle);
    }
    // Stable: shortest first, fundamental cycles first among equals.
    let mut order: Vec<usize> = (0..candidates.len()).collect();
    order.sort_by_key(|&c| candidates[c].len());
    // Greedy GF(2) elimination; each kept reduced vector has a distinct pivot bit.
    let words = m.div_ceil(64);
    let mut reduced: Vec<(usize, Vec<u64>)> = Vec::with_capacity(wanted);
    let mut loops = Vec::with_capacity(wanted);
    let mut bits = vec![0u64; words];
    for c in order {
        if loops.len() == wanted {
            break;
        }
        bits.iter_mut().for_each(|w| *w = 0);
        for &(jj, _) in &candidates[c] {
            bits[jj.0 / 64] ^= 1 << (jj.0 % 64);
        }
        for (pivot, basis) in &reduced {
            if bits[pivot / 64] >> (pivot % 64) & 1 == 1 {
                bits.iter_mut().zip(basis).for_each(|(w, b)| *w ^= b);
            }
        }
        let Some(pivot) = bits
            .iter()
            .enumerate()
            .find(|(_, w)| **w != 0)
            .map(|(i, w)| 64 * i + w.trailing_zeros() as usize)
        else {
            continue; // dependent on those kept
        };
        reduced.push((pivot, bits.clone()));
        let mut joints_of: Vec<(JointId, f64)> = std::mem::take(&mut candidates[c]);
        joints_of.sort_by_key(|&(jj, _)| jj);
        loops.push(Loop { joints: joints_of });
    }
    debug_assert_eq!(loops.len(), wanted, "the fundamental cycles are a basis");
    loops
}

/// Index of the unordered pair {a, b} (a != b) in the list
/// (0,1), (0,2), ..., (0,n-1), (1,2), ... of `n` links.
#[inline]
pub fn pair_index(n: usize, a: LinkId, b: LinkId) -> usize {
    let (i, j) = if a.0 < b.0 { (a.0, b.0) } else { (b.0, a.0) };
    debug_assert!(i != j && j < n);
    i * (2 * n - i - 1) / 2 + (j - i - 1)
}

/// An immutable closed-chain mechanism (topology and joint types).
#[derive(Clone, Debug)]
pub struct Mechanism {
    name: String,
    couplings: Vec<Coupling>,
    links: Vec<Link>,
    joints: Vec<Joint>,
    ground: LinkId,
    tree: Vec<TreeEdge>,
    parent_edge: Vec<Option<TreeEdge>>,
    loops: Vec<Loop>,
    link_index: HashMap<String, LinkId>,
    joint_index: HashMap<String, JointId>,
    freedoms: usize,
    /// `(pair_index, joint)` of every pair joined by a one-freedom joint, sorted.
    pair_joint: Vec<(usize, JointId)>,
}

impl Mechanism {
    /// The mechanism's name.
    pub fn name(&self) -> &str {
        &self.name
    }
    /// All links, indexed by [`LinkId`].
    pub fn links(&self) -> &[Link] {
        &self.links
    }
    /// All joints, indexed by [`JointId`].
    pub fn joints(&self) -> &[Joint] {
        &self.joints
    }
    /// One link.
    pub fn link(&self, id: LinkId) -> &Link {
        &self.links[id.0]
    }
    /// One joint.
    pub fn joint(&self, id: JointId) -> &Joint {
        &self.joints[id.0]
    }
    /// The ground (base) link.
    pub fn ground(&self) -> LinkId {
        self.ground
    }
    /// Spanning-tree edges in breadth-first order (a parent always comes before its child).
    pub fn tree(&self) -> &[TreeEdge] {
        &self.tree
    }
    /// The tree edge that attaches `link` (None for the ground).
    pub fn parent_edge(&self, link: LinkId) -> Option<&TreeEdge> {
        self.parent_edge[link.0].as_ref()
    }
    /// The independent loops: `joints - links + 1` cycles whose signed joint sets are a
    /// basis of the graph's cycle space, each as short as the greedy choice below gives.
    ///
    /// Candidates are, for each joint, the shortest cycle through it (a breadth-first
    /// path between its two links avoiding it), then the fundamental cycles of the
    /// spanning tree (which alone are a basis); they are taken shortest first when
    /// independent of those taken, over GF(2). Independence over GF(2) implies it over
    /// the rationals (reduce an integer relation with coprime coefficients mod 2), so the
    /// `6 L` closure rows span the same constraints as any other basis and the velocity
    /// null space is the same; only the rows' sparsity differs. On a ladder of cells (a
    /// scissor lift) the loops are the cells, each of bounded length, where the
    /// fundamental cycles run back to the ground and grow with the height (issue 20).
    /// Setup cost `O(j (n + j) + j^2 L / 64)`.
    pub fn loops(&self) -> &[Loop] {
        &self.loops
    }
    /// The rate couplings (mimic joints, gears): one constraint row each.
    pub fn couplings(&self) -> &[Coupling] {
        &self.couplings
    }
    /// Number of scalar velocity constraints: 6 per loop plus one per coupling.
    pub fn constraint_rows(&self) -> usize {
        6 * self.loops.len() + self.couplings.len()
    }
    /// Total number of joint freedoms (columns of the constraint matrix).
    pub fn freedoms(&self) -> usize {
        self.freedoms
    }
    /// Number of unordered link pairs, `n(n-1)/2`.
    pub fn pair_count(&self) -> usize {
        let n = self.links.len();
        n * n.saturating_sub(1) / 2
    }
    /// The one-freedom joint joining `a` and `b`, if there is one.
    pub fn joint_between(&self, a: LinkId, b: LinkId) -> Option<JointId> {
        if a == b {
            return None;
        }
        let k = pair_index(self.links.len(), a, b);
        self.pair_joint
            .binary_search_by_key(&k, |&(p, _)| p)
            .ok()
            .map(|i| self.pair_joint[i].1)
    }
    /// `(pair_index, joint)` of every pair joined by a one-freedom joint (the first such
    /// joint of the pair), sorted by pair index.
    pub(crate) fn pair_joints(&self) -> &[(usize, JointId)] {
        &self.pair_joint
    }
    /// Looks a link up by name.
    pub fn link_id(&self, name: &str) -> Option<LinkId> {
        self.link_index.get(name).copied()
    }
    /// Looks a joint up by name.
    pub fn joint_id(&self, name: &str) -> Option<JointId> {
        self.joint_index.get(name).copied()
    }
    /// The Chebychev–Grübler–Kutzbach count `6(n - 1) - sum(6 - f_i) - couplings`, for comparison
    /// only: the real mobility comes from the rank of the constraints.
    pub fn gruebler_count(&self) -> i64 {
        let n = self.links.len() as i64;
        6 * (n - 1)
            - self
                .joints
                .iter()
                .map(|j| 6 - j.kind.dof() as i64)
                .sum::<i64>()
            - self.couplings.len() as i64
    }
}

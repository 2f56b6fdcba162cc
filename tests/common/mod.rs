//! Helpers shared by the integration tests.
#![allow(dead_code)]

use std::path::PathBuf;

/// The thesis fixtures of the repository: `fixtures/` at its root.
pub fn fixtures_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("fixtures")
}

/// Every fixture file, sorted by name: those in `fixtures/`, plus those in
/// `$AXODE_FIXTURES` when set whose names are not already there (see fixtures/README.md).
/// Panics when the repository's are missing (a test that finds nothing must not pass).
pub fn fixture_files() -> Vec<PathBuf> {
    let dir = fixtures_dir();
    let mut files = json_files(&dir);
    assert!(
        files.len() >= 10,
        "expected the thesis fixtures in {}",
        dir.display()
    );
    if let Some(extra) = std::env::var_os("AXODE_FIXTURES") {
        for f in json_files(&PathBuf::from(extra)) {
            if !files.iter().any(|g| g.file_name() == f.file_name()) {
                files.push(f);
            }
        }
    }
    files.sort_by(|a, b| a.file_name().cmp(&b.file_name()));
    files
}

fn json_files(dir: &std::path::Path) -> Vec<PathBuf> {
    std::fs::read_dir(dir)
        .unwrap_or_else(|e| panic!("cannot read fixtures at {}: {e}", dir.display()))
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "json"))
        .collect()
}

/// A private directory under the system temp dir, removed (with what the test wrote)
/// when dropped; kept, with its path printed, when the test fails, for a look inside.
pub struct TempDir(PathBuf);

impl TempDir {
    /// `$TMPDIR/axode_<tag>_<pid>_<k>`, fresh (a stale one of the same name is removed).
    pub fn new(tag: &str) -> TempDir {
        use std::sync::atomic::{AtomicU64, Ordering};
        static COUNTER: AtomicU64 = AtomicU64::new(0);
        let k = COUNTER.fetch_add(1, Ordering::Relaxed);
        let dir = std::env::temp_dir().join(format!("axode_{tag}_{}_{k}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir)
            .unwrap_or_else(|e| panic!("cannot create {}: {e}", dir.display()));
        TempDir(dir)
    }

    pub fn path(&self) -> &std::path::Path {
        &self.0
    }

    /// A path inside the directory.
    pub fn join(&self, name: &str) -> PathBuf {
        self.0.join(name)
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        if std::thread::panicking() {
            eprintln!("kept the failed test's files in {}", self.0.display());
        } else {
            let _ = std::fs::remove_dir_all(&self.0);
        }
    }
}

/// The link names of every pair `(a, b)`, `a < b`, in the order of the axis table and
/// the frames.
#[allow(dead_code)]
pub fn every_pair_names(mech: &axode::Mechanism) -> Vec<(String, String)> {
    let names: Vec<&String> = mech.links().iter().map(|l| &l.name).collect();
    let mut pairs = Vec::with_capacity(names.len() * names.len().saturating_sub(1) / 2);
    for a in 0..names.len() {
        for b in a + 1..names.len() {
            pairs.push((names[a].clone(), names[b].clone()));
        }
    }
    pairs
}

/// The four-bar ground-crank-coupler-rocker with revolute joints J12, J23, J34, J41.
pub fn four_bar() -> axode::Mechanism {
    let mut b = axode::MechanismBuilder::new("four_bar");
    for l in ["ground", "crank", "coupler", "rocker"] {
        b.link(l);
    }
    b.joint("J12", axode::JointKind::Revolute, "ground", "crank")
        .joint("J23", axode::JointKind::Revolute, "crank", "coupler")
        .joint("J34", axode::JointKind::Revolute, "coupler", "rocker")
        .joint("J41", axode::JointKind::Revolute, "rocker", "ground");
    b.build().unwrap()
}

/// A workspace of `mech` (a [`four_bar`]) with its joints planar revolutes (z axes)
/// through `pts` (J12, J23, J34, J41) and the rank tolerance `rank_tol`.
pub fn planar_four_bar_at(
    mech: &axode::Mechanism,
    pts: [axode::math::Vec3; 4],
    rank_tol: f64,
) -> axode::Workspace {
    let mut ws = axode::Workspace::new(mech);
    ws.set_rank_tolerance(rank_tol);
    for (j, p) in pts.iter().enumerate() {
        ws.set_joint_screws(
            mech,
            axode::JointId(j),
            &[axode::Twist::rotation_about(axode::math::Vec3::z(), *p)],
        )
        .unwrap();
    }
    ws
}

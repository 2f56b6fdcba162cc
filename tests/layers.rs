//! The workspace's layering (docs/ARCHITECTURE.md): each crate depends only on the
//! crates below it, and the core on no ROS, DDS, CDR, IPC or command-line crate. Read
//! from the manifests and the sources, so that a new dependency that breaks the picture
//! fails here.

use std::path::Path;

/// The `[dependencies]` names of a member's Cargo.toml (not dev-dependencies).
fn dependencies(krate: &str) -> Vec<String> {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("crates")
        .join(krate)
        .join("Cargo.toml");
    let text = std::fs::read_to_string(&path).unwrap();
    let mut out = Vec::new();
    let mut in_deps = false;
    for line in text.lines() {
        let line = line.trim();
        if line.starts_with('[') {
            in_deps = line == "[dependencies]";
            continue;
        }
        if in_deps && !line.is_empty() && !line.starts_with('#') {
            let name = line.split(['=', '.', ' ']).next().unwrap().trim();
            out.push(name.to_string());
        }
    }
    assert!(!out.is_empty(), "{krate}: no [dependencies] found");
    out
}

#[test]
fn each_crate_depends_only_on_the_layers_below() {
    // (crate, the workspace crates it may use)
    let layers: [(&str, &[&str]); 5] = [
        ("axode-core", &[]),
        ("axode-msg", &["axode-core"]),
        ("axode-log", &["axode-core", "axode-msg"]),
        ("axode-ros", &["axode-core", "axode-msg", "axode-log"]),
        ("axode-cli", &["axode-core", "axode-msg"]),
    ];
    for (krate, allowed) in layers {
        for dep in dependencies(krate) {
            if dep.starts_with("axode") {
                assert!(
                    allowed.contains(&dep.as_str()),
                    "{krate} depends on {dep}, which is not below it"
                );
            }
        }
    }
}

#[test]
fn the_core_has_no_ros_dds_cdr_ipc_or_cli_dependency() {
    let deps = dependencies("axode-core");
    for forbidden in [
        "ros2-client",
        "iceoryx2",
        "cdr-encoding",
        "mcap",
        "clap",
        "tracing",
        "libc",
    ] {
        assert!(
            !deps.iter().any(|d| d == forbidden),
            "axode-core depends on {forbidden}"
        );
    }
    // Nor does its code name them (or write unsafe code).
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("crates/axode-core/src");
    let mut stack = vec![src];
    let mut files = 0;
    while let Some(dir) = stack.pop() {
        for entry in std::fs::read_dir(&dir).unwrap() {
            let path = entry.unwrap().path();
            if path.is_dir() {
                stack.push(path);
            } else if path.extension().is_some_and(|e| e == "rs") {
                files += 1;
                let text = std::fs::read_to_string(&path).unwrap();
                for word in ["ros2_client::", "iceoryx2::", "cdr_encoding::", "clap::"] {
                    assert!(!text.contains(word), "{} names {word}", path.display());
                }
            }
        }
    }
    assert!(files > 20, "only {files} source files found");
    let lib = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("crates/axode-core/src/lib.rs"),
    )
    .unwrap();
    assert!(lib.contains("#![forbid(unsafe_code)]"));
}

/// The code (not the doc comments) of a core source file.
fn core_code(file: &str) -> String {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("crates/axode-core/src")
        .join(file);
    std::fs::read_to_string(&path)
        .unwrap()
        .lines()
        .filter(|l| !l.trim_start().starts_with("//"))
        .collect::<Vec<_>>()
        .join("\n")
}

#[test]
fn the_workspace_does_not_import_the_velocity_analysis_or_the_axis_table() {
    // velocity, axis_table -> workspace -> constraint, isa: one way (docs/ARCHITECTURE.md).
    for file in ["workspace.rs", "constraint.rs", "isa.rs"] {
        let code = core_code(file);
        assert!(!code.contains("crate::velocity"), "{file} imports velocity");
        assert!(
            !code.contains("crate::axis_table"),
            "{file} imports axis_table"
        );
    }
    assert!(!core_code("constraint.rs").contains("crate::workspace"));
}

//! The workspace's `rust-version` (MSRV), checked without a second toolchain: the CI machines
//! can install only one, so the MSRV itself cannot be built with. Checked here: every workspace
//! crate declares the same `rust-version`, and no crate of the resolved dependency graph needs
//! a newer compiler. Standard-library APIs newer than the MSRV are caught by clippy's
//! `incompatible_msrv` lint, which CI runs with warnings denied.

use std::collections::{BTreeMap, BTreeSet};
use std::process::Command;

use serde_json::Value;

/// `1.89` and `1.89.0` as the same (major, minor, patch).
fn version(text: &str) -> Option<[u64; 3]> {
    let mut parts = [0; 3];
    for (slot, part) in parts.iter_mut().zip(text.split('.')) {
        *slot = part.parse().ok()?;
    }
    Some(parts)
}

#[test]
fn dependencies_need_no_newer_compiler_than_rust_version() {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let output = Command::new(cargo)
        .args(["metadata", "--format-version", "1", "--offline"])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("cargo metadata runs");
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    let metadata: Value = serde_json::from_slice(&output.stdout).expect("cargo metadata's JSON");
    let ids = |v: &Value| -> BTreeSet<String> {
        v.as_array()
            .expect("array")
            .iter()
            .map(|id| id.as_str().expect("id").to_string())
            .collect()
    };
    let members = ids(&metadata["workspace_members"]);
    let used: BTreeSet<String> = metadata["resolve"]["nodes"]
        .as_array()
        .expect("nodes")
        .iter()
        .map(|node| node["id"].as_str().expect("id").to_string())
        .collect();
    let packages = metadata["packages"].as_array().expect("packages");
    let rust_version = |p: &Value| p["rust_version"].as_str().map(str::to_string);
    let declared: BTreeMap<String, Option<String>> = packages
        .iter()
        .filter(|p| members.contains(p["id"].as_str().expect("id")))
        .map(|p| {
            (
                p["name"].as_str().expect("name").to_string(),
                rust_version(p),
            )
        })
        .collect();
    let msrvs: BTreeSet<&Option<String>> = declared.values().collect();
    assert_eq!(
        msrvs.len(),
        1,
        "one rust-version for all crates: {declared:?}"
    );
    let msrv = declared
        .values()
        .next()
        .cloned()
        .flatten()
        .expect("a rust-version");
    let msrv = version(&msrv).expect("a version number");
    let newer: Vec<String> = packages
        .iter()
        .filter(|p| {
            let id = p["id"].as_str().expect("id");
            used.contains(id) && !members.contains(id)
        })
        .filter_map(|p| {
            let needs = rust_version(p)?;
            (version(&needs)? > msrv).then(|| {
                format!(
                    "{} {} needs {needs}",
                    p["name"].as_str().unwrap_or("?"),
                    p["version"].as_str().unwrap_or("?")
                )
            })
        })
        .collect();
    assert!(
        newer.is_empty(),
        "dependencies newer than {msrv:?}: {newer:#?}"
    );
}

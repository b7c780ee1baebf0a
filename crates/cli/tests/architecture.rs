//! The README's architecture drawing is the workspace as it is: each crate's
//! arrows are exactly the workspace crates its `Cargo.toml` depends on
//! (`*` marks an optional dependency), and every crate is drawn.

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

fn root() -> &'static Path {
    Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../.."))
}

/// Workspace crate -> its workspace dependencies (optional ones with `*`).
fn manifests() -> BTreeMap<String, BTreeSet<String>> {
    let ws: toml::Table =
        toml::from_str(&std::fs::read_to_string(root().join("Cargo.toml")).unwrap()).unwrap();
    let members: Vec<String> = ws["workspace"]["members"]
        .as_array()
        .unwrap()
        .iter()
        .map(|m| m.as_str().unwrap().to_string())
        .collect();
    let mut names = BTreeMap::new();
    for m in &members {
        let t: toml::Table =
            toml::from_str(&std::fs::read_to_string(root().join(m).join("Cargo.toml")).unwrap())
                .unwrap();
        names.insert(m.clone(), t);
    }
    let crate_of = |m: &str| m.trim_start_matches("crates/").to_string();
    let workspace: BTreeSet<String> = names
        .values()
        .map(|t| t["package"]["name"].as_str().unwrap().to_string())
        .collect();
    let mut out = BTreeMap::new();
    for (m, t) in &names {
        let mut deps = BTreeSet::new();
        if let Some(d) = t.get("dependencies").and_then(|d| d.as_table()) {
            for (name, spec) in d {
                if workspace.contains(name) {
                    let optional = spec.get("optional").and_then(|o| o.as_bool()) == Some(true);
                    deps.insert(if optional {
                        format!("{name}*")
                    } else {
                        name.clone()
                    });
                }
            }
        }
        out.insert(crate_of(m), deps);
    }
    out
}

#[test]
fn the_readme_drawing_matches_the_manifests() {
    let readme = std::fs::read_to_string(root().join("README.md")).unwrap();
    let start = readme
        .find("## Architecture")
        .expect("README has an Architecture section");
    let block = readme[start..].split("```").nth(1).expect("a drawing");
    let mut drawn = BTreeMap::new();
    for line in block.lines().filter(|l| l.contains("->")) {
        let name = line.split_whitespace().next().unwrap().to_string();
        let arrows = line.rsplit("->").next().unwrap().trim();
        let deps: BTreeSet<String> = if arrows == "(none)" {
            BTreeSet::new()
        } else {
            arrows.split(',').map(|d| d.trim().to_string()).collect()
        };
        drawn.insert(name, deps);
    }
    // The crate folder is the package name but for the two applications.
    let mut real = manifests();
    for (dir, name) in [("cli", "cli"), ("py", "py")] {
        let deps = real.remove(dir).unwrap();
        real.insert(name.to_string(), deps);
    }
    assert_eq!(
        drawn, real,
        "README drawing (left) against the Cargo.toml files (right)"
    );
}

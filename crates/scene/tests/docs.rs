//! docs/scene.md lists every parameter settable by name, with its default
//! and its limit as `SCENE_PARAMS` states them.

use scene::{SceneParams, SCENE_PARAMS};

#[test]
fn the_scene_doc_lists_every_settable_name_with_its_default_and_limit() {
    let doc = std::fs::read_to_string(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../docs/scene.md"),
    )
    .unwrap();
    let d = SceneParams::default();
    let rows: Vec<&str> = doc.lines().filter(|l| l.starts_with("| `")).collect();
    for info in SCENE_PARAMS {
        let row = rows
            .iter()
            .find(|l| l.starts_with(&format!("| `{}` |", info.name)))
            .unwrap_or_else(|| panic!("docs/scene.md has no row for {}", info.name));
        let default = d.get_named(info.name).unwrap();
        assert!(
            row.contains(&format!("| {default} |")),
            "{}: {row}",
            info.name
        );
        assert!(row.contains(info.range), "{}: {row}", info.name);
    }
}

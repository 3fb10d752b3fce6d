//! The CLI's layers (docs/architecture.md): `output` (files, plots, maps) and `scenarios`
//! (the built-in scenarios) below `serve` (the browser console) below `cli` (the
//! commands) below `main`; no modules, nor the files of one folder (the commands of
//! `cli/`), use each other in a circle. The scanner is the library's
//! (crates/drillsim/tests/source_scan).

#[path = "../../drillsim/tests/source_scan/mod.rs"]
mod source_scan;

use std::path::Path;

/// The CLI's layers, lowest first; `main` is the crate root (main.rs). The same table as
/// "Layers of the CLI" in docs/architecture.md.
const LAYERS: &[&[&str]] = &[&["output", "scenarios"], &["serve"], &["cli"], &["main"]];

#[test]
fn no_module_uses_a_higher_layer_and_none_a_circle() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let problems = source_scan::check(&src, LAYERS);
    assert!(
        problems.is_empty(),
        "the CLI breaks its layers (docs/architecture.md):\n{}",
        problems.join("\n")
    );
}

#[test]
fn the_table_is_the_one_in_the_architecture_doc() {
    let doc = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../docs/architecture.md"),
    )
    .expect("docs/architecture.md");
    assert_eq!(
        source_scan::doc_table(&doc, "## Layers of the CLI"),
        source_scan::owned(LAYERS)
    );
}

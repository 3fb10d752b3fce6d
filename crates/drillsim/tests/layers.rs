//! The library's layers (docs/architecture.md): a module may use the modules of its own
//! layer and of the layers below, never one above, and no modules use each other in a
//! circle. Read from the sources (`crate::` paths in `use` lines and inline; comments and
//! literals do not count), so a forbidden import fails here, not in a review.

mod source_scan;

use std::path::Path;

/// The library's layers, lowest first; `lib` is the crate root (lib.rs: `error_chain`).
/// The same table as "Layers of the library" in docs/architecture.md (checked below).
const LAYERS: &[&[&str]] = &[
    &["lib", "linalg", "bondgraph"],
    &["solver", "drives", "bitlaws", "well", "record"],
    &["scenario"],
    &["model"],
    &["controllers", "operations"],
    &["observer"],
    &["sim"],
    &["analysis", "replay"],
    &["sweep", "calibrate"],
];

fn manifest_dir() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

#[test]
fn no_module_uses_a_higher_layer_and_none_a_circle() {
    let problems = source_scan::check(&manifest_dir().join("src"), LAYERS);
    assert!(
        problems.is_empty(),
        "the library breaks its layers (docs/architecture.md):\n{}",
        problems.join("\n")
    );
}

/// Below the front ends the library reads parameters through `model::Params`'s section
/// accessors, never through the scenario it was validated from (docs/architecture.md,
/// "Parameters at run time"): `Params::scenario` is for the CLI and the Python module.
#[test]
fn the_library_reads_parameters_through_params() {
    let src = manifest_dir().join("src");
    let found = source_scan::occurrences(&src, ".scenario()", &["model/params.rs"]);
    assert!(
        found.is_empty(),
        "library code reads the scenario behind a Params (use its section accessors):\n{}",
        found.join("\n")
    );
    // The check itself: the one definition is found where it is.
    assert!(!source_scan::occurrences(&src, "fn scenario(&self)", &[]).is_empty());
}

#[test]
fn the_table_is_the_one_in_the_architecture_doc() {
    let doc = std::fs::read_to_string(manifest_dir().join("../../docs/architecture.md"))
        .expect("docs/architecture.md");
    assert_eq!(
        source_scan::doc_table(&doc, "## Layers of the library"),
        source_scan::owned(LAYERS)
    );
}

/// The check on a made-up crate: an upward import (in a `use` group and inline) fails, one
/// in a comment, a doc link or a string does not, and a circle inside a layer or among the
/// files of a folder fails.
#[test]
fn the_check_finds_what_it_should() {
    let dir = std::env::temp_dir().join(format!("drillsim-layers-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let write = |path: &str, text: &str| {
        let p = dir.join(path);
        std::fs::create_dir_all(p.parent().unwrap()).unwrap();
        std::fs::write(p, text).unwrap();
    };
    write(
        "lib.rs",
        "pub mod low;\npub mod high;\npub fn helper() {}\n",
    );
    write(
        "low/mod.rs",
        "//! Uses [`crate::high::f`] in a doc link only.\n\
         pub mod a;\npub mod b;\n\
         /* crate::high::f() */\n\
         pub fn g() -> &'static str { crate::helper(); let _c = '\"'; \"crate::high::f()\" }\n\
         pub fn h() -> &'static str { r#\"crate::high::f()\"# }\n",
    );
    write("low/a.rs", "pub fn a() { super::b::b() }\n");
    write("low/b.rs", "pub fn b() {}\n");
    write(
        "high/mod.rs",
        "use crate::{low::g, helper};\npub fn f() { g(); }\n",
    );
    let layers: &[&[&str]] = &[&["lib", "low"], &["high"]];
    let ok = source_scan::check(&dir, layers);
    assert!(ok.is_empty(), "{ok:?}");

    // An upward import, in a group and inline.
    write(
        "low/b.rs",
        "use crate::{helper, high::f};\npub fn b() { crate::high::f() }\n",
    );
    let bad = source_scan::check(&dir, layers);
    assert!(
        bad.iter()
            .any(|p| p.starts_with("low/b.rs:1: `low` (layer 0) uses `crate::high::f`"))
            && bad.iter().any(|p| p.starts_with("low/b.rs:2:")),
        "{bad:?}"
    );
    // The same two modules in one layer: the circle.
    let flat: &[&[&str]] = &[&["lib", "low", "high"]];
    let circle = source_scan::check(&dir, flat);
    assert!(
        circle
            .iter()
            .any(|p| p.contains("circle: high → low → high")),
        "{circle:?}"
    );

    // Two files of a folder using each other.
    write("low/b.rs", "pub fn b() { crate::low::a::a() }\n");
    let files = source_scan::check(&dir, layers);
    assert!(
        files
            .iter()
            .any(|p| p.contains("files of low/ use each other in a circle")),
        "{files:?}"
    );

    // A module missing from the table, and a name of the table that is no module.
    let missing = source_scan::check(&dir, &[&["lib", "low", "gone"]]);
    assert!(missing
        .iter()
        .any(|p| p.contains("`high` is not in the layer table")));
    assert!(missing.iter().any(|p| p.contains("names `gone`")));
    std::fs::remove_dir_all(&dir).unwrap();
}

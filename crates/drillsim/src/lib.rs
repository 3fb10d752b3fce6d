//! drillsim: a bond-graph drillstring vibration simulator and top-drive controller
//! design tool.
//!
//! Data flow: [`scenario`] (TOML) → [`model`] (lumped segments built as a [`bondgraph`]
//! and compiled) → [`sim`] (the hybrid system advanced by [`solver`], driven by a
//! [`controllers`] drive and the set points of [`operations`], watched by an [`observer`])
//! → results (the `drillsim` binary's crate writes them as CSV, JSON and plots). On the
//! side: [`analysis`]
//! (modes, stability, threshold speed) and [`linalg`] (the Riccati equation). Which module
//! may use which: docs/architecture.md (checked by `tests/layers.rs`).
//!
//! ```
//! use drillsim::{model::Drillstring, scenario::Scenario, sim};
//! // The paper's Fig. 10 case, shortened; every field can be changed like the CLI's --set.
//! let mut s = Scenario::default();
//! s.set("simulation.duration_s=4").unwrap();
//! s.set("simulation.metrics_window_s=2").unwrap();
//! let model = Drillstring::new(&s).unwrap(); // validates the scenario first
//! let r = sim::run(&model, |_| {}).unwrap();
//! assert!(r.metrics.bit_speed_mean_rad_s > 10.0);
//! ```

#![deny(missing_docs)]

pub mod analysis;
pub mod bitlaws;
pub mod bondgraph;
pub mod calibrate;
pub mod controllers;
pub mod drives;
pub mod linalg;
pub mod model;
pub mod observer;
pub mod operations;
pub mod record;
pub mod replay;
pub mod scenario;
pub mod sim;
pub mod solver;
pub mod sweep;
pub mod well;

/// A scenario's file name `path` (a survey, a record) made absolute from the scenario file's
/// folder `dir` when relative, so the scenario as run (`drillsim show`, summary.json) still
/// finds it from another folder. An empty name stays empty.
pub(crate) fn resolve_relative(dir: &std::path::Path, path: &mut String) {
    let p = std::path::Path::new(path.as_str());
    if !path.is_empty() && p.is_relative() {
        let joined = dir.join(p);
        let full = std::path::absolute(&joined).unwrap_or(joined);
        *path = full.display().to_string();
    }
}

/// An error and its sources, one after another (as the CLI prints them): library errors
/// keep the field and the cause in their chain, not only in the top message.
pub fn error_chain(e: &dyn std::error::Error) -> String {
    let mut text = e.to_string();
    let mut source = e.source();
    while let Some(s) = source {
        text += &format!(": {s}");
        source = s.source();
    }
    text
}

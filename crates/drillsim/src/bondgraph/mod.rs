//! The bond-graph core: elements and bonds ([`Graph`]), sequential causality assignment
//! ([`causality`]), compilation to a flat evaluation plan ([`Plan`]) and DOT output
//! ([`dot`]). It knows nothing about drillstrings.

pub mod causality;
pub mod dot;
mod graph;
mod plan;

pub use graph::{
    Bond, BondId, CLaw, ElemId, Element, Graph, GraphError, Kind, Law, Modulus, NoLaw, RLaw,
    Signal, Source,
};
pub use plan::{Plan, PowerReport, Probe, Workspace, MAX_LAW_INPUTS};

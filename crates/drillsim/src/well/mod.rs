//! The well path and the string's statics in it: survey stations and their validation,
//! the minimum-curvature path between them ([`survey`]), and the soft-string torque &
//! drag of Johancsik, Friesen & Dawson (SPE 11380, 1984) in vector form
//! ([`mod@soft_string`]).
//!
//! Pure geometry and statics: this module uses no other drillsim module and sits in layer 1
//! beside the solver, the drives and the bit–rock laws (docs/architecture.md). The
//! equations and their sources: docs/model.md, "Well path and soft-string torque & drag".

pub mod soft_string;
pub mod survey;

pub use soft_string::{
    soft_string, Operation, Profile, SoftStringError, StringElement, MAX_STEPS_PER_ELEMENT,
};
pub use survey::{read_csv, PathPoint, Station, WellPath, WellPathError, MAX_DOGLEG_DEG_PER_30M};

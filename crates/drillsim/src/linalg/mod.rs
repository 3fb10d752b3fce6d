//! Dense linear-algebra tools that no crate provides: the continuous algebraic Riccati
//! equation and the matrix exponential (on faer).

pub mod care;
pub mod expm;

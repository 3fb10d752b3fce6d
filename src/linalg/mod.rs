//! Dense linear-algebra tools that no crate provides: the continuous algebraic Riccati
//! equation (on faer).

pub mod care;

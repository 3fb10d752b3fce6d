//! Linear-algebra tools that no crate provides in the form needed: the continuous algebraic
//! Riccati equation and the matrix exponential (dense, on faer), and the banded LU of the
//! implicit solver, and the symmetric tridiagonal eigenproblem of a long chain.

pub mod banded;
pub mod care;
pub mod expm;
pub mod tridiagonal;

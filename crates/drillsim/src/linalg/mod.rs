//! Linear-algebra tools that no crate provides in the form needed: the continuous algebraic
//! Riccati equation and the matrix exponential (dense, on faer), and the banded LU of the
//! implicit solver, the symmetric tridiagonal eigenproblem of a long chain, and the
//! shift-invert Arnoldi method for the spectra of long strings.

pub mod arnoldi;
pub mod banded;
pub mod care;
pub mod expm;
pub mod tridiagonal;

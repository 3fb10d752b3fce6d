//! Analyses on the model: linearisation and natural frequencies, stability, the threshold
//! speed, the observer's suite, static torque and drag.

pub mod linear;
pub mod modes;
pub mod observer_suite;
pub mod stability;
pub mod threshold;
pub mod torque_drag;

//! Turning a plan into joint torques every sample: the online controller (eqs. 27–31)
//! and the safety filter between it and operational space control, and the n-link
//! controller with both redundancies (eqs. 5–8).

pub mod chain;
pub mod controller;
pub mod safety;

//! Turning a plan into joint torques every sample: the online controller (eqs. 27–31)
//! and the safety filter between it and operational space control.

pub mod controller;
pub mod safety;

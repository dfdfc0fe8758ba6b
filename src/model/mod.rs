//! The arm and the task as mathematics: the two-link arm (eqs. 1–4), the n-link chain
//! (eqs. 1–4, 7), the lifted double integrator (eqs. 5–13), the point-to-point task
//! (eqs. 15–17) and its trajectory redundancy (eqs. 18–23), with dense forms as test
//! oracles.

pub mod arm;
pub mod chain;
pub mod dense;
pub mod lifted;
pub mod redundancy;
pub mod task;

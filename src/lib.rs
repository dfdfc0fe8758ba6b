//! # trajred
//!
//! Trajectory redundancy for point-to-point robot motion, after "Trajectory Redundancy
//! in Point-to-Point Tracking and Applications to Obstacle Avoidance".
#![warn(missing_docs)]

pub mod arm;
pub mod bench;
pub mod clearance;
pub mod controller;
pub mod cost;
pub mod dense;
pub mod dynamics;
pub mod engine;
pub mod episode;
pub mod lifted;
pub mod obstacle;
pub mod output;
pub mod planner;
pub mod redundancy;
pub mod safety;
pub mod scenario;
pub mod stress;
pub mod sweep;
pub mod task;

//! The arm of a scenario file as an n-link chain: `[[robot.links]]` repeated `n` times
//! (`2 ≤ n ≤ 6`, the keys every link has) and `[start] q_rad` with `n` angles.
//!
//! A two-link file reads as it always has ([`Scenario::from_toml`](super::Scenario));
//! a file with more links is read here, by `trajred dynamics`, and by `trajred run`
//! through [`ChainRun`](super::ChainRun); the commands that run campaigns (sweep, fuzz,
//! compare) take two-link scenes only.

use super::raw::{self, Angles, Num, RawLink, RawScenario};
use super::validate::Cx;
use super::ScenarioError;
use crate::model::arm::{Link, Robot};
use crate::model::chain::{Chain, JointVector, MAX_LINKS, MIN_LINKS};
use nalgebra::Point2;

/// Below this smallest singular value of the tip Jacobian (m) a start pose counts as
/// singular (the n-link form of `sin q2 ≠ 0`).
pub const SINGULAR_START_M: f64 = 1e-3;

/// The arm of a scenario file as a chain, with its start and limits.
#[derive(Clone, Debug, PartialEq)]
pub struct ChainScenario {
    /// Name (the file's stem unless `name` is given).
    pub name: String,
    /// Control sample `h`, in s.
    pub dt: f64,
    /// Gravity along −y, in m/s².
    pub gravity: f64,
    /// The arm.
    pub chain: Chain,
    /// Start joint angles, in rad (each relative to the previous link).
    pub start_q: JointVector,
    /// Per joint, the motor's torque limit, in N·m (`None`: none).
    pub torque_limits: Vec<Option<f64>>,
    /// Per joint, the end stops `[lo, hi]`, in rad (`None`: none).
    pub joint_limits: Vec<Option<[f64; 2]>>,
    /// Per joint, the speed limit, in rad/s (`None`: none).
    pub velocity_limits: Vec<Option<f64>>,
}

impl ChainScenario {
    /// Reads the arm of any scenario file, two links or more: the checks of
    /// [`Scenario::from_toml`](super::Scenario::from_toml) for the name, the horizon,
    /// gravity, every link and the start (with `n` angles, not at a singularity, within
    /// the joint limits); the rest of the file is read only for its shape.
    pub fn from_toml(file: &str, text: &str) -> Result<Self, ScenarioError> {
        let cx = Cx { file };
        let raw = raw::parse(file, text)?;
        Self::read(&cx, &raw).map_err(|e| super::locate::located(e, text))
    }

    /// [`ChainScenario::from_toml`] on a parsed file.
    pub(super) fn read(cx: &Cx, raw: &RawScenario) -> Result<Self, ScenarioError> {
        let name = cx.name(raw)?;
        let (_, dt, _) = cx.horizon(raw)?;
        let gravity = cx.non_negative("gravity_mps2", raw.gravity_mps2, 0.0)?;
        let tables = raw.robot.links.as_deref().unwrap_or_default();
        let n = match &raw.robot.links {
            None => 2,
            Some(t) => cx.link_count(t.len())?,
        };
        let table_one = Robot::default().links;
        let (mut links, mut torque_limits) = (Vec::with_capacity(n), Vec::with_capacity(n));
        for i in 0..n {
            let default = table_one[i.min(1)];
            let (link, limit) = match tables.get(i) {
                Some(t) => cx.link(i, t, default)?,
                None => (default, None),
            };
            links.push(link);
            torque_limits.push(limit);
        }
        let base = raw
            .robot
            .base_m
            .map_or(Point2::origin(), |p| Point2::new(p.0[0], p.0[1]));
        let chain = Chain::new(base, &links).map_err(|e| cx.err("robot.links", e.to_string()))?;
        let q = cx.angles(raw, n)?;
        let start_q = Chain::joint_vector(&q);
        if chain.smallest_singular_value(&start_q) < SINGULAR_START_M {
            return Err(cx.err(
                "start.q_rad",
                format!(
                    "the start is at a kinematic singularity (the tip Jacobian's smallest \
                     singular value is below {SINGULAR_START_M} m)"
                ),
            ));
        }
        let (mut joint_limits, mut velocity_limits) = (Vec::new(), Vec::new());
        for (i, t) in tables.iter().enumerate() {
            let (joint, speed) = cx.joint_limits(i, t, q[i])?;
            joint_limits.push(joint);
            velocity_limits.push(speed);
        }
        joint_limits.resize(n, None);
        velocity_limits.resize(n, None);
        Ok(ChainScenario {
            name,
            dt,
            gravity,
            chain,
            start_q,
            torque_limits,
            joint_limits,
            velocity_limits,
        })
    }
}

impl ChainScenario {
    /// True when some link sets a torque, joint or speed limit.
    pub fn has_limits(&self) -> bool {
        self.torque_limits.iter().any(Option::is_some)
            || self.joint_limits.iter().any(Option::is_some)
            || self.velocity_limits.iter().any(Option::is_some)
    }
}

impl Cx<'_> {
    /// The joint task `task` with the arm's stops (its pull pushes back from them),
    /// refusing a posture (`controller.posture_q_rad`) with a joint outside its stops:
    /// the posture pull would push the arm against them.
    pub(super) fn posture_within_stops(
        &self,
        mut task: crate::control::chain::JointTaskSettings,
        arm: &ChainScenario,
    ) -> Result<crate::control::chain::JointTaskSettings, ScenarioError> {
        for (i, stops) in arm.joint_limits.iter().enumerate() {
            let (Some([lo, hi]), q) = (stops, task.posture[i]) else {
                continue;
            };
            if !(*lo..=*hi).contains(&q) {
                return Err(self.err(
                    "controller.posture_q_rad",
                    format!(
                        "joint {} is at {q} rad, outside its joint_limits_rad [{lo}, {hi}] \
                         (robot.links[{i}]): the posture would push it against its stops",
                        i + 1
                    ),
                ));
            }
        }
        for (slot, stops) in task.stops.iter_mut().zip(&arm.joint_limits) {
            *slot = *stops;
        }
        Ok(task)
    }

    /// Link `i`'s table `lt` (a key left out keeps `d`'s value) and the torque limit of
    /// its joint (N·m, `None` when not given).
    pub(super) fn link(
        &self,
        i: usize,
        lt: &RawLink,
        d: Link,
    ) -> Result<(Link, Option<f64>), ScenarioError> {
        let key = |k: &str| format!("robot.links[{i}].{k}");
        let link = Link {
            length: self.positive(&key("length_m"), lt.length_m, d.length)?,
            com: self.non_negative(&key("com_m"), lt.com_m, d.com)?,
            mass: self.positive(&key("mass_kg"), lt.mass_kg, d.mass)?,
            inertia: self.positive(&key("inertia_kgm2"), lt.inertia_kgm2, d.inertia)?,
            radius: self.positive(&key("radius_m"), lt.radius_m, d.radius)?,
        };
        if link.com > link.length {
            return Err(self.err(
                &key("com_m"),
                format!(
                    "{} m must lie on the link (≤ length_m = {} m)",
                    link.com, link.length
                ),
            ));
        }
        let limit = match lt.torque_limit_nm {
            None => None,
            Some(Num(x)) if x > 0.0 => Some(x),
            Some(Num(x)) => {
                return Err(self.err(
                    &key("torque_limit_nm"),
                    format!("{x} must be > 0 (N·m), or leave the key out for no limit"),
                ))
            }
        };
        Ok((link, limit))
    }

    /// `start.q_rad` for an arm of `n` links: `n` angles (rad); by default `π/4, π/2`
    /// and zeros after.
    pub(super) fn angles(&self, raw: &RawScenario, n: usize) -> Result<Vec<f64>, ScenarioError> {
        match &raw.start.q_rad {
            None => {
                let mut q = vec![0.0; n];
                q[0] = std::f64::consts::FRAC_PI_4;
                q[1] = std::f64::consts::FRAC_PI_2;
                Ok(q)
            }
            Some(Angles(q)) if q.len() == n => Ok(q.clone()),
            Some(Angles(q)) => Err(self.err(
                "start.q_rad",
                format!(
                    "has {} angles; the arm has {n} links, so it needs {n} [q1, …, q{n}] (rad)",
                    q.len()
                ),
            )),
        }
    }

    /// `n` tables `[[robot.links]]`: from [`MIN_LINKS`] to [`MAX_LINKS`].
    pub(super) fn link_count(&self, n: usize) -> Result<usize, ScenarioError> {
        if (MIN_LINKS..=MAX_LINKS).contains(&n) {
            Ok(n)
        } else {
            Err(self.err(
                "robot.links",
                format!(
                    "must be an array of {MIN_LINKS} to {MAX_LINKS} tables `[[robot.links]]`, \
                     got {n}"
                ),
            ))
        }
    }
}

/// What the two-link [`Scenario`](super::Scenario) reader says of an arm of more than
/// two links: such a file is a [`ChainRun`](super::ChainRun) (`trajred run` reads it
/// so).
pub const N_LINK_RUNS: &str =
    "an arm of 3 to 6 links is read as an n-link run (ChainRun), not as a two-link scenario";

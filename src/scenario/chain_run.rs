//! A scenario file with 3 to 6 links read for `trajred run`: the arm
//! ([`ChainScenario`]), the horizon, the target and via points, the feedback gains, the joint task of
//! the null space (`[controller] joint_task`, `posture_q_rad`, `joint_task_kp_per_s2`,
//! `joint_task_kd_per_s`), the model error, the outcome tolerances and the engine's
//! substeps.
//!
//! Static obstacles are read as for two links. What the n-link pipeline does not do yet
//! is refused in one line naming the key, "… need n = 2 in this release" (exit status
//! 2), never silently ignored: sensor noise and torque disturbance, and learning across trials.
//! Moving obstacles are read with the two-link keys (the `chain_moving` module); the
//! n-link plan is made once, before motion, so `[controller] online = "replan"` is
//! refused.
//! The per-link limits (`torque_limit_nm`, `joint_limits_rad`, `velocity_limit_radps`)
//! and `stretch` act as for two links (the run layer's `chain_limits`); a start or a
//! `posture_q_rad` outside a joint's stops is refused.
//! The `safety_*` keys set the n-link safety filter on joint torques
//! ([`crate::control::safety::ChainSafetyFilter`]) as they set the two-link one. Keys
//! that only steer the two-link planner (`objective`, `cost`, `paper_sigma_m`, the
//! learning schedule) are read and checked and have no effect; `margin_m` is the
//! clearance the plan's predicted arm must keep.

use super::chain::ChainScenario;
use super::raw::{self, Angles, Num, RawController, RawScenario};
use super::validate::Cx;
use super::{ScenarioError, Via};
use crate::control::chain::{JointTask, JointTaskSettings};
use crate::control::controller::ControllerSettings;
use crate::geometry::motion::{ObstacleMotion, Prediction};
use crate::geometry::obstacle::Obstacle;
use crate::model::chain::{Chain, JointVector};
use nalgebra::{Point2, Vector2};

/// The built-in n-link scenarios, compiled into the binary: `(name, TOML text)`. Kept
/// apart from [`super::BUILT_IN`] (the two-link set that the built-in run, sweeps and
/// fuzz use), so that those keep their outputs.
pub const CHAIN_BUILT_IN: [(&str, &str); 2] = [
    ("three_link", include_str!("../../assets/three_link.toml")),
    ("elbow", include_str!("../../assets/elbow.toml")),
];

/// The words of a refusal: what the n-link pipeline does not do yet.
pub const NEEDS_TWO_LINKS: &str = "need n = 2 in this release";

/// A validated n-link (3 to 6 links) scenario for a run.
#[derive(Clone, Debug, PartialEq)]
pub struct ChainRun {
    /// The arm, its start and its per-joint limits.
    pub arm: ChainScenario,
    /// One line on what the scenario shows.
    pub description: String,
    /// Duration `T`, in s.
    pub duration: f64,
    /// Number of samples `N = T/h`.
    pub samples: usize,
    /// Target end-effector position, reached at rest at `T`, in m.
    pub target: Point2<f64>,
    /// The via points of the task, sorted by time (`[[via]]`, as for two links).
    pub vias: Vec<Via>,
    /// The obstacles at their reference poses, in world coordinates.
    pub obstacles: Vec<Obstacle>,
    /// Each obstacle's motion (one per obstacle; all static in a static scene).
    pub motions: Vec<ObstacleMotion>,
    /// `[controller] obstacle_prediction`: what the filter assumes of a moving
    /// obstacle's acceleration (the plan is made against the known paths).
    pub obstacle_prediction: Prediction,
    /// Clearance margin, in m (`[controller] margin_m`): the plan's predicted arm must
    /// clear every obstacle by it.
    pub margin: f64,
    /// Controller gains and the safety filter's settings (`K_p`, `K_d` and `safety`
    /// act; see the module documentation).
    pub controller: ControllerSettings,
    /// The null-space joint task.
    pub joint_task: JointTaskSettings,
    /// Scale of the controller's estimated masses (1 = exact).
    pub mass_scale: f64,
    /// Scale of the controller's estimated inertias (1 = exact).
    pub inertia_scale: f64,
    /// Final position error within which the target counts as reached, in m.
    pub position_tolerance: f64,
    /// Final speed below which the arm counts as at rest, in m/s.
    pub speed_tolerance: f64,
    /// Hold after `T` before judging, in s.
    pub hold: f64,
    /// Number of hold samples.
    pub hold_samples: usize,
    /// Engine substeps per control sample (count).
    pub engine_substeps: usize,
    /// Run over the least duration whose plan keeps the limits when the plan over `T`
    /// breaks a torque or speed limit (`stretch = true`, `--stretch`).
    pub stretch: bool,
}

impl ChainRun {
    /// Parses and validates an n-link scenario (3 to 6 `[[robot.links]]`); `file`
    /// names it in errors. A two-link file is refused (it is a [`super::Scenario`]).
    pub fn from_toml(file: &str, text: &str) -> Result<Self, ScenarioError> {
        let cx = Cx { file };
        let raw = raw::parse(file, text)?;
        Self::read(&cx, &raw).map_err(|e| super::locate::located(e, text))
    }

    /// The built-in n-link scenario called `name`.
    pub fn built_in(name: &str) -> Option<Result<Self, ScenarioError>> {
        CHAIN_BUILT_IN
            .iter()
            .find(|(n, _)| *n == name)
            .map(|(n, text)| Self::from_toml(&format!("{n}.toml"), text))
    }

    /// The controller's estimated chain (the true one with its scales applied).
    pub fn estimate(&self) -> Chain {
        self.arm.chain.scaled(self.mass_scale, self.inertia_scale)
    }

    /// The start end-effector position, in m.
    pub fn start_position(&self) -> Point2<f64> {
        self.arm.chain.tip(&self.arm.start_q)
    }

    fn read(cx: &Cx, raw: &RawScenario) -> Result<Self, ScenarioError> {
        let arm = ChainScenario::read(cx, raw)?;
        let n = arm.chain.n();
        if n == 2 {
            return Err(cx.err(
                "robot.links",
                "has two links: a two-link file is read as a scenario of the two-link arm",
            ));
        }
        cx.refuse_for_chains(raw)?;
        let (duration, dt, samples) = cx.horizon(raw)?;
        let target = cx.chain_target(raw, &arm)?;
        let vias = cx.vias_within(raw, (dt, duration), |p| in_workspace(&arm.chain, p))?;
        let (controller, _, margin, ..) = cx.controller(&raw.controller, dt)?;
        let start = arm.chain.tip(&arm.start_q);
        let (obstacles, motions, _) = cx.obstacles(raw, (start, target))?;
        let obstacle_prediction = cx.chain_motions(raw, &arm, &obstacles, &motions)?;
        let joint_task = cx.joint_task(&raw.controller, &arm.start_q, n)?;
        let joint_task = cx.posture_within_stops(joint_task, &arm)?;
        let e = &raw.estimate;
        let o = &raw.outcome;
        let (hold, hold_samples) = cx.hold(o.hold_s, dt, samples)?;
        Ok(ChainRun {
            description: raw.description.clone().unwrap_or_default(),
            duration,
            samples,
            target,
            vias,
            obstacles,
            motions,
            obstacle_prediction,
            margin,
            controller,
            joint_task,
            mass_scale: cx.positive("estimate.mass_scale", e.mass_scale, 1.0)?,
            inertia_scale: cx.positive("estimate.inertia_scale", e.inertia_scale, 1.0)?,
            position_tolerance: cx.positive(
                "outcome.position_tolerance_m",
                o.position_tolerance_m,
                1e-3,
            )?,
            speed_tolerance: cx.positive(
                "outcome.speed_tolerance_mps",
                o.speed_tolerance_mps,
                1e-2,
            )?,
            hold,
            hold_samples,
            engine_substeps: cx.engine_substeps(raw.engine.substeps_per_sample)?,
            stretch: raw.stretch == Some(true),
            arm,
        })
    }
}

/// `Ok` when `p` lies in the chain's workspace annulus `[max(0, 2 l_max − Σl), Σl]` with
/// [`super::SINGULAR_START_M`] to spare at both edges (where the chain is singular),
/// else the text of the error.
fn in_workspace(chain: &Chain, p: &Point2<f64>) -> Result<(), String> {
    let reach = chain.reach();
    let longest = chain.links().iter().map(|l| l.length).fold(0.0, f64::max);
    let inner = (2.0 * longest - reach).max(0.0);
    let d = (p - chain.base).norm();
    let spare = super::SINGULAR_START_M;
    if d > inner + spare && d < reach - spare {
        return Ok(());
    }
    Err(format!(
        "({}, {}) m is {d:.3} m from the base, outside the arm's workspace ({inner:.3} m \
         to {reach:.3} m, {spare} m inside either edge)",
        p.x, p.y
    ))
}

impl Cx<'_> {
    /// Refuses, in one line naming the key, what an n-link run does not do yet
    /// ([`NEEDS_TWO_LINKS`]).
    fn refuse_for_chains(&self, raw: &RawScenario) -> Result<(), ScenarioError> {
        let refuse =
            |key: &str, what: &str| Err(self.err(key, format!("{what} {NEEDS_TWO_LINKS}")));
        let s = &raw.stress;
        let noisy = [s.q_noise_rad, s.qd_noise_rad_per_s, s.torque_noise_nm]
            .iter()
            .any(|x| x.is_some_and(|Num(v)| v != 0.0));
        if noisy {
            return refuse("stress", "sensor noise and torque disturbance");
        }
        if raw.learning.trials.is_some_and(|t| t.0 != 1) {
            return refuse("learning.trials", "learning across trials");
        }
        Ok(())
    }

    /// The target of an n-link arm: `offset_m` from the start tip or `position_m`, at a
    /// distance from the base within the chain's workspace annulus
    /// `[max(0, 2 l_max − Σl), Σl]` with [`super::SINGULAR_START_M`] to spare at both
    /// edges (where the chain is singular).
    fn chain_target(
        &self,
        raw: &RawScenario,
        arm: &ChainScenario,
    ) -> Result<Point2<f64>, ScenarioError> {
        let t = raw
            .target
            .as_ref()
            .ok_or_else(|| self.err("target", "missing; give `offset_m` or `position_m`"))?;
        let chain = &arm.chain;
        let target = match (t.offset_m, t.position_m) {
            (Some(raw::Pair([x, y])), None) => chain.tip(&arm.start_q) + Vector2::new(x, y),
            (None, Some(raw::Pair([x, y]))) => Point2::new(x, y),
            (None, None) => {
                return Err(self.err("target", "give one of `offset_m` or `position_m`"))
            }
            (Some(_), Some(_)) => {
                return Err(self.err("target", "give `offset_m` or `position_m`, not both"))
            }
        };
        in_workspace(chain, &target).map_err(|e| self.err("target", e))?;
        Ok(target)
    }

    /// `[controller] joint_task` (default `clearance`), `posture_q_rad` (default the
    /// start, `n` angles), `joint_task_kp_per_s2` and `joint_task_kd_per_s` (≥ 0).
    fn joint_task(
        &self,
        t: &RawController,
        start: &JointVector,
        n: usize,
    ) -> Result<JointTaskSettings, ScenarioError> {
        let d = JointTaskSettings::for_start(start);
        let task = match t.joint_task.as_deref() {
            None => d.task,
            Some(w) => JointTask::from_name(w).ok_or_else(|| {
                self.err(
                    "controller.joint_task",
                    format!("\"{w}\" is not a joint task; one of clearance, posture, none"),
                )
            })?,
        };
        let posture = match &t.posture_q_rad {
            None => d.posture,
            Some(Angles(q)) if q.len() == n => Chain::joint_vector(q),
            Some(Angles(q)) => {
                return Err(self.err(
                    "controller.posture_q_rad",
                    format!(
                        "has {} angles; the arm has {n} links, so it needs {n} (rad)",
                        q.len()
                    ),
                ))
            }
        };
        Ok(JointTaskSettings {
            task,
            posture,
            kp: self.non_negative(
                "controller.joint_task_kp_per_s2",
                t.joint_task_kp_per_s2,
                d.kp,
            )?,
            kd: self.non_negative(
                "controller.joint_task_kd_per_s",
                t.joint_task_kd_per_s,
                d.kd,
            )?,
            ..d
        })
    }

    /// Refuses the joint-task keys in a two-link file: a two-link arm has no internal
    /// motion (`N = 0`), so they would mean nothing.
    pub(super) fn no_joint_task(&self, t: &RawController) -> Result<(), ScenarioError> {
        let given = [
            ("joint_task", t.joint_task.is_some()),
            ("posture_q_rad", t.posture_q_rad.is_some()),
            ("joint_task_kp_per_s2", t.joint_task_kp_per_s2.is_some()),
            ("joint_task_kd_per_s", t.joint_task_kd_per_s.is_some()),
        ];
        match given.iter().find(|(_, g)| *g) {
            Some((key, _)) => Err(self.err(
                &format!("controller.{key}"),
                "needs an arm of 3 to 6 links: a two-link arm has no internal motion (J is \
                 square, the null space is empty)",
            )),
            None => Ok(()),
        }
    }
}

//! The online controller (eqs. 27–31) on top of operational space control (eqs. 2–4).
//!
//! At control sample `j` the controller runs `r` learning iterations of the planner
//! (several, or some before motion starts, are allowed because the feed-forward never
//! depends on measurements: ERRATA, eq. 31), then commands
//!
//! ```text
//! ν(j) = ν_T(j) + K_p (x_ff(j) − x(j)) + K_d (ẋ_ff(j) − ẋ(j))        (eqs. 28–31)
//! Γ    = Jᵀ (Λ̂ ν + μ̂ + p̂)                                          (eqs. 3–4)
//! ```
//!
//! with the sign of eq. (29) corrected (ERRATA) and the hat terms from the controller's
//! *estimated* arm model, which is kept apart from the engine's true one. After the last
//! sample `N` it holds the final planned state with feedback only.
//!
//! Between the two lines sits the safety filter ([`crate::control::safety`]): the `ν` that goes
//! into eqs. (3)–(4) is the least change of the learned command that keeps every
//! link–obstacle clearance above the safety distance (barrier condition (B1) there).
//! It leaves the command untouched while the measured arm is farther than the
//! activation distance from every obstacle.

use crate::control::safety::{FilterReport, ObstacleKinematics, SafetyFilter, SafetySettings};
use crate::geometry::motion::{ObstacleState, Prediction};
use crate::model::arm::{Robot, SINGULAR_SIN_Q2};
use crate::model::redundancy::remaining_range_input;
use crate::plan::planner::Planner;
use nalgebra::{Point2, Vector2};

/// Gains and learning schedule of the online controller.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ControllerSettings {
    /// Position gain `K_p`, in 1/s².
    pub kp: f64,
    /// Velocity gain `K_d`, in 1/s.
    pub kd: f64,
    /// Learning iterations `r` per control sample (count).
    pub iterations_per_sample: usize,
    /// Learning iterations allowed before motion starts, stopping early once the plan has
    /// converged (count; 0 for the paper's schedule).
    pub pre_iterations_max: usize,
    /// A plan has converged when no planned position moves by more than this in one
    /// iteration, in m.
    pub convergence: f64,
    /// The safety filter between the learned command and the torque.
    pub safety: SafetySettings,
    /// What the planner does at each sample of the motion among moving obstacles
    /// ([`Online`]).
    pub online: Online,
}

/// What the planner does at each control sample of the motion when obstacles move
/// (scenario key `controller.online`). Static scenes always learn.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Online {
    /// `r` learning iterations per sample ([`ControllerSettings::iterations_per_sample`]).
    #[default]
    Learn,
    /// A converged re-plan every sample: the plan warm-started from the previous
    /// sample's solution, multipliers and curvature pairs, with the obstacles where
    /// they are now observed, iterated until its KKT test holds, at most
    /// [`REPLAN_STEP_ITERATIONS_MAX`] iterations.
    Replan,
}

impl Online {
    /// The name used in scenario files.
    pub fn name(&self) -> &'static str {
        match self {
            Online::Learn => "learn",
            Online::Replan => "replan",
        }
    }
}

/// Most iterations of a re-plan in one control sample ([`Online::Replan`], count): a
/// re-plan that has not converged by then goes on from where it stopped at the next
/// sample, against the next observation.
pub const REPLAN_STEP_ITERATIONS_MAX: usize = 10;

impl Default for ControllerSettings {
    /// The project's defaults: a critically damped feedback pair with a 20 rad/s natural
    /// frequency (`K_d = 2√K_p`), one iteration per sample, a plan iterated to
    /// convergence before motion starts (up to 5000 iterations, 0.1 µm per iteration),
    /// and the safety filter on with [`SafetySettings::default`].
    ///
    /// A stiffer loop (60 rad/s) would end a ±20 % model error within 0.4 mm of the
    /// target at `T` instead of 2.3 mm, but when the feedback pulls the arm into an
    /// obstacle the safety filter then keeps only 1.4 mm of its 2 mm distance (1.9 mm
    /// at 20 rad/s), with 32 N·m torque peaks instead of 8 N·m.
    fn default() -> Self {
        Self {
            kp: 400.0,
            kd: 40.0,
            iterations_per_sample: 1,
            pre_iterations_max: REPLAN_ITERATIONS_MAX,
            convergence: 1e-7,
            safety: SafetySettings::default(),
            online: Online::Learn,
        }
    }
}

impl ControllerSettings {
    /// The paper's schedule (Sec. IV-B): `r = 1`, no iterations before motion, `K = 50`
    /// for both the position and the velocity gain. The safety filter stays on (the
    /// paper has none; it is what keeps the arm clear while the plan is still crossing
    /// an obstacle).
    pub fn paper() -> Self {
        Self {
            kp: 50.0,
            kd: 50.0,
            iterations_per_sample: 1,
            pre_iterations_max: 0,
            convergence: 1e-7,
            safety: SafetySettings::default(),
            online: Online::Learn,
        }
    }
}

/// What the controller commands at one sample.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Command {
    /// Joint torques `Γ`, in N·m.
    pub torque: Vector2<f64>,
    /// Task-space command `ν` given to operational space control (the learned command
    /// after the safety filter), in m/s².
    pub acceleration: Vector2<f64>,
    /// The learned command `ν_cmd` (feed-forward plus feedback) before the filter, in m/s².
    pub learned_acceleration: Vector2<f64>,
    /// What the safety filter did.
    pub filter: FilterReport,
    /// Planned position `x_ff(j)` in use, in m.
    pub planned_position: Point2<f64>,
    /// Planned velocity `ẋ_ff(j)` in use, in m/s.
    pub planned_velocity: Vector2<f64>,
}

/// Learning iterations a new motion in a run's long hold may run before it starts: the
/// larger of this and the schedule's `pre_iterations_max`,
/// so the paper's schedule (none before motion) plans a new motion like the default
/// schedule plans its first.
pub const REPLAN_ITERATIONS_MAX: usize = 5000;

/// Learning iterations per control sample for a new motion's plan while the arm holds
/// still ([`Controller::hold`]): a median 0.11 ms, p99 0.22 ms of a 1 ms sample at
/// N = 600 (`trajred bench`), so 5000 iterations take at most 0.625 s of holding.
pub const REPLAN_ITERATIONS_PER_SAMPLE: usize = 8;

/// Line-search trials per learning iteration during the motion when obstacles move
/// ([`Planner::limit_line_search`]): the problem changes every sample, so an iteration
/// that would need many halvings is better skipped than allowed to take a sample's
/// time. Static scenes keep [`crate::plan::planner::LINE_SEARCH_TRIALS`].
pub const ONLINE_LINE_SEARCH_TRIALS: usize = 3;

/// How close to the plan's next target the feedback steers the measured deviation to
/// zero at the target ([`Controller::step`]), in s: where the least-norm gains
/// (about `6/τ²`, `4/τ`) pass the PD loop's 400 1/s², 40 1/s.
pub const STEER_WINDOW_S: f64 = 0.1;

/// The shortest remaining horizon the steering takes (count of samples): 10 ms, gains
/// of about 60 000 1/s² and 400 1/s, damping 0.8, well inside the 1 ms sample.
pub const STEER_MIN_SAMPLES: usize = 10;

/// The largest deviation from the plan the steering closes, in m: a wider gap is an
/// evasion or a filter's hold, not a lag, and the PD loop keeps it.
pub const STEER_REACH_M: f64 = 0.02;

/// The steering's largest task acceleration when the PD feedback asks less, in m/s²:
/// a gap that asks more this close to the target is left to the PD loop (and the
/// hold) rather than closed by a snap.
pub const STEER_ACCEL_MAX_MPS2: f64 = 30.0;

/// The online point-to-point learning controller.
#[derive(Clone, Debug)]
pub struct Controller {
    planner: Planner,
    estimate: Robot,
    gravity: f64,
    settings: ControllerSettings,
    filter: SafetyFilter,
    /// Control sample `h` over which each torque is held, in s.
    sample_time: f64,
    /// Learning iterations of the planners replaced by [`Controller::replan`].
    earlier_iterations: usize,
}

impl Controller {
    /// A controller driving `planner`'s plan with the estimated arm `estimate` under the
    /// estimated gravity `gravity` (m/s², along −y).
    pub fn new(
        planner: Planner,
        estimate: Robot,
        gravity: f64,
        settings: ControllerSettings,
    ) -> Self {
        let pairs = 2 * planner.cost().clearance().obstacle_count();
        let sample_time = planner.model().sample_time();
        let mut filter = SafetyFilter::new(settings.safety, pairs, sample_time);
        if planner.cost().scene().is_some() {
            filter = filter.with_moving_obstacles(pairs / 2);
        }
        Self {
            sample_time,
            planner,
            estimate,
            gravity,
            settings,
            filter,
            earlier_iterations: 0,
        }
    }

    /// Replaces the plan with a new motion (`planner`, same obstacles, typically
    /// converged while the arm held still, [`Controller::hold`]); sample 0 of the new
    /// plan is the next step, and the schedule goes on with its `r` iterations per
    /// sample.
    pub fn replan(&mut self, planner: Planner) {
        self.earlier_iterations += self.planner.iterations();
        self.planner = planner;
    }

    /// Takes a measurement of the obstacles at `t` (s), the plan's sample 0 being at
    /// `t_plan0` (s): the planner's cost sees them where the prediction puts them
    /// ([`Planner::observe_obstacles`]) and the safety filter takes each one's measured
    /// velocity, predicted acceleration and the bound on what the prediction leaves
    /// out ([`crate::control::safety`], (B6)–(B8)). Does nothing for a static scene.
    /// Allocates nothing.
    pub fn observe(&mut self, t: f64, t_plan0: f64, states: &[ObstacleState]) {
        self.planner.observe_obstacles(t, t_plan0, states);
        let Some(scene) = self.planner.cost().scene() else {
            return;
        };
        let mode = scene.mode();
        for &k in scene.dynamic() {
            let m = scene.measured(k);
            let motion = scene.motion(k);
            let kinematics = if m.present {
                ObstacleKinematics {
                    velocity: m.velocity,
                    acceleration: motion.predicted_acceleration(mode, t),
                    unpredicted: match mode {
                        Prediction::Known => 0.0,
                        _ => motion.motion.peak_acceleration(),
                    },
                }
            } else {
                ObstacleKinematics::default()
            };
            self.filter.set_motion(k, kinematics);
        }
    }

    /// Learning iterations run so far, by every plan this controller followed.
    pub fn iterations(&self) -> usize {
        self.earlier_iterations + self.planner.iterations()
    }

    /// The controller's estimated arm model.
    pub fn estimate(&self) -> &Robot {
        &self.estimate
    }

    /// Learning iterations before motion starts: until converged, at most
    /// `pre_iterations_max`. Returns how many ran.
    pub fn prepare(&mut self) -> usize {
        self.planner
            .converge(self.settings.pre_iterations_max, self.settings.convergence)
    }

    /// The command at control sample `j` (`0..=N`) for the measured joint state.
    /// Runs `r` learning iterations first for `j < N`. Allocates nothing.
    pub fn step(&mut self, j: usize, q: &Vector2<f64>, qd: &Vector2<f64>) -> Command {
        let n = self.planner.model().samples();
        let feed_forward = if j < n {
            let moving = self.planner.cost().scene().is_some();
            if moving {
                self.planner.limit_line_search(ONLINE_LINE_SEARCH_TRIALS);
            }
            if moving && self.settings.online == Online::Replan {
                self.replan_sample();
            } else {
                for _ in 0..self.settings.iterations_per_sample {
                    self.planner.iterate();
                }
            }
            self.planner.input(j)
        } else {
            Vector2::zeros()
        };
        let (x_ff, v_ff) = self.planner.state(j.min(n));
        let x = self.estimate.tip(q);
        let v = self.estimate.jacobian(q) * qd;
        let pd = self.settings.kp * (x_ff - x) + self.settings.kd * (v_ff - v);
        let learned = match self.steering(j, x - x_ff, v - v_ff, &pd) {
            Some(u) => feed_forward + u,
            // The PD sum in the old order: static scenes keep their bytes.
            None => feed_forward + self.settings.kp * (x_ff - x) + self.settings.kd * (v_ff - v),
        };
        self.command(q, qd, learned, x_ff, v_ff)
    }

    /// One sample's re-plan ([`Online::Replan`]): the planner, warm-started where the
    /// last sample left it and with the obstacles as last observed
    /// ([`Controller::observe`]), iterated until it converges, at most
    /// [`REPLAN_STEP_ITERATIONS_MAX`] times. Returns the iterations run. Allocates
    /// nothing.
    pub fn replan_sample(&mut self) -> usize {
        self.planner
            .converge(REPLAN_STEP_ITERATIONS_MAX, self.settings.convergence)
    }

    /// In a moving scene, within [`STEER_WINDOW_S`] of the plan's next target (a via
    /// point's sample or `N`): the feedback that takes the measured deviation from the
    /// plan (`dx` m, `dv` m/s) to zero *at* that target, the least-norm input over the
    /// remaining samples (eq. 21 restricted to them,
    /// [`crate::model::redundancy::remaining_range_input`], at least
    /// [`STEER_MIN_SAMPLES`] ahead), in place of the PD feedback `pd` (m/s²). The plan
    /// meets its targets by construction (`ΦGΞ = 0`), but a plan re-learned under the
    /// arm or a filter's push leaves the arm off it, and the PD loop (20 rad/s) closes
    /// only about half of a gap in the 90 ms before a via. `None` elsewhere (static
    /// scenes keep the PD loop), for a gap wider than [`STEER_REACH_M`], and when it
    /// would ask more than the larger of `|pd|` and [`STEER_ACCEL_MAX_MPS2`].
    fn steering(
        &self,
        j: usize,
        dx: Vector2<f64>,
        dv: Vector2<f64>,
        pd: &Vector2<f64>,
    ) -> Option<Vector2<f64>> {
        self.planner.cost().scene()?;
        if dx.norm() > STEER_REACH_M {
            return None;
        }
        let h = self.sample_time;
        let w = *self.planner.target_samples().iter().find(|&&w| w > j)?;
        if (w - j) as f64 * h > STEER_WINDOW_S + 0.5 * h {
            return None;
        }
        let k = (w - j).max(STEER_MIN_SAMPLES);
        let axis = |a: usize| remaining_range_input(h, k, dx[a], dv[a]);
        let u = Vector2::new(axis(0)?, axis(1)?);
        (u.norm() <= STEER_ACCEL_MAX_MPS2.max(pd.norm())).then_some(u)
    }

    /// The command that holds the arm still at `x_hold` (m): feedback alone,
    /// `ν = K_p (x_hold − x) − K_d ẋ`, through the safety filter and operational space
    /// control, while a new motion is planned. Runs no learning iteration. Allocates
    /// nothing.
    pub fn hold(&mut self, x_hold: &Point2<f64>, q: &Vector2<f64>, qd: &Vector2<f64>) -> Command {
        let x = self.estimate.tip(q);
        let v = self.estimate.jacobian(q) * qd;
        let learned = self.settings.kp * (x_hold - x) - self.settings.kd * v;
        self.command(q, qd, learned, *x_hold, Vector2::zeros())
    }

    /// The learned command `learned` through the filter, and its torque (held over the
    /// sample, eqs. 3–4 at the mid-sample state).
    fn command(
        &mut self,
        q: &Vector2<f64>,
        qd: &Vector2<f64>,
        learned: Vector2<f64>,
        x_ff: Point2<f64>,
        v_ff: Vector2<f64>,
    ) -> Command {
        let (nu, filter) = self
            .filter
            .filter(self.planner.cost().clearance(), q, qd, &learned);
        let torque = self.torque(q, qd, &nu, filter.active);
        Command {
            torque,
            acceleration: nu,
            learned_acceleration: learned,
            filter,
            planned_position: x_ff,
            planned_velocity: v_ff,
        }
    }

    /// The torque (N·m) of the command `ν` (m/s²), `filtered` when the safety filter
    /// changed it. Where the pose is clear of singularities
    /// ([`SINGULAR_SIN_Q2`]) and `q̈ = J⁻¹(ν − J̇q̇)` keeps every joint within the
    /// filter's bound `q̈̄` (`safety_joint_accel_max_radps2`): operational space control
    /// at the mid-sample state (eqs. 2–4), or, for a filtered command, that `q̈` as the
    /// filter models it ([`Controller::joint_space_torque`]). Elsewhere the guarded
    /// `q̈` ([`Robot::guarded_joint_acceleration`]: damped near the singularity, scaled
    /// into the bound) through the joint-space dynamics: no command asks more of a joint
    /// than `q̈̄`, and none is unbounded at a singular pose (issue 18).
    fn torque(
        &self,
        q: &Vector2<f64>,
        qd: &Vector2<f64>,
        nu: &Vector2<f64>,
        filtered: bool,
    ) -> Vector2<f64> {
        let r = &self.estimate;
        let bound = self.settings.safety.joint_accel_max;
        let exact = r
            .jacobian(q)
            .try_inverse()
            .filter(|_| r.singularity_measure(q) >= SINGULAR_SIN_Q2)
            .map(|inv| inv * (nu - r.jacobian_dot_qdot(q, qd)))
            // The filter's own corner of the bound may round a hair above it.
            .filter(|qdd| qdd.amax() <= bound * (1.0 + 1e-9));
        let guarded = || r.guarded_joint_acceleration(q, qd, nu, bound);
        match exact {
            Some(qdd) if filtered => self.joint_space_torque(q, qd, &qdd),
            Some(_) => r
                .operational_space_torque_over_sample(q, qd, nu, self.gravity, self.sample_time)
                .unwrap_or_else(|| self.joint_space_torque(q, qd, &guarded())),
            None => self.joint_space_torque(q, qd, &guarded()),
        }
    }

    /// The torque (N·m) of the joint accelerations `q̈` (rad/s²), held over the
    /// sample: `Γ = M q̈ + b + g` at the predicted mid-sample state (eq. 1). For the
    /// filter's command this is `q̈` as the filter models it: near a singularity
    /// operational space control at the mid-sample pose gives other joint accelerations
    /// than those the filter's barrier was written for.
    fn joint_space_torque(
        &self,
        q: &Vector2<f64>,
        qd: &Vector2<f64>,
        qdd: &Vector2<f64>,
    ) -> Vector2<f64> {
        let r = &self.estimate;
        let h = self.sample_time;
        let q_mid = q + 0.5 * h * qd + 0.125 * h * h * qdd;
        let qd_mid = qd + 0.5 * h * qdd;
        r.mass_matrix(&q_mid) * qdd + r.bias(&q_mid, &qd_mid) + r.gravity(&q_mid, self.gravity)
    }

    /// The planner behind the controller.
    pub fn planner(&self) -> &Planner {
        &self.planner
    }

    /// The planner behind the controller, to correct its plan between trials
    /// ([`Planner::correct_range`]).
    pub fn planner_mut(&mut self) -> &mut Planner {
        &mut self.planner
    }

    /// The settings in use.
    pub fn settings(&self) -> &ControllerSettings {
        &self.settings
    }

    /// The safety filter, with the constraints of the last step.
    pub fn safety_filter(&self) -> &SafetyFilter {
        &self.filter
    }
}

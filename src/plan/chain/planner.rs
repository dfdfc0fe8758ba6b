//! The n-link planner ([`ChainPlanner`]): trajectory redundancy (eqs. 21–27) with the
//! whole-arm clearance of the *predicted* arm ([`InternalMotion`]) as its secondary
//! cost, so that the end effector's plan takes every link around static obstacles.
//!
//! The input is `ν = ν_R* + ν_N` (eq. 26), `ν_N` in the null space of `ΦG` (eq. 23),
//! so every plan meets the target at rest at `T`. For a plan `z = Gν + Hz(0)` (eq. 27)
//! the predicted configurations `q(j)` follow from [`InternalMotion`],
//! `q(j+1) = q(j) + h f(q(j), ẋ(j))`, `f = J̄ẋ + N a/d_N`, and the cost is
//!
//! ```text
//! J₂ = Σ_{j=0..N} [ Σ_{links i, obstacles k} ½ (δ' − d_ik(q(j)))₊²  +  ½ (σ_a − σ_min(J(q(j))))₊² ]
//! ```
//!
//! with `δ' = δ + s` the margin and the spare ([`ChainPlanSettings::spare`]), `d_ik`
//! parry's exact signed distance of link capsule `i` to obstacle `k`
//! ([`ChainClearance`]; `∂d/∂q = −J_pᵀn`, `J_p` the Jacobian of the link's witness
//! point and `n` the normal towards the obstacle), and `σ_a` ([`SINGULAR_MARGIN_M`])
//! the distance from a kinematic singularity the predicted arm keeps (its gradient in
//! `q` by forward differences).
//!
//! **The gradient** is that of the prediction itself: the adjoint of its Euler steps
//! ([`ChainPlanner`]'s `gradient`), `λ(j) = ∂φ/∂q(j) + (I + h ∂f/∂q)ᵀ λ(j+1)` and
//! `∂J₂/∂ẋ(j) = h J̄ᵀ λ(j+1)`, pulled back to `ν_N` by `ΞGᵀ` (eq. 24). Its one
//! approximation is `∂f/∂q` by forward differences of `f` ([`DIFFERENCE_STEP_RAD`]).
//! (The cheaper first-order map `δq(j) = J̄ δx(j)`, the issue's `J⁺` map, was tried
//! first: it leaves out that `q(j)` integrates the whole velocity history, the
//! prediction being path dependent in the null space, and on `elbow` with the `none`
//! task it gave no descent direction at all; the adjoint clears it in 4 evaluations.)
//!
//! **The descent.** Each iteration steps `ν_N` along the projected negative gradient
//! `−ΞGᵀPᵀ∇ₓJ₂` (eq. 24), scaled so that no planned position moves by more than a
//! trust radius `r` (starting at `δ'`, ×2 after a step that lowers `J₂` and up to
//! [`MAX_RADIUS_M`], ×½ and the step retried after one that does not, the search
//! ending below [`MIN_RADIUS_M`]). It ends when `J₂ = 0` (every link at every sample
//! clears every obstacle by `δ'`) or when the evaluations allowed
//! ([`ChainPlanSettings::evaluations`], counted, never timed) run out; the plan is
//! clear when its predicted arm keeps `δ` at every sample. A search that ends without
//! a clear plan is not a proof that there is none: "no route found within budget".

use super::plan::ChainPlan;
use super::prediction::{InternalMotion, TaskInverse};
use super::stops::{stop_penalty, Stops};
use crate::geometry::chain::ChainClearance;
use crate::model::chain::{JointMatrix, JointVector};
use crate::model::lifted::LiftedModel;
use crate::model::redundancy::Decomposition;
use crate::model::task::Task;
use crate::plan::lbfgs::{dot, Lbfgs};
use crate::plan::planner::PlanError;
use nalgebra::Vector2;

/// The step of the forward differences of the prediction's joint velocity in `q`, in
/// rad.
pub const DIFFERENCE_STEP_RAD: f64 = 1e-7;

/// The plan's predicted arm is kept this far from a kinematic singularity, in m of
/// `σ_min(J)`: `J₂` adds `½ (σ_a − σ_min(J(q(j))))₊²` at every sample (the singular
/// direction's tip speed per joint speed, as the two-link `|sin q2|` bound).
pub const SINGULAR_MARGIN_M: f64 = 0.05;

/// A plan counts as clear only if its predicted arm keeps `σ_min(J)` at least this
/// (m), or as much as the least-norm plan's, when that is less.
pub const SINGULAR_FLOOR_M: f64 = 0.02;

/// Curvature pairs the L-BFGS memory keeps (count).
pub const LBFGS_MEMORY: usize = 8;

/// The largest trust radius of a descent step (m of planned tip position).
pub const MAX_RADIUS_M: f64 = 0.2;

/// The descent ends when its trust radius falls below this (m).
pub const MIN_RADIUS_M: f64 = 1e-5;

/// What the n-link planner aims for and may spend.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ChainPlanSettings {
    /// The clearance `δ` the predicted arm must keep at every sample, in m
    /// (`[controller] margin_m`).
    pub margin: f64,
    /// Planned beyond the margin, in m (default 5 mm): `J₂` is zero once the predicted
    /// arm clears `δ + s`, so the run's tracking error and the prediction's own error
    /// have room before the margin.
    pub spare: f64,
    /// The most evaluations of the predicted arm's cost (count, default 300), each one
    /// pass over the horizon.
    pub evaluations: usize,
}

impl ChainPlanSettings {
    /// The defaults for the margin `margin` (m).
    pub fn for_margin(margin: f64) -> Self {
        ChainPlanSettings {
            margin,
            spare: 0.005,
            evaluations: 300,
        }
    }
}

/// What a search gave.
#[derive(Clone, Debug, PartialEq)]
pub struct PlanSearch {
    /// The last plan accepted (the least-norm one when no step lowered the cost).
    pub plan: ChainPlan,
    /// The smallest whole-arm clearance of its predicted arm over `j = 0..=N` within
    /// `δ + s`, in m (`+∞` when every pair clears `δ + s`).
    pub min_clearance: f64,
    /// The smallest singular value of `J` along its predicted arm, in m.
    pub min_singular_value: f64,
    /// Its cost `J₂`, in m².
    pub cost: f64,
    /// Evaluations spent (count).
    pub evaluations: usize,
    /// Steps accepted (count).
    pub steps: usize,
    /// The predicted arm keeps the margin at every sample.
    pub clear: bool,
}

/// The cost of one plan's predicted arm.
#[derive(Clone, Copy, Debug)]
struct Evaluation {
    cost: f64,
    min_clearance: f64,
    min_singular_value: f64,
}

/// The planner's problem and working memory (allocated once, in [`ChainPlanner::new`]).
#[derive(Debug)]
pub struct ChainPlanner<'a> {
    motion: InternalMotion<'a>,
    obstacles: &'a ChainClearance,
    settings: ChainPlanSettings,
    model: LiftedModel,
    decomposition: Decomposition,
    z0: [f64; 4],
    q0: JointVector,
    nu_r: Vec<f64>,
    nu_n: Vec<f64>,
    trial: Vec<f64>,
    nu: Vec<f64>,
    z: Vec<f64>,
    dz: Vec<f64>,
    grad_z: Vec<f64>,
    grad_nu: Vec<f64>,
    grad_old: Vec<f64>,
    dir: Vec<f64>,
    qs: Vec<JointVector>,
    vs: Vec<JointVector>,
    accs: Vec<JointVector>,
    us: Vec<JointVector>,
    cost_q: Vec<JointVector>,
    inverses: Vec<TaskInverse>,
    projectors: Vec<JointMatrix>,
    stops: Stops,
}

impl<'a> ChainPlanner<'a> {
    /// A planner for `task` from the start `z0 = [x; ẋ]` (m, m/s) and the start pose
    /// `q0` (rad) of the arm whose internal motion is `motion`, clear of `obstacles`.
    /// Errors: a task that does not fit the (planar) model, or a singular Gram matrix.
    pub fn new(
        motion: InternalMotion<'a>,
        obstacles: &'a ChainClearance,
        settings: ChainPlanSettings,
        (model, task): (LiftedModel, &Task),
        (z0, q0): ([f64; 4], JointVector),
    ) -> Result<Self, PlanError> {
        if model.axes() != 2 || task.axes() != 2 || task.samples() != model.samples() {
            return Err(PlanError::Mismatch);
        }
        let mut decomposition = Decomposition::new(model, task).ok_or(PlanError::Singular)?;
        let nu_r = decomposition.tracking_input(task, &z0);
        let (n_in, n_out, n) = (model.input_len(), model.output_len(), model.samples());
        Ok(ChainPlanner {
            motion,
            obstacles,
            settings,
            model,
            decomposition,
            z0,
            q0,
            nu_r,
            nu_n: vec![0.0; n_in],
            trial: vec![0.0; n_in],
            nu: vec![0.0; n_in],
            z: vec![0.0; n_out],
            dz: vec![0.0; n_out],
            grad_z: vec![0.0; n_out],
            grad_nu: vec![0.0; n_in],
            grad_old: vec![0.0; n_in],
            dir: vec![0.0; n_in],
            qs: Vec::with_capacity(n + 1),
            vs: Vec::with_capacity(n + 1),
            accs: Vec::with_capacity(n + 1),
            us: Vec::with_capacity(n + 1),
            cost_q: Vec::with_capacity(n + 1),
            inverses: Vec::with_capacity(n + 1),
            projectors: Vec::with_capacity(n + 1),
            stops: [None; crate::model::chain::MAX_LINKS],
        })
    }

    /// The same planner keeping the predicted arm inside the joint stops `stops`
    /// (per joint `[lo, hi]` in rad, `None`: none): `J₂` adds the penalty of
    /// [`super::stops::stop_penalty`] at every sample (zero once each angle is
    /// [`super::stops::STOP_AIM_RAD`] inside).
    pub fn with_stops(mut self, stops: &[Option<[f64; 2]>]) -> Self {
        for (slot, s) in self.stops.iter_mut().zip(stops) {
            *slot = *s;
        }
        self
    }

    /// The planner started from the reference input `nu_ref` (m/s², the layout of
    /// `ν`; a route's, [`super::ChainRoute::reference_input`]) rather than from the
    /// least-norm plan: its first `ν_N` is `nu_ref − ν_R*` projected onto the inputs
    /// that keep the targets (eq. 23), so the search starts at the plan nearest the
    /// reference that meets them. An input of the wrong length is ignored.
    pub fn seeded(mut self, nu_ref: &[f64]) -> Self {
        if nu_ref.len() == self.trial.len() {
            for ((t, r), x) in self.trial.iter_mut().zip(&self.nu_r).zip(nu_ref) {
                *t = x - r;
            }
            self.decomposition.project(&mut self.trial);
        }
        self
    }

    /// Searches for a plan whose predicted arm clears every obstacle (module doc).
    pub fn search(mut self) -> PlanSearch {
        let budget = self.settings.evaluations.max(1);
        let mut best = self.evaluate_trial();
        let floor = SINGULAR_FLOOR_M.min(best.min_singular_value);
        let (mut evaluations, mut steps) = (1, 0);
        self.nu_n.copy_from_slice(&self.trial);
        self.gradient();
        let mut memory = Lbfgs::new(self.nu_n.len(), LBFGS_MEMORY, 1.0);
        let mut curved = false;
        let mut radius = self.settings.margin + self.settings.spare;
        while best.cost > 0.0 && evaluations < budget && radius >= MIN_RADIUS_M {
            memory.direction(&self.grad_nu, &mut self.dir);
            if dot(&self.dir, &self.grad_nu) >= 0.0 {
                // Not a descent direction for the model: start the memory afresh.
                memory.reset();
                curved = false;
                memory.direction(&self.grad_nu, &mut self.dir);
            }
            let Some(peak) = self.direction_peak() else {
                break;
            };
            let t = if curved {
                1.0_f64.min(radius / peak)
            } else {
                radius / peak
            };
            for ((x, n), d) in self.trial.iter_mut().zip(&self.nu_n).zip(&self.dir) {
                *x = n + t * d;
            }
            let e = self.evaluate_trial();
            evaluations += 1;
            if e.cost < best.cost {
                best = e;
                steps += 1;
                self.nu_n.copy_from_slice(&self.trial);
                self.grad_old.copy_from_slice(&self.grad_nu);
                self.gradient();
                memory.push(t, &self.dir, &self.grad_nu, &self.grad_old);
                curved = true;
                radius = (2.0 * radius).min(MAX_RADIUS_M);
            } else {
                radius = 0.5 * radius.min(t * peak);
            }
        }
        let nu: Vec<f64> = self
            .nu_r
            .iter()
            .zip(&self.nu_n)
            .map(|(r, n)| r + n)
            .collect();
        PlanSearch {
            plan: ChainPlan::from_input(self.model, nu, self.z0),
            min_clearance: best.min_clearance,
            cost: best.cost,
            evaluations,
            steps,
            clear: best.min_clearance >= self.settings.margin && best.min_singular_value >= floor,
            min_singular_value: best.min_singular_value,
        }
    }

    /// The largest planned-position change (m per unit step) of the direction `dir`,
    /// or `None` when it moves nothing.
    fn direction_peak(&mut self) -> Option<f64> {
        self.model.forward(&self.dir, &[0.0; 4], &mut self.dz);
        let peak = self
            .dz
            .chunks_exact(4)
            .map(|s| s[0].abs().max(s[1].abs()))
            .fold(0.0, f64::max);
        (peak > 0.0 && peak.is_finite()).then_some(peak)
    }

    /// The cost of the trial input `ν_R* + trial`: its plan, the predicted arm, `J₂`
    /// and (in `cost_q`) `∂φ/∂q(j)` at every sample. A plan whose prediction meets a
    /// singular pose costs `+∞`.
    fn evaluate_trial(&mut self) -> Evaluation {
        for ((nu, r), n) in self.nu.iter_mut().zip(&self.nu_r).zip(&self.trial) {
            *nu = r + n;
        }
        self.model.forward(&self.nu, &self.z0, &mut self.z);
        if !self.predict() {
            return Evaluation {
                cost: f64::INFINITY,
                min_clearance: f64::NEG_INFINITY,
                min_singular_value: 0.0,
            };
        }
        let within = self.settings.margin + self.settings.spare;
        let obstacles = self.obstacles;
        let (mut cost, mut least, mut least_sv) = (0.0, f64::INFINITY, f64::INFINITY);
        self.cost_q.clear();
        let chain = self.motion.chain;
        for (j, q) in self.qs.iter().enumerate() {
            let t = j as f64 * self.motion.sample_time;
            let sv = chain.smallest_singular_value(q);
            least_sv = least_sv.min(sv);
            let mut grad_q = JointVector::zeros();
            let gap = SINGULAR_MARGIN_M - sv;
            if gap > 0.0 {
                cost += 0.5 * gap * gap;
                for k in 0..chain.n() {
                    let mut qk = *q;
                    qk[k] += DIFFERENCE_STEP_RAD;
                    let dsv = (chain.smallest_singular_value(&qk) - sv) / DIFFERENCE_STEP_RAD;
                    grad_q[k] -= gap * dsv;
                }
            }
            cost += stop_penalty(&self.stops, q, &mut grad_q);
            obstacles.for_each_pair_within_at(q, t, within, |p| {
                least = least.min(p.distance);
                let gap = within - p.distance;
                if gap > 0.0 {
                    cost += 0.5 * gap * gap;
                    grad_q -= gap * obstacles.gradient(p, q);
                }
            });
            self.cost_q.push(grad_q);
        }
        Evaluation {
            cost,
            min_clearance: least,
            min_singular_value: least_sv,
        }
    }

    /// `grad_nu = ΞGᵀ ∂J₂/∂z` (eq. 24) of the plan last evaluated: the adjoint of the
    /// prediction's steps ([`InternalMotion`]: `q' = q + h q̇`, `u = q̇ + h A(q, q̇)`,
    /// `q̇' = G(q', u, ẋ') = J̄(q')ẋ' + N(q')u`), co-states `λ_q`, `λ_v`:
    ///
    /// ```text
    /// μ_u = N(q')ᵀ λ_v',   μ_q = λ_q' + G_qᵀ λ_v',   ∂J₂/∂ẋ' = J̄(q')ᵀ λ_v',
    /// λ_q = ∂φ/∂q + μ_q + h A_qᵀ μ_u,   λ_v = h μ_q + μ_u + h A_vᵀ μ_u,
    /// ```
    ///
    /// with `G_q = ∂G/∂q'`, `A_q`, `A_v` by forward differences
    /// ([`DIFFERENCE_STEP_RAD`]); the gradient lands on the planned velocities.
    fn gradient(&mut self) {
        let n = self.model.samples();
        let h = self.motion.sample_time;
        let links = self.motion.chain.n();
        self.grad_z.iter_mut().for_each(|g| *g = 0.0);
        let (mut lq, mut lv) = (self.cost_q[n], JointVector::zeros());
        for j in (0..n).rev() {
            self.motion.at_time(j as f64 * h);
            let next = j + 1;
            let g: Vector2<f64> = self.inverses[next].transpose() * lv;
            self.grad_z[j * 4 + 2] = g.x;
            self.grad_z[j * 4 + 3] = g.y;
            let mu_u = self.projectors[next].transpose() * lv;
            let mut mu_q = lq;
            if lv.iter().any(|x| *x != 0.0) {
                let (q1, v1, u) = (self.qs[next], self.vs[next], self.us[next]);
                let xd = self.velocity_at(next);
                for k in 0..links {
                    let mut qk = q1;
                    qk[k] += DIFFERENCE_STEP_RAD;
                    if let Some((vk, _, _)) = self.motion.velocity(&qk, &xd, &u) {
                        mu_q[k] += ((vk - v1) / DIFFERENCE_STEP_RAD).dot(&lv);
                    }
                }
            }
            let mut back = self.cost_q[j] + mu_q;
            let mut lv_new = h * mu_q + mu_u;
            if mu_u.iter().any(|x| *x != 0.0) {
                let (q, v, acc) = (self.qs[j], self.vs[j], self.accs[j]);
                for k in 0..links {
                    let (mut qk, mut vk) = (q, v);
                    qk[k] += DIFFERENCE_STEP_RAD;
                    vk[k] += DIFFERENCE_STEP_RAD;
                    let da = (self.motion.acceleration(&qk, &v) - acc) / DIFFERENCE_STEP_RAD;
                    back[k] += h * da.dot(&mu_u);
                    let dv = (self.motion.acceleration(&q, &vk) - acc) / DIFFERENCE_STEP_RAD;
                    lv_new[k] += h * dv.dot(&mu_u);
                }
            }
            lv = lv_new;
            lq = back;
        }
        self.decomposition
            .projected_adjoint(&self.grad_z, &mut self.grad_nu);
    }

    /// The planned end-effector velocity at sample `j` (m/s): `ẋ(0)` of the start,
    /// zero from `N` on (the plan is at rest there).
    fn velocity_at(&self, j: usize) -> Vector2<f64> {
        if j == 0 {
            Vector2::new(self.z0[2], self.z0[3])
        } else if j < self.model.samples() {
            Vector2::new(self.z[(j - 1) * 4 + 2], self.z[(j - 1) * 4 + 3])
        } else {
            Vector2::zeros()
        }
    }

    /// The predicted arm along the current plan `z` ([`InternalMotion`]): per sample
    /// its pose, joint velocity, acceleration `A`, carried velocity and `J̄`, `N` there; `false` at
    /// a singular pose.
    fn predict(&mut self) -> bool {
        let n = self.model.samples();
        let h = self.motion.sample_time;
        for v in [&mut self.qs, &mut self.vs, &mut self.accs, &mut self.us] {
            v.clear();
        }
        self.inverses.clear();
        self.projectors.clear();
        let (mut q, mut v, mut u) = (self.q0, JointVector::zeros(), JointVector::zeros());
        for j in 0..=n {
            self.motion.at_time(j as f64 * h);
            if j > 0 {
                u = self.motion.carried(&v, &self.accs[j - 1]);
                q += h * v;
            }
            let Some((next, inverse, projector)) =
                self.motion.velocity(&q, &self.velocity_at(j), &u)
            else {
                return false;
            };
            if j > 0 {
                v = next;
            }
            self.qs.push(q);
            self.vs.push(v);
            self.accs.push(self.motion.acceleration(&q, &v));
            self.us.push(u);
            self.inverses.push(inverse);
            self.projectors.push(projector);
        }
        true
    }
}

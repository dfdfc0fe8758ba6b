//! The secondary task `J₂` on the planned trajectory (the design's replacement for
//! eq. 32), and the paper's potential for comparison.
//!
//! Both costs are sums over the planned samples `j = 1..N` of a term of the planned
//! end-effector position `x(j)` (the position rows of `z_ff`, eq. 27), so their gradient
//! with respect to the planned positions is computed sample by sample and pulled back
//! to the input by `Gᵀ` (see [`crate::plan::planner`]).
//!
//! **Whole arm** (`cost = "whole_arm"`, the default): `x(j)` maps to the arm's pose by
//! closed-form inverse kinematics on the start's elbow branch (the elbow point, without
//! angles: [`ArmPoints::from_tip`]), and every link–obstacle pair whose exact signed
//! clearance `d` is below the margin `δ` adds
//!
//! ```text
//! φ(d) = ½ (δ − d)²,   ∇ₓφ = −(δ − d) J⁻ᵀ ∂d/∂q,   ∂d/∂q = −nᵀ J_p(q)
//! ```
//!
//! (witness point and normal from parry, see [`crate::geometry::clearance`]). The cost is zero,
//! and the plan left alone, once every sample clears every obstacle by `δ`. Pairs whose
//! bounding-disc bound already clears `δ` are culled before parry's exact query, so a
//! sample far from every obstacle costs a few multiplications per obstacle: the cost of
//! one evaluation grows as `N · (number of obstacles)`, plus one exact query per pair
//! within reach.
//!
//! **Constraints** ([`ObstacleCost::augmented`], for the effort objective): the same
//! exact clearances as constraints `c(j, i) = min_k d_ik − δ ≥ 0`, one per sample and
//! link, each entering the augmented Lagrangian through `ψ(c, λ)`
//! ([`augmented_term`]); `∂ψ/∂x = ∂ψ/∂c · J⁻ᵀ ∂d/∂q` as above. A pair is queried when
//! within `δ + λ/ρ`, where `ψ` is not flat.
//!
//! **Paper** (`cost = "paper"`): eq. (32) is garbled in print. It is read here, as
//! ERRATA describes it, as a bounded, flat-topped bump around each obstacle's centre `μ`
//! acting on the end-effector only:
//!
//! ```text
//! φ(r) = 1/(σ√(2π)) · exp(−½ (r/ρ)¹⁰),   r = ‖x(j) − μ‖,   ρ = R + σ,
//! ```
//!
//! with `R` the obstacle's bounding radius and `σ = 2 cm` the width of its edge. The
//! printed `1/r` factor is dropped (it is singular at the centre).

use crate::geometry::clearance::{ArmClearance, ArmPoints};
use crate::geometry::motion::{MovingScene, ObstacleState};
use crate::geometry::obstacle::Obstacle;
use crate::model::arm::{ElbowBranch, Robot};
use crate::plan::regime::Regime;
use nalgebra::{Point2, Vector2};
use regime_memo::{MemoPass, RegimeMemo};

mod regime_memo;

/// A regime constraint's value (m) and its gradients in the tip position (m/m), the
/// tip velocity (s) and the input (s²) ([`ObstacleCost::regime_gradient`]).
pub type RegimeGradient = (f64, Vector2<f64>, Vector2<f64>, Vector2<f64>);

/// What [`ObstacleCost::augmented`] reads and writes for the regime constraints
/// ([`crate::plan::regime`]): `per_sample` entries per planned sample `j = 0..N`
/// (entry `k·j + b` for bound `b`).
pub struct RegimeSlots<'a> {
    /// Their multipliers, in m/s³.
    pub lambda: &'a [f64],
    /// Their values (out), in m (`+∞` where flat: undefined, or holding with room
    /// without a multiplier, [`Regime::values`]).
    pub c: &'a mut [f64],
    /// The plan's input `ν` (layout of the lifted model), in m/s².
    pub nu: &'a [f64],
    /// The plan's start `[x; ẋ]`, in m and m/s.
    pub z0: [f64; 4],
    /// The terms' gradient in `ν` (out; layout of `nu`), before the projection `Ξ`.
    pub grad_nu: &'a mut [f64],
}

/// Which obstacle cost the planner minimises.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum CostKind {
    /// Exact whole-arm clearance below a margin, quadratic penalty (default).
    WholeArm,
    /// The paper's super-Gaussian potential on the end-effector (eq. 32, read as above).
    Paper,
}

impl CostKind {
    /// The name used in scenario files.
    pub fn name(&self) -> &'static str {
        match self {
            CostKind::WholeArm => "whole_arm",
            CostKind::Paper => "paper",
        }
    }
}

/// What the planner optimises (scenario key `controller.objective`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Objective {
    /// Learn until the plan clears every obstacle by the margin (the cost [`CostKind`]
    /// reaches zero), then leave it alone: the first safe plan.
    Clear,
    /// The least effort `h·Σ|ν|²` subject to whole-arm clearance ≥ margin at every
    /// planned sample (see [`crate::plan::planner`] for the augmented Lagrangian).
    Effort,
}

impl Objective {
    /// The name used in scenario files.
    pub fn name(&self) -> &'static str {
        match self {
            Objective::Clear => "clear",
            Objective::Effort => "effort",
        }
    }
}

/// `ψ_ρ(c, λ)` of the augmented Lagrangian for one constraint `c ≥ 0` (Rockafellar's
/// form) and its derivative `∂ψ/∂c = −max(0, λ − ρc)`:
///
/// ```text
/// ψ = −λc + ρc²/2   if ρc < λ,     ψ = −λ²/(2ρ)   otherwise.
/// ```
#[inline]
pub fn augmented_term(c: f64, lambda: f64, rho: f64) -> (f64, f64) {
    if rho * c < lambda {
        (-lambda * c + 0.5 * rho * c * c, rho * c - lambda)
    } else {
        (-0.5 * lambda * lambda / rho, 0.0)
    }
}

/// The obstacle cost over a planned trajectory, with its per-sample working memory.
#[derive(Clone, Debug)]
pub struct ObstacleCost {
    kind: CostKind,
    margin: f64,
    sigma: f64,
    clearance: ArmClearance,
    centers: Vec<(Point2<f64>, f64)>,
    branch: ElbowBranch,
    q0: Vector2<f64>,
    /// Tip position of each planned sample `j = 0..N` that was in reach in the last
    /// evaluation (an earlier value, or the start's, where it was not).
    tips: Vec<Point2<f64>>,
    /// Samples whose planned position was out of reach in the last evaluation.
    unreachable: usize,
    /// Scratch: the elbow of each planned sample `j = 1..N`, in m.
    elbows: Vec<[f64; 2]>,
    /// See [`ObstacleCost::reach_violation`], in m.
    reach_violation: f64,
    /// The moving obstacles as predicted ([`ObstacleCost::with_scene`]); `None` for a
    /// static scene, whose evaluation is exactly as before.
    scene: Option<Box<MovingScene>>,
    /// Planned positions of the samples already executed, `[x, y]` per sample `1..=N`
    /// (allocated with a scene), and how many of them are pinned ([`ObstacleCost::pin`]).
    anchors: Vec<[f64; 2]>,
    pinned: usize,
    /// The regime constraints of the effort objective ([`ObstacleCost::set_regime`]).
    regime: Option<Regime>,
    /// The regime terms of the last evaluation, replayed when the next one is of the
    /// same plan (a moving scene with regime constraints only, [`regime_memo`]).
    memo: Option<Box<RegimeMemo>>,
}

/// The effort objective keeps every planned tip this far inside the arm's reach
/// (the annulus `|l₁ − l₂| ≤ |x − base| ≤ l₁ + l₂`), in m: at its edge the arm is
/// singular and no clearance gradient reaches the tip.
pub const REACH_MARGIN: f64 = 1e-3;

impl ObstacleCost {
    /// A cost for `samples` = N planned samples of an arm starting at `q0`.
    ///
    /// `margin` (m) is the clearance below which the whole-arm cost acts; `sigma` (m)
    /// the edge width of the paper's potential.
    pub fn new(
        kind: CostKind,
        margin: f64,
        sigma: f64,
        clearance: ArmClearance,
        obstacles: &[Obstacle],
        q0: Vector2<f64>,
        samples: usize,
    ) -> Self {
        let centers = obstacles
            .iter()
            .map(|o| (o.center(), o.bounding_radius() + sigma))
            .collect();
        let start_tip = clearance.robot().tip(&q0);
        Self {
            kind,
            margin,
            sigma,
            clearance,
            centers,
            branch: ElbowBranch::of(&q0),
            q0,
            tips: vec![start_tip; samples + 1],
            elbows: vec![[0.0; 2]; samples],
            unreachable: 0,
            reach_violation: 0.0,
            scene: None,
            anchors: Vec::new(),
            pinned: 0,
            regime: None,
            memo: None,
        }
    }

    /// Allocates the record of the regime terms ([`regime_memo`]) when the cost has both
    /// a moving scene and regime constraints (a static plan is never re-evaluated
    /// unchanged with moved obstacles); drops it otherwise.
    fn allocate_memo(&mut self) {
        self.memo = match (&self.scene, &self.regime) {
            (Some(_), Some(r)) => {
                Some(Box::new(RegimeMemo::new(self.elbows.len(), r.per_sample())))
            }
            _ => None,
        };
    }

    /// Sets the regime constraints that [`ObstacleCost::augmented`] adds
    /// ([`crate::plan::regime`]); `None` removes them.
    pub fn set_regime(&mut self, regime: Option<Regime>) {
        self.regime = regime;
        self.allocate_memo();
    }

    /// The regime constraints, if set.
    pub fn regime(&self) -> Option<&Regime> {
        self.regime.as_ref()
    }

    /// The cost of a scene whose obstacles move: each planned sample sees every
    /// obstacle where `scene` predicts it at that sample's time (absent before the
    /// measurement). `None` leaves the cost static. Makes the clearance movable.
    pub fn with_scene(mut self, scene: Option<MovingScene>) -> Self {
        if let Some(scene) = scene {
            self.clearance.make_movable();
            scene.place_measured(&mut self.clearance);
            self.scene = Some(Box::new(scene));
            self.anchors = vec![[f64::NAN; 2]; self.elbows.len()];
            self.allocate_memo();
        }
        self
    }

    /// Pins the planned positions of samples `1..=upto` (m; layout of
    /// [`ObstacleCost::evaluate`], from `z`) where they are: the samples already
    /// executed. The augmented Lagrangian then holds each pinned sample there with the
    /// penalty `ρ|x − x_pinned|²/2`, so that learning during the motion re-plans the
    /// rest and does not move the part already run (or the current sample) away from
    /// the arm. Only with a moving scene; samples pinned before stay as they were.
    /// Allocates nothing.
    pub fn pin(&mut self, z: &[f64], upto: usize) {
        const P: usize = 4;
        let upto = upto.min(self.anchors.len());
        for s in self.pinned..upto {
            self.anchors[s] = [z[s * P], z[s * P + 1]];
        }
        self.pinned = self.pinned.max(upto);
    }

    /// The moving scene, if any.
    pub fn scene(&self) -> Option<&MovingScene> {
        self.scene.as_deref()
    }

    /// Takes a measurement of the obstacles at `t` (s) for a plan starting at
    /// `t_plan0` (s) ([`MovingScene::observe`]); the clearance then holds them where
    /// measured. False (nothing done) for a static scene. Allocates nothing.
    pub fn observe(&mut self, t: f64, t_plan0: f64, states: &[ObstacleState]) -> bool {
        let Some(scene) = self.scene.as_deref_mut() else {
            return false;
        };
        scene.observe(t, t_plan0, states);
        scene.place_measured(&mut self.clearance);
        true
    }

    /// Places the moving obstacles for planned sample `j` (a no-op when static).
    #[inline]
    fn place(&mut self, j: usize) {
        if let Some(scene) = self.scene.as_deref() {
            scene.place(&mut self.clearance, j);
        }
    }

    /// Puts the moving obstacles back where measured (a no-op when static).
    fn place_measured(&mut self) {
        if let Some(scene) = self.scene.as_deref() {
            scene.place_measured(&mut self.clearance);
        }
    }

    /// The kind of cost.
    pub fn kind(&self) -> CostKind {
        self.kind
    }

    /// The clearance margin `δ`, in m.
    pub fn margin(&self) -> f64 {
        self.margin
    }

    /// The clearance queries this cost uses.
    pub fn clearance(&self) -> &ArmClearance {
        &self.clearance
    }

    /// Joint angles of planned sample `j` (0 = start) from the last evaluation of the
    /// whole-arm cost: the inverse kinematics of its tip on the start's elbow branch, with
    /// `q1` within π of the start's. Computed on demand; the cost itself never needs
    /// angles (see [`ArmPoints::from_tip`]).
    pub fn planned_q(&self, j: usize) -> Vector2<f64> {
        if j == 0 {
            return self.q0;
        }
        self.clearance
            .robot()
            .inverse_kinematics(&self.tips[j], self.branch, self.q0[0])
            .unwrap_or(self.q0)
    }

    /// Planned samples that were out of the arm's reach in the last evaluation.
    pub fn unreachable_samples(&self) -> usize {
        self.unreachable
    }

    /// `J₂` of the planned states `z` (`p·N` entries, layout of
    /// [`crate::model::lifted::LiftedModel`], two axes) and its gradient with respect to them,
    /// written into `grad` (same layout; velocity entries are zero). Allocates nothing.
    pub fn evaluate(&mut self, z: &[f64], grad: &mut [f64]) -> f64 {
        const P: usize = 4;
        let robot = *self.clearance.robot();
        let samples = z.len() / P;
        let mut total = 0.0;
        self.unreachable = 0;
        if self.kind == CostKind::WholeArm {
            ArmPoints::elbows_from_tips(&robot, self.branch, z, P, &mut self.elbows[..samples]);
        }
        for j in 0..samples {
            self.place(j + 1);
            let x = Point2::new(z[j * P], z[j * P + 1]);
            let (cost, g) = match self.kind {
                CostKind::WholeArm => {
                    let arm = arm_at(&robot, self.elbows[j], x, self.branch);
                    match arm {
                        Some(arm) => {
                            self.tips[j + 1] = x;
                            self.whole_arm(&arm)
                        }
                        None => {
                            self.unreachable += 1;
                            (0.0, Vector2::zeros())
                        }
                    }
                }
                CostKind::Paper => self.paper(&x),
            };
            total += cost;
            let s = &mut grad[j * P..j * P + P];
            s[0] = g.x;
            s[1] = g.y;
            s[2] = 0.0;
            s[3] = 0.0;
        }
        self.place_measured();
        total
    }

    /// The constraint terms of the augmented Lagrangian (see [`crate::plan::planner`]) on
    /// the planned states `z` (layout of [`ObstacleCost::evaluate`]), whole arm.
    ///
    /// There is one constraint per planned sample `j = 1..N` and link `i`:
    /// `c(j, i) = min_k d_ik(x(j)) − δ`, the link's clearance to its closest obstacle
    /// less the margin. Its multiplier is `lambda[2(j−1) + i]` (m/s³); `rho` (1/s³) is the
    /// penalty weight. Every other obstacle within the margin of that link adds a
    /// pure penalty `ψ_ρ(d − δ, 0)`. Writes `c` into `c_out` (`+∞` where no obstacle is
    /// within `δ + λ/ρ`, so that the term is flat there) and `∂/∂x` of the sum of the
    /// terms into `grad` (velocity entries zero). A tip outside the arm's reach by more
    /// than [`REACH_MARGIN`] adds the pure penalty `ρe²/2` of its excess `e`
    /// ([`ObstacleCost::reach_violation`]). Returns the sum of the terms, with
    /// `−λ²/(2ρ)` for the flat ones. Allocates nothing.
    pub fn augmented(
        &mut self,
        z: &[f64],
        lambda: &[f64],
        rho: f64,
        (c_out, mut regime): (&mut [f64], Option<RegimeSlots>),
        grad: &mut [f64],
    ) -> f64 {
        const P: usize = 4;
        let robot = *self.clearance.robot();
        let samples = z.len() / P;
        let mut total = 0.0;
        let mut memo = self.memo.take();
        let pass = match regime.as_mut() {
            Some(r) => self.regime_begin((r, memo.as_deref_mut()), (z, rho), &mut total),
            None => MemoPass::Off,
        };
        self.unreachable = 0;
        self.reach_violation = 0.0;
        let [l1, l2] = [robot.links[0].length, robot.links[1].length];
        let reach = (l1 + l2, (l1 - l2).abs());
        ArmPoints::elbows_from_tips(&robot, self.branch, z, P, &mut self.elbows[..samples]);
        for j in 0..samples {
            self.place(j + 1);
            let x = Point2::new(z[j * P], z[j * P + 1]);
            let s = &mut grad[j * P..j * P + P];
            s.iter_mut().for_each(|v| *v = 0.0);
            let lam = [lambda[2 * j], lambda[2 * j + 1]];
            let arm = arm_at(&robot, self.elbows[j], x, self.branch);
            self.reach_penalty(&robot, x, reach, rho, s, &mut total);
            if j < self.pinned {
                let [ax, ay] = self.anchors[j];
                let (dx, dy) = (x.x - ax, x.y - ay);
                total += 0.5 * rho * (dx * dx + dy * dy);
                s[0] += rho * dx;
                s[1] += rho * dy;
            }
            if let Some(r) = regime.as_mut() {
                let v = Vector2::new(z[j * P + 2], z[j * P + 3]);
                let nu =
                    r.nu.get(2 * j + 2..2 * j + 4)
                        .map(|n| Vector2::new(n[0], n[1]));
                let at = (arm.as_ref(), v, nu);
                let pass = (pass, memo.as_deref_mut());
                self.regime_sample(pass, at, (rho, r, j + 1), (s, &mut total));
            }
            let Some(arm) = arm else {
                self.unreachable += 1;
                for (i, l) in lam.iter().enumerate() {
                    c_out[2 * j + i] = f64::INFINITY;
                    total += augmented_term(f64::INFINITY, *l, rho).0;
                }
                continue;
            };
            self.tips[j + 1] = x;
            let c = &mut c_out[2 * j..2 * j + 2];
            self.constraint_terms(&arm, lam, rho, c, s, &mut total);
        }
        if let Some(r) = &regime {
            Self::regime_end(pass, r, memo.as_deref_mut());
        }
        self.memo = memo;
        self.place_measured();
        total
    }

    /// Reach, in [`ObstacleCost::augmented`]: a tip `x` outside the annulus the arm
    /// reaches (`reach = (l₁ + l₂, |l₁ − l₂|)`, in m, shrunk by [`REACH_MARGIN`]) has no
    /// clearance to constrain; a pure penalty `ρe²/2` on its excess `e`, added to
    /// `total` and its gradient to `s`, pulls it back, so that no plan can dodge an
    /// obstacle out of reach.
    fn reach_penalty(
        &mut self,
        robot: &Robot,
        x: Point2<f64>,
        (reach_max, reach_min): (f64, f64),
        rho: f64,
        s: &mut [f64],
        total: &mut f64,
    ) {
        let r = x - robot.base;
        let radius = r.norm();
        let excess = (radius - (reach_max - REACH_MARGIN))
            .max(reach_min + REACH_MARGIN - radius)
            .max(0.0);
        if excess > 0.0 && radius > 0.0 {
            self.reach_violation = self.reach_violation.max(excess);
            *total += 0.5 * rho * excess * excess;
            let outward = if radius > reach_max - REACH_MARGIN {
                1.0
            } else {
                -1.0
            };
            s[0] += rho * excess * outward * r.x / radius;
            s[1] += rho * excess * outward * r.y / radius;
        }
    }

    /// The regime terms of planned sample `j` (`at`: the arm, `None` out of reach, its
    /// tip velocity `v`, m/s, and the input `ν(j)`, m/s², `None` at `j = N`), in
    /// [`ObstacleCost::augmented`]: each bound's constraint into `r.c` (`+∞`, flat,
    /// where undefined) with its multiplier from `r.lambda`, its term added to `total`,
    /// its gradient (`J⁻ᵀ∂c/∂q`, `∂c/∂ẋ`) to `s` and `∂c/∂ν` to `r.grad_nu`. Returns
    /// the tip gradient it added to `s[0]`, `s[1]`, if any.
    fn regime_terms(
        &self,
        (arm, v, nu): (Option<&ArmPoints>, Vector2<f64>, Option<Vector2<f64>>),
        rho: f64,
        (r, j): (&mut RegimeSlots, usize),
        (s, total): (&mut [f64], &mut f64),
    ) -> Option<Vector2<f64>> {
        let Some(regime) = &self.regime else {
            return None;
        };
        let k = regime.per_sample();
        let sample = arm.map(|a| regime.sample(a, v, nu));
        let (values, lambda) = (&mut r.c[j * k..(j + 1) * k], &r.lambda[j * k..(j + 1) * k]);
        match &sample {
            // Every term flat (each adds −0 to the total, a no-op): nothing more to do.
            Some(s) if regime.flat_at(s, lambda) => {
                values.fill(f64::INFINITY);
                return None;
            }
            Some(s) => regime.values(s, lambda, values),
            None => values.fill(f64::INFINITY),
        }
        let mut grad_q = Vector2::zeros();
        let mut jet = None;
        for b in 0..k {
            let entry = j * k + b;
            let c = r.c[entry];
            let (value, slope) = augmented_term(c, r.lambda[entry], rho);
            *total += value;
            // The gradient only where the term is not flat.
            let term =
                (slope != 0.0).then(|| sample.as_ref().and_then(|s| regime.term(b, s, &mut jet)));
            if let Some(t) = term.flatten() {
                grad_q += slope * t.dq;
                s[2] += slope * t.dv.x;
                s[3] += slope * t.dv.y;
                if nu.is_some() {
                    r.grad_nu[2 * j] += slope * t.dnu.x;
                    r.grad_nu[2 * j + 1] += slope * t.dnu.y;
                }
            }
        }
        if grad_q == Vector2::zeros() {
            return None;
        }
        let g = arm.and_then(|a| tip_gradient(a, &grad_q))?;
        s[0] += g.x;
        s[1] += g.y;
        Some(g)
    }

    /// The regime terms of sample 0 (the start, fixed: only its input `ν(0)` moves), in
    /// [`ObstacleCost::augmented`], after `r.grad_nu` is cleared.
    fn regime_start(&self, r: &mut RegimeSlots, rho: f64, total: &mut f64) {
        r.grad_nu.iter_mut().for_each(|g| *g = 0.0);
        let arm = ArmPoints::at(self.clearance.robot(), &self.q0);
        let v = Vector2::new(r.z0[2], r.z0[3]);
        let nu = r.nu.get(0..2).map(|n| Vector2::new(n[0], n[1]));
        let mut fixed = [0.0; 4];
        self.regime_terms((Some(&arm), v, nu), rho, (r, 0), (&mut fixed, total));
    }

    /// The regime constraint `b` at tip `x`, velocity `v` and input `nu` (`None`: the
    /// last sample): its value (m) and gradients in the tip position, velocity and the
    /// input; `None` without a regime, out of reach or at a singular pose. For tests
    /// and diagnostics.
    pub fn regime_gradient(
        &self,
        (x, v, nu): (&Point2<f64>, &Vector2<f64>, Option<Vector2<f64>>),
        b: usize,
    ) -> Option<RegimeGradient> {
        let regime = self.regime.as_ref()?;
        let arm = ArmPoints::from_tip(self.clearance.robot(), x, self.branch)?;
        let t = regime.term(b, &regime.sample(&arm, *v, nu), &mut None)?;
        Some((t.c, tip_gradient(&arm, &t.dq)?, t.dv, t.dnu))
    }

    /// The clearance terms of one sample's `arm`, in [`ObstacleCost::augmented`]: per
    /// link, the constraint `c = min_k d − δ` (into `c_out[i]`) with its multiplier
    /// `lam[i]`, and the pure penalty of every other pair within the margin; their sum
    /// is added to `total` and their tip gradient to `s`.
    fn constraint_terms(
        &self,
        arm: &ArmPoints,
        lam: [f64; 2],
        rho: f64,
        c_out: &mut [f64],
        s: &mut [f64],
        total: &mut f64,
    ) {
        let delta = self.margin;
        let within = delta + lam[0].max(lam[1]).max(0.0) / rho;
        // Per link: the closest pair (its distance and ∂d/∂q), and the pure
        // penalty of every pair within the margin.
        let mut closest = [(f64::INFINITY, Vector2::zeros()); 2];
        let mut grad_q = Vector2::zeros();
        self.clearance.for_each_pair_within_at(arm, within, |p| {
            let dq = ArmClearance::gradient_at(p, arm);
            let c = p.distance - delta;
            if c < 0.0 {
                *total += 0.5 * rho * c * c;
                grad_q += rho * c * dq;
            }
            if p.distance < closest[p.link].0 {
                closest[p.link] = (p.distance, dq);
            }
        });
        for i in 0..2 {
            let (d, dq) = closest[i];
            let c = d - delta;
            c_out[i] = c;
            if c.is_finite() && c < 0.0 {
                // Replace the pure penalty of the closest pair by its full term.
                *total -= 0.5 * rho * c * c;
                grad_q -= rho * c * dq;
            }
            let (value, slope) = augmented_term(c, lam[i], rho);
            *total += value;
            if slope != 0.0 {
                grad_q += slope * dq;
            }
        }
        if grad_q == Vector2::zeros() {
            return;
        }
        if let Some(g) = tip_gradient(arm, &grad_q) {
            s[0] += g.x;
            s[1] += g.y;
        }
    }

    /// The largest distance, in m, by which a planned tip lay outside the arm's reach
    /// (less [`REACH_MARGIN`]) in the last [`ObstacleCost::augmented`]; 0 when none did.
    pub fn reach_violation(&self) -> f64 {
        self.reach_violation
    }

    /// `∂c/∂x` of constraint `(j, i)` (sample `j ≥ 1`, link `i`) at the tip position `x`
    /// of that sample: the gradient of the link's clearance to its closest obstacle,
    /// `J⁻ᵀ ∂d/∂q`; `None` when no obstacle is within `within` (m) of the link, or the
    /// tip is out of reach or at a singular pose. For tests and diagnostics.
    pub fn constraint_gradient(
        &self,
        x: &Point2<f64>,
        link: usize,
        within: f64,
    ) -> Option<(f64, Vector2<f64>)> {
        let robot = self.clearance.robot();
        let arm = ArmPoints::from_tip(robot, x, self.branch)?;
        let mut best: Option<(f64, Vector2<f64>)> = None;
        self.clearance.for_each_pair_within_at(&arm, within, |p| {
            if p.link == link && best.is_none_or(|b| p.distance < b.0) {
                best = Some((p.distance, ArmClearance::gradient_at(p, &arm)));
            }
        });
        let (d, dq) = best?;
        Some((d - self.margin, tip_gradient(&arm, &dq)?))
    }

    /// One sample's whole-arm term and its gradient in the tip position. Pairs beyond the
    /// margin are culled by [`ArmClearance::for_each_pair_within_at`] before parry.
    #[inline]
    fn whole_arm(&self, arm: &ArmPoints) -> (f64, Vector2<f64>) {
        let delta = self.margin;
        let mut cost = 0.0;
        let mut grad_q = Vector2::zeros();
        self.clearance.for_each_pair_within_at(arm, delta, |p| {
            let gap = delta - p.distance;
            cost += 0.5 * gap * gap;
            grad_q -= gap * ArmClearance::gradient_at(p, arm);
        });
        if cost == 0.0 {
            return (0.0, Vector2::zeros());
        }
        (
            cost,
            tip_gradient(arm, &grad_q).unwrap_or_else(Vector2::zeros),
        )
    }

    fn paper(&self, x: &Point2<f64>) -> (f64, Vector2<f64>) {
        let norm = 1.0 / (self.sigma * (2.0 * std::f64::consts::PI).sqrt());
        let mut cost = 0.0;
        let mut grad = Vector2::zeros();
        for (k, (mu, rho)) in self.centers.iter().enumerate() {
            let mu = match &self.scene {
                None => *mu,
                Some(_) => match self.clearance.center(k) {
                    (c, true) => c,
                    (_, false) => continue,
                },
            };
            let d = x - mu;
            let r = d.norm();
            let s = r / rho;
            let phi = norm * (-0.5 * s.powi(10)).exp();
            cost += phi;
            if r > 0.0 {
                // dφ/dr = −5 φ r⁹ / ρ¹⁰
                grad += (-5.0 * phi * s.powi(9) / rho) * (d / r);
            }
        }
        (cost, grad)
    }

    /// A bound on the curvature (Lipschitz constant of the gradient) of one sample's
    /// term with respect to the planned position, used for the step size of eq. (25).
    ///
    /// Whole arm: within the margin, `|φ''|∇ₓd|² + φ'∇ₓ²d| ≤ κ² (1 + δ/ρ)`, where `κ ≥ 1`
    /// bounds how fast any point of the arm moves per unit of tip motion at the given
    /// configurations (`σ̄(J_elbow J⁻¹)`: a link point moves as a convex combination of
    /// base, elbow and tip) and `ρ` is the smallest radius of curvature of the clearance
    /// (the smaller link radius: the capsule rounds every corner of the obstacle by at
    /// least that much). The bound holds where `0 ≤ d ≤ δ`; deeper inside an obstacle
    /// steps may be larger than it allows, which only moves the plan out faster. Paper: the largest second
    /// derivative of `φ` sampled finely over `r ∈ (0, 2ρ]`, times the obstacle count.
    pub fn curvature_bound(&self, configurations: &[Vector2<f64>]) -> f64 {
        match self.kind {
            CostKind::WholeArm => {
                let robot = self.clearance.robot();
                let mut kappa: f64 = 1.0;
                for q in configurations {
                    let j = robot.jacobian(q);
                    let je = robot.point_jacobian(0, &robot.elbow(q), q);
                    if let Some(j_inv) = j.try_inverse() {
                        let gain = (je * j_inv).singular_values().max();
                        kappa = kappa.max(gain);
                    }
                }
                let r_link = robot.links[0].radius.min(robot.links[1].radius);
                let rho = r_link.max(1e-6);
                kappa * kappa * (1.0 + self.margin / rho)
            }
            CostKind::Paper => {
                let norm = 1.0 / (self.sigma * (2.0 * std::f64::consts::PI).sqrt());
                let mut worst: f64 = 0.0;
                for (_, rho) in &self.centers {
                    let steps = 4000;
                    for k in 1..=steps {
                        let r = 2.0 * rho * k as f64 / steps as f64;
                        let s = r / rho;
                        let phi = norm * (-0.5 * s.powi(10)).exp();
                        let d1 = -5.0 * phi * s.powi(9) / rho;
                        let d2 = phi * (25.0 * s.powi(18) - 45.0 * s.powi(8)) / (rho * rho);
                        worst = worst.max(d2.abs()).max((d1 / r).abs());
                    }
                }
                worst * self.centers.len().max(1) as f64
            }
        }
    }
}

/// `∇ₓ = J⁻ᵀ ∇_q` by Cramer's rule on the 2×2 system `Jᵀ ∇ₓ = ∇_q`; `None` at a
/// singular Jacobian (the sample then contributes no gradient).
#[inline]
fn tip_gradient(arm: &ArmPoints, grad_q: &Vector2<f64>) -> Option<Vector2<f64>> {
    let j = arm.jacobian();
    let det = j[(0, 0)] * j[(1, 1)] - j[(1, 0)] * j[(0, 1)];
    if det == 0.0 || !det.is_finite() {
        return None;
    }
    // Jᵀ = [[j00, j10], [j01, j11]].
    Some(
        Vector2::new(
            j[(1, 1)] * grad_q.x - j[(1, 0)] * grad_q.y,
            j[(0, 0)] * grad_q.y - j[(0, 1)] * grad_q.x,
        ) / det,
    )
}

/// The planned arm with its tip at `tip`: the elbow found in closed form for the whole
/// plan (`elbow`), or, where that gave NaN, by inverse kinematics on `branch`; `None`
/// where the tip is out of reach.
fn arm_at(
    robot: &Robot,
    elbow: [f64; 2],
    tip: Point2<f64>,
    branch: ElbowBranch,
) -> Option<ArmPoints> {
    let [ex, ey] = elbow;
    if ex.is_nan() {
        ArmPoints::from_tip(robot, &tip, branch)
    } else {
        Some(ArmPoints {
            base: robot.base,
            elbow: Point2::new(ex, ey),
            tip,
        })
    }
}

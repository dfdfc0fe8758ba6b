//! The regime terms of the last augmented-Lagrangian evaluation, kept so that an
//! evaluation of the same plan under moved obstacles replays them instead of
//! evaluating every bound at every sample again ([`super::ObstacleCost::augmented`]).
//!
//! The regime terms ([`crate::plan::regime`]) read the planned states `z`, the input
//! `ν`, the start `z(0)`, their multipliers `λ` and the weight `ρ`, never the
//! obstacles. A moving scene's controller re-evaluates its plan at every sample,
//! because the obstacles were observed anew ([`crate::plan::planner::Planner::observe_obstacles`]):
//! most often the plan is the one the last evaluation accepted. When every input is
//! bit for bit the one of the last evaluation, its results are those of the last
//! evaluation; the replay adds them to the total and the gradients in the same order,
//! so the sums, and every output, are bit for bit those of a full evaluation.

/// The inputs and results of the regime terms of one evaluation (see the module doc),
/// allocated once for a plan of `N` samples and `k` bounds per sample.
#[derive(Clone, Debug)]
pub(super) struct RegimeMemo {
    /// The inputs' bits: `z`, `ν`, `z(0)`, `λ`, `ρ` of the recorded evaluation.
    z: Vec<u64>,
    nu: Vec<u64>,
    z0: [u64; 4],
    lambda: Vec<u64>,
    rho: u64,
    /// The recorded constraint values (layout of `RegimeSlots::c`), in m.
    c: Vec<f64>,
    /// The recorded gradient in `ν` (layout of `RegimeSlots::grad_nu`).
    grad_nu: Vec<f64>,
    /// Per planned sample `j = 1..N` (entry `j − 1`): the regime's velocity entries of
    /// the gradient (`s[2]`, `s[3]`, which only the regime writes) and the tip gradient
    /// it added to the position entries, if any.
    samples: Vec<SampleTerms>,
    /// The record is complete and may be replayed.
    valid: bool,
}

/// What the regime terms of one planned sample wrote into its gradient entries.
#[derive(Clone, Copy, Debug, Default)]
struct SampleTerms {
    /// The velocity entries `s[2]`, `s[3]` after the terms (from zero).
    velocity: [f64; 2],
    /// The tip gradient added to `s[0]`, `s[1]`, if the terms added one.
    tip: Option<Vector2<f64>>,
}

/// How one evaluation treats the regime terms.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum MemoPass {
    /// Evaluated, not recorded (no record kept: a static scene).
    Off,
    /// Evaluated and recorded.
    Record,
    /// Replayed from the record.
    Replay,
}

use super::{augmented_term, ArmPoints, ObstacleCost, RegimeSlots};
use nalgebra::Vector2;

/// The bits of `values`, compared with `bits` (equal lengths, every bit equal).
fn same_bits(bits: &[u64], values: &[f64]) -> bool {
    bits.len() == values.len() && bits.iter().zip(values).all(|(b, v)| *b == v.to_bits())
}

/// Stores the bits of `values` into `bits` (equal lengths).
fn store_bits(bits: &mut [u64], values: &[f64]) {
    for (b, v) in bits.iter_mut().zip(values) {
        *b = v.to_bits();
    }
}

impl RegimeMemo {
    /// An empty record for `samples` = N planned samples with `per_sample` bounds.
    pub(super) fn new(samples: usize, per_sample: usize) -> Self {
        let entries = per_sample * (samples + 1);
        Self {
            z: vec![0; 4 * samples],
            nu: vec![0; 2 * samples],
            z0: [0; 4],
            lambda: vec![0; entries],
            rho: 0,
            c: vec![0.0; entries],
            grad_nu: vec![0.0; 2 * samples],
            samples: vec![SampleTerms::default(); samples],
            valid: false,
        }
    }

    /// The slots `r` and the plan `z` have the sizes this record was allocated for.
    fn fits(&self, z: &[f64], r: &RegimeSlots) -> bool {
        z.len() == self.z.len()
            && r.nu.len() == self.nu.len()
            && r.lambda.len() == self.lambda.len()
            && r.c.len() == self.c.len()
            && r.grad_nu.len() == self.grad_nu.len()
    }

    /// True when the record is complete and its inputs are, bit for bit, the plan `z`,
    /// the input, start and multipliers of `r`, and the weight `rho`.
    fn matches(&self, z: &[f64], r: &RegimeSlots, rho: f64) -> bool {
        self.valid
            && self.fits(z, r)
            && self.rho == rho.to_bits()
            && same_bits(&self.z0, &r.z0)
            && same_bits(&self.z, z)
            && same_bits(&self.nu, r.nu)
            && same_bits(&self.lambda, r.lambda)
    }

    /// Starts a record of an evaluation of these inputs (it is valid once
    /// [`RegimeMemo::finish`] stores its results). False, and nothing recorded, when
    /// the inputs do not have the sizes the record was allocated for.
    fn start(&mut self, z: &[f64], r: &RegimeSlots, rho: f64) -> bool {
        self.valid = false;
        if !self.fits(z, r) {
            return false;
        }
        store_bits(&mut self.z, z);
        store_bits(&mut self.nu, r.nu);
        store_bits(&mut self.z0, &r.z0);
        store_bits(&mut self.lambda, r.lambda);
        self.rho = rho.to_bits();
        true
    }

    /// Completes a record started by [`RegimeMemo::start`] (whose per-sample terms
    /// were written into [`RegimeMemo::samples`]) with the evaluation's constraint
    /// values `c` and gradient in `ν`.
    fn finish(&mut self, r: &RegimeSlots) {
        self.c.copy_from_slice(r.c);
        self.grad_nu.copy_from_slice(r.grad_nu);
        self.valid = true;
    }
}

impl ObstacleCost {
    /// The regime terms of sample 0 in [`ObstacleCost::augmented`], replayed from
    /// `memo` when it holds this evaluation's inputs, else evaluated (and recorded into
    /// `memo`, when given). Returns how the evaluation's other samples are treated.
    pub(super) fn regime_begin(
        &self,
        (r, memo): (&mut RegimeSlots, Option<&mut RegimeMemo>),
        (z, rho): (&[f64], f64),
        total: &mut f64,
    ) -> MemoPass {
        let pass = match memo {
            Some(m) if m.matches(z, r, rho) => {
                r.c.copy_from_slice(&m.c);
                r.grad_nu.copy_from_slice(&m.grad_nu);
                MemoPass::Replay
            }
            Some(m) => match m.start(z, r, rho) {
                true => MemoPass::Record,
                false => MemoPass::Off,
            },
            None => MemoPass::Off,
        };
        match pass {
            MemoPass::Replay => self.replay_totals(r, 0, rho, total),
            _ => self.regime_start(r, rho, total),
        }
        pass
    }

    /// The regime terms of planned sample `j ≥ 1` in [`ObstacleCost::augmented`] (`at`
    /// as [`ObstacleCost::regime_terms`] takes it), by `pass` ([`ObstacleCost::regime_begin`]).
    pub(super) fn regime_sample(
        &self,
        (pass, memo): (MemoPass, Option<&mut RegimeMemo>),
        at: (Option<&ArmPoints>, Vector2<f64>, Option<Vector2<f64>>),
        (rho, r, j): (f64, &mut RegimeSlots, usize),
        (s, total): (&mut [f64], &mut f64),
    ) {
        match (pass, memo) {
            (MemoPass::Replay, Some(m)) => {
                self.replay_totals(r, j, rho, total);
                let t = m.samples[j - 1];
                s[2] = t.velocity[0];
                s[3] = t.velocity[1];
                if let Some(g) = t.tip {
                    s[0] += g.x;
                    s[1] += g.y;
                }
            }
            (pass, memo) => {
                let tip = self.regime_terms(at, rho, (r, j), (s, total));
                if let (MemoPass::Record, Some(m)) = (pass, memo) {
                    m.samples[j - 1] = SampleTerms {
                        velocity: [s[2], s[3]],
                        tip,
                    };
                }
            }
        }
    }

    /// Completes the record of an evaluation recorded by `pass`.
    pub(super) fn regime_end(pass: MemoPass, r: &RegimeSlots, memo: Option<&mut RegimeMemo>) {
        if let (MemoPass::Record, Some(m)) = (pass, memo) {
            m.finish(r);
        }
    }

    /// Adds the recorded terms of sample `j`'s bounds to `total`, in the order
    /// [`ObstacleCost::regime_terms`] adds them: their values follow from the recorded
    /// constraint values (already in `r.c`), the multipliers and `rho`.
    fn replay_totals(&self, r: &RegimeSlots, j: usize, rho: f64, total: &mut f64) {
        let k = self.regime.as_ref().map_or(0, |g| g.per_sample());
        for entry in j * k..(j + 1) * k {
            *total += augmented_term(r.c[entry], r.lambda[entry], rho).0;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::{CostKind, ObstacleCost, RegimeSlots};
    use crate::geometry::clearance::ArmClearance;
    use crate::geometry::motion::{Motion, MovingScene, ObstacleMotion, ObstacleState, Prediction};
    use crate::geometry::obstacle::Obstacle;
    use crate::model::arm::Robot;
    use crate::model::lifted::LiftedModel;
    use crate::plan::regime::{Regime, RegimeSettings};
    use nalgebra::{Point2, Vector2};

    /// Every output of one evaluation, as bits.
    type Bits = (u64, Vec<u64>, Vec<u64>, Vec<u64>, Vec<u64>);

    fn bits(v: &[f64]) -> Vec<u64> {
        v.iter().map(|x| x.to_bits()).collect()
    }

    /// A cost with a moving ball and the default regime bounds for `n` samples of `h`
    /// s, and a plan from its start that accelerates toward the ball and brakes: the
    /// cost, the start tip, its input, start state and planned states.
    fn cost_and_plan(
        n: usize,
        h: f64,
    ) -> (ObstacleCost, Point2<f64>, Vec<f64>, [f64; 4], Vec<f64>) {
        let robot = Robot::default();
        let q0 = Vector2::new(std::f64::consts::FRAC_PI_4, std::f64::consts::FRAC_PI_2);
        let x0 = robot.tip(&q0);
        let ball = Obstacle::Ball {
            center: x0 + Vector2::new(0.15, 0.0),
            radius: 0.05,
        };
        let motion = ObstacleMotion {
            motion: Motion::ConstantVelocity {
                velocity: Vector2::new(0.0, -0.5),
            },
            ..ObstacleMotion::default()
        };
        let balls = std::slice::from_ref(&ball);
        let scene = MovingScene::new(balls, &[motion], Prediction::ConstantVelocity, h);
        let clearance = ArmClearance::new(&robot, balls).unwrap();
        let mut cost = ObstacleCost::new(CostKind::WholeArm, 0.05, 0.02, clearance, balls, q0, n)
            .with_scene(scene);
        let regime = Regime::new(
            &RegimeSettings::default(),
            &robot,
            &q0,
            &[],
            &Vector2::zeros(),
        );
        cost.set_regime(Some(regime));
        let nu: Vec<f64> = (0..n)
            .flat_map(|j| {
                let a = if j < n / 2 { 2.0 } else { -2.0 };
                [a, 0.5 * a]
            })
            .collect();
        let z0 = [x0.x, x0.y, 0.0, 0.0];
        let mut z = vec![0.0; 4 * n];
        LiftedModel::new(h, n, 2).forward(&nu, &z0, &mut z);
        (cost, x0, nu, z0, z)
    }

    #[test]
    fn a_replayed_evaluation_is_bit_for_bit_a_full_one_after_the_obstacle_moved() {
        let (n, h) = (200, 0.003);
        let (mut cost, x0, nu, z0, z) = cost_and_plan(n, h);
        let k = cost.regime().map_or(0, |r| r.per_sample());
        let lambda: Vec<f64> = (0..2 * n).map(|i| (i % 7) as f64 * 10.0).collect();
        let lambda_r: Vec<f64> = (0..k * (n + 1)).map(|i| (i % 5) as f64 * 100.0).collect();
        let rho = 50.0;
        let (mut c_r, mut grad_nu) = (vec![0.0; k * (n + 1)], vec![0.0; 2 * n]);
        let mut evaluate = |cost: &mut ObstacleCost, replay: bool| -> Bits {
            let (mut c, mut grad) = (vec![0.0; 2 * n], vec![0.0; 4 * n]);
            let slots = RegimeSlots {
                lambda: &lambda_r,
                c: &mut c_r,
                nu: &nu,
                z0,
                grad_nu: &mut grad_nu,
            };
            let memo = cost.memo.as_deref();
            assert_eq!(memo.is_some_and(|m| m.matches(&z, &slots, rho)), replay);
            let total = cost.augmented(&z, &lambda, rho, (&mut c, Some(slots)), &mut grad);
            (
                total.to_bits(),
                bits(&c),
                bits(&c_r),
                bits(&grad_nu),
                bits(&grad),
            )
        };
        let first = evaluate(&mut cost, false);
        let moved = ObstacleState {
            center: x0 + Vector2::new(0.12, -0.03),
            velocity: Vector2::new(0.0, -0.5),
            present: true,
        };
        cost.observe(0.06, 0.0, &[moved]);
        let mut fresh = cost.clone();
        fresh.memo = None;
        let full = evaluate(&mut fresh, false);
        let replayed = evaluate(&mut cost, true);
        assert!(
            replayed == full,
            "the replay differs from a full evaluation"
        );
        // The obstacle's move changed the clearance terms, and the regime's terms act.
        assert_ne!(first.1, full.1);
        assert_ne!(first.0, full.0);
        assert!(full.4.iter().any(|&g| f64::from_bits(g) != 0.0));
        assert_eq!(first.2, full.2);
    }
}

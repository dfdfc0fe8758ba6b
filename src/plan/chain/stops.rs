//! The joint stops in the n-link planner's cost ([`super::ChainPlanner::with_stops`]):
//! a one-sided quadratic penalty on each predicted angle that comes within
//! [`STOP_AIM_RAD`] of a stop, added to `J₂` beside the clearance term; and in the joint
//! task ([`super::JointTaskSettings::stops`]), the push back its gradient gives.

use crate::model::chain::{JointVector, MAX_LINKS};
use crate::plan::regime::JOINT_MARGIN;

/// How far inside its stops the planner aims to keep each predicted joint angle, in
/// rad: the plan's joint margin ([`JOINT_MARGIN`], 10 mrad) and a spare of 5 mrad for
/// the prediction's own error (as the clearance term plans `δ + s`).
pub const STOP_AIM_RAD: f64 = JOINT_MARGIN + 0.005;

/// Per joint, its stops `[lo, hi]` in rad (`None`: none), entries past `n` `None`.
pub type Stops = [Option<[f64; 2]>; MAX_LINKS];

/// `Σᵢ ½ (lo + a − qᵢ)₊² + ½ (qᵢ − hi + a)₊²` over the joints with stops (rad²,
/// `a` = [`STOP_AIM_RAD`]) at the pose `q`, its gradient in `q` added to `grad_q`.
pub fn stop_penalty(stops: &Stops, q: &JointVector, grad_q: &mut JointVector) -> f64 {
    let mut cost = 0.0;
    for (i, s) in stops.iter().enumerate() {
        let Some([lo, hi]) = s else { continue };
        let below = lo + STOP_AIM_RAD - q[i];
        let above = q[i] - (hi - STOP_AIM_RAD);
        if below > 0.0 {
            cost += 0.5 * below * below;
            grad_q[i] -= below;
        }
        if above > 0.0 {
            cost += 0.5 * above * above;
            grad_q[i] += above;
        }
    }
    cost
}

/// The joint task's push back from the stops (rad/s²): `−k ∇P(q)` of
/// [`stop_penalty`]'s `P`, a spring of rate `k` (1/s²) on each joint within
/// [`STOP_AIM_RAD`] of a stop.
pub fn stop_pull(stops: &Stops, q: &JointVector, k: f64) -> JointVector {
    let mut g = JointVector::zeros();
    stop_penalty(stops, q, &mut g);
    -k * g
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The penalty's gradient is its derivative (central differences), zero inside.
    #[test]
    fn gradient_matches_differences() {
        let mut stops: Stops = [None; MAX_LINKS];
        stops[1] = Some([-0.5, 0.5]);
        let mut q = JointVector::zeros();
        q[1] = 0.49;
        let mut g = JointVector::zeros();
        let c = stop_penalty(&stops, &q, &mut g);
        assert!(c > 0.0);
        let e = 1e-6;
        let (mut qp, mut qm) = (q, q);
        qp[1] += e;
        qm[1] -= e;
        let mut scratch = JointVector::zeros();
        let d = (stop_penalty(&stops, &qp, &mut scratch) - stop_penalty(&stops, &qm, &mut scratch))
            / (2.0 * e);
        assert!((d - g[1]).abs() < 1e-8, "{d} {}", g[1]);
        q[1] = 0.0;
        let mut g = JointVector::zeros();
        assert_eq!(stop_penalty(&stops, &q, &mut g), 0.0);
        assert_eq!(g, JointVector::zeros());
    }
}

//! An end-effector plan of an n-link arm ([`ChainPlan`]): the input `ν_T` and the
//! states it gives (eq. 12), the least-norm one (eq. 21) or one the n-link planner
//! ([`super::ChainPlanner`]) learned.

use super::super::planner::PlanError;
use crate::model::lifted::LiftedModel;
use crate::model::redundancy::Decomposition;
use crate::model::task::Task;
use nalgebra::{Point2, Vector2};

/// An end-effector plan over `N` samples: the input `ν_T` (m/s²) and the states it
/// gives (eq. 12), kept as the lifted model lays them out.
#[derive(Clone, Debug, PartialEq)]
pub struct ChainPlan {
    z0: [f64; 4],
    nu: Vec<f64>,
    z: Vec<f64>,
}

impl ChainPlan {
    /// The least-norm plan `ν_R*` of `task` (eq. 21) from the start state
    /// `z0 = [x; ẋ]` (m, m/s) on the model `model`. Errors: a task that does not fit
    /// the (planar, two-axis) model, or a singular Gram matrix.
    pub fn least_norm(model: LiftedModel, task: &Task, z0: [f64; 4]) -> Result<Self, PlanError> {
        if model.axes() != 2 || task.axes() != 2 || task.samples() != model.samples() {
            return Err(PlanError::Mismatch);
        }
        let mut d = Decomposition::new(model, task).ok_or(PlanError::Singular)?;
        let nu = d.tracking_input(task, &z0);
        let mut z = vec![0.0; model.output_len()];
        model.forward(&nu, &z0, &mut z);
        Ok(ChainPlan { z0, nu, z })
    }

    /// The plan of the input `nu` (m/s², layout of the lifted model: `2N` entries) from
    /// the start state `z0 = [x; ẋ]` (m, m/s): the states of eq. 12.
    pub fn from_input(model: LiftedModel, nu: Vec<f64>, z0: [f64; 4]) -> Self {
        let mut z = vec![0.0; model.output_len()];
        model.forward(&nu, &z0, &mut z);
        ChainPlan { z0, nu, z }
    }

    /// The plan's input `ν_T`, in m/s² (layout of the lifted model).
    pub fn inputs(&self) -> &[f64] {
        &self.nu
    }

    /// Number of samples `N`.
    pub fn samples(&self) -> usize {
        self.nu.len() / 2
    }

    /// Feed-forward input `ν_T(j)` (m/s²), zero from `j = N` on.
    pub fn input(&self, j: usize) -> Vector2<f64> {
        if j < self.samples() {
            Vector2::new(self.nu[2 * j], self.nu[2 * j + 1])
        } else {
            Vector2::zeros()
        }
    }

    /// Planned position (m) and velocity (m/s) at sample `j`, held at `z(N)` after it.
    pub fn state(&self, j: usize) -> (Point2<f64>, Vector2<f64>) {
        let j = j.min(self.samples());
        let s: &[f64] = if j == 0 {
            &self.z0
        } else {
            &self.z[(j - 1) * 4..j * 4]
        };
        (Point2::new(s[0], s[1]), Vector2::new(s[2], s[3]))
    }
}

//! The planner's learning iteration in dense matrices: the baseline that `trajred bench`
//! times the structured O(N) [`Planner`] against, and the oracle its iteration is
//! checked with.
//!
//! It lives in `plan/`, beside the planner it mirrors, because it takes the planner's
//! own state, cost and step size ([`Planner`], [`ObstacleCost`]): `model/` may not use
//! `plan/`. The dense operators it multiplies with (`G`, `H`, `Φ`, `(ΦG)†`, `Ξ`) are
//! in [`crate::model::dense`], with the other dense oracles.

use crate::model::dense;
use crate::model::lifted::LiftedModel;
use crate::model::task::Task;
use crate::plan::cost::ObstacleCost;
use crate::plan::planner::Planner;
use nalgebra::{DMatrix, DVector};

/// The dense implementation of the planner's iteration, the form most research code
/// takes: `z = G ν + H z(0)`, `∇_ν = Gᵀ ∇_z`, `g = Ξ ∇_ν` as dense matrix–vector
/// products (eqs. 13, 23, 24), with the same cost, step and update as [`Planner`].
/// O(N²) memory and time per iteration; the baseline of `trajred bench`
/// and an oracle of the structured code in tests, never on the controller's path.
#[derive(Clone, Debug)]
pub struct DensePlanner {
    g: DMatrix<f64>,
    xi: DMatrix<f64>,
    h_z0: DVector<f64>,
    nu_r: DVector<f64>,
    nu_n: DVector<f64>,
    nu: DVector<f64>,
    z: DVector<f64>,
    grad_z: DVector<f64>,
    grad_nu: DVector<f64>,
    projected: DVector<f64>,
    cost: ObstacleCost,
    step: f64,
    cost_value: f64,
}

impl DensePlanner {
    /// Memory of the dense `G` (`pN × mN`) and `Ξ` (`mN × mN`) for `model`, in bytes.
    pub fn bytes(model: &LiftedModel) -> usize {
        let (n_in, n_out) = (model.input_len(), model.output_len());
        (n_out * n_in + n_in * n_in) * std::mem::size_of::<f64>()
    }

    /// The dense counterpart of `planner` (at its least-norm plan) for `task`: dense
    /// `G`, `H`, `Φ`, `(ΦG)†` and `Ξ` from [`crate::model::dense`], `ν_R*` from the dense
    /// pseudo-inverse (eq. 21); the step size and the cost are the planner's.
    pub fn new(planner: &Planner, task: &Task) -> Self {
        let model = *planner.model();
        let g = dense::lifted_g(&model);
        let phi = dense::selection(&model, task);
        let phi_g = &phi * &g;
        let pinv = dense::phi_g_pinv(&phi_g);
        let xi = dense::null_projector_with(&pinv, &phi_g);
        let (x0, v0) = planner.state(0);
        let z0 = DVector::from_vec(vec![x0.x, x0.y, v0.x, v0.y]);
        let h_z0 = dense::lifted_h(&model) * &z0;
        let z_ref = DVector::from_vec(task.reference());
        let nu_r = &pinv * (z_ref - &phi * &h_z0);
        let (n_in, n_out) = (model.input_len(), model.output_len());
        Self {
            g,
            xi,
            h_z0,
            nu: nu_r.clone(),
            nu_r,
            nu_n: DVector::zeros(n_in),
            z: DVector::zeros(n_out),
            grad_z: DVector::zeros(n_out),
            grad_nu: DVector::zeros(n_in),
            projected: DVector::zeros(n_in),
            cost: planner.cost().clone(),
            step: planner.step_size(),
            cost_value: f64::NAN,
        }
    }

    /// Sets the null-space input `ν_N` (the state one iteration starts from).
    pub fn set_null_space_input(&mut self, nu_n: &[f64]) {
        self.nu_n.copy_from_slice(nu_n);
    }

    /// One learning iteration (eq. 24) from the current `ν_N`, all in dense products.
    pub fn iterate(&mut self) {
        self.nu.copy_from(&self.nu_r);
        self.nu += &self.nu_n;
        self.g.mul_to(&self.nu, &mut self.z);
        self.z += &self.h_z0;
        self.cost_value = self
            .cost
            .evaluate(self.z.as_slice(), self.grad_z.as_mut_slice());
        if self.cost_value == 0.0 {
            return;
        }
        self.g.tr_mul_to(&self.grad_z, &mut self.grad_nu);
        self.xi.mul_to(&self.grad_nu, &mut self.projected);
        self.nu_n.axpy(-self.step, &self.projected, 1.0);
    }

    /// The current null-space input `ν_N`.
    pub fn null_space_input(&self) -> &[f64] {
        self.nu_n.as_slice()
    }

    /// The least-norm tracking input `ν_R*` (eq. 21), from the dense pseudo-inverse.
    pub fn tracking_input(&self) -> &[f64] {
        self.nu_r.as_slice()
    }

    /// The cost `J₂` at the start of the last iteration.
    pub fn cost_value(&self) -> f64 {
        self.cost_value
    }
}

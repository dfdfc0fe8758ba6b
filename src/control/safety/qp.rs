//! The filter's small QP: the least change of a command in ℝ² that meets a set of
//! half-planes, solved exactly by enumeration (the [module doc](super), *The filter*).

use nalgebra::{Matrix2, Vector2};

/// One half-plane `aᵀν ≥ b` of the filter, with the pair it came from.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Constraint {
    /// `a = J⁻ᵀ ∇d` (dimensionless: m of clearance per m of tip motion).
    pub a: Vector2<f64>,
    /// `b`, in m/s².
    pub b: f64,
    /// The link (0 or 1) of the pair.
    pub link: usize,
    /// The obstacle of the pair.
    pub obstacle: usize,
    /// The pair's clearance, in m.
    pub distance: f64,
}

impl Constraint {
    pub(super) fn slack(&self, nu: &Vector2<f64>) -> f64 {
        self.a.dot(nu) - self.b
    }
}

/// The round-off tolerance of [`project`]'s feasibility test from `nu_cmd`, in m/s².
fn tolerance(nu_cmd: &Vector2<f64>, constraints: &[Constraint]) -> f64 {
    let scale = constraints
        .iter()
        .map(|c| c.b.abs())
        .fold(nu_cmd.norm(), f64::max)
        .max(1.0);
    1e-12 * scale
}

fn within(nu: &Vector2<f64>, constraints: &[Constraint], tol: f64) -> bool {
    constraints.iter().all(|c| c.slack(nu) >= -tol)
}

/// True when `nu` meets every half-plane to [`project`]'s tolerance: then
/// `project(nu, constraints)` returns `nu` itself.
pub(super) fn meets(nu: &Vector2<f64>, constraints: &[Constraint]) -> bool {
    within(nu, constraints, tolerance(nu, constraints))
}

/// The solution of [`project`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Projection {
    /// The command chosen, in m/s².
    pub nu: Vector2<f64>,
    /// Every constraint is met (to round-off).
    pub feasible: bool,
}

/// The point closest to `nu_cmd` that meets every half-plane `aᵢᵀν ≥ bᵢ`, found
/// exactly by enumeration (module doc). Without a feasible point, the candidate with
/// the smallest worst violation `max (bᵢ − aᵢᵀν)/‖aᵢ‖` (ties: closest to `nu_cmd`).
/// Allocates nothing.
///
/// ```
/// use nalgebra::Vector2;
/// use trajred::control::safety::{project, Constraint};
/// let c = |ax: f64, ay: f64, b: f64| Constraint {
///     a: Vector2::new(ax, ay), b, link: 0, obstacle: 0, distance: 0.0 };
/// // ν_x ≥ 1 and ν_y ≥ 2 from the origin: the corner (1, 2).
/// let p = project(&Vector2::zeros(), &[c(1.0, 0.0, 1.0), c(0.0, 1.0, 2.0)]);
/// assert!(p.feasible && (p.nu - Vector2::new(1.0, 2.0)).norm() < 1e-12);
/// ```
pub fn project(nu_cmd: &Vector2<f64>, constraints: &[Constraint]) -> Projection {
    let tol = tolerance(nu_cmd, constraints);
    // Worst normalised violation of a candidate (≤ tol·… means feasible).
    let worst = |nu: &Vector2<f64>| -> f64 {
        constraints
            .iter()
            .filter(|c| c.a.norm_squared() > 0.0)
            .map(|c| -c.slack(nu) / c.a.norm())
            .fold(f64::NEG_INFINITY, f64::max)
            .max(
                // A constraint with a = 0 is met by every ν, or by none.
                constraints
                    .iter()
                    .filter(|c| c.a.norm_squared() == 0.0 && c.b > 0.0)
                    .map(|c| c.b)
                    .fold(f64::NEG_INFINITY, f64::max),
            )
    };
    let feasible = |nu: &Vector2<f64>| within(nu, constraints, tol);
    if feasible(nu_cmd) {
        return Projection {
            nu: *nu_cmd,
            feasible: true,
        };
    }
    let mut best: Option<(f64, Vector2<f64>)> = None;
    let mut fallback: Option<(f64, f64, Vector2<f64>)> = None;
    let mut consider = |nu: Vector2<f64>| {
        if !(nu.x.is_finite() && nu.y.is_finite()) {
            return;
        }
        let change = (nu - nu_cmd).norm_squared();
        if feasible(&nu) {
            if best.is_none_or(|(c, _)| change < c) {
                best = Some((change, nu));
            }
        } else {
            let w = worst(&nu);
            if fallback.is_none_or(|(fw, fc, _)| w < fw || (w == fw && change < fc)) {
                fallback = Some((w, change, nu));
            }
        }
    };
    consider(*nu_cmd);
    for (i, ci) in constraints.iter().enumerate() {
        let n2 = ci.a.norm_squared();
        if n2 == 0.0 {
            continue;
        }
        // Projection on the line aᵢᵀν = bᵢ.
        consider(nu_cmd + ci.a * ((ci.b - ci.a.dot(nu_cmd)) / n2));
        for cj in &constraints[i + 1..] {
            let m = Matrix2::new(ci.a.x, ci.a.y, cj.a.x, cj.a.y);
            let det = m.determinant();
            if det.abs() <= 1e-12 * ci.a.norm() * cj.a.norm() {
                continue;
            }
            if let Some(inv) = m.try_inverse() {
                consider(inv * Vector2::new(ci.b, cj.b));
            }
        }
    }
    match (best, fallback) {
        (Some((_, nu)), _) => Projection { nu, feasible: true },
        (None, Some((_, _, nu))) => Projection {
            nu,
            feasible: false,
        },
        (None, None) => Projection {
            nu: *nu_cmd,
            feasible: false,
        },
    }
}

//! Obstacle motion: where an obstacle's centre is at time `t`, whether it exists then,
//! and what the controller predicts from a measurement.
//!
//! An obstacle moves by translation only; its shape keeps its angle. Its centre is
//! [`Obstacle::center`](crate::geometry::obstacle::Obstacle::center) at the reference
//! pose, displaced by the motion's offset:
//!
//! ```text
//! static:            c(t) = c₀
//! constant_velocity: c(t) = c₀ + w t
//! sinusoid:          c(t) = c₀ + A sin(2πt/T + φ)
//! waypoints:         c(t) = piecewise linear through (tₖ, cₖ), held before t₀ and after the last
//! ```
//!
//! An obstacle exists for `appear ≤ t ≤ vanish` ([`ObstacleMotion::present`]).
//!
//! **Prediction** ([`Prediction`]): from the centre `c_m` and velocity `w_m` measured at
//! `t_m`, the controller assumes for a later time `t`: `frozen` `c_m`; `constant_velocity`
//! `c_m + w_m (t − t_m)`, kept within what the motion describes ([`Motion::bounded`]: a
//! sinusoid on its segment `c₀ ± A`, waypoints in their box) and gone after its
//! `vanish`; `known` the true `c(t)` (an upper bound for comparison). An obstacle not
//! present at `t_m` is unknown to the controller (in every mode); one that is present is
//! assumed to stay, except that `constant_velocity` and `known` know when it vanishes
//! (the scenario says so).

use crate::geometry::clearance::ArmClearance;
use crate::geometry::obstacle::Obstacle;
use nalgebra::{Point2, Vector2};
use std::f64::consts::TAU;

/// How an obstacle's centre moves, as an offset from its reference centre `c₀`.
#[derive(Clone, Debug, PartialEq)]
pub enum Motion {
    /// It does not move.
    Static,
    /// `c(t) = c₀ + w t`.
    ConstantVelocity {
        /// `w`, in m/s.
        velocity: Vector2<f64>,
    },
    /// `c(t) = c₀ + A sin(2πt/T + φ)`.
    Sinusoid {
        /// `A`, in m.
        amplitude: Vector2<f64>,
        /// `T`, in s (> 0).
        period: f64,
        /// `φ`, in rad.
        phase: f64,
    },
    /// Piecewise linear through `(time, offset from c₀)`, times strictly increasing;
    /// held before the first and after the last.
    Waypoints {
        /// `(tₖ in s, cₖ − c₀ in m)`.
        points: Vec<(f64, Vector2<f64>)>,
    },
}

/// An obstacle's motion and the interval it exists in.
#[derive(Clone, Debug, PartialEq)]
pub struct ObstacleMotion {
    /// The motion of its centre.
    pub motion: Motion,
    /// It exists from this time on, in s (≥ 0).
    pub appear: f64,
    /// And not after this time, in s (`∞`: never vanishes).
    pub vanish: f64,
}

impl Default for ObstacleMotion {
    fn default() -> Self {
        Self {
            motion: Motion::Static,
            appear: 0.0,
            vanish: f64::INFINITY,
        }
    }
}

/// What the planner and the safety filter assume about an obstacle's future
/// (`[controller] obstacle_prediction`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Prediction {
    /// Where it was measured, for ever.
    Frozen,
    /// On at its measured velocity (the default).
    #[default]
    ConstantVelocity,
    /// Its true motion (an upper bound for comparison).
    Known,
}

impl Prediction {
    /// The word used in scenario files and reports.
    pub fn name(&self) -> &'static str {
        match self {
            Prediction::Frozen => "frozen",
            Prediction::ConstantVelocity => "constant_velocity",
            Prediction::Known => "known",
        }
    }

    /// The prediction called `name`.
    pub fn from_name(name: &str) -> Option<Self> {
        match name {
            "frozen" => Some(Prediction::Frozen),
            "constant_velocity" => Some(Prediction::ConstantVelocity),
            "known" => Some(Prediction::Known),
            _ => None,
        }
    }
}

/// An obstacle's state as the controller measures it at one sample.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ObstacleState {
    /// Its centre, in m.
    pub center: Point2<f64>,
    /// Its velocity, in m/s.
    pub velocity: Vector2<f64>,
    /// It exists.
    pub present: bool,
}

impl Motion {
    /// The word used in scenario files and `summary.json`.
    pub fn name(&self) -> &'static str {
        match self {
            Motion::Static => "static",
            Motion::ConstantVelocity { .. } => "constant_velocity",
            Motion::Sinusoid { .. } => "sinusoid",
            Motion::Waypoints { .. } => "waypoints",
        }
    }

    /// `c(t) − c₀`, in m.
    pub fn offset(&self, t: f64) -> Vector2<f64> {
        match self {
            Motion::Static => Vector2::zeros(),
            Motion::ConstantVelocity { velocity } => velocity * t,
            Motion::Sinusoid {
                amplitude,
                period,
                phase,
            } => amplitude * (TAU * t / period + phase).sin(),
            Motion::Waypoints { points } => {
                let (first, last) = (points[0], points[points.len() - 1]);
                if t <= first.0 {
                    return first.1;
                }
                if t >= last.0 {
                    return last.1;
                }
                let k = points.partition_point(|p| p.0 <= t).max(1);
                let (a, b) = (points[k - 1], points[k]);
                a.1 + (b.1 - a.1) * ((t - a.0) / (b.0 - a.0))
            }
        }
    }

    /// `ċ(t)`, in m/s (for waypoints, the velocity of the segment after `t`).
    pub fn velocity(&self, t: f64) -> Vector2<f64> {
        match self {
            Motion::Static => Vector2::zeros(),
            Motion::ConstantVelocity { velocity } => *velocity,
            Motion::Sinusoid {
                amplitude,
                period,
                phase,
            } => amplitude * (TAU / period * (TAU * t / period + phase).cos()),
            Motion::Waypoints { points } => {
                let (first, last) = (points[0], points[points.len() - 1]);
                if t < first.0 || t >= last.0 {
                    return Vector2::zeros();
                }
                let k = points.partition_point(|p| p.0 <= t).max(1);
                let (a, b) = (points[k - 1], points[k]);
                (b.1 - a.1) / (b.0 - a.0)
            }
        }
    }

    /// `c̈(t)`, in m/s² (0 between waypoints; their corners are velocity jumps).
    pub fn acceleration(&self, t: f64) -> Vector2<f64> {
        match self {
            Motion::Sinusoid {
                amplitude,
                period,
                phase,
            } => -amplitude * ((TAU / period).powi(2) * (TAU * t / period + phase).sin()),
            _ => Vector2::zeros(),
        }
    }

    /// The centre `p` (m) brought back into what the motion describes about its
    /// reference centre `c0`: a sinusoid's centre never leaves its segment `c₀ ± A`
    /// (`p − c₀` projected onto it and clamped); waypoints never leave the box of their
    /// centres (clamped into it); the others are unbounded (`p` as given, bit for bit).
    /// What the constant-velocity prediction extrapolates is kept inside, so it never
    /// puts an obstacle past its turn.
    pub fn bounded(&self, c0: &Point2<f64>, p: Point2<f64>) -> Point2<f64> {
        let o = p - c0;
        match self {
            Motion::Sinusoid { amplitude, .. } if amplitude.norm_squared() > 0.0 => {
                c0 + amplitude * (o.dot(amplitude) / amplitude.norm_squared()).clamp(-1.0, 1.0)
            }
            Motion::Waypoints { points } => {
                let (lo, hi) = points.iter().fold(
                    (
                        Vector2::repeat(f64::INFINITY),
                        Vector2::repeat(f64::NEG_INFINITY),
                    ),
                    |(lo, hi), q| (lo.inf(&q.1), hi.sup(&q.1)),
                );
                c0 + o.sup(&lo).inf(&hi)
            }
            _ => p,
        }
    }

    /// False for [`Motion::Static`].
    pub fn moves(&self) -> bool {
        !matches!(self, Motion::Static)
    }

    /// The largest `|c̈|` over all time, in m/s² (`A (2π/T)²` for a sinusoid; 0 for the
    /// others, whose only changes of velocity are the waypoints' jumps).
    pub fn peak_acceleration(&self) -> f64 {
        match self {
            Motion::Sinusoid {
                amplitude, period, ..
            } => amplitude.norm() * (TAU / period).powi(2),
            _ => 0.0,
        }
    }
}

impl ObstacleMotion {
    /// True when the obstacle exists at `t` (s): `appear ≤ t ≤ vanish`.
    pub fn present(&self, t: f64) -> bool {
        t >= self.appear && t <= self.vanish
    }

    /// True when it moves or does not exist at all times.
    pub fn is_dynamic(&self) -> bool {
        self.motion.moves() || self.appear > 0.0 || self.vanish.is_finite()
    }

    /// Its true state at `t`, with the reference centre `c0`.
    pub fn state(&self, c0: &Point2<f64>, t: f64) -> ObstacleState {
        ObstacleState {
            center: c0 + self.motion.offset(t),
            velocity: self.motion.velocity(t),
            present: self.present(t),
        }
    }

    /// Where `mode` puts the obstacle at `t` (s) from the measurement `m` at `t_m`
    /// (module doc): its centre and whether it is there. Times before `t_m` are taken at
    /// `t_m`.
    pub fn predict(
        &self,
        mode: Prediction,
        c0: &Point2<f64>,
        m: &ObstacleState,
        t_m: f64,
        t: f64,
    ) -> (Point2<f64>, bool) {
        let t = t.max(t_m);
        match mode {
            Prediction::Frozen => (m.center, m.present),
            Prediction::ConstantVelocity => (
                self.motion.bounded(c0, m.center + m.velocity * (t - t_m)),
                m.present && t <= self.vanish,
            ),
            Prediction::Known => (c0 + self.motion.offset(t), m.present && self.present(t)),
        }
    }

    /// The predicted acceleration at `t_m` (m/s²): the true one when `known`, else 0.
    pub fn predicted_acceleration(&self, mode: Prediction, t_m: f64) -> Vector2<f64> {
        match mode {
            Prediction::Known => self.motion.acceleration(t_m),
            _ => Vector2::zeros(),
        }
    }
}

/// The obstacles as the controller knows them: each one's motion, the last
/// measurement and the prediction mode; places them in an [`ArmClearance`] where the
/// prediction puts them at a planned sample's time. Allocated once; every call after
/// set-up allocates nothing.
#[derive(Clone, Debug)]
pub struct MovingScene {
    motions: Vec<ObstacleMotion>,
    /// Reference centres `c₀`, in m.
    centers: Vec<Point2<f64>>,
    /// The obstacles that move, appear or vanish.
    dynamic: Vec<usize>,
    mode: Prediction,
    measured: Vec<ObstacleState>,
    /// Time of the measurement, in s.
    t_measured: f64,
    /// Time of planned sample 0, in s.
    t_plan0: f64,
    /// Planned sample time `h`, in s.
    dt: f64,
}

impl MovingScene {
    /// The scene of `obstacles` (their reference centres) moving by `motions` (one per
    /// obstacle), predicted by `mode`, measured at `t = 0`, the plan starting then with
    /// samples `dt` (s) apart. `None` when no obstacle is dynamic
    /// ([`ObstacleMotion::is_dynamic`]): a static scene is left exactly as it was.
    pub fn new(
        obstacles: &[Obstacle],
        motions: &[ObstacleMotion],
        mode: Prediction,
        dt: f64,
    ) -> Option<Self> {
        let dynamic: Vec<usize> = (0..obstacles.len())
            .filter(|&k| motions.get(k).is_some_and(ObstacleMotion::is_dynamic))
            .collect();
        if dynamic.is_empty() {
            return None;
        }
        let centers: Vec<Point2<f64>> = obstacles.iter().map(Obstacle::center).collect();
        let motions: Vec<ObstacleMotion> = (0..obstacles.len())
            .map(|k| motions.get(k).cloned().unwrap_or_default())
            .collect();
        let measured = motions
            .iter()
            .zip(&centers)
            .map(|(m, c)| m.state(c, 0.0))
            .collect();
        Some(Self {
            motions,
            centers,
            dynamic,
            mode,
            measured,
            t_measured: 0.0,
            t_plan0: 0.0,
            dt,
        })
    }

    /// The prediction mode.
    pub fn mode(&self) -> Prediction {
        self.mode
    }

    /// The obstacles that move, appear or vanish.
    pub fn dynamic(&self) -> &[usize] {
        &self.dynamic
    }

    /// Obstacle `k`'s motion.
    pub fn motion(&self, k: usize) -> &ObstacleMotion {
        &self.motions[k]
    }

    /// The last measurement of obstacle `k`.
    pub fn measured(&self, k: usize) -> &ObstacleState {
        &self.measured[k]
    }

    /// Takes the measurement `states` (one per obstacle; the static ones are ignored) at
    /// `t` (s), for a plan whose sample 0 is at `t_plan0` (s).
    pub fn observe(&mut self, t: f64, t_plan0: f64, states: &[ObstacleState]) {
        for &k in &self.dynamic {
            if let Some(s) = states.get(k) {
                self.measured[k] = *s;
            }
        }
        self.t_measured = t;
        self.t_plan0 = t_plan0;
    }

    /// The true states of every obstacle at `t` (s), into `out` (one per obstacle).
    pub fn truth(&self, t: f64, out: &mut [ObstacleState]) {
        for (k, o) in out.iter_mut().enumerate() {
            *o = self.motions[k].state(&self.centers[k], t);
        }
    }

    /// Places the dynamic obstacles in `clearance` where the prediction puts them at
    /// planned sample `j`'s time. A sample before the measurement (the past) sees each
    /// obstacle where it was measured at that time (the motion's true state then, which
    /// every sample measured exactly): the part of the plan already run stays what it
    /// was, instead of being re-learned against where the obstacle is *now* (which
    /// would move the plan's current sample away from the arm).
    #[inline]
    pub fn place(&self, clearance: &mut ArmClearance, j: usize) {
        let t = self.t_plan0 + j as f64 * self.dt;
        let past = t < self.t_measured - 0.5 * self.dt;
        for &k in &self.dynamic {
            let (c, present) = if past {
                // The centre and presence of the true state (`state`), without its velocity.
                let m = &self.motions[k];
                (self.centers[k] + m.motion.offset(t), m.present(t))
            } else {
                self.motions[k].predict(
                    self.mode,
                    &self.centers[k],
                    &self.measured[k],
                    self.t_measured,
                    t,
                )
            };
            clearance.place(k, c, present);
        }
    }

    /// Places the dynamic obstacles in `clearance` where they were measured.
    pub fn place_measured(&self, clearance: &mut ArmClearance) {
        for &k in &self.dynamic {
            let m = &self.measured[k];
            clearance.place(k, m.center, m.present);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn waypoints_interpolate_and_hold() {
        let m = Motion::Waypoints {
            points: vec![(0.5, Vector2::new(0.0, 0.0)), (1.5, Vector2::new(1.0, 0.0))],
        };
        assert_eq!(m.offset(0.0), Vector2::zeros());
        assert!((m.offset(1.0).x - 0.5).abs() < 1e-15);
        assert_eq!(m.offset(2.0), Vector2::new(1.0, 0.0));
        assert_eq!(m.velocity(1.0), Vector2::new(1.0, 0.0));
        assert_eq!(m.velocity(2.0), Vector2::zeros());
    }

    #[test]
    fn sinusoid_derivatives_match_differences() {
        let m = Motion::Sinusoid {
            amplitude: Vector2::new(0.1, 0.05),
            period: 0.7,
            phase: 0.3,
        };
        let (t, e) = (0.41, 1e-5);
        let v = (m.offset(t + e) - m.offset(t - e)) / (2.0 * e);
        let a = (m.velocity(t + e) - m.velocity(t - e)) / (2.0 * e);
        assert!((v - m.velocity(t)).norm() < 1e-8);
        assert!((a - m.acceleration(t)).norm() < 1e-6);
    }

    #[test]
    fn constant_velocity_stops_at_the_vanish_and_at_the_sinusoid_turn() {
        let c0 = Point2::new(1.0, 2.0);
        // A sinusoid of amplitude 0.1 m along x, measured at its centre moving at its
        // peak speed: extrapolated 1 s, it would be 0.785 m away; it stays within 0.1 m.
        let sine = ObstacleMotion {
            motion: Motion::Sinusoid {
                amplitude: Vector2::new(0.1, 0.0),
                period: 0.8,
                phase: 0.0,
            },
            appear: 0.0,
            vanish: 0.5,
        };
        let m = sine.state(&c0, 0.0);
        let (c, present) = sine.predict(Prediction::ConstantVelocity, &c0, &m, 0.0, 1.0);
        assert!((c - c0 - Vector2::new(0.1, 0.0)).norm() < 1e-12, "{c}");
        assert!(!present, "predicted present after its vanish");
        let (_, present) = sine.predict(Prediction::ConstantVelocity, &c0, &m, 0.0, 0.4);
        assert!(present);
        // A constant velocity is unbounded, and frozen keeps what it measured.
        let line = ObstacleMotion {
            motion: Motion::ConstantVelocity {
                velocity: Vector2::new(0.5, 0.0),
            },
            ..ObstacleMotion::default()
        };
        let m = line.state(&c0, 0.0);
        let (c, _) = line.predict(Prediction::ConstantVelocity, &c0, &m, 0.0, 2.0);
        assert_eq!(c, c0 + Vector2::new(1.0, 0.0));
    }
}

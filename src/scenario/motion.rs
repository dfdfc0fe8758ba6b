//! The motion keys of `[[obstacles]]` and `[controller] obstacle_prediction`:
//! `motion` (`static`, `constant_velocity`, `sinusoid`, `waypoints`) with its own keys,
//! `appear_s` and `vanish_s` (see [`crate::geometry::motion`]).

use super::raw::{self, Num, Pair, RawController, RawObstacle};
use super::{Cx, ScenarioError};
use crate::geometry::motion::{Motion, ObstacleMotion, Prediction};
use nalgebra::Vector2;

/// The motions a scenario may name.
const MOTIONS: &str = "static, constant_velocity, sinusoid, waypoints";

impl Cx<'_> {
    /// Obstacle `i`'s motion and the interval it exists in.
    pub(super) fn motion(
        &self,
        i: usize,
        t: &RawObstacle,
    ) -> Result<ObstacleMotion, ScenarioError> {
        let key = |k: &str| format!("obstacles[{i}].{k}");
        let name = t.motion.as_deref().unwrap_or("static");
        let allowed = raw::motion_keys(name).ok_or_else(|| {
            self.err(
                &key("motion"),
                format!("\"{name}\" is not a motion; one of {MOTIONS}"),
            )
        })?;
        if let Some(k) = t.motion_given().into_iter().find(|k| !allowed.contains(k)) {
            let has = if allowed.is_empty() {
                "no keys of its own".to_string()
            } else {
                allowed.join(", ")
            };
            return Err(self.err(
                &key(k),
                format!("not a key of motion \"{name}\"; a {name} obstacle has {has}"),
            ));
        }
        let required = |k: &str| {
            let needs: Vec<&str> = allowed
                .iter()
                .copied()
                .filter(|k| *k != "phase_rad")
                .collect();
            self.err(
                &key(k),
                format!("missing; motion \"{name}\" needs {}", needs.join(" and ")),
            )
        };
        let motion = match name {
            "static" => Motion::Static,
            "constant_velocity" => {
                let Pair([vx, vy]) = t.velocity_mps.ok_or_else(|| required("velocity_mps"))?;
                Motion::ConstantVelocity {
                    velocity: Vector2::new(vx, vy),
                }
            }
            "sinusoid" => {
                let Pair([ax, ay]) = t.amplitude_m.ok_or_else(|| required("amplitude_m"))?;
                let Num(period) = t.period_s.ok_or_else(|| required("period_s"))?;
                if period <= 0.0 {
                    return Err(self.err(
                        &key("period_s"),
                        format!("{period} must be a finite number > 0 (s)"),
                    ));
                }
                Motion::Sinusoid {
                    amplitude: Vector2::new(ax, ay),
                    period,
                    phase: t.phase_rad.map_or(0.0, |Num(p)| p),
                }
            }
            _ => self.waypoints(i, t)?,
        };
        let (appear, vanish) = self.lifetime(i, t)?;
        Ok(ObstacleMotion {
            motion,
            appear,
            vanish,
        })
    }

    /// Obstacle `i`'s `appear_s` (default 0) and `vanish_s` (default never), in s: the
    /// interval it exists in.
    fn lifetime(&self, i: usize, t: &RawObstacle) -> Result<(f64, f64), ScenarioError> {
        let key = |k: &str| format!("obstacles[{i}].{k}");
        let appear = match t.appear_s {
            None => 0.0,
            Some(Num(a)) if a >= 0.0 => a,
            Some(Num(a)) => {
                return Err(self.err(
                    &key("appear_s"),
                    format!("{a} must be a finite number ≥ 0 (s)"),
                ))
            }
        };
        let vanish = match t.vanish_s {
            None => f64::INFINITY,
            Some(Num(v)) if v > appear => v,
            Some(Num(v)) => {
                return Err(self.err(
                    &key("vanish_s"),
                    format!("{v} must be a finite number > appear_s = {appear} (s)"),
                ))
            }
        };
        Ok((appear, vanish))
    }

    /// `[[obstacles.waypoints]]`: times strictly increasing from ≥ 0, each with a
    /// centre; no `center_m` or `path_fraction` on the obstacle. Offsets are from the
    /// first waypoint's centre (the obstacle's reference centre).
    fn waypoints(&self, i: usize, t: &RawObstacle) -> Result<Motion, ScenarioError> {
        let key = format!("obstacles[{i}]");
        for (k, given) in [
            ("center_m", t.center_m.is_some()),
            ("path_fraction", t.path_fraction.is_some()),
            ("path_offset_m", t.path_offset_m.is_some()),
        ] {
            if given {
                return Err(self.err(
                    &format!("{key}.{k}"),
                    "a waypoints obstacle takes its centre from its waypoints; leave this key out",
                ));
            }
        }
        let list = t.waypoints.as_deref().unwrap_or(&[]);
        if list.is_empty() {
            return Err(self.err(
                &format!("{key}.waypoints"),
                "missing; motion \"waypoints\" needs at least one [[obstacles.waypoints]] with time_s and center_m",
            ));
        }
        let mut points: Vec<(f64, Vector2<f64>)> = Vec::with_capacity(list.len());
        let mut c0 = Vector2::zeros();
        for (w, p) in list.iter().enumerate() {
            let k = |name: &str| format!("{key}.waypoints[{w}].{name}");
            let Num(time) = p
                .time_s
                .ok_or_else(|| self.err(&k("time_s"), "missing; a time in s, ≥ 0"))?;
            let Pair([x, y]) = p
                .center_m
                .ok_or_else(|| self.err(&k("center_m"), "missing; the centre [x, y] in m"))?;
            let c = Vector2::new(x, y);
            if w == 0 {
                if time < 0.0 {
                    return Err(self.err(&k("time_s"), format!("{time} must be ≥ 0 (s)")));
                }
                c0 = c;
            } else if let Some(&(before, _)) = points.last() {
                if time <= before {
                    return Err(self.err(
                        &k("time_s"),
                        format!(
                            "{time} s must be after the previous waypoint's {before} s (times strictly increasing)"
                        ),
                    ));
                }
            }
            points.push((time, c - c0));
        }
        Ok(Motion::Waypoints { points })
    }

    /// `[controller] obstacle_prediction`: `constant_velocity` (default), `frozen` or
    /// `known`.
    pub(super) fn prediction(&self, t: &RawController) -> Result<Prediction, ScenarioError> {
        match t.obstacle_prediction.as_deref() {
            None => Ok(Prediction::default()),
            Some(name) => Prediction::from_name(name).ok_or_else(|| {
                self.err(
                    "controller.obstacle_prediction",
                    format!(
                        "\"{name}\" is not a prediction; one of constant_velocity, frozen, known"
                    ),
                )
            }),
        }
    }
}

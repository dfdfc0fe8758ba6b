//! Stress on a run: seeded sensor noise on the measured joint state and a seeded
//! torque disturbance (the `[stress]` table of a scenario). Model error is the
//! scenario's `[estimate]` table and the paper's schedule its `controller.preset`.
//!
//! Every sample `j` the controller sees `q̃ = q + σ_q ξ` and `q̇̃ = q̇ + σ_q̇ ξ'`, and the
//! engine gets `Γ + σ_τ ξ''`, held over the sample, with `ξ, ξ', ξ''` independent
//! standard normal pairs (one per joint). Each of the three sources draws from its own
//! stream, so turning one on does not change the others. The streams are [`SplitMix64`]
//! generators seeded from the scenario's seed; normals come from the Box–Muller
//! transform. A source whose σ is zero draws nothing and changes nothing, bit for bit.

use nalgebra::Vector2;

use crate::rng::{mix, SplitMix64};

/// The stress settings of a scenario (all zero: none).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StressSettings {
    /// Standard deviation of the noise on each measured joint angle, in rad.
    pub q_noise: f64,
    /// Standard deviation of the noise on each measured joint velocity, in rad/s.
    pub qd_noise: f64,
    /// Standard deviation of the torque disturbance on each joint, in N·m (white: drawn
    /// anew every sample and held over it).
    pub torque_noise: f64,
    /// Seed of the noise streams.
    pub seed: u64,
}

impl StressSettings {
    /// True when no noise or disturbance is on.
    pub fn is_quiet(&self) -> bool {
        self.q_noise == 0.0 && self.qd_noise == 0.0 && self.torque_noise == 0.0
    }
}

/// The noise and disturbance of one run, sample by sample.
#[derive(Clone, Debug)]
pub struct Stress {
    settings: StressSettings,
    streams: [SplitMix64; 3],
}

impl Stress {
    /// The streams for `settings`.
    pub fn new(settings: StressSettings) -> Self {
        let stream = |k: u64| SplitMix64::new(mix(settings.seed ^ mix(k + 1)));
        Self {
            settings,
            streams: [stream(0), stream(1), stream(2)],
        }
    }

    /// The joint state the controller measures for the true `(q, q̇)` (rad, rad/s).
    pub fn measure(&mut self, q: &Vector2<f64>, qd: &Vector2<f64>) -> (Vector2<f64>, Vector2<f64>) {
        let s = &self.settings;
        let mut qm = *q;
        let mut qdm = *qd;
        if s.q_noise > 0.0 {
            qm += s.q_noise * self.streams[0].normal_pair();
        }
        if s.qd_noise > 0.0 {
            qdm += s.qd_noise * self.streams[1].normal_pair();
        }
        (qm, qdm)
    }

    /// The torque the engine gets for the commanded `tau` (N·m).
    pub fn disturb(&mut self, tau: &Vector2<f64>) -> Vector2<f64> {
        if self.settings.torque_noise > 0.0 {
            tau + self.settings.torque_noise * self.streams[2].normal_pair()
        } else {
            *tau
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quiet_stress_changes_nothing() {
        let mut s = Stress::new(StressSettings::default());
        let q = Vector2::new(0.3, -1.25);
        let qd = Vector2::new(-0.0, 2.0);
        let (qm, qdm) = s.measure(&q, &qd);
        assert_eq!((qm, qdm), (q, qd));
        assert_eq!(s.disturb(&q), q);
    }

    #[test]
    fn streams_do_not_depend_on_each_other() {
        let on = StressSettings {
            q_noise: 1e-4,
            seed: 3,
            ..StressSettings::default()
        };
        let both = StressSettings {
            torque_noise: 0.1,
            ..on
        };
        let (mut a, mut b) = (Stress::new(on), Stress::new(both));
        for _ in 0..10 {
            let q = Vector2::new(1.0, 1.0);
            assert_eq!(a.measure(&q, &q), b.measure(&q, &q));
            b.disturb(&q);
        }
    }
}

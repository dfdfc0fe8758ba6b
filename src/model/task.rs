//! The point-to-point task (eqs. 15–17, Remark 1).
//!
//! A task asks the task-space state `z = [x; ẋ]` to take given values at `L` target
//! samples `1 ≤ w_1 < … < w_L ≤ N`; every other sample is free. `Φ` picks `z(w_1) …
//! z(w_L)` out of `z_T` (eqs. 15–16; `z(0)` is fixed and not picked, ERRATA) and
//! `z_ref` stacks the wanted values (eq. 17). The final target `w_L = N` of the built-in
//! scenarios is "at the target, at rest".
//!
//! Trajectory redundancy (Remark 1, read as in ERRATA) needs `ΦG` of full row rank
//! `p·L` and `m·N > p·L`; for the double integrator that means `w_1 ≥ 2` and
//! `w_{l+1} − w_l ≥ 2`, since each target sets a position and a velocity and one input
//! sample can set only one of them. [`Task::new`] rejects tasks that break it.

/// One target of the task: the full state `z(w) = [x; ẋ]` wanted at sample `w`.
#[derive(Clone, Debug, PartialEq)]
pub struct Target {
    /// The sample index `w`, `1 ≤ w ≤ N`.
    pub sample: usize,
    /// Wanted position, one entry per task axis, in m.
    pub position: Vec<f64>,
    /// Wanted velocity, one entry per task axis, in m/s.
    pub velocity: Vec<f64>,
}

/// Why a task has no trajectory redundancy or is malformed.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum TaskError {
    /// The task has no target.
    #[error("the task has no target")]
    NoTargets,
    /// A target's sample index lies outside `1..=N`.
    #[error("target {index} is at sample {sample}, outside 1..={samples} of the horizon")]
    SampleOutOfRange {
        /// Position of the target in the list (0-based).
        index: usize,
        /// Its sample index.
        sample: usize,
        /// The horizon `N`.
        samples: usize,
    },
    /// Two targets are too close (or out of order) for both position and velocity to be
    /// set: `w_{l+1} − w_l ≥ 2` and `w_1 ≥ 2` are needed.
    #[error(
        "target {index} at sample {sample} is {} sample(s) after {} at sample \
         {previous_sample}; trajectory redundancy needs at least 2 samples between \
         targets to set both position and velocity",
        sample.saturating_sub(*previous_sample),
        before(*index, *previous_sample)
    )]
    TooClose {
        /// Position of the later target in the list (0-based).
        index: usize,
        /// Sample index of the earlier target (0 for the start).
        previous_sample: usize,
        /// Sample index of the later target.
        sample: usize,
    },
    /// A target's position or velocity has the wrong number of axes.
    #[error("target {index} must give {axes} position and {axes} velocity values")]
    WrongAxes {
        /// Position of the target in the list (0-based).
        index: usize,
        /// The number of task axes `m`.
        axes: usize,
    },
    /// A target value is NaN or infinite.
    #[error("target {index} has a value that is NaN or infinite")]
    NotFinite {
        /// Position of the target in the list (0-based).
        index: usize,
    },
}

/// What comes before target `index` at `previous_sample`: the start or the target before.
fn before(index: usize, previous_sample: usize) -> String {
    if previous_sample == 0 && index == 0 {
        "the start".to_string()
    } else {
        format!("target {}", index.saturating_sub(1))
    }
}

/// A validated point-to-point task with trajectory redundancy.
#[derive(Clone, Debug, PartialEq)]
pub struct Task {
    samples: usize,
    axes: usize,
    targets: Vec<Target>,
}

impl Task {
    /// Checks the targets against the horizon `samples` = N and the redundancy condition
    /// of Remark 1 (see the module doc), for `axes` = m task axes.
    ///
    /// ```
    /// use trajred::model::task::{Target, Task};
    /// let at_rest = Target { sample: 600, position: vec![0.54, 2.44], velocity: vec![0.0, 0.0] };
    /// assert!(Task::new(600, 2, vec![at_rest]).is_ok());
    /// let too_early = Target { sample: 1, position: vec![0.0, 0.0], velocity: vec![0.0, 0.0] };
    /// assert!(Task::new(600, 2, vec![too_early]).is_err());
    /// ```
    pub fn new(samples: usize, axes: usize, targets: Vec<Target>) -> Result<Self, TaskError> {
        if targets.is_empty() {
            return Err(TaskError::NoTargets);
        }
        let mut previous = 0;
        for (index, t) in targets.iter().enumerate() {
            if t.position.len() != axes || t.velocity.len() != axes {
                return Err(TaskError::WrongAxes { index, axes });
            }
            if t.position.iter().chain(&t.velocity).any(|v| !v.is_finite()) {
                return Err(TaskError::NotFinite { index });
            }
            if t.sample == 0 || t.sample > samples {
                return Err(TaskError::SampleOutOfRange {
                    index,
                    sample: t.sample,
                    samples,
                });
            }
            if t.sample < previous + 2 {
                return Err(TaskError::TooClose {
                    index,
                    previous_sample: previous,
                    sample: t.sample,
                });
            }
            previous = t.sample;
        }
        Ok(Self {
            samples,
            axes,
            targets,
        })
    }

    /// The horizon `N`.
    pub fn samples(&self) -> usize {
        self.samples
    }

    /// The number of task axes `m`.
    pub fn axes(&self) -> usize {
        self.axes
    }

    /// The targets, in order of their samples.
    pub fn targets(&self) -> &[Target] {
        &self.targets
    }

    /// `z_ref` (eq. 17): the wanted states stacked, `p·L` entries.
    pub fn reference(&self) -> Vec<f64> {
        self.targets
            .iter()
            .flat_map(|t| t.position.iter().chain(&t.velocity).copied())
            .collect()
    }
}

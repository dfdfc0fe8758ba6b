//! Counts of a sweep's (or a fuzz's) runs by how they ended.

use super::{SweepOutcome, SweepRun};
use crate::run::Outcome;

/// Counts of a sweep's runs by how they ended.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Counts {
    /// Runs done (every placement, rejected ones included).
    pub done: usize,
    /// Runs that reached the target.
    pub reached: usize,
    /// Runs whose target was blocked.
    pub blocked: usize,
    /// Runs the safety filter stopped short.
    pub stopped: usize,
    /// Runs that missed (final error or speed above tolerance).
    pub missed: usize,
    /// Placements rejected as bad input.
    pub rejected: usize,
    /// Runs that could not be set up.
    pub failed: usize,
    /// Runs that panicked (an internal error).
    pub panicked: usize,
    /// Runs with at least one contact step.
    pub touched: usize,
    /// Runs in which the safety filter intervened at least once.
    pub filtered: usize,
}

impl Counts {
    /// Counts one run.
    pub fn add(&mut self, r: &SweepRun) {
        self.count(r.outcome, r.contact_steps, r.filter_interventions);
    }

    /// Counts one run that ended as `outcome`, with `contact_steps` rows in contact
    /// and `filter_interventions` rows where the safety filter changed the command
    /// (for runs that are not sweep placements, such as `trajred fuzz`'s scenes).
    pub fn count(
        &mut self,
        outcome: SweepOutcome,
        contact_steps: usize,
        filter_interventions: usize,
    ) {
        self.done += 1;
        match outcome {
            SweepOutcome::Run(Outcome::Reached) => self.reached += 1,
            SweepOutcome::Run(Outcome::Blocked) => self.blocked += 1,
            SweepOutcome::Run(Outcome::Stopped) => self.stopped += 1,
            SweepOutcome::Run(Outcome::Missed) => self.missed += 1,
            // Its state broke down: counted with the failures (exit status 1).
            SweepOutcome::Run(Outcome::Diverged) => self.failed += 1,
            SweepOutcome::Rejected => self.rejected += 1,
            SweepOutcome::Failed => self.failed += 1,
            SweepOutcome::Panicked => self.panicked += 1,
        }
        self.touched += usize::from(contact_steps > 0);
        self.filtered += usize::from(filter_interventions > 0);
    }

    /// The counts of `runs`.
    pub fn of<'a>(runs: impl IntoIterator<Item = &'a SweepRun>) -> Self {
        let mut c = Self::default();
        for r in runs {
            c.add(r);
        }
        c
    }
}

impl std::fmt::Display for Counts {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "reached {}, blocked {}, stopped {}, missed {}, rejected {}, touched {}, filter on in {}",
            self.reached,
            self.blocked,
            self.stopped,
            self.missed,
            self.rejected,
            self.touched,
            self.filtered
        )?;
        if self.failed > 0 {
            write!(f, ", failed {}", self.failed)?;
        }
        if self.panicked > 0 {
            write!(f, ", panicked {}", self.panicked)?;
        }
        Ok(())
    }
}

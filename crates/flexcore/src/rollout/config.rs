//! Timing and integration settings of a batch.

use crate::error::ParamError;
use crate::integrate::IntegratorKind;

/// Timing and integration settings of a batch.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RolloutConfig {
    /// Sample interval (s).
    pub dt: f64,
    /// Number of sample intervals; the rollout ends at `t = steps * dt`.
    pub steps: usize,
    /// Control period in sample intervals (>= 1).
    pub control_every: usize,
    /// Recording stride in sample intervals; 0 records nothing.
    pub record_every: usize,
    pub integrator: IntegratorKind,
    /// A rollout whose state has a component with `|x_i| > state_bound` is flagged diverged.
    pub state_bound: f64,
    /// The study-wide index of the batch's first rollout: row `i` is reset as rollout
    /// `first_rollout + i` (the index a controller's noise stream and a population's member
    /// follow), so a study run in chunks gives every rollout the results it has in one batch.
    pub first_rollout: usize,
    /// The number of rollouts of the whole study this batch is a chunk of (`None`: the batch
    /// is the study): what controllers with per-rollout data (a population's members, an
    /// open-loop input per rollout) are checked against.
    pub study_rollouts: Option<usize>,
}

impl RolloutConfig {
    pub fn new(dt: f64, steps: usize, integrator: IntegratorKind) -> Self {
        Self {
            dt,
            steps,
            control_every: 1,
            record_every: 1,
            integrator,
            state_bound: 1e6,
            first_rollout: 0,
            study_rollouts: None,
        }
    }

    /// Number of records per rollout, `T`.
    pub fn n_records(&self) -> usize {
        self.steps
            .checked_div(self.record_every)
            .map_or(0, |n| n + 1)
    }

    /// Number of control periods that start inside the rollout.
    pub fn n_control_steps(&self) -> usize {
        self.steps.div_ceil(self.control_every.max(1))
    }

    /// Time of record `j` (s).
    pub fn record_time(&self, j: usize) -> f64 {
        (j * self.record_every) as f64 * self.dt
    }

    /// The study size the batch's controllers are checked against, after checking that the
    /// batch's `n` rollouts from `first_rollout` lie inside it.
    pub fn study_size(&self, n: usize) -> Result<usize, ParamError> {
        let end = self.first_rollout.saturating_add(n);
        match self.study_rollouts {
            None if self.first_rollout == 0 => Ok(n),
            None => Err(ParamError::new(
                "first_rollout",
                self.first_rollout,
                "0 unless the study's size is given (study_rollouts)",
            )),
            Some(total) if end <= total => Ok(total),
            Some(total) => Err(ParamError::new(
                "study_rollouts",
                total,
                format!("at least first_rollout + N = {end}"),
            )),
        }
    }

    pub fn validate(&self) -> Result<(), ParamError> {
        if !(self.dt.is_finite() && self.dt > 0.0) {
            return Err(ParamError::new("dt", self.dt, "a finite number > 0 (s)"));
        }
        if self.steps == 0 {
            return Err(ParamError::new("steps", 0, "an integer >= 1"));
        }
        if self.control_every == 0 {
            return Err(ParamError::new("control_every", 0, "an integer >= 1"));
        }
        if self.state_bound.is_nan() || self.state_bound <= 0.0 {
            return Err(ParamError::new(
                "state_bound",
                self.state_bound,
                "a number > 0",
            ));
        }
        if let IntegratorKind::DormandPrince(o) = self.integrator {
            if !(o.rtol > 0.0 && o.rtol.is_finite()) {
                return Err(ParamError::new("rtol", o.rtol, "a finite number > 0"));
            }
            if !(o.atol > 0.0 && o.atol.is_finite()) {
                return Err(ParamError::new("atol", o.atol, "a finite number > 0"));
            }
        }
        Ok(())
    }
}

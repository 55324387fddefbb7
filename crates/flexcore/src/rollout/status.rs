//! How a rollout ended, and the NaN records after a failure.

use super::RolloutConfig;

/// How a rollout ended. The numeric codes are what the Python layer sees.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u8)]
pub enum StatusCode {
    Ok = 0,
    /// A state or input became NaN or infinite.
    NonFinite = 1,
    /// A state component exceeded `state_bound`.
    Diverged = 2,
    /// The model could not be evaluated (mass matrix not positive definite).
    ModelError = 3,
    /// The adaptive integrator failed (step-size underflow, too many steps).
    StepFailure = 4,
    /// The batch was cancelled (Ctrl-C) before this rollout finished.
    Cancelled = 5,
}

impl StatusCode {
    pub fn name(self) -> &'static str {
        match self {
            StatusCode::Ok => "ok",
            StatusCode::NonFinite => "non_finite",
            StatusCode::Diverged => "diverged",
            StatusCode::ModelError => "model_error",
            StatusCode::StepFailure => "step_failure",
            StatusCode::Cancelled => "cancelled",
        }
    }
}

/// The end of a rollout: its status and, unless ok, the step at which it stopped
/// (the record time index is `step / record_every`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RolloutStatus {
    pub code: StatusCode,
    pub step: usize,
}

impl RolloutStatus {
    pub const OK: RolloutStatus = RolloutStatus {
        code: StatusCode::Ok,
        step: 0,
    };
}

/// Fills the records from index `from_record` on with NaN (after a failure).
pub fn poison_records(rec: &mut [f64], width: usize, from_record: usize) {
    let start = (from_record * width).min(rec.len());
    rec[start..].fill(f64::NAN);
}

/// First record index not yet written when a rollout stops at `step`.
pub fn first_unwritten_record(cfg: &RolloutConfig, step: usize) -> usize {
    if cfg.record_every == 0 {
        0
    } else {
        step.div_ceil(cfg.record_every)
    }
}

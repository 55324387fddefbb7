//! The batch rollout engine.
//!
//! A batch is `N` independent rollouts of one model type (one shared model, or one model per
//! rollout for Monte Carlo parameter studies) under one controller. Rollouts run in parallel
//! with rayon; each worker owns its model workspace, integrator buffers and controller
//! instance, made once, so the step loop allocates nothing. A rollout's result depends only on
//! its own inputs (its row of `x0`, its model, its index), never on the thread that ran it or
//! on what that thread ran before: results are bit-identical for any thread count and chunking.
//!
//! Timing: the state is advanced in sample intervals of `dt`; the controller is evaluated every
//! `control_every` intervals and its output held (zero-order hold); every `record_every`
//! intervals `(x, u)` is recorded, so record `j` is at `t = j * record_every * dt` and record 0
//! is `x0`. `u` at a record is the input applied from that time on (at the final record, the
//! input held over the last interval). `record_every = 0` records
//! nothing (summary mode: final state and status only, constant memory per rollout).
//!
//! A rollout that fails (non-finite state or input, a state component beyond `state_bound`,
//! a model error such as a mass matrix that lost definiteness, an adaptive-step failure) stops,
//! is flagged with the step at which the bad state appeared, and its remaining records are NaN;
//! its `x_final` is the last good state. The other rollouts carry on. An overflow inside an
//! integrator stage is `NonFinite` (a blow-up); `ModelError` is kept for a truly invalid model
//! state (a finite mass matrix that is not positive definite).
//!
//! Cancellation (Ctrl-C) is polled before every step, so even a control period of millions of
//! steps stops at once; a cancelled rollout's later records are left unwritten (not filled
//! with NaN), since its caller discards a cancelled batch.

mod actuation;
mod batch;
mod config;
mod lane_control;
mod lane_driver;
mod lane_instances;
mod lane_mlp;
mod lanes;
mod lanes_chain;
mod lanes_flexible;
mod lanes_flexible_joint;
mod lanes_rk4;
mod lockstep;
mod outputs;
mod pool;
mod records_alloc;
mod records_cache;
mod simulator;
mod status;
mod step_team;
mod stepper;

pub use batch::{
    check_batch, run_batch, run_batch_recording, run_one, split_slots, BatchOutput, RolloutSlot,
};
pub use config::RolloutConfig;
pub use lockstep::{Lockstep, Recorded};
pub use outputs::{split_output, OutputName, OutputSet, Quantity};
pub use pool::{cached_pools, thread_pool, MAX_CACHED_POOLS};
pub use records_alloc::{huge_pages_enabled, zeroed_records, HUGE_PAGES_FROM};
pub use records_cache::{
    cached_record_bytes, record_buffer, record_cache_budget, release_cached_records,
    return_record_buffer, CACHED_FROM,
};
pub use simulator::Simulator;
pub use status::{first_unwritten_record, poison_records, RolloutStatus, StatusCode};
pub use stepper::Stepper;

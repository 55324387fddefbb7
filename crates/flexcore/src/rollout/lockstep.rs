//! Lockstep batches: every rollout advances one control period, then the caller computes the
//! next inputs for the whole batch at once. This serves controllers that live outside Rust
//! (a Python callable `(N, nx) -> (N, nu)`), at the price of one synchronisation per period.
//! The stepping code is the same [`Stepper`] as in [`run_batch`](super::run_batch), so both modes
//! give the same trajectories for the same inputs.

use super::outputs::OutputSet;
use super::{
    check_batch, first_unwritten_record, poison_records, BatchOutput, RolloutConfig, RolloutStatus,
    StatusCode, Stepper,
};
use crate::error::ParamError;
use crate::model::Mechanism;
use rayon::prelude::*;
use std::sync::atomic::AtomicBool;

/// `(x (N, T, nx), u (N, T, nu), x_final (N, nx), status (N,))` of a finished batch.
pub type Recorded = (Vec<f64>, Vec<f64>, Vec<f64>, Vec<RolloutStatus>);

/// Per-rollout state of a lockstep batch.
struct Lane<'m, M: Mechanism> {
    stepper: Stepper<'m, M>,
    x: Vec<f64>,
    u: Vec<f64>,
    scratch: Vec<f64>,
    status: RolloutStatus,
}

/// A batch advanced one control period at a time. Buffers are allocated once in
/// [`Lockstep::new`].
pub struct Lockstep<'m, M: Mechanism> {
    cfg: RolloutConfig,
    nx: usize,
    nu: usize,
    n_records: usize,
    lanes: Vec<Lane<'m, M>>,
    rec_x: Vec<f64>,
    rec_u: Vec<f64>,
    step: usize,
    k: usize,
}

impl<'m, M: Mechanism> Lockstep<'m, M> {
    pub fn new(
        models: &'m [M],
        nu: usize,
        x0: &[f64],
        cfg: RolloutConfig,
    ) -> Result<Self, ParamError> {
        let nx = models.first().map(|m| m.nx()).unwrap_or(0);
        let n_guess = x0.len().checked_div(nx).unwrap_or(0);
        let t = cfg.n_records();
        let records = (vec![0.0; n_guess * t * nx], vec![0.0; n_guess * t * nu]);
        Self::with_records(models, nu, x0, cfg, records)
    }

    /// [`new`](Self::new) recording into the buffers `records = (x (N*T*nx), u (N*T*nu))` the
    /// caller allocated (e.g. fallibly, to turn a refused allocation into an error instead of
    /// an abort, or from the record cache: their contents do not matter, every element is
    /// written unless the batch is cancelled).
    pub fn with_records(
        models: &'m [M],
        nu: usize,
        x0: &[f64],
        cfg: RolloutConfig,
        records: (Vec<f64>, Vec<f64>),
    ) -> Result<Self, ParamError> {
        let nx = models.first().map(|m| m.nx()).unwrap_or(0);
        let n_guess = x0.len().checked_div(nx).unwrap_or(0);
        let t = cfg.n_records();
        // Validate with output views of the right sizes.
        let (mut ex, mut eu) = records;
        let mut ef = vec![0.0; n_guess * nx];
        let mut es = vec![RolloutStatus::OK; n_guess];
        let n = check_batch(
            models,
            &cfg,
            x0,
            nu,
            &BatchOutput {
                x: &mut ex,
                u: &mut eu,
                x_final: &mut ef,
                status: &mut es,
            },
        )?;
        let lanes = (0..n)
            .map(|i| {
                let model = &models[if models.len() == 1 { 0 } else { i }];
                Lane {
                    stepper: Stepper::new(model, cfg.integrator),
                    x: x0[i * nx..(i + 1) * nx].to_vec(),
                    u: vec![0.0; nu],
                    scratch: vec![0.0; nx],
                    status: RolloutStatus::OK,
                }
            })
            .collect();
        Ok(Self {
            cfg,
            nx,
            nu,
            n_records: t,
            lanes,
            rec_x: ex,
            rec_u: eu,
            step: 0,
            k: 0,
        })
    }

    pub fn n_rollouts(&self) -> usize {
        self.lanes.len()
    }

    /// `(k, t)` of the next control period, or `None` when the batch is done.
    pub fn next_control(&self) -> Option<(usize, f64)> {
        (self.step < self.cfg.steps).then_some((self.k, self.step as f64 * self.cfg.dt))
    }

    /// Current states, row-major `(N, nx)` (failed rollouts hold their last good state).
    pub fn states_into(&self, out: &mut [f64]) {
        for (i, lane) in self.lanes.iter().enumerate() {
            out[i * self.nx..(i + 1) * self.nx].copy_from_slice(&lane.x);
        }
    }

    /// Applies inputs `u (N, nu)` for one control period and advances every live rollout.
    pub fn advance(&mut self, u: &[f64]) {
        self.advance_cancellable(u, &AtomicBool::new(false));
    }

    /// [`advance`](Self::advance) that stops every rollout within one step once `cancel` is
    /// set (their status becomes `Cancelled`; the batch is then meant to be discarded).
    pub fn advance_cancellable(&mut self, u: &[f64], cancel: &AtomicBool) {
        let (cfg, nx, nu, t) = (self.cfg, self.nx, self.nu, self.n_records);
        let from = self.step;
        let to = (from + cfg.control_every).min(cfg.steps);
        let rec_x_rows: Vec<&mut [f64]> = if t == 0 {
            self.lanes.iter().map(|_| <&mut [f64]>::default()).collect()
        } else {
            self.rec_x.chunks_mut(t * nx).collect()
        };
        let rec_u_rows: Vec<&mut [f64]> = if t == 0 || nu == 0 {
            self.lanes.iter().map(|_| <&mut [f64]>::default()).collect()
        } else {
            self.rec_u.chunks_mut(t * nu).collect()
        };
        self.lanes
            .par_iter_mut()
            .zip(rec_x_rows)
            .zip(rec_u_rows)
            .enumerate()
            .for_each(|(i, ((lane, rx), ru))| {
                if lane.status.code != StatusCode::Ok {
                    return;
                }
                lane.u.copy_from_slice(&u[i * nu..(i + 1) * nu]);
                if lane.u.iter().any(|v| !v.is_finite()) {
                    lane.status = RolloutStatus {
                        code: StatusCode::NonFinite,
                        step: from,
                    };
                } else {
                    lane.stepper.actuate(&mut lane.u);
                    if let Err(s) = lane.stepper.run_steps_cancellable(
                        &cfg,
                        &mut lane.x,
                        &lane.u,
                        from,
                        to,
                        rx,
                        ru,
                        &mut lane.scratch,
                        cancel,
                    ) {
                        lane.status = s;
                    }
                }
                if lane.status.code != StatusCode::Ok && lane.status.code != StatusCode::Cancelled {
                    let j = first_unwritten_record(&cfg, lane.status.step);
                    poison_records(rx, nx, j);
                    poison_records(ru, nu, j);
                }
            });
        self.step = to;
        self.k += 1;
    }

    /// Marks every unfinished rollout as cancelled (e.g. after Ctrl-C). Their records after
    /// the current step are left as they are (zero), not filled with NaN: a cancelled batch is
    /// discarded, and filling gigabytes would delay the interrupt.
    pub fn cancel(&mut self) {
        for lane in self.lanes.iter_mut() {
            if lane.status.code == StatusCode::Ok {
                lane.status = RolloutStatus {
                    code: StatusCode::Cancelled,
                    step: self.step,
                };
            }
        }
        self.step = self.cfg.steps;
    }

    /// [`finish`](Self::finish), then the recorded `outputs`, `y (N, T, ny)`, evaluated from
    /// the recorded states (in parallel over rollouts, in the current rayon pool).
    pub fn finish_recording(self, outputs: &OutputSet) -> (Recorded, Vec<f64>) {
        let (cfg, nx, t, ny) = (self.cfg, self.nx, self.n_records, outputs.ny());
        let models: Vec<&'m M> = self.lanes.iter().map(|l| l.stepper.model()).collect();
        let recorded = self.finish();
        let mut y = vec![0.0; models.len() * t * ny];
        if t > 0 && ny > 0 {
            let (x, status) = (&recorded.0, &recorded.3);
            y.par_chunks_mut(t * ny)
                .zip(x.par_chunks(t * nx))
                .enumerate()
                .for_each_init(
                    || (models[0].make_data(), vec![0.0; outputs.scratch_len()]),
                    |(data, scratch), (i, (yi, xi))| {
                        outputs.record(models[i], data, scratch, &cfg, status[i], xi, yi);
                    },
                );
        }
        (recorded, y)
    }

    /// Writes the final records and returns `(x (N,T,nx), u (N,T,nu), x_final (N,nx), status)`.
    pub fn finish(mut self) -> Recorded {
        let (cfg, nx, nu, t) = (self.cfg, self.nx, self.nu, self.n_records);
        let mut x_final = vec![0.0; self.lanes.len() * nx];
        let mut status = Vec::with_capacity(self.lanes.len());
        for (i, lane) in self.lanes.iter().enumerate() {
            if lane.status.code == StatusCode::Ok && t > 0 && cfg.steps % cfg.record_every == 0 {
                let j = t - 1;
                self.rec_x[(i * t + j) * nx..(i * t + j + 1) * nx].copy_from_slice(&lane.x);
                self.rec_u[(i * t + j) * nu..(i * t + j + 1) * nu].copy_from_slice(&lane.u);
            }
            x_final[i * nx..(i + 1) * nx].copy_from_slice(&lane.x);
            status.push(lane.status);
        }
        (self.rec_x, self.rec_u, x_final, status)
    }
}

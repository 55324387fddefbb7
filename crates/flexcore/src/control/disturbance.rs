//! Disturbances for rollouts, as a combinator around any controller: input disturbances are
//! added to the inner controller's output (a torque at a chosen input), measurement
//! disturbances to the state the inner controller sees (a chosen state component), and
//! generalized-force disturbances to the dynamics themselves, `M qdd + h = B u + e_k d(t)` on
//! any coordinate `k` (a joint or a modal coordinate of a flexible link): the batch engine
//! adds them (`Controller::has_generalized_force`), so no model needs an input for them.
//!
//! Each disturbance is a row of one of three tables, its first two columns the channel
//! (`0`: input, `1`: measurement, `2`: generalized force) and the index (an input `< nu`, a
//! state component `< nx` or a coordinate `< nq = nx / 2`):
//!
//! * `steps` `(k, 4)`: `[channel, index, t_on, amplitude]`, `amplitude` from `t_on` on.
//! * `pulses` `(k, 5)`: `[channel, index, t_on, duration, amplitude]`, `amplitude` on
//!   `[t_on, t_on + duration)`.
//! * `noise` `(k, 4)`: `[channel, index, std, bandwidth]`: band-limited Gaussian noise, a
//!   first-order low-pass (Ornstein-Uhlenbeck) process of standard deviation `std` and corner
//!   frequency `bandwidth` (rad/s) sampled exactly at the control times
//!   (`n_k = a n_{k-1} + sqrt(1 - a^2) std g_k`, `a = exp(-bandwidth (t_k - t_{k-1}))`, started
//!   in its stationary distribution) and held over the control period. `g_k` depends only on
//!   `(seed, rollout, k, row)` (`observer::counter_gaussian`), so every rollout of a batch has
//!   its own reproducible realization, identical for any thread count.
//!
//! Amplitudes are in the units of the channel: N m for an input, the state's unit for a
//! measurement, the coordinate's generalized force for a coordinate (N m for a joint angle;
//! for a modal coordinate the force whose work is `d * delta_k`). A generalized force is held
//! over the control period like the input. Times are rollout times (s).

// Index loops read as the matrix algebra they implement.
#![allow(clippy::needless_range_loop)]

use super::linalg::check_finite_all;
use super::observer::counter_gaussian;
use super::registry::{shape_str, Built, KindSpec, ParamDefault, ParamSpec, ParamType, Params};
use super::wrapper::{Inner, Wrapper, WrapperState};
use super::Controller;
use crate::error::ParamError;
use std::sync::Arc;

/// Where a disturbance acts.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Channel {
    /// Added to input `index` (N m).
    Input,
    /// Added to state component `index` as the inner controller measures it.
    Measurement,
    /// A generalized force on coordinate `index` of `q`, added to the dynamics.
    Coordinate,
}

/// One disturbance signal.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Signal {
    Step {
        t_on: f64,
        amplitude: f64,
    },
    Pulse {
        t_on: f64,
        duration: f64,
        amplitude: f64,
    },
    Noise {
        std: f64,
        bandwidth: f64,
    },
}

/// A disturbance: a signal on a channel's component.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Disturbance {
    pub channel: Channel,
    pub index: usize,
    pub signal: Signal,
}

/// `inner` with disturbances on its input and its measurement (see the module docs).
#[derive(Clone)]
pub struct Disturbed {
    inner: Arc<dyn Controller>,
    items: Vec<Disturbance>,
    seed: u64,
    rollout_offset: u64,
}

impl Disturbed {
    /// Checks each disturbance's index against the inner controller's sizes and its numbers.
    pub fn new(
        inner: Arc<dyn Controller>,
        items: Vec<Disturbance>,
        seed: u64,
    ) -> Result<Self, ParamError> {
        let (nu, nx) = (inner.nu(), inner.nx());
        for (i, d) in items.iter().enumerate() {
            let (limit, what) = match d.channel {
                Channel::Input => (nu, "an input index < nu"),
                Channel::Measurement => (nx, "a state index < nx"),
                Channel::Coordinate => (nx / 2, "a coordinate index < nq"),
            };
            if d.index >= limit {
                return Err(ParamError::new(
                    format!("disturbance {i} index"),
                    d.index,
                    format!("{what} = {limit}"),
                ));
            }
            match d.signal {
                Signal::Step { t_on, amplitude } => {
                    check_finite_all(&format!("disturbance {i} (step)"), &[t_on, amplitude])?
                }
                Signal::Pulse {
                    t_on,
                    duration,
                    amplitude,
                } => {
                    check_finite_all(
                        &format!("disturbance {i} (pulse)"),
                        &[t_on, duration, amplitude],
                    )?;
                    if duration < 0.0 {
                        return Err(ParamError::new(
                            format!("disturbance {i} duration"),
                            duration,
                            "a finite number >= 0 (s)",
                        ));
                    }
                }
                Signal::Noise { std, bandwidth } => {
                    if !(std.is_finite() && std >= 0.0) {
                        return Err(ParamError::new(
                            format!("disturbance {i} std"),
                            std,
                            "a finite number >= 0",
                        ));
                    }
                    if !(bandwidth.is_finite() && bandwidth > 0.0) {
                        return Err(ParamError::new(
                            format!("disturbance {i} bandwidth"),
                            bandwidth,
                            "a finite number > 0 (rad/s)",
                        ));
                    }
                }
            }
        }
        Ok(Self {
            inner,
            items,
            seed,
            rollout_offset: 0,
        })
    }

    /// The same disturbances, the noise of rollout `r` being that of rollout `r + offset`.
    pub fn with_rollout_offset(mut self, offset: u64) -> Self {
        self.rollout_offset = offset;
        self
    }

    fn has_channel(&self, channel: Channel) -> bool {
        self.items.iter().any(|d| d.channel == channel)
    }
}

/// A [`Disturbed`] instance's state: the measured state, the force, the noise processes.
pub struct DisturbedState<'a> {
    owner: &'a Disturbed,
    measured: Vec<f64>,
    /// `(nq,)` generalized force of the current control period.
    force: Vec<f64>,
    /// Whether any disturbance is a generalized force.
    forced: bool,
    /// Current value of each noise item (0 for the others).
    noise: Vec<f64>,
    rollout: u64,
    t_prev: f64,
    started: bool,
}

impl DisturbedState<'_> {
    /// Advances the noise processes to step `k` (time `t`).
    fn advance_noise(&mut self, k: usize, t: f64) {
        let o = self.owner;
        for (row, d) in o.items.iter().enumerate() {
            if let Signal::Noise { std, bandwidth } = d.signal {
                let g = counter_gaussian(o.seed, self.rollout, k as u64, row as u64);
                self.noise[row] = if self.started {
                    let a = (-bandwidth * (t - self.t_prev)).exp();
                    a * self.noise[row] + (1.0 - a * a).max(0.0).sqrt() * std * g
                } else {
                    std * g
                };
            }
        }
        self.t_prev = t;
        self.started = true;
    }

    fn value(&self, row: usize, t: f64) -> f64 {
        match self.owner.items[row].signal {
            Signal::Step { t_on, amplitude } => {
                if t >= t_on {
                    amplitude
                } else {
                    0.0
                }
            }
            Signal::Pulse {
                t_on,
                duration,
                amplitude,
            } => {
                if t >= t_on && t < t_on + duration {
                    amplitude
                } else {
                    0.0
                }
            }
            Signal::Noise { .. } => self.noise[row],
        }
    }
}

impl WrapperState for DisturbedState<'_> {
    fn restart(&mut self, rollout: usize, _x0: &[f64]) {
        self.rollout = (rollout as u64).wrapping_add(self.owner.rollout_offset);
        self.noise.fill(0.0);
        self.started = false;
    }
    fn control(&mut self, inner: &mut Inner, k: usize, t: f64, x: &[f64], u: &mut [f64]) {
        self.advance_noise(k, t);
        self.measured.copy_from_slice(x);
        for row in 0..self.owner.items.len() {
            let d = self.owner.items[row];
            if d.channel == Channel::Measurement {
                self.measured[d.index] += self.value(row, t);
            }
        }
        inner.control(k, t, &self.measured, u);
        self.force.fill(0.0);
        for row in 0..self.owner.items.len() {
            let d = self.owner.items[row];
            match d.channel {
                Channel::Input => u[d.index] += self.value(row, t),
                Channel::Coordinate => self.force[d.index] += self.value(row, t),
                Channel::Measurement => {}
            }
        }
    }
    fn generalized_force(&self) -> Option<&[f64]> {
        self.forced.then_some(&self.force[..])
    }
}

impl Wrapper for Disturbed {
    fn inner(&self) -> &dyn Controller {
        &*self.inner
    }
    type State<'a> = DisturbedState<'a>;
    fn state(&self) -> DisturbedState<'_> {
        DisturbedState {
            owner: self,
            measured: vec![0.0; self.inner.nx()],
            force: vec![0.0; self.inner.nx() / 2],
            forced: self.adds_generalized_force(),
            noise: vec![0.0; self.items.len()],
            rollout: 0,
            t_prev: 0.0,
            started: false,
        }
    }
    fn adds_generalized_force(&self) -> bool {
        self.has_channel(Channel::Coordinate)
    }
}

/// Registry description of [`Disturbed`].
pub const DISTURBED: KindSpec = KindSpec {
    name: "disturbed",
    doc: "inner with disturbances: steps, pulses and band-limited noise added to its input \
          (channel 0), to the state it measures (channel 1) or as a generalized force on a \
          coordinate of q, joint or modal (channel 2), seeded per rollout.",
    needs_model: false,
    params: &[
        ParamSpec::new(
            "inner",
            ParamType::Controller,
            "",
            "the disturbed controller",
        ),
        ParamSpec::new(
            "steps",
            ParamType::Matrix,
            "s; channel units",
            "(k, 4) rows [channel, index, t_on, amplitude]",
        )
        .optional(),
        ParamSpec::new(
            "pulses",
            ParamType::Matrix,
            "s; channel units",
            "(k, 5) rows [channel, index, t_on, duration, amplitude]",
        )
        .optional(),
        ParamSpec::new(
            "noise",
            ParamType::Matrix,
            "channel units; rad/s",
            "(k, 4) rows [channel, index, std, bandwidth]",
        )
        .optional(),
        ParamSpec::new(
            "seed",
            ParamType::Count,
            "",
            "noise seed (with the rollout index)",
        )
        .default(ParamDefault::Count(0)),
        ParamSpec::new(
            "rollout_offset",
            ParamType::Count,
            "",
            "added to the rollout index of the noise (a part of a split batch)",
        )
        .default(ParamDefault::Count(0)),
    ],
};

fn rows<'a>(p: &'a Params, name: &'static str, width: usize) -> Result<Vec<&'a [f64]>, ParamError> {
    if !p.has(name) {
        return Ok(Vec::new());
    }
    let (d, s) = p.array(name)?;
    match s {
        [_, w] if *w == width => Ok(d.chunks(width).collect()),
        [0] => Ok(Vec::new()),
        _ => Err(ParamError::new(
            name,
            format!("shape {}", shape_str(s)),
            format!("shape (k, {width})"),
        )),
    }
}

fn head(name: &str, i: usize, row: &[f64]) -> Result<(Channel, usize), ParamError> {
    let channel = match row[0] {
        0.0 => Channel::Input,
        1.0 => Channel::Measurement,
        2.0 => Channel::Coordinate,
        c => {
            return Err(ParamError::new(
                format!("{name}[{i}, 0]"),
                c,
                "a channel: 0 (input), 1 (measurement) or 2 (generalized force)",
            ))
        }
    };
    let index = row[1];
    if !(index.is_finite() && index >= 0.0 && index.fract() == 0.0) {
        return Err(ParamError::new(
            format!("{name}[{i}, 1]"),
            index,
            "an index: an integer >= 0",
        ));
    }
    Ok((channel, index as usize))
}

/// Builds [`DISTURBED`].
pub fn build_disturbed(p: &Params) -> Result<Built, ParamError> {
    let mut items = Vec::new();
    for (i, r) in rows(p, "steps", 4)?.into_iter().enumerate() {
        let (channel, index) = head("steps", i, r)?;
        let signal = Signal::Step {
            t_on: r[2],
            amplitude: r[3],
        };
        items.push(Disturbance {
            channel,
            index,
            signal,
        });
    }
    for (i, r) in rows(p, "pulses", 5)?.into_iter().enumerate() {
        let (channel, index) = head("pulses", i, r)?;
        let signal = Signal::Pulse {
            t_on: r[2],
            duration: r[3],
            amplitude: r[4],
        };
        items.push(Disturbance {
            channel,
            index,
            signal,
        });
    }
    for (i, r) in rows(p, "noise", 4)?.into_iter().enumerate() {
        let (channel, index) = head("noise", i, r)?;
        let signal = Signal::Noise {
            std: r[2],
            bandwidth: r[3],
        };
        items.push(Disturbance {
            channel,
            index,
            signal,
        });
    }
    Ok(Built::new(
        Disturbed::new(p.controller("inner")?, items, p.count("seed")?)?
            .with_rollout_offset(p.count("rollout_offset")?),
    ))
}

#[cfg(test)]
mod tests {
    use super::super::ZeroInput;
    use super::*;

    #[test]
    fn steps_and_pulses_add_to_the_input() {
        let inner: Arc<dyn Controller> = Arc::new(ZeroInput::new(2, 1));
        let items = vec![
            Disturbance {
                channel: Channel::Input,
                index: 0,
                signal: Signal::Step {
                    t_on: 1.0,
                    amplitude: 2.0,
                },
            },
            Disturbance {
                channel: Channel::Input,
                index: 0,
                signal: Signal::Pulse {
                    t_on: 0.5,
                    duration: 0.25,
                    amplitude: -1.0,
                },
            },
        ];
        let c = Disturbed::new(inner, items, 0).unwrap();
        let mut inst = c.instance();
        inst.reset(0, &[0.0, 0.0]);
        let mut u = [0.0];
        let mut at = |k: usize, t: f64| {
            inst.control(k, t, &[0.0, 0.0], &mut u);
            u[0]
        };
        assert_eq!(at(0, 0.0), 0.0);
        assert_eq!(at(1, 0.6), -1.0);
        assert_eq!(at(2, 0.75), 0.0);
        assert_eq!(at(3, 1.0), 2.0);
    }

    #[test]
    fn a_coordinate_force_is_held_apart_from_the_input() {
        // nx = 4: two coordinates. A step on coordinate 1 and a pulse on coordinate 0 go to
        // the generalized force, not to u.
        let inner: Arc<dyn Controller> = Arc::new(ZeroInput::new(4, 1));
        let items = vec![
            Disturbance {
                channel: Channel::Coordinate,
                index: 1,
                signal: Signal::Step {
                    t_on: 0.5,
                    amplitude: 3.0,
                },
            },
            Disturbance {
                channel: Channel::Coordinate,
                index: 0,
                signal: Signal::Pulse {
                    t_on: 0.0,
                    duration: 0.75,
                    amplitude: -1.0,
                },
            },
        ];
        let c = Disturbed::new(inner, items, 0).unwrap();
        assert!(c.has_generalized_force());
        let mut inst = c.instance();
        inst.reset(0, &[0.0; 4]);
        let mut u = [0.0];
        for (k, t, want) in [
            (0, 0.0, [-1.0, 0.0]),
            (1, 0.5, [-1.0, 3.0]),
            (2, 1.0, [0.0, 3.0]),
        ] {
            inst.control(k, t, &[0.0; 4], &mut u);
            assert_eq!(u, [0.0], "t = {t}");
            assert_eq!(inst.generalized_force(), Some(&want[..]), "t = {t}");
        }
        let input_only = Disturbed::new(Arc::new(ZeroInput::new(4, 1)), vec![], 0).unwrap();
        assert!(!input_only.has_generalized_force());
        assert_eq!(input_only.instance().generalized_force(), None);
        let beyond = Disturbance {
            channel: Channel::Coordinate,
            index: 2,
            signal: Signal::Step {
                t_on: 0.0,
                amplitude: 1.0,
            },
        };
        let e = Disturbed::new(Arc::new(ZeroInput::new(4, 1)), vec![beyond], 0)
            .err()
            .unwrap();
        assert!(e.to_string().contains("< nq = 2"), "{e}");
    }

    #[test]
    fn an_index_out_of_range_is_named() {
        let inner: Arc<dyn Controller> = Arc::new(ZeroInput::new(2, 1));
        let items = vec![Disturbance {
            channel: Channel::Input,
            index: 1,
            signal: Signal::Step {
                t_on: 0.0,
                amplitude: 1.0,
            },
        }];
        let e = Disturbed::new(inner, items, 0).err().unwrap();
        assert!(e.to_string().contains("disturbance 0 index"), "{e}");
    }

    #[test]
    fn an_offset_rollout_draws_the_noise_of_the_shifted_index() {
        let inner: Arc<dyn Controller> = Arc::new(ZeroInput::new(2, 1));
        let items = vec![Disturbance {
            channel: Channel::Input,
            index: 0,
            signal: Signal::Noise {
                std: 1.0,
                bandwidth: 10.0,
            },
        }];
        let plain = Disturbed::new(inner.clone(), items.clone(), 7).unwrap();
        let shifted = Disturbed::new(inner, items, 7)
            .unwrap()
            .with_rollout_offset(3);
        let run = |c: &Disturbed, rollout: usize| {
            let mut inst = c.instance();
            inst.reset(rollout, &[0.0, 0.0]);
            let mut u = [0.0];
            (0..5)
                .map(|k| {
                    inst.control(k, k as f64 * 0.01, &[0.0, 0.0], &mut u);
                    u[0]
                })
                .collect::<Vec<_>>()
        };
        assert_eq!(run(&shifted, 1), run(&plain, 4));
        assert_ne!(run(&shifted, 1), run(&plain, 1));
    }
}

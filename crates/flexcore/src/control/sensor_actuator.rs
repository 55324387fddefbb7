//! A sampled sensor and a late actuator around any controller: the inner controller reads a
//! quantized measurement and its input reaches the plant a whole number of control periods
//! late.
//!
//! * Quantization: state component `i` is measured as `round(x_i / q_i) * q_i` (a uniform
//!   quantizer of step `q_i`, an encoder's count for an angle, in the component's unit;
//!   `q_i = 0` measures it exactly). `round` is half away from zero (`f64::round`).
//! * Input delay: the input computed at control sample `k` is applied over control period
//!   `k + d` (`d` = `input_delay`); over the first `d` periods the plant gets `u = 0`. This
//!   models a computation or bus delay of whole sample periods, for every model (the engine's
//!   own `input_delay` is for the two-link arm only).
//!
//! Around a `Disturbed` controller (`Disturbed(SensorActuator(inner))`) the noise is added
//! before quantization, as a real sensor quantizes a noisy signal, and input disturbances
//! after the delay.

use super::registry::{Built, KindSpec, ParamDefault, ParamSpec, ParamType, Params};
use super::wrapper::{Inner, Wrapper, WrapperState};
use super::Controller;
use crate::error::ParamError;
use std::sync::Arc;

/// `inner` behind a quantizing sensor and an actuator `delay` control periods late.
#[derive(Clone)]
pub struct SensorActuator {
    inner: Arc<dyn Controller>,
    /// `(nx,)` quantization steps (0: exact).
    step: Vec<f64>,
    delay: usize,
}

impl SensorActuator {
    /// `step (nx,)`: finite, `>= 0`, in each state component's unit; `delay`: control periods.
    pub fn new(
        inner: Arc<dyn Controller>,
        step: Vec<f64>,
        delay: usize,
    ) -> Result<Self, ParamError> {
        let nx = inner.nx();
        if step.len() != nx {
            return Err(ParamError::new(
                "quantization",
                format!("{} entries", step.len()),
                format!("one step per state component, shape ({nx},)"),
            ));
        }
        if let Some(i) = step.iter().position(|q| !(q.is_finite() && *q >= 0.0)) {
            return Err(ParamError::new(
                format!("quantization[{i}]"),
                step[i],
                "a finite step >= 0 (0: exact)",
            ));
        }
        Ok(Self { inner, step, delay })
    }
}

/// `round(v / q) * q`, or `v` for `q = 0`.
#[inline]
pub fn quantize(v: f64, q: f64) -> f64 {
    if q > 0.0 {
        (v / q).round() * q
    } else {
        v
    }
}

/// A [`SensorActuator`] instance's state: the quantized measurement and the inputs in flight.
pub struct SensorActuatorState<'a> {
    owner: &'a SensorActuator,
    measured: Vec<f64>,
    /// `delay` inputs in flight, `(delay, nu)` row-major, a ring with its oldest row at `head`.
    queue: Vec<f64>,
    head: usize,
}

impl WrapperState for SensorActuatorState<'_> {
    fn restart(&mut self, _rollout: usize, _x0: &[f64]) {
        self.queue.fill(0.0);
        self.head = 0;
    }
    fn control(&mut self, inner: &mut Inner, k: usize, t: f64, x: &[f64], u: &mut [f64]) {
        let o = self.owner;
        for ((m, &v), &q) in self.measured.iter_mut().zip(x).zip(&o.step) {
            *m = quantize(v, q);
        }
        inner.control(k, t, &self.measured, u);
        if o.delay > 0 {
            let nu = u.len();
            let row = &mut self.queue[self.head * nu..(self.head + 1) * nu];
            // The oldest input leaves for the plant; the new one takes its place.
            row.swap_with_slice(u);
            self.head = (self.head + 1) % o.delay;
        }
    }
}

impl Wrapper for SensorActuator {
    fn inner(&self) -> &dyn Controller {
        &*self.inner
    }
    type State<'a> = SensorActuatorState<'a>;
    fn state(&self) -> SensorActuatorState<'_> {
        SensorActuatorState {
            owner: self,
            measured: vec![0.0; self.inner.nx()],
            queue: vec![0.0; self.delay * self.inner.nu()],
            head: 0,
        }
    }
}

/// Registry description of [`SensorActuator`].
pub const SENSOR_ACTUATOR: KindSpec = KindSpec {
    name: "sensor_actuator",
    doc: "inner reading a quantized state (round(x/q)*q per component) and applying its input \
          input_delay control periods late (u = 0 before).",
    needs_model: false,
    params: &[
        ParamSpec::new(
            "inner",
            ParamType::Controller,
            "",
            "the controller behind the sensor and actuator",
        ),
        ParamSpec::new(
            "quantization",
            ParamType::Vector,
            "state units",
            "(nx,) quantization step per state component, >= 0 (0: exact); default exact",
        )
        .optional(),
        ParamSpec::new(
            "input_delay",
            ParamType::Count,
            "control periods",
            "whole control periods between computing an input and applying it",
        )
        .default(ParamDefault::Count(0)),
    ],
};

/// Builds [`SENSOR_ACTUATOR`].
pub fn build_sensor_actuator(p: &Params) -> Result<Built, ParamError> {
    let inner = p.controller("inner")?;
    let step = if p.has("quantization") {
        p.vector("quantization")?
    } else {
        vec![0.0; inner.nx()]
    };
    let delay = p.count("input_delay")?;
    let delay = usize::try_from(delay)
        .ok()
        .filter(|d| *d <= 1 << 20)
        .ok_or_else(|| ParamError::new("input_delay", delay, "at most 2^20 control periods"))?;
    Ok(Built::new(SensorActuator::new(inner, step, delay)?))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::ControllerInstance;

    /// Outputs the control sample index and records the last state it measured.
    struct Counter;
    struct CounterInstance;
    impl ControllerInstance for CounterInstance {
        fn reset(&mut self, _: usize, _: &[f64]) {}
        fn control(&mut self, k: usize, _: f64, x: &[f64], u: &mut [f64]) {
            u[0] = k as f64 + 1.0;
            u[1] = x[0];
        }
    }
    impl Controller for Counter {
        fn nx(&self) -> usize {
            2
        }
        fn nu(&self) -> usize {
            2
        }
        fn instance(&self) -> Box<dyn ControllerInstance + '_> {
            Box::new(CounterInstance)
        }
    }

    #[test]
    fn the_input_is_applied_delay_periods_late_and_zero_before() {
        for delay in [0usize, 1, 3] {
            let c = SensorActuator::new(Arc::new(Counter), vec![0.0, 0.0], delay).unwrap();
            let mut inst = c.instance();
            for rollout in 0..2 {
                inst.reset(rollout, &[0.0, 0.0]);
                let mut u = [0.0; 2];
                for k in 0..8 {
                    inst.control(k, 0.0, &[0.5, 0.0], &mut u);
                    let expected = if k < delay {
                        0.0
                    } else {
                        (k - delay) as f64 + 1.0
                    };
                    assert_eq!(u[0], expected, "delay {delay}, k {k}");
                }
            }
        }
    }

    #[test]
    fn the_measurement_is_rounded_to_the_step() {
        let c = SensorActuator::new(Arc::new(Counter), vec![0.25, 0.0], 0).unwrap();
        let mut inst = c.instance();
        inst.reset(0, &[0.0, 0.0]);
        let mut u = [0.0; 2];
        for (x, q) in [
            (0.3, 0.25),
            (0.375, 0.5),
            (-0.375, -0.5),
            (-0.1, 0.0),
            (1.0, 1.0),
        ] {
            inst.control(0, 0.0, &[x, 0.0], &mut u);
            assert_eq!(u[1], q, "x = {x}");
        }
    }

    #[test]
    fn bad_steps_are_named() {
        let e = SensorActuator::new(Arc::new(Counter), vec![0.1, -1.0], 0)
            .err()
            .unwrap();
        assert!(e.to_string().contains("quantization[1]"), "{e}");
        let e = SensorActuator::new(Arc::new(Counter), vec![0.1], 0)
            .err()
            .unwrap();
        assert!(e.to_string().contains("quantization"), "{e}");
    }
}

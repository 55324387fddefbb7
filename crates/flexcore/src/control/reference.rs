//! Joint references: `(q_r, qd_r, qdd_r)` at time `t` for a vector of `n` joints
//! (rad, rad/s, rad/s^2).
//!
//! * `setpoint` ([`Reference::setpoint`]): constant.
//! * `step` ([`Reference::step`]): `q_before` for `t < t_step`, `q_after` from `t_step` on (derivatives 0);
//!   the reference that input shapers are usually demonstrated on.
//! * `quintic` ([`Reference::quintic`]): rest-to-rest point-to-point move over `[t0, t0 + T]`,
//!   `q = q0 + (q1 - q0) s(tau)`, `s = 10 tau^3 - 15 tau^4 + 6 tau^5`, `tau = (t - t0)/T`;
//!   position, velocity and acceleration are continuous (velocity and acceleration vanish at
//!   both ends); held at `q0` before and `q1` after.
//! * `sinusoid` ([`Reference::sinusoid`]): `q = offset + amplitude sin(omega t + phase)` per joint.
//! * `piecewise_linear` ([`Reference::piecewise_linear`]): linear interpolation between knots, held before the
//!   first and after the last knot; `qd` is the segment slope, `qdd = 0` (the impulses at the
//!   knots are ignored).
//! * `shaped` ([`Reference::shaped`]): a reference convolved with an input shaper,
//!   `r_s(t) = sum_i A_i r(t - t_i)` (see [`crate::control::shaping`]).
//!
//! Evaluation allocates nothing.

use super::linalg::{check_finite_all, check_len};
use super::shaping::Shaper;
use crate::error::{require_finite, require_positive, ParamError};

#[derive(Debug, Clone, PartialEq)]
enum Kind {
    Setpoint {
        q: Vec<f64>,
    },
    Step {
        before: Vec<f64>,
        after: Vec<f64>,
        t_step: f64,
    },
    Quintic {
        q0: Vec<f64>,
        q1: Vec<f64>,
        t0: f64,
        duration: f64,
    },
    Sinusoid {
        offset: Vec<f64>,
        amplitude: Vec<f64>,
        omega: Vec<f64>,
        phase: Vec<f64>,
    },
    PiecewiseLinear {
        times: Vec<f64>,
        values: Vec<f64>,
    },
    Shaped {
        base: Box<Reference>,
        shaper: Shaper,
    },
}

/// A joint reference for `n` joints; see the module documentation for the kinds.
#[derive(Debug, Clone, PartialEq)]
pub struct Reference {
    n: usize,
    kind: Kind,
}

impl Reference {
    /// Constant `q` `(n,)` (rad).
    pub fn setpoint(q: Vec<f64>) -> Result<Self, ParamError> {
        check_finite_all("q", &q)?;
        Ok(Self {
            n: q.len(),
            kind: Kind::Setpoint { q },
        })
    }

    /// `before` for `t < t_step`, `after` for `t >= t_step` (rad, s).
    pub fn step(before: Vec<f64>, after: Vec<f64>, t_step: f64) -> Result<Self, ParamError> {
        check_finite_all("before", &before)?;
        check_finite_all("after", &after)?;
        check_len("after", after.len(), before.len(), "the shape of before")?;
        require_finite("t_step", t_step)?;
        Ok(Self {
            n: before.len(),
            kind: Kind::Step {
                before,
                after,
                t_step,
            },
        })
    }

    /// Rest-to-rest quintic from `q0` to `q1` `(n,)` (rad) over `[t0, t0 + duration]` (s,
    /// `duration > 0`).
    pub fn quintic(q0: Vec<f64>, q1: Vec<f64>, t0: f64, duration: f64) -> Result<Self, ParamError> {
        check_finite_all("q0", &q0)?;
        check_finite_all("q1", &q1)?;
        check_len("q1", q1.len(), q0.len(), "the shape of q0")?;
        require_finite("t0", t0)?;
        require_positive("duration", duration)?;
        Ok(Self {
            n: q0.len(),
            kind: Kind::Quintic {
                q0,
                q1,
                t0,
                duration,
            },
        })
    }

    /// `offset + amplitude sin(omega t + phase)`, each `(n,)` (rad, rad, rad/s, rad).
    pub fn sinusoid(
        offset: Vec<f64>,
        amplitude: Vec<f64>,
        omega: Vec<f64>,
        phase: Vec<f64>,
    ) -> Result<Self, ParamError> {
        let n = offset.len();
        check_finite_all("offset", &offset)?;
        check_len("amplitude", amplitude.len(), n, "the shape of offset")?;
        check_len("omega", omega.len(), n, "the shape of offset")?;
        check_len("phase", phase.len(), n, "the shape of offset")?;
        check_finite_all("amplitude", &amplitude)?;
        check_finite_all("omega", &omega)?;
        check_finite_all("phase", &phase)?;
        Ok(Self {
            n,
            kind: Kind::Sinusoid {
                offset,
                amplitude,
                omega,
                phase,
            },
        })
    }

    /// Knots `times` `(m,)` strictly increasing (s) and `values` row-major `(m, n)` (rad),
    /// `m >= 1`.
    pub fn piecewise_linear(times: Vec<f64>, values: Vec<f64>) -> Result<Self, ParamError> {
        let m = times.len();
        if m == 0 {
            return Err(ParamError::new("times", "[]", "at least one knot"));
        }
        check_finite_all("times", &times)?;
        if let Some(i) = (1..m).find(|&i| times[i] <= times[i - 1]) {
            return Err(ParamError::new(
                format!("times[{i}]"),
                times[i],
                format!(
                    "> times[{}] = {} (strictly increasing)",
                    i - 1,
                    times[i - 1]
                ),
            ));
        }
        if values.is_empty() || !values.len().is_multiple_of(m) {
            return Err(ParamError::new(
                "values",
                format!("{} values", values.len()),
                format!("shape ({m}, n >= 1), row-major"),
            ));
        }
        check_finite_all("values", &values)?;
        Ok(Self {
            n: values.len() / m,
            kind: Kind::PiecewiseLinear { times, values },
        })
    }

    /// `base` convolved with `shaper`: `sum_i A_i base(t - t_i)`.
    pub fn shaped(base: Reference, shaper: Shaper) -> Self {
        Self {
            n: base.n,
            kind: Kind::Shaped {
                base: Box::new(base),
                shaper,
            },
        }
    }

    /// Number of joints `n`.
    pub fn n(&self) -> usize {
        self.n
    }

    /// Writes `q_r, qd_r, qdd_r` `(n,)` at `t` (s).
    #[inline]
    pub fn eval(&self, t: f64, q: &mut [f64], qd: &mut [f64], qdd: &mut [f64]) {
        q.fill(0.0);
        qd.fill(0.0);
        qdd.fill(0.0);
        self.eval_add(t, 1.0, q, qd, qdd);
    }

    /// Adds `scale * (q_r, qd_r, qdd_r)(t)` to the outputs.
    fn eval_add(&self, t: f64, scale: f64, q: &mut [f64], qd: &mut [f64], qdd: &mut [f64]) {
        match &self.kind {
            Kind::Setpoint { q: qs } => {
                for (o, v) in q.iter_mut().zip(qs) {
                    *o += scale * v;
                }
            }
            Kind::Step {
                before,
                after,
                t_step,
            } => {
                let src = if t < *t_step { before } else { after };
                for (o, v) in q.iter_mut().zip(src) {
                    *o += scale * v;
                }
            }
            Kind::Quintic {
                q0,
                q1,
                t0,
                duration,
            } => {
                let tau = ((t - t0) / duration).clamp(0.0, 1.0);
                let (t2, t3) = (tau * tau, tau * tau * tau);
                let s = t3 * (10.0 - 15.0 * tau + 6.0 * t2);
                let ds = 30.0 * t2 * (1.0 - 2.0 * tau + t2) / duration;
                let dds = 60.0 * tau * (1.0 - 3.0 * tau + 2.0 * t2) / (duration * duration);
                for i in 0..self.n {
                    let d = q1[i] - q0[i];
                    q[i] += scale * (q0[i] + d * s);
                    qd[i] += scale * d * ds;
                    qdd[i] += scale * d * dds;
                }
            }
            Kind::Sinusoid {
                offset,
                amplitude,
                omega,
                phase,
            } => {
                for i in 0..self.n {
                    let (s, c) = (omega[i] * t + phase[i]).sin_cos();
                    let a = amplitude[i];
                    q[i] += scale * (offset[i] + a * s);
                    qd[i] += scale * a * omega[i] * c;
                    qdd[i] -= scale * a * omega[i] * omega[i] * s;
                }
            }
            Kind::PiecewiseLinear { times, values } => {
                let n = self.n;
                let m = times.len();
                // Index of the first knot later than t.
                let j = times.partition_point(|&tk| tk <= t);
                if j == 0 || j == m {
                    let row = if j == 0 { 0 } else { m - 1 };
                    for i in 0..n {
                        q[i] += scale * values[row * n + i];
                    }
                } else {
                    let (ta, tb) = (times[j - 1], times[j]);
                    let w = (t - ta) / (tb - ta);
                    for i in 0..n {
                        let (a, b) = (values[(j - 1) * n + i], values[j * n + i]);
                        q[i] += scale * (a + w * (b - a));
                        qd[i] += scale * (b - a) / (tb - ta);
                    }
                }
            }
            Kind::Shaped { base, shaper } => {
                for (a, ti) in shaper.amplitudes().iter().zip(shaper.times()) {
                    base.eval_add(t - ti, scale * a, q, qd, qdd);
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quintic_is_rest_to_rest_and_consistent() {
        let r = Reference::quintic(vec![0.0, 1.0], vec![1.0, -1.0], 0.5, 2.0).unwrap();
        let (mut q, mut qd, mut qdd) = ([0.0; 2], [0.0; 2], [0.0; 2]);
        r.eval(0.5, &mut q, &mut qd, &mut qdd);
        assert_eq!((q, qd, qdd), ([0.0, 1.0], [0.0; 2], [0.0; 2]));
        r.eval(2.5, &mut q, &mut qd, &mut qdd);
        assert!((q[0] - 1.0).abs() < 1e-15 && qd[0].abs() < 1e-15 && qdd[0].abs() < 1e-13);
        // Central differences of q and qd match qd and qdd.
        let h = 1e-5;
        for &t in &[0.7, 1.3, 2.1] {
            let (mut qa, mut qb, mut da, mut db, mut x) =
                ([0.0; 2], [0.0; 2], [0.0; 2], [0.0; 2], [0.0; 2]);
            r.eval(t - h, &mut qa, &mut da, &mut x);
            r.eval(t + h, &mut qb, &mut db, &mut x);
            r.eval(t, &mut q, &mut qd, &mut qdd);
            for i in 0..2 {
                assert!(((qb[i] - qa[i]) / (2.0 * h) - qd[i]).abs() < 1e-8);
                assert!(((db[i] - da[i]) / (2.0 * h) - qdd[i]).abs() < 1e-7);
            }
        }
    }

    #[test]
    fn piecewise_linear_interpolates_and_holds() {
        let r = Reference::piecewise_linear(vec![0.0, 1.0, 3.0], vec![0.0, 2.0, 2.0]).unwrap();
        let (mut q, mut qd, mut qdd) = ([0.0], [0.0], [0.0]);
        r.eval(0.5, &mut q, &mut qd, &mut qdd);
        assert_eq!((q[0], qd[0]), (1.0, 2.0));
        r.eval(2.0, &mut q, &mut qd, &mut qdd);
        assert_eq!((q[0], qd[0]), (2.0, 0.0));
        r.eval(-1.0, &mut q, &mut qd, &mut qdd);
        assert_eq!(q[0], 0.0);
        r.eval(5.0, &mut q, &mut qd, &mut qdd);
        assert_eq!((q[0], qd[0]), (2.0, 0.0));
    }

    #[test]
    fn bad_parameters_name_the_field() {
        assert_eq!(
            Reference::quintic(vec![0.0], vec![1.0], 0.0, -1.0)
                .unwrap_err()
                .field,
            "duration"
        );
        assert_eq!(
            Reference::setpoint(vec![0.0, f64::NAN]).unwrap_err().field,
            "q[1]"
        );
        assert_eq!(
            Reference::piecewise_linear(vec![0.0, 0.0], vec![1.0, 2.0])
                .unwrap_err()
                .field,
            "times[1]"
        );
        assert_eq!(
            Reference::sinusoid(vec![0.0], vec![1.0, 2.0], vec![1.0], vec![0.0])
                .unwrap_err()
                .field,
            "amplitude"
        );
    }
}

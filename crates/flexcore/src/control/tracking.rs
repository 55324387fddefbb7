//! Tracking of a precomputed state and input trajectory (stable inversion, Devasia, Chen and
//! Paden 1996): `u = clamp(u_ff(s) - K(s) (x - x_d(s)), u_min, u_max)` with `s = t_start + t`
//! the trajectory time at rollout time `t`.
//!
//! The trajectory is sampled every `dt` from `s_0 = t_start`: `x_d` `(n, nx)`, `u_ff` `(n, nu)`
//! and, for time-varying LQR, `K` `(n, nu, nx)` (or one constant `(nu, nx)` gain). Between
//! samples the values are interpolated linearly; before the first sample and after the last the
//! end values are held. A non-causal (stable) inverse starts before the motion: the rollout's
//! `t = 0` is the trajectory's `s = t_start`, typically `-T_pre`.

// Index loops read as the matrix algebra they implement.
#![allow(clippy::needless_range_loop)]

use super::linalg::{check_finite_all, check_limits};
use super::registry::{
    shape_str, Bound, Built, Dim, KindSpec, ParamSpec, ParamType, Params, U_MAX, U_MIN,
};
use super::{saturate, Controller, ControllerInstance};
use crate::error::{require_finite, ParamError};

/// Feedforward plus state feedback around a sampled trajectory (see the module docs).
#[derive(Debug, Clone)]
pub struct TrajectoryTracking {
    nx: usize,
    nu: usize,
    n: usize,
    t_start: f64,
    dt: f64,
    /// `(n, nx)` row-major.
    x_d: Vec<f64>,
    /// `(n, nu)` row-major.
    u_ff: Vec<f64>,
    /// `(n_k, nu, nx)` row-major with `n_k` 1 (constant) or `n`.
    gain: Vec<f64>,
    n_gain: usize,
    u_min: Vec<f64>,
    u_max: Vec<f64>,
}

impl TrajectoryTracking {
    /// `x_d` `(n, nx)`, `u_ff` `(n, nu)`, `gain` `(n_gain, nu, nx)` with `n_gain` 1 or `n`, all
    /// row-major and flat; `t_start` (s) is the trajectory time of rollout time 0 and `dt > 0`
    /// (s) the sample interval.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        nx: usize,
        nu: usize,
        t_start: f64,
        dt: f64,
        x_d: Vec<f64>,
        u_ff: Vec<f64>,
        gain: Vec<f64>,
        u_min: Vec<f64>,
        u_max: Vec<f64>,
    ) -> Result<Self, ParamError> {
        require_finite("t_start", t_start)?;
        if !(dt.is_finite() && dt > 0.0) {
            return Err(ParamError::new("dt", dt, "a finite number > 0"));
        }
        if nx == 0 || x_d.is_empty() || !x_d.len().is_multiple_of(nx) {
            return Err(ParamError::new(
                "x_d",
                format!("{} values", x_d.len()),
                "shape (n_samples >= 1, nx >= 1)",
            ));
        }
        let n = x_d.len() / nx;
        if u_ff.len() != n * nu {
            return Err(ParamError::new(
                "u_ff",
                format!("{} values", u_ff.len()),
                format!("shape ({n}, nu = {nu}): one row per sample of x_d"),
            ));
        }
        let per = nu * nx;
        let n_gain = if gain.len() == per {
            1
        } else if gain.len() == n * per {
            n
        } else {
            return Err(ParamError::new(
                "K",
                format!("{} values", gain.len()),
                format!("shape ({nu}, {nx}) or ({n}, {nu}, {nx})"),
            ));
        };
        check_finite_all("x_d", &x_d)?;
        check_finite_all("u_ff", &u_ff)?;
        check_finite_all("K", &gain)?;
        check_limits(&u_min, &u_max, nu)?;
        Ok(Self {
            nx,
            nu,
            n,
            t_start,
            dt,
            x_d,
            u_ff,
            gain,
            n_gain,
            u_min,
            u_max,
        })
    }

    /// Sample index `i` and weight `w` of `i + 1` at rollout time `t` (held at the ends).
    #[inline]
    fn locate(&self, t: f64) -> (usize, f64) {
        let r = t / self.dt;
        // NaN (and t <= 0) holds the first sample.
        if r.is_nan() || r <= 0.0 || self.n == 1 {
            return (0, 0.0);
        }
        let last = (self.n - 1) as f64;
        if r >= last {
            return (self.n - 1, 0.0);
        }
        let i = r.floor() as usize;
        (i, r - i as f64)
    }

    /// Evaluates the law at rollout time `t` (allocation-free).
    #[inline]
    pub fn evaluate(&self, t: f64, x: &[f64], u: &mut [f64]) {
        let (i, w) = self.locate(t);
        let j = if w > 0.0 { i + 1 } else { i };
        let (nx, nu) = (self.nx, self.nu);
        let per = nu * nx;
        let (gi, gj) = if self.n_gain == 1 { (0, 0) } else { (i, j) };
        for r in 0..nu {
            let mut acc = (1.0 - w) * self.u_ff[i * nu + r] + w * self.u_ff[j * nu + r];
            for c in 0..nx {
                let xd = (1.0 - w) * self.x_d[i * nx + c] + w * self.x_d[j * nx + c];
                let k = (1.0 - w) * self.gain[gi * per + r * nx + c]
                    + w * self.gain[gj * per + r * nx + c];
                acc -= k * (x[c] - xd);
            }
            u[r] = acc;
        }
        saturate(u, &self.u_min, &self.u_max);
    }

    /// Trajectory time (s) of rollout time 0.
    pub fn t_start(&self) -> f64 {
        self.t_start
    }
}

struct TrackingInstance<'a>(&'a TrajectoryTracking);

impl ControllerInstance for TrackingInstance<'_> {
    fn reset(&mut self, _rollout: usize, _x0: &[f64]) {}
    #[inline]
    fn control(&mut self, _k: usize, t: f64, x: &[f64], u: &mut [f64]) {
        self.0.evaluate(t, x, u);
    }
}

impl Controller for TrajectoryTracking {
    fn nx(&self) -> usize {
        self.nx
    }
    fn nu(&self) -> usize {
        self.nu
    }
    fn instance(&self) -> Box<dyn ControllerInstance + '_> {
        Box::new(TrackingInstance(self))
    }
}

/// Registry description of [`TrajectoryTracking`].
pub const TRAJECTORY_TRACKING: KindSpec = KindSpec {
    name: "trajectory_tracking",
    doc: "u = clamp(u_ff(s) - K(s) (x - x_d(s)), u_min, u_max) along a sampled trajectory, \
          s = t_start + t, linear interpolation between samples, end values held (stable \
          inversion + LQR or time-varying LQR).",
    needs_model: false,
    params: &[
        ParamSpec::new(
            "t_start",
            ParamType::Real,
            "s",
            "trajectory time of the first sample, at rollout time 0 (e.g. -T_pre)",
        )
        .bound(Bound::Finite),
        ParamSpec::new("dt", ParamType::Real, "s", "sample interval, > 0").bound(Bound::Above(0.0)),
        ParamSpec::new(
            "x_d",
            ParamType::Matrix,
            "state units",
            "desired states (n_samples, nx)",
        )
        .dims(&[Dim::Free("n_samples"), Dim::Nx])
        .bound(Bound::Finite),
        ParamSpec::new(
            "u_ff",
            ParamType::Matrix,
            "N m",
            "feedforward inputs (n_samples, nu)",
        )
        .dims(&[Dim::Free("n_samples"), Dim::Nu])
        .bound(Bound::Finite),
        ParamSpec::new(
            "K",
            ParamType::Array,
            "N m per state unit",
            "gain (nu, nx), or (n_samples, nu, nx) time-varying",
        )
        .bound(Bound::Finite),
        U_MAX,
        U_MIN,
    ],
};

/// Builds [`TRAJECTORY_TRACKING`].
pub fn build_trajectory_tracking(p: &Params) -> Result<Built, ParamError> {
    let (x_d, xs) = p.array("x_d")?;
    let (u_ff, us) = p.array("u_ff")?;
    let (&[_, nx], &[_, nu]) = (xs, us) else {
        return Err(ParamError::new(
            "x_d, u_ff",
            format!("shapes {}, {}", shape_str(xs), shape_str(us)),
            "shapes (n_samples, nx) and (n_samples, nu)",
        ));
    };
    let (gain, gs) = p.array("K")?;
    let gain_ok = matches!(gs, [r, c] if *r == nu && *c == nx)
        || matches!(gs, [n, r, c] if *n == xs[0] && *r == nu && *c == nx);
    if !gain_ok {
        return Err(ParamError::new(
            "K",
            format!("shape {}", shape_str(gs)),
            format!("shape ({nu}, {nx}) or ({}, {nu}, {nx})", xs[0]),
        ));
    }
    let (u_min, u_max) = p.input_limits(nu)?;
    Ok(Built::new(TrajectoryTracking::new(
        nx,
        nu,
        p.real("t_start")?,
        p.real("dt")?,
        x_d.to_vec(),
        u_ff.to_vec(),
        gain.to_vec(),
        u_min,
        u_max,
    )?))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn interpolates_linearly_and_holds_the_ends() {
        // One state, one input: x_d = [0, 1, 2], u_ff = [10, 20, 30], K = 2.
        let c = TrajectoryTracking::new(
            1,
            1,
            -0.5,
            0.5,
            vec![0.0, 1.0, 2.0],
            vec![10.0, 20.0, 30.0],
            vec![2.0],
            vec![f64::NEG_INFINITY],
            vec![f64::INFINITY],
        )
        .unwrap();
        let mut u = [0.0];
        c.evaluate(0.25, &[0.0], &mut u);
        assert!((u[0] - (15.0 + 2.0 * 0.5)).abs() < 1e-14);
        c.evaluate(-1.0, &[0.0], &mut u);
        assert_eq!(u[0], 10.0);
        c.evaluate(5.0, &[2.0], &mut u);
        assert_eq!(u[0], 30.0);
    }

    #[test]
    fn rejects_mismatched_shapes() {
        let e = TrajectoryTracking::new(
            2,
            1,
            0.0,
            0.1,
            vec![0.0; 4],
            vec![0.0; 3],
            vec![0.0; 2],
            vec![-1.0],
            vec![1.0],
        )
        .unwrap_err();
        assert!(e.to_string().contains("u_ff"), "{e}");
    }
}

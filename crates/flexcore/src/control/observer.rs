//! Dynamic output feedback: a Luenberger observer with state feedback on the estimate, and
//! reproducible measurement noise.
//!
//! ```text
//! y      = C_meas (x - x_op) + noise          (ny,)   measured, sampled once per period
//! u      = clamp(u_op - K xhat, u_min, u_max)  (nu,)   applied over the period (ZOH)
//! xhat'  = A xhat + B (u - u_op) + L (y - C xhat)      observer, deviation coordinates (n,)
//! ```
//!
//! The observer is integrated exactly over each control period `T` with `u` and `y` held:
//! `xhat+ = Phi xhat + Gamma_u (u - u_op) + Gamma_y y` with `F = A - L C`,
//! `Phi = exp(F T)`, `[Gamma_u Gamma_y] = int_0^T exp(F s) ds [B L]`, both read off one
//! matrix exponential of `[[F, B, L], [0, 0, 0]] T`, computed once at construction. `T` must
//! be the rollout's control period, `control_every * dt`. The observer's model `(A, B, C)` may
//! be a reduced or linearized model of the plant (its size `n` need not be the plant's `nx`).
//! Holding `y` over the period is a zero-order hold of the measurement, so on a plant that
//! moves between samples the estimate carries an `O(T)` lag.
//!
//! Noise: `noise_std[i] * N(0, 1)` on output `i`, with the Gaussian a pure function of
//! `(seed, rollout index, control step, output index)` ([`counter_gaussian`]: SplitMix64
//! hashing + Box-Muller). Rollouts are reproducible and independent of thread count and order.
//! `u` uses the estimate *before* the period's update (prediction form), so it depends on
//! measurements up to the previous sample plus the observer's own propagation.

// Index loops read as the matrix algebra they implement.
#![allow(clippy::needless_range_loop)]

use super::linalg::{check_finite_all, check_len, check_limits, check_non_negative_all, matrix};
use super::{saturate, wrap_angle, Controller, ControllerInstance};
use crate::error::{require_positive, ParamError};
use nalgebra::DMatrix;

/// SplitMix64's finalizer (Steele, Lea, Flood 2014).
#[inline]
fn mix64(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// A standard normal sample that depends only on `(seed, rollout, step, channel)`: a
/// counter-based generator (SplitMix64 hashing of the counters) and the Box-Muller transform.
pub fn counter_gaussian(seed: u64, rollout: u64, step: u64, channel: u64) -> f64 {
    let base = mix64(mix64(mix64(seed) ^ rollout) ^ step.rotate_left(17));
    let h1 = mix64(base ^ channel.wrapping_mul(2));
    let h2 = mix64(base ^ channel.wrapping_mul(2).wrapping_add(1));
    // u1 in (0, 1], u2 in [0, 1).
    let u1 = ((h1 >> 11) as f64 + 1.0) / (1u64 << 53) as f64;
    let u2 = (h2 >> 11) as f64 / (1u64 << 53) as f64;
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

/// Everything a [`LuenbergerObserver`] needs. Matrices are row-major slices.
#[derive(Debug, Clone, PartialEq)]
pub struct ObserverSpec {
    /// Plant state size `nx` and input size `nu`.
    pub nx: usize,
    pub nu: usize,
    /// Observer model: `a` `(n, n)`, `b` `(n, nu)`, `c` `(ny, n)`, gain `l` `(n, ny)`.
    pub n: usize,
    pub ny: usize,
    pub a: Vec<f64>,
    pub b: Vec<f64>,
    pub c: Vec<f64>,
    pub l: Vec<f64>,
    /// Measurement matrix on the plant state, `(ny, nx)`.
    pub c_meas: Vec<f64>,
    /// Feedback gain on the estimate `(nu, n)`.
    pub k: Vec<f64>,
    /// Operating point of plant state `(nx,)` and input `(nu,)`.
    pub x_op: Vec<f64>,
    pub u_op: Vec<f64>,
    /// Plant state components whose deviation from `x_op` is wrapped to `[-pi, pi)` `(nx,)`.
    pub wrap: Vec<bool>,
    /// Initial estimate `(n,)` at every rollout start.
    pub xhat0: Vec<f64>,
    /// Input limits `(nu,)` (N m; +-inf for none).
    pub u_min: Vec<f64>,
    pub u_max: Vec<f64>,
    /// Measurement noise standard deviations `(ny,)` (units of `y`; 0 for none).
    pub noise_std: Vec<f64>,
    pub seed: u64,
    /// Control period `T = control_every * dt` (s).
    pub period: f64,
}

impl ObserverSpec {
    /// A spec with `C = C_meas`, no operating point offset, no wrapping, zero initial estimate,
    /// no limits and no noise; fill in the rest by field.
    #[allow(clippy::too_many_arguments)]
    pub fn full_order(
        nx: usize,
        nu: usize,
        ny: usize,
        a: Vec<f64>,
        b: Vec<f64>,
        c: Vec<f64>,
        l: Vec<f64>,
        k: Vec<f64>,
        period: f64,
    ) -> Self {
        Self {
            nx,
            nu,
            n: nx,
            ny,
            a,
            b,
            c_meas: c.clone(),
            c,
            l,
            k,
            x_op: vec![0.0; nx],
            u_op: vec![0.0; nu],
            wrap: vec![false; nx],
            xhat0: vec![0.0; nx],
            u_min: vec![f64::NEG_INFINITY; nu],
            u_max: vec![f64::INFINITY; nu],
            noise_std: vec![0.0; ny],
            seed: 0,
            period,
        }
    }
}

/// Observer-based output feedback (see module docs).
#[derive(Debug, Clone)]
pub struct LuenbergerObserver {
    spec: ObserverSpec,
    phi: DMatrix<f64>,
    gamma_u: DMatrix<f64>,
    gamma_y: DMatrix<f64>,
    c_meas: DMatrix<f64>,
    k: DMatrix<f64>,
}

impl LuenbergerObserver {
    pub fn new(spec: ObserverSpec) -> Result<Self, ParamError> {
        let s = &spec;
        let (n, nx, nu, ny) = (s.n, s.nx, s.nu, s.ny);
        for (field, v) in [("n", n), ("nx", nx), ("ny", ny)] {
            if v == 0 {
                return Err(ParamError::new(field, 0, "an integer >= 1"));
            }
        }
        let a = matrix("A", &s.a, n, n)?;
        let b = matrix("B", &s.b, n, nu)?;
        let c = matrix("C", &s.c, ny, n)?;
        let l = matrix("L", &s.l, n, ny)?;
        let c_meas = matrix("C_meas", &s.c_meas, ny, nx)?;
        let k = matrix("K", &s.k, nu, n)?;
        check_len("x_op", s.x_op.len(), nx, "shape (nx,)")?;
        check_finite_all("x_op", &s.x_op)?;
        check_len("u_op", s.u_op.len(), nu, "shape (nu,)")?;
        check_finite_all("u_op", &s.u_op)?;
        check_len("wrap", s.wrap.len(), nx, "shape (nx,)")?;
        check_len("xhat0", s.xhat0.len(), n, "shape (n,)")?;
        check_finite_all("xhat0", &s.xhat0)?;
        check_limits(&s.u_min, &s.u_max, nu)?;
        check_len("noise_std", s.noise_std.len(), ny, "shape (ny,)")?;
        check_non_negative_all("noise_std", &s.noise_std)?;
        require_positive("period", s.period)?;
        // Augmented exponential: exp([[F, B, L], [0, 0, 0]] T) = [[Phi, Gu, Gy], [0, I, 0...]].
        let f = &a - &l * &c;
        let m = n + nu + ny;
        let mut aug = DMatrix::zeros(m, m);
        aug.view_mut((0, 0), (n, n)).copy_from(&(f * s.period));
        aug.view_mut((0, n), (n, nu)).copy_from(&(&b * s.period));
        aug.view_mut((0, n + nu), (n, ny))
            .copy_from(&(&l * s.period));
        let e = aug.exp();
        if e.iter().any(|v| !v.is_finite()) {
            return Err(ParamError::new(
                "A, L, period",
                "exp((A - L C) period) overflows",
                "an observer whose discretization is finite",
            ));
        }
        let phi = e.view((0, 0), (n, n)).into_owned();
        let gamma_u = e.view((0, n), (n, nu)).into_owned();
        let gamma_y = e.view((0, n + nu), (n, ny)).into_owned();
        Ok(Self {
            spec,
            phi,
            gamma_u,
            gamma_y,
            c_meas,
            k,
        })
    }

    /// The one-period transition `Phi = exp((A - L C) T)` `(n, n)`.
    pub fn transition(&self) -> &DMatrix<f64> {
        &self.phi
    }

    /// A concrete instance (the same as [`Controller::instance`], with access to the estimate).
    pub fn make_instance(&self) -> ObserverInstance<'_> {
        let s = &self.spec;
        ObserverInstance {
            o: self,
            xhat: s.xhat0.clone(),
            next: vec![0.0; s.n],
            y: vec![0.0; s.ny],
            du: vec![0.0; s.nu],
            rollout: 0,
        }
    }
}

/// Per-rollout observer state.
pub struct ObserverInstance<'a> {
    o: &'a LuenbergerObserver,
    xhat: Vec<f64>,
    next: Vec<f64>,
    y: Vec<f64>,
    du: Vec<f64>,
    rollout: usize,
}

impl ObserverInstance<'_> {
    /// The current estimate `xhat` `(n,)` (deviation coordinates).
    pub fn estimate(&self) -> &[f64] {
        &self.xhat
    }
}

impl ControllerInstance for ObserverInstance<'_> {
    fn reset(&mut self, rollout: usize, _x0: &[f64]) {
        self.rollout = rollout;
        self.xhat.copy_from_slice(&self.o.spec.xhat0);
    }
    fn control(&mut self, k: usize, _t: f64, x: &[f64], u: &mut [f64]) {
        let o = self.o;
        let s = &o.spec;
        for i in 0..s.ny {
            let mut acc = 0.0;
            for j in 0..s.nx {
                let mut e = x[j] - s.x_op[j];
                if s.wrap[j] {
                    e = wrap_angle(e);
                }
                acc += o.c_meas[(i, j)] * e;
            }
            if s.noise_std[i] > 0.0 {
                acc += s.noise_std[i]
                    * counter_gaussian(s.seed, self.rollout as u64, k as u64, i as u64);
            }
            self.y[i] = acc;
        }
        for r in 0..s.nu {
            let mut acc = s.u_op[r];
            for j in 0..s.n {
                acc -= o.k[(r, j)] * self.xhat[j];
            }
            u[r] = acc;
        }
        saturate(u, &s.u_min, &s.u_max);
        for r in 0..s.nu {
            self.du[r] = u[r] - s.u_op[r];
        }
        for i in 0..s.n {
            let mut acc = 0.0;
            for j in 0..s.n {
                acc += o.phi[(i, j)] * self.xhat[j];
            }
            for j in 0..s.nu {
                acc += o.gamma_u[(i, j)] * self.du[j];
            }
            for j in 0..s.ny {
                acc += o.gamma_y[(i, j)] * self.y[j];
            }
            self.next[i] = acc;
        }
        std::mem::swap(&mut self.xhat, &mut self.next);
    }
}

impl Controller for LuenbergerObserver {
    fn nx(&self) -> usize {
        self.spec.nx
    }
    fn nu(&self) -> usize {
        self.spec.nu
    }
    fn instance(&self) -> Box<dyn ControllerInstance + '_> {
        Box::new(self.make_instance())
    }
}

use super::registry::{Bound, Built, Dim, KindSpec, ParamSpec, ParamType, Params, U_MAX, U_MIN};

/// Registry description of [`LuenbergerObserver`] (all matrices row-major).
pub const LUENBERGER_OBSERVER: KindSpec = KindSpec {
    name: "luenberger_observer",
    doc: "Output feedback through a Luenberger observer in deviation coordinates, integrated \
          exactly over each control period, with reproducible measurement noise.",
    needs_model: false,
    params: &[
        ParamSpec::new("nx", ParamType::Count, "", "plant state size"),
        ParamSpec::new("nu", ParamType::Count, "", "plant input size"),
        ParamSpec::new("A", ParamType::Matrix, "1/s", "observer model (n, n)")
            .dims(&[Dim::Free("n"), Dim::Free("n")])
            .bound(Bound::Finite),
        ParamSpec::new("B", ParamType::Matrix, "", "observer model (n, nu)")
            .dims(&[Dim::Free("n"), Dim::Nu])
            .bound(Bound::Finite),
        ParamSpec::new("C", ParamType::Matrix, "", "observer outputs (ny, n)")
            .dims(&[Dim::Free("ny"), Dim::Free("n")])
            .bound(Bound::Finite),
        ParamSpec::new("L", ParamType::Matrix, "", "observer gain (n, ny)")
            .dims(&[Dim::Free("n"), Dim::Free("ny")])
            .bound(Bound::Finite),
        ParamSpec::new(
            "C_meas",
            ParamType::Matrix,
            "",
            "measurements of the plant state (ny, nx)",
        )
        .dims(&[Dim::Free("ny"), Dim::Nx])
        .bound(Bound::Finite),
        ParamSpec::new(
            "K",
            ParamType::Matrix,
            "",
            "state feedback on the estimate (nu, n)",
        )
        .dims(&[Dim::Nu, Dim::Free("n")])
        .bound(Bound::Finite),
        ParamSpec::new(
            "x_op",
            ParamType::Vector,
            "state units",
            "plant operating point (nx,)",
        )
        .dims(&[Dim::Nx]),
        ParamSpec::new(
            "u_op",
            ParamType::Vector,
            "N m",
            "input operating point (nu,)",
        )
        .dims(&[Dim::Nu]),
        ParamSpec::new(
            "wrap",
            ParamType::Flags,
            "",
            "(nx,): wrap that deviation into [-pi, pi)",
        ),
        ParamSpec::new("xhat0", ParamType::Vector, "", "initial estimate (n,)")
            .dims(&[Dim::Free("n")]),
        U_MIN,
        U_MAX,
        ParamSpec::new(
            "noise_std",
            ParamType::Vector,
            "units of y",
            "measurement noise (ny,)",
        ),
        ParamSpec::new("seed", ParamType::Count, "", "noise seed"),
        ParamSpec::new(
            "period",
            ParamType::Real,
            "s",
            "control period control_every * dt",
        )
        .bound(Bound::Above(0.0)),
    ],
};

/// Builds [`LUENBERGER_OBSERVER`].
pub fn build_luenberger_observer(p: &Params) -> Result<Built, ParamError> {
    let (a, ashape) = p.array("A")?;
    let (c, cshape) = p.array("C")?;
    let (&[n, _], &[ny, _]) = (ashape, cshape) else {
        return Err(ParamError::new(
            "A, C",
            format!(
                "shapes {}, {}",
                super::registry::shape_str(ashape),
                super::registry::shape_str(cshape)
            ),
            "2-D arrays",
        ));
    };
    let nu = p.count("nu")? as usize;
    let (u_min, u_max) = p.input_limits(nu)?;
    let spec = ObserverSpec {
        nx: p.count("nx")? as usize,
        nu,
        n,
        ny,
        a: a.to_vec(),
        b: p.vector("B")?,
        c: c.to_vec(),
        l: p.vector("L")?,
        c_meas: p.vector("C_meas")?,
        k: p.vector("K")?,
        x_op: p.vector("x_op")?,
        u_op: p.vector("u_op")?,
        wrap: p.flags("wrap")?,
        xhat0: p.vector("xhat0")?,
        u_min,
        u_max,
        noise_std: p.vector("noise_std")?,
        seed: p.count("seed")?,
        period: p.real("period")?,
    };
    Ok(Built::new(LuenbergerObserver::new(spec)?))
}

//! Zero input, open-loop arrays, and linear state feedback.

use super::{saturate, wrap_angle, Controller, ControllerInstance};
use crate::error::{require_finite, ParamError};
use std::sync::Arc;

/// `u = 0`: passive motion.
#[derive(Debug, Clone)]
pub struct ZeroInput {
    nx: usize,
    nu: usize,
}

impl ZeroInput {
    pub fn new(nx: usize, nu: usize) -> Self {
        Self { nx, nu }
    }
}

struct ZeroInstance;

impl ControllerInstance for ZeroInstance {
    fn reset(&mut self, _rollout: usize, _x0: &[f64]) {}
    fn control(&mut self, _k: usize, _t: f64, _x: &[f64], u: &mut [f64]) {
        u.fill(0.0);
    }
}

impl Controller for ZeroInput {
    fn nx(&self) -> usize {
        self.nx
    }
    fn nu(&self) -> usize {
        self.nu
    }
    fn instance(&self) -> Box<dyn ControllerInstance + '_> {
        Box::new(ZeroInstance)
    }
}

/// Prescribed inputs: `u[i, k, :]` for rollout `i` at control step `k`, from a C-contiguous
/// `(n_rows, n_steps, nu)` array; `n_rows` is 1 (shared by all rollouts) or the batch size.
/// Past the array's last step the last value is held.
#[derive(Debug, Clone)]
pub struct OpenLoop {
    nx: usize,
    nu: usize,
    n_rows: usize,
    n_steps: usize,
    values: Arc<[f64]>,
}

impl OpenLoop {
    pub fn new(
        nx: usize,
        nu: usize,
        n_rows: usize,
        n_steps: usize,
        values: Arc<[f64]>,
    ) -> Result<Self, ParamError> {
        if values.len() != n_rows * n_steps * nu || n_rows == 0 || n_steps == 0 {
            return Err(ParamError::new(
                "u",
                format!("{} values", values.len()),
                format!("an array of shape (n_rows >= 1, n_steps >= 1, nu = {nu})"),
            ));
        }
        if let Some(i) = values.iter().position(|v| !v.is_finite()) {
            require_finite(&format!("u.flat[{i}]"), values[i])?;
        }
        Ok(Self {
            nx,
            nu,
            n_rows,
            n_steps,
            values,
        })
    }
}

struct OpenLoopInstance<'a> {
    owner: &'a OpenLoop,
    row: usize,
}

impl ControllerInstance for OpenLoopInstance<'_> {
    fn reset(&mut self, rollout: usize, _x0: &[f64]) {
        self.row = if self.owner.n_rows == 1 { 0 } else { rollout };
    }
    fn control(&mut self, k: usize, _t: f64, _x: &[f64], u: &mut [f64]) {
        let o = self.owner;
        let k = k.min(o.n_steps - 1);
        let start = (self.row * o.n_steps + k) * o.nu;
        u.copy_from_slice(&o.values[start..start + o.nu]);
    }
}

impl Controller for OpenLoop {
    fn nx(&self) -> usize {
        self.nx
    }
    fn nu(&self) -> usize {
        self.nu
    }
    fn instance(&self) -> Box<dyn ControllerInstance + '_> {
        Box::new(OpenLoopInstance {
            owner: self,
            row: 0,
        })
    }
    fn check_batch(&self, n_rollouts: usize, _n_control_steps: usize) -> Result<(), ParamError> {
        if self.n_rows != 1 && self.n_rows != n_rollouts {
            return Err(ParamError::new(
                "u.shape[0]",
                self.n_rows,
                format!("1 or the batch size {n_rollouts}"),
            ));
        }
        Ok(())
    }
}

/// `u = clamp(u_ff - K (x - x_ref), u_min, u_max)`, with optional wrapping of angle errors
/// into `[-pi, pi)` so that a balance controller sees the upright from any winding.
#[derive(Debug, Clone)]
pub struct StateFeedback {
    pub(crate) nx: usize,
    pub(crate) nu: usize,
    /// Gain, row-major `(nu, nx)`.
    pub(crate) gain: Vec<f64>,
    pub(crate) x_ref: Vec<f64>,
    pub(crate) u_ff: Vec<f64>,
    pub(crate) u_min: Vec<f64>,
    pub(crate) u_max: Vec<f64>,
    pub(crate) wrap: Vec<bool>,
}

impl StateFeedback {
    /// `gain` row-major `(nu, nx)`; `u_min`/`u_max` per input (use +-inf for none); `wrap[i]`
    /// marks state `i` as an angle whose error is wrapped.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        nx: usize,
        nu: usize,
        gain: Vec<f64>,
        x_ref: Vec<f64>,
        u_ff: Vec<f64>,
        u_min: Vec<f64>,
        u_max: Vec<f64>,
        wrap: Vec<bool>,
    ) -> Result<Self, ParamError> {
        let shape = |field: &str, len: usize, want: usize, what: &str| {
            if len == want {
                Ok(())
            } else {
                Err(ParamError::new(
                    field,
                    format!("length {len}"),
                    format!("{what} ({want} values)"),
                ))
            }
        };
        shape("K", gain.len(), nu * nx, "shape (nu, nx)")?;
        shape("x_ref", x_ref.len(), nx, "shape (nx,)")?;
        shape("u_ff", u_ff.len(), nu, "shape (nu,)")?;
        shape("u_min", u_min.len(), nu, "shape (nu,)")?;
        shape("u_max", u_max.len(), nu, "shape (nu,)")?;
        shape("wrap", wrap.len(), nx, "shape (nx,)")?;
        for (i, v) in gain.iter().enumerate() {
            require_finite(&format!("K[{}, {}]", i / nx, i % nx), *v)?;
        }
        for (i, v) in x_ref.iter().enumerate() {
            require_finite(&format!("x_ref[{i}]"), *v)?;
        }
        for (i, v) in u_ff.iter().enumerate() {
            require_finite(&format!("u_ff[{i}]"), *v)?;
        }
        for i in 0..nu {
            if u_min[i].is_nan() || u_max[i].is_nan() || u_min[i] > u_max[i] {
                return Err(ParamError::new(
                    format!("u_min[{i}], u_max[{i}]"),
                    format!("{}, {}", u_min[i], u_max[i]),
                    "u_min <= u_max",
                ));
            }
        }
        Ok(Self {
            nx,
            nu,
            gain,
            x_ref,
            u_ff,
            u_min,
            u_max,
            wrap,
        })
    }

    /// The gain `K`, row-major `(nu, nx)`.
    pub fn gain(&self) -> &[f64] {
        &self.gain
    }

    /// `u = 0` of `nx` states and `nu` inputs (a law of given sizes, e.g. for size checks).
    pub fn zero(nx: usize, nu: usize) -> Self {
        let inf = f64::INFINITY;
        Self {
            nx,
            nu,
            gain: vec![0.0; nx * nu],
            x_ref: vec![0.0; nx],
            u_ff: vec![0.0; nu],
            u_min: vec![-inf; nu],
            u_max: vec![inf; nu],
            wrap: vec![false; nx],
        }
    }

    /// Evaluates the law (shared by instances and by controllers that embed it).
    #[inline]
    pub fn evaluate(&self, x: &[f64], u: &mut [f64]) {
        for (r, out) in u.iter_mut().enumerate() {
            let row = &self.gain[r * self.nx..(r + 1) * self.nx];
            let mut acc = self.u_ff[r];
            for i in 0..self.nx {
                let mut e = x[i] - self.x_ref[i];
                if self.wrap[i] {
                    e = wrap_angle(e);
                }
                acc -= row[i] * e;
            }
            *out = acc;
        }
        saturate(u, &self.u_min, &self.u_max);
    }
}

struct StateFeedbackInstance<'a>(&'a StateFeedback);

impl ControllerInstance for StateFeedbackInstance<'_> {
    fn reset(&mut self, _rollout: usize, _x0: &[f64]) {}
    #[inline]
    fn control(&mut self, _k: usize, _t: f64, x: &[f64], u: &mut [f64]) {
        self.0.evaluate(x, u);
    }
}

impl Controller for StateFeedback {
    fn nx(&self) -> usize {
        self.nx
    }
    fn nu(&self) -> usize {
        self.nu
    }
    fn instance(&self) -> Box<dyn ControllerInstance + '_> {
        Box::new(StateFeedbackInstance(self))
    }
    fn as_state_feedback(&self) -> Option<&StateFeedback> {
        Some(self)
    }
}

use super::registry::{Bound, Built, Dim, KindSpec, ParamSpec, ParamType, Params, U_MAX, U_MIN};

/// Registry description of [`ZeroInput`].
pub const ZERO_INPUT: KindSpec = KindSpec {
    name: "zero_input",
    doc: "u = 0: passive motion.",
    needs_model: false,
    params: &[
        ParamSpec::new("nx", ParamType::Count, "", "state size"),
        ParamSpec::new("nu", ParamType::Count, "", "input size"),
    ],
};

/// Builds [`ZERO_INPUT`].
pub fn build_zero_input(p: &Params) -> Result<Built, ParamError> {
    Ok(Built::new(ZeroInput::new(
        p.count("nx")? as usize,
        p.count("nu")? as usize,
    )))
}

/// Registry description of [`OpenLoop`].
pub const OPEN_LOOP: KindSpec = KindSpec {
    name: "open_loop",
    doc: "Prescribed inputs, one row per rollout (or one shared), the last value held.",
    needs_model: false,
    params: &[
        ParamSpec::new("nx", ParamType::Count, "", "state size"),
        ParamSpec::new(
            "u",
            ParamType::Array,
            "N m",
            "inputs (1 or N, n_control_steps, nu)",
        )
        .dims(&[Dim::Free("N"), Dim::Free("T"), Dim::Nu])
        .bound(Bound::Finite),
    ],
};

/// Builds [`OPEN_LOOP`].
pub fn build_open_loop(p: &Params) -> Result<Built, ParamError> {
    let (values, shape) = p.array("u")?;
    let [rows, steps, nu] = shape else {
        return Err(ParamError::new(
            "u",
            format!("shape {}", super::registry::shape_str(shape)),
            "shape (N, n_control_steps, nu)",
        ));
    };
    let c = OpenLoop::new(p.count("nx")? as usize, *nu, *rows, *steps, values.into())?;
    Ok(Built::new(c))
}

/// Registry description of [`StateFeedback`].
pub const STATE_FEEDBACK: KindSpec = KindSpec {
    name: "state_feedback",
    doc: "u = clamp(u_ff - K (x - x_ref), u_min, u_max), angle errors wrapped where asked.",
    needs_model: false,
    params: &[
        ParamSpec::new("K", ParamType::Matrix, "N m per state unit", "K (nu, nx)")
            .dims(&[Dim::Nu, Dim::Nx])
            .bound(Bound::Finite),
        ParamSpec::new("x_ref", ParamType::Vector, "state units", "(nx,)")
            .dims(&[Dim::Nx])
            .bound(Bound::Finite),
        ParamSpec::new("u_ff", ParamType::Vector, "N m", "feedforward (nu,)")
            .dims(&[Dim::Nu])
            .bound(Bound::Finite),
        U_MIN,
        U_MAX,
        ParamSpec::new(
            "wrap",
            ParamType::Flags,
            "",
            "(nx,): wrap that state's error into [-pi, pi)",
        ),
    ],
};

/// Builds [`STATE_FEEDBACK`].
pub fn build_state_feedback(p: &Params) -> Result<Built, ParamError> {
    let (k, shape) = p.array("K")?;
    let [nu, nx] = shape else {
        return Err(ParamError::new(
            "K",
            format!("shape {}", super::registry::shape_str(shape)),
            "shape (nu, nx)",
        ));
    };
    let (u_min, u_max) = p.input_limits(*nu)?;
    let c = StateFeedback::new(
        *nx,
        *nu,
        k.to_vec(),
        p.vector("x_ref")?,
        p.vector("u_ff")?,
        u_min,
        u_max,
        p.flags("wrap")?,
    )?;
    Ok(Built::new(c))
}

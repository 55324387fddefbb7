//! A multilayer-perceptron state-feedback policy with weights from outside (numpy, a tuner).
//!
//! `z = (e - mean) / scale` with `e = x`, angle components optionally wrapped after
//! subtracting `mean` (so an upright reference is seen from any winding); hidden layers
//! `h = act(W h + b)` (`tanh` or `relu`); the last layer is affine, then squashed by `tanh`
//! or left linear, multiplied by `output_scale` (N m) and clamped to `±u_max`.
//!
//! [`Mlp::new`] takes the layer sizes `[n_in, n_1, ..., n_out]` and one flat `weights`
//! vector: for each layer in order, `W_l` row-major `(n_{l+1}, n_l)` then `b_l` `(n_{l+1},)`;
//! the registry kind `mlp` takes the layers as lists of arrays, their shapes declared once
//! (`weights[k]` `(n_{k+1}, n_k)`, `biases[k]` `(n_{k+1},)`) and checked by the registry. The
//! instance holds two buffers of the widest layer, so `control` does not allocate.

use super::registry::{Built, Dim, KindSpec, ParamDefault, ParamSpec, ParamType, Params};
use super::{wrap_angle, Controller, ControllerInstance};
use crate::error::{require_finite, ParamError};

/// Hidden-layer activation.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Activation {
    Tanh,
    Relu,
}

/// What the last affine layer goes through before `output_scale`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum OutputMap {
    Linear,
    Tanh,
}

/// The policy (immutable, shared by rollouts).
#[derive(Debug, Clone)]
pub struct Mlp {
    pub(crate) sizes: Vec<usize>,
    pub(crate) weights: Vec<f64>,
    pub(crate) activation: Activation,
    pub(crate) output: OutputMap,
    pub(crate) mean: Vec<f64>,
    pub(crate) inv_scale: Vec<f64>,
    pub(crate) wrap: Vec<bool>,
    pub(crate) output_scale: Vec<f64>,
    pub(crate) u_max: Vec<f64>,
    pub(crate) width: usize,
}

/// Number of weights (matrices and biases) of a network with these layer sizes.
pub fn weight_count(sizes: &[usize]) -> usize {
    sizes.windows(2).map(|w| w[1] * w[0] + w[1]).sum()
}

impl Mlp {
    /// Checks shapes and values: `sizes` has at least two entries, all `>= 1`; `weights` has
    /// [`weight_count`] finite values; `mean`, `scale` (`> 0`), `wrap` are `(n_in,)`;
    /// `output_scale` and `u_max` (`> 0`, may be infinite) are `(n_out,)`.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        sizes: Vec<usize>,
        weights: Vec<f64>,
        activation: Activation,
        output: OutputMap,
        mean: Vec<f64>,
        scale: Vec<f64>,
        wrap: Vec<bool>,
        output_scale: Vec<f64>,
        u_max: Vec<f64>,
    ) -> Result<Self, ParamError> {
        if sizes.len() < 2 || sizes.contains(&0) {
            return Err(ParamError::new(
                "sizes",
                format!("{sizes:?}"),
                "at least two layer sizes [n_in, ..., n_out], each >= 1",
            ));
        }
        let want = weight_count(&sizes);
        if weights.len() != want {
            return Err(ParamError::new(
                "weights",
                format!("{} values", weights.len()),
                format!(
                    "{want} values (W (n_out, n_in) then b (n_out,) per layer) for sizes {sizes:?}"
                ),
            ));
        }
        for (i, w) in weights.iter().enumerate() {
            require_finite(&format!("weights[{i}]"), *w)?;
        }
        let n_in = sizes[0];
        let n_out = sizes[sizes.len() - 1];
        let len = |field: &str, n: usize, want: usize| {
            if n == want {
                Ok(())
            } else {
                Err(ParamError::new(
                    field,
                    format!("length {n}"),
                    format!("length {want}"),
                ))
            }
        };
        len("input_mean", mean.len(), n_in)?;
        len("input_scale", scale.len(), n_in)?;
        len("wrap", wrap.len(), n_in)?;
        len("output_scale", output_scale.len(), n_out)?;
        len("u_max", u_max.len(), n_out)?;
        for (i, m) in mean.iter().enumerate() {
            require_finite(&format!("input_mean[{i}]"), *m)?;
        }
        for (i, s) in scale.iter().enumerate() {
            if !(s.is_finite() && *s > 0.0) {
                return Err(ParamError::new(
                    format!("input_scale[{i}]"),
                    s,
                    "a finite number > 0",
                ));
            }
        }
        for (i, s) in output_scale.iter().enumerate() {
            require_finite(&format!("output_scale[{i}]"), *s)?;
        }
        for (i, s) in u_max.iter().enumerate() {
            if s.is_nan() || *s <= 0.0 {
                return Err(ParamError::new(
                    format!("u_max[{i}]"),
                    s,
                    "a number > 0 (inf for none)",
                ));
            }
        }
        let width = *sizes.iter().max().unwrap_or(&1);
        Ok(Self {
            inv_scale: scale.iter().map(|s| 1.0 / s).collect(),
            sizes,
            weights,
            activation,
            output,
            mean,
            wrap,
            output_scale,
            u_max,
            width,
        })
    }

    /// Evaluates the network at `x` into `u`, with `a`, `b` two buffers of `width` values.
    fn forward(&self, x: &[f64], a: &mut [f64], b: &mut [f64], u: &mut [f64]) {
        let n_in = self.sizes[0];
        for i in 0..n_in {
            let mut e = x[i] - self.mean[i];
            if self.wrap[i] {
                e = wrap_angle(e);
            }
            a[i] = e * self.inv_scale[i];
        }
        let n_layers = self.sizes.len() - 1;
        let mut offset = 0;
        let (mut cur, mut next) = (a, b);
        for l in 0..n_layers {
            let (n, m) = (self.sizes[l], self.sizes[l + 1]);
            let w = &self.weights[offset..offset + m * n];
            let bias = &self.weights[offset + m * n..offset + m * n + m];
            offset += m * n + m;
            let last = l + 1 == n_layers;
            for j in 0..m {
                let row = &w[j * n..(j + 1) * n];
                let mut acc = 0.0;
                for i in 0..n {
                    acc += row[i] * cur[i];
                }
                let v = acc + bias[j];
                next[j] = if last {
                    v
                } else {
                    match self.activation {
                        Activation::Tanh => v.tanh(),
                        Activation::Relu => v.max(0.0),
                    }
                };
            }
            std::mem::swap(&mut cur, &mut next);
        }
        for (k, out) in u.iter_mut().enumerate() {
            let y = match self.output {
                OutputMap::Linear => cur[k],
                OutputMap::Tanh => cur[k].tanh(),
            };
            let lim = self.u_max[k];
            *out = (self.output_scale[k] * y).clamp(-lim, lim);
        }
    }
}

struct MlpInstance<'a> {
    owner: &'a Mlp,
    a: Vec<f64>,
    b: Vec<f64>,
}

impl ControllerInstance for MlpInstance<'_> {
    fn reset(&mut self, _rollout: usize, _x0: &[f64]) {}
    fn control(&mut self, _k: usize, _t: f64, x: &[f64], u: &mut [f64]) {
        self.owner.forward(x, &mut self.a, &mut self.b, u);
    }
}

impl Controller for Mlp {
    fn nx(&self) -> usize {
        self.sizes[0]
    }
    fn nu(&self) -> usize {
        self.sizes[self.sizes.len() - 1]
    }
    fn instance(&self) -> Box<dyn ControllerInstance + '_> {
        Box::new(MlpInstance {
            owner: self,
            a: vec![0.0; self.width],
            b: vec![0.0; self.width],
        })
    }
    fn lane_form(&self) -> Option<super::LaneForm> {
        Some(super::LaneForm::Mlp(super::ClampedMlp::new(self.clone())))
    }
}

/// Registry description of [`Mlp`].
pub const MLP: KindSpec = KindSpec {
    name: "mlp",
    doc: "Multilayer-perceptron policy u = clamp(output_scale * f(W_L act(... act(W_1 z + b_1)) + b_L), -u_max, u_max), z = (x - input_mean) / input_scale.",
    needs_model: false,
    params: &[
        ParamSpec::new(
            "weights",
            ParamType::ArrayList,
            "",
            "per layer k, W_k (n_k+1, n_k): n_0 = nx, the last n = nu",
        )
        .dims(&[Dim::Chain(1), Dim::Chain(0)]),
        ParamSpec::new(
            "biases",
            ParamType::ArrayList,
            "",
            "per layer k, b_k (n_k+1,), default zeros",
        )
        .dims(&[Dim::Chain(1)])
        .optional(),
        ParamSpec::new(
            "activation",
            ParamType::Choice(&["tanh", "relu"]),
            "",
            "hidden-layer activation",
        )
        .default(ParamDefault::Choice("tanh")),
        ParamSpec::new(
            "output",
            ParamType::Choice(&["linear", "tanh"]),
            "",
            "map of the last affine layer before output_scale",
        )
        .default(ParamDefault::Choice("tanh")),
        ParamSpec::new("input_mean", ParamType::Vector, "state units", "(nx,), default 0")
            .optional(),
        ParamSpec::new("input_scale", ParamType::Vector, "state units", "(nx,) > 0, default 1")
            .optional(),
        ParamSpec::new(
            "wrap",
            ParamType::Flags,
            "",
            "(nx,): wrap x - input_mean into [-pi, pi), default none",
        )
        .optional(),
        ParamSpec::new("output_scale", ParamType::PerInput, "N m", "(nu,), default 1").optional(),
        ParamSpec::new("u_max", ParamType::PerInput, "N m", "(nu,) torque limit, default inf")
            .optional(),
    ],
};

/// Builds [`MLP`]: the layers (their shapes chained by the registry) flattened into the
/// layout of [`Mlp::new`].
pub fn build_mlp(p: &Params) -> Result<Built, ParamError> {
    let layers = p.arrays("weights")?;
    let biases = if p.has("biases") {
        Some(p.arrays("biases")?)
    } else {
        None
    };
    let mut sizes = vec![layers[0].1[1]];
    let mut weights = Vec::new();
    for (k, (w, shape)) in layers.iter().enumerate() {
        sizes.push(shape[0]);
        weights.extend_from_slice(w);
        match biases {
            Some(b) => weights.extend_from_slice(&b[k].0),
            None => weights.extend(std::iter::repeat_n(0.0, shape[0])),
        }
    }
    let n_in = sizes[0];
    let n_out = sizes[sizes.len() - 1];
    let activation = match p.text("activation")? {
        "relu" => Activation::Relu,
        _ => Activation::Tanh,
    };
    let output = match p.text("output")? {
        "linear" => OutputMap::Linear,
        _ => OutputMap::Tanh,
    };
    let mean = if p.has("input_mean") {
        p.vector("input_mean")?
    } else {
        vec![0.0; n_in]
    };
    let scale = if p.has("input_scale") {
        p.vector("input_scale")?
    } else {
        vec![1.0; n_in]
    };
    let wrap = if p.has("wrap") {
        p.flags("wrap")?
    } else {
        vec![false; n_in]
    };
    let c = Mlp::new(
        sizes,
        weights,
        activation,
        output,
        mean,
        scale,
        wrap,
        p.per_input("output_scale", n_out, 1.0)?,
        p.per_input("u_max", n_out, f64::INFINITY)?,
    )?;
    Ok(Built::new(c))
}

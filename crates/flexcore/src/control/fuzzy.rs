//! Fuzzy-logic control: Takagi-Sugeno and Mamdani rule bases given as arrays.
//!
//! Inputs: `z = C e` with `e = x - x_ref` (angle components optionally wrapped into
//! `[-pi, pi)`), `C` `(n_in, nx)`: errors, rates or a tip deflection (a linear function of the
//! modal coordinates) are rows of `C`.
//!
//! Fuzzy sets: row `s` of `sets` is `(input, shape, points)`: the input it is defined on and
//! its membership function, `"triangular"` `(a, b, c)`, `"trapezoidal"` `(a, b, c, d)`
//! (`a = b = -inf` or `c = d = inf` make a shoulder) or `"gaussian"` `(mean, sigma)` (at most
//! four points; [`Fuzzy::new`] takes [`Membership`]s). The formulas are scikit-fuzzy's
//! `trimf`, `trapmf`, `gaussmf`.
//!
//! Rules: row `r` of `rules` `(n_rules, n_in)` names, per input, the set of that input in the
//! antecedent (`-1`: the input is not used). The firing strength is the product or the
//! minimum (`inference`) of the memberships.
//!
//! * Takagi-Sugeno (`method = "sugeno"`): `consequents` `(n_rules, nu, n_in + 1)`, rule `r`
//!   proposes `u_k = c[r, k, :n_in] . z + c[r, k, n_in]`; the output is the firing-weighted
//!   average (`defuzzification = "weighted_average"`).
//! * Mamdani (`method = "mamdani"`): output sets `out_sets`, rows
//!   `(output, shape, points)` as the input sets; `rule_outputs` `(n_rules, nu)` names
//!   rule `r`'s output set for each output (`-1`: none). Implication is the same t-norm as
//!   the inference (min clips, product scales), aggregation the maximum. `centroid`: the exact
//!   centroid of the piecewise-linear interpolant of the aggregate sampled at `resolution`
//!   points over `[universe_min, universe_max]` (scikit-fuzzy's `centroid`);
//!   `weighted_average`: the firing-weighted average of the output sets' centres (peak `b` of a
//!   triangle, `(b + c) / 2` of a trapezoid, the mean of a Gaussian).
//!
//! Where no rule fires (all strengths 0) the output is 0. The output is clamped to `±u_max`.
//! The instance preallocates inputs, strengths and the sampled aggregate, so `control` does
//! not allocate.

use super::registry::{
    shape_str, Built, KindSpec, ParamDefault, ParamSpec, ParamType, Params, Value,
};
use super::{wrap_angle, Controller, ControllerInstance};
use crate::error::{require_finite, ParamError};

/// A membership function.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Membership {
    Triangular(f64, f64, f64),
    Trapezoidal(f64, f64, f64, f64),
    Gaussian(f64, f64),
}

impl Membership {
    /// From a shape code (`0`, `1`, `2`) and four points; `field` names the row in errors.
    pub fn from_row(code: f64, p: &[f64], field: &str) -> Result<Self, ParamError> {
        let ordered =
            |v: &[f64]| v.windows(2).all(|w| w[0] <= w[1]) && !v.iter().any(|x| x.is_nan());
        let m = if code == 0.0 {
            for (i, v) in p[..3].iter().enumerate() {
                require_finite(&format!("{field}[{i}]"), *v)?;
            }
            if !ordered(&p[..3]) {
                return Err(ParamError::new(
                    field,
                    format!("{:?}", &p[..3]),
                    "a triangle a <= b <= c",
                ));
            }
            Membership::Triangular(p[0], p[1], p[2])
        } else if code == 1.0 {
            if !ordered(p) {
                return Err(ParamError::new(
                    field,
                    format!("{p:?}"),
                    "a trapezoid a <= b <= c <= d (a = b = -inf or c = d = inf for a shoulder)",
                ));
            }
            if (p[0].is_infinite() && p[0] != p[1]) || (p[3].is_infinite() && p[3] != p[2]) {
                return Err(ParamError::new(
                    field,
                    format!("{p:?}"),
                    "infinite outer points only as a shoulder (a = b = -inf or c = d = inf)",
                ));
            }
            Membership::Trapezoidal(p[0], p[1], p[2], p[3])
        } else if code == 2.0 {
            require_finite(&format!("{field}[0]"), p[0])?;
            if !(p[1].is_finite() && p[1] > 0.0) {
                return Err(ParamError::new(
                    format!("{field}[1]"),
                    p[1],
                    "a Gaussian width sigma: a finite number > 0",
                ));
            }
            Membership::Gaussian(p[0], p[1])
        } else {
            return Err(ParamError::new(
                format!("{field} shape"),
                code,
                "0 (triangular), 1 (trapezoidal) or 2 (Gaussian)",
            ));
        };
        Ok(m)
    }

    /// Membership degree of `x`, in `[0, 1]`.
    #[inline]
    pub fn degree(&self, x: f64) -> f64 {
        match *self {
            Membership::Triangular(a, b, c) => {
                if x == b {
                    1.0
                } else if a < x && x < b {
                    (x - a) / (b - a)
                } else if b < x && x < c {
                    (c - x) / (c - b)
                } else {
                    0.0
                }
            }
            Membership::Trapezoidal(a, b, c, d) => {
                if b <= x && x <= c {
                    1.0
                } else if a < x && x < b {
                    (x - a) / (b - a)
                } else if c < x && x < d {
                    (d - x) / (d - c)
                } else {
                    0.0
                }
            }
            Membership::Gaussian(m, s) => (-((x - m) * (x - m)) / (2.0 * s * s)).exp(),
        }
    }

    /// The centre used by weighted-average defuzzification, if finite.
    pub fn centre(&self) -> f64 {
        match *self {
            Membership::Triangular(_, b, _) => b,
            Membership::Trapezoidal(_, b, c, _) => 0.5 * (b + c),
            Membership::Gaussian(m, _) => m,
        }
    }
}

/// Takagi-Sugeno or Mamdani.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FuzzyMethod {
    Sugeno,
    Mamdani,
}

/// Product or minimum t-norm.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TNorm {
    Product,
    Min,
}

/// Mamdani defuzzification.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Defuzzification {
    Centroid,
    WeightedAverage,
}

/// The Mamdani part: output sets, rule outputs and the sampled universe.
#[derive(Debug, Clone)]
pub struct MamdaniOutputs {
    pub sets: Vec<Membership>,
    /// Output index of each output set.
    pub set_output: Vec<usize>,
    /// Row-major `(n_rules, nu)`: output set per rule and output (`None`: no contribution).
    pub rule_outputs: Vec<Option<usize>>,
    pub defuzzification: Defuzzification,
    /// Per output: `[lo, hi]` of the sampled universe.
    pub universe: Vec<(f64, f64)>,
    pub resolution: usize,
}

/// The fuzzy controller (immutable, shared by rollouts).
#[derive(Debug, Clone)]
pub struct Fuzzy {
    nx: usize,
    nu: usize,
    n_in: usize,
    /// Row-major `(n_in, nx)`.
    input_matrix: Vec<f64>,
    x_ref: Vec<f64>,
    wrap: Vec<bool>,
    sets: Vec<Membership>,
    /// Row-major `(n_rules, n_in)`: antecedent set per rule and input.
    rules: Vec<Option<usize>>,
    n_rules: usize,
    tnorm: TNorm,
    method: FuzzyMethod,
    /// Sugeno: row-major `(n_rules, nu, n_in + 1)`.
    consequents: Vec<f64>,
    mamdani: Option<MamdaniOutputs>,
    u_max: Vec<f64>,
}

fn index(v: f64, n: usize, field: &str, what: &str) -> Result<Option<usize>, ParamError> {
    if v == -1.0 {
        return Ok(None);
    }
    if v.is_finite() && v >= 0.0 && v.fract() == 0.0 && (v as usize) < n {
        Ok(Some(v as usize))
    } else {
        Err(ParamError::new(
            field,
            v,
            format!("-1 or the index of {what} (0..{n})"),
        ))
    }
}

impl Fuzzy {
    /// Builds and checks a rule base; see the module doc for the layout. `sets` holds
    /// `(input, membership)` pairs.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        nx: usize,
        nu: usize,
        input_matrix: Vec<f64>,
        x_ref: Vec<f64>,
        wrap: Vec<bool>,
        sets: Vec<(usize, Membership)>,
        rules: Vec<Option<usize>>,
        tnorm: TNorm,
        method: FuzzyMethod,
        consequents: Vec<f64>,
        mamdani: Option<MamdaniOutputs>,
        u_max: Vec<f64>,
    ) -> Result<Self, ParamError> {
        if nx == 0 || input_matrix.is_empty() || !input_matrix.len().is_multiple_of(nx) {
            return Err(ParamError::new(
                "input_matrix",
                format!("{} values", input_matrix.len()),
                format!("shape (n_in >= 1, nx = {nx})"),
            ));
        }
        let n_in = input_matrix.len() / nx;
        for (i, v) in input_matrix.iter().enumerate() {
            require_finite(&format!("input_matrix[{}, {}]", i / nx, i % nx), *v)?;
        }
        if x_ref.len() != nx || wrap.len() != nx {
            return Err(ParamError::new(
                "x_ref, wrap",
                format!("lengths {}, {}", x_ref.len(), wrap.len()),
                format!("length nx = {nx}"),
            ));
        }
        for (i, v) in x_ref.iter().enumerate() {
            require_finite(&format!("x_ref[{i}]"), *v)?;
        }
        if sets.is_empty() {
            return Err(ParamError::new("sets", "empty", "at least one fuzzy set"));
        }
        if let Some((s, (inp, _))) = sets.iter().enumerate().find(|(_, (i, _))| *i >= n_in) {
            return Err(ParamError::new(
                format!("set_input[{s}]"),
                inp,
                format!("an input index 0..{n_in}"),
            ));
        }
        if rules.is_empty() {
            return Err(ParamError::new(
                "rules",
                "an empty rule base",
                "at least one rule (n_rules >= 1)",
            ));
        }
        if !rules.len().is_multiple_of(n_in) {
            return Err(ParamError::new(
                "rules",
                format!("{} values", rules.len()),
                format!("shape (n_rules, n_in = {n_in})"),
            ));
        }
        let n_rules = rules.len() / n_in;
        for r in 0..n_rules {
            let row = &rules[r * n_in..(r + 1) * n_in];
            if row.iter().all(|s| s.is_none()) {
                return Err(ParamError::new(
                    format!("rules[{r}]"),
                    "all -1",
                    "at least one antecedent set",
                ));
            }
            for (i, s) in row.iter().enumerate() {
                if let Some(s) = s {
                    if sets[*s].0 != i {
                        return Err(ParamError::new(
                            format!("rules[{r}, {i}]"),
                            s,
                            format!("a set of input {i} (set {s} is on input {})", sets[*s].0),
                        ));
                    }
                }
            }
        }
        match method {
            FuzzyMethod::Sugeno => {
                let want = n_rules * nu * (n_in + 1);
                if consequents.len() != want {
                    return Err(ParamError::new(
                        "consequents",
                        format!("{} values", consequents.len()),
                        format!(
                            "shape (n_rules = {n_rules}, nu = {nu}, n_in + 1 = {})",
                            n_in + 1
                        ),
                    ));
                }
                for (i, v) in consequents.iter().enumerate() {
                    require_finite(&format!("consequents.flat[{i}]"), *v)?;
                }
            }
            FuzzyMethod::Mamdani => {
                let Some(m) = &mamdani else {
                    return Err(ParamError::new(
                        "out_sets",
                        "missing",
                        "output sets and rule_outputs for a Mamdani rule base",
                    ));
                };
                if m.sets.is_empty() {
                    return Err(ParamError::new(
                        "out_sets",
                        "empty",
                        "at least one output set",
                    ));
                }
                if let Some((s, o)) = m.set_output.iter().enumerate().find(|(_, o)| **o >= nu) {
                    return Err(ParamError::new(
                        format!("out_set_output[{s}]"),
                        o,
                        format!("an output index 0..{nu}"),
                    ));
                }
                if m.rule_outputs.len() != n_rules * nu {
                    return Err(ParamError::new(
                        "rule_outputs",
                        format!("{} values", m.rule_outputs.len()),
                        format!("shape (n_rules = {n_rules}, nu = {nu})"),
                    ));
                }
                for (i, s) in m.rule_outputs.iter().enumerate() {
                    if let Some(s) = s {
                        if m.set_output[*s] != i % nu {
                            return Err(ParamError::new(
                                format!("rule_outputs[{}, {}]", i / nu, i % nu),
                                s,
                                format!("an output set of output {}", i % nu),
                            ));
                        }
                    }
                }
                match m.defuzzification {
                    Defuzzification::Centroid => {
                        if m.resolution < 2 {
                            return Err(ParamError::new(
                                "resolution",
                                m.resolution,
                                "at least 2 sample points",
                            ));
                        }
                        for (k, (lo, hi)) in m.universe.iter().enumerate() {
                            if !(lo.is_finite() && hi.is_finite() && lo < hi) {
                                return Err(ParamError::new(
                                    format!("universe_min[{k}], universe_max[{k}]"),
                                    format!("{lo}, {hi}"),
                                    "finite numbers with universe_min < universe_max",
                                ));
                            }
                        }
                        if m.universe.len() != nu {
                            return Err(ParamError::new(
                                "universe_min",
                                format!("length {}", m.universe.len()),
                                format!("length nu = {nu}"),
                            ));
                        }
                    }
                    Defuzzification::WeightedAverage => {
                        if let Some(s) = m.sets.iter().position(|s| !s.centre().is_finite()) {
                            return Err(ParamError::new(
                                format!("out_sets[{s}]"),
                                format!("{:?}", m.sets[s]),
                                "an output set with a finite centre (weighted average)",
                            ));
                        }
                    }
                }
            }
        }
        if u_max.len() != nu {
            return Err(ParamError::new(
                "u_max",
                format!("length {}", u_max.len()),
                format!("length nu = {nu}"),
            ));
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
        Ok(Self {
            nx,
            nu,
            n_in,
            input_matrix,
            x_ref,
            wrap,
            sets: sets.into_iter().map(|(_, m)| m).collect(),
            rules,
            n_rules,
            tnorm,
            method,
            consequents,
            mamdani: if method == FuzzyMethod::Mamdani {
                mamdani
            } else {
                None
            },
            u_max,
        })
    }

    #[inline]
    fn tnorm(&self, a: f64, b: f64) -> f64 {
        match self.tnorm {
            TNorm::Product => a * b,
            TNorm::Min => a.min(b),
        }
    }

    /// The controller's output for state `x`, using the instance's buffers.
    fn evaluate(&self, x: &[f64], buf: &mut Buffers, u: &mut [f64]) {
        for (i, e) in buf.e.iter_mut().enumerate() {
            let mut d = x[i] - self.x_ref[i];
            if self.wrap[i] {
                d = wrap_angle(d);
            }
            *e = d;
        }
        for (j, z) in buf.z.iter_mut().enumerate() {
            let row = &self.input_matrix[j * self.nx..(j + 1) * self.nx];
            let mut acc = 0.0;
            for (c, e) in row.iter().zip(&buf.e) {
                acc += c * e;
            }
            *z = acc;
        }
        let mut total = 0.0;
        for r in 0..self.n_rules {
            let mut w = 1.0;
            for (i, s) in self.rules[r * self.n_in..(r + 1) * self.n_in]
                .iter()
                .enumerate()
            {
                if let Some(s) = s {
                    w = self.tnorm(w, self.sets[*s].degree(buf.z[i]));
                }
            }
            buf.w[r] = w;
            total += w;
        }
        match self.method {
            FuzzyMethod::Sugeno => {
                let stride = self.nu * (self.n_in + 1);
                for (k, out) in u.iter_mut().enumerate() {
                    let mut num = 0.0;
                    for r in 0..self.n_rules {
                        let c =
                            &self.consequents[r * stride + k * (self.n_in + 1)..][..self.n_in + 1];
                        let mut y = c[self.n_in];
                        for (a, z) in c[..self.n_in].iter().zip(&buf.z) {
                            y += a * z;
                        }
                        num += buf.w[r] * y;
                    }
                    *out = if total > 0.0 { num / total } else { 0.0 };
                }
            }
            FuzzyMethod::Mamdani => {
                let m = self.mamdani.as_ref().expect("checked at build");
                for (k, out) in u.iter_mut().enumerate() {
                    *out = match m.defuzzification {
                        Defuzzification::WeightedAverage => {
                            let (mut num, mut den) = (0.0, 0.0);
                            for r in 0..self.n_rules {
                                if let Some(s) = m.rule_outputs[r * self.nu + k] {
                                    num += buf.w[r] * m.sets[s].centre();
                                    den += buf.w[r];
                                }
                            }
                            if den > 0.0 {
                                num / den
                            } else {
                                0.0
                            }
                        }
                        Defuzzification::Centroid => self.centroid(m, k, buf),
                    };
                }
            }
        }
        for (v, lim) in u.iter_mut().zip(&self.u_max) {
            *v = v.clamp(-lim, *lim);
        }
    }

    /// Samples the aggregate of output `k` and returns the centroid of its linear interpolant.
    fn centroid(&self, m: &MamdaniOutputs, k: usize, buf: &mut Buffers) -> f64 {
        let (lo, hi) = m.universe[k];
        let n = m.resolution;
        let step = (hi - lo) / (n - 1) as f64;
        for (j, g) in buf.grid.iter_mut().enumerate() {
            let y = if j + 1 == n { hi } else { lo + j as f64 * step };
            let mut agg: f64 = 0.0;
            for r in 0..self.n_rules {
                if let Some(s) = m.rule_outputs[r * self.nu + k] {
                    let v = self.tnorm(buf.w[r], m.sets[s].degree(y));
                    agg = agg.max(v);
                }
            }
            *g = agg;
        }
        // scikit-fuzzy's piecewise-linear centroid (moment / area of each segment).
        let (mut moment, mut area) = (0.0, 0.0);
        let at = |j: usize| if j + 1 == n { hi } else { lo + j as f64 * step };
        for j in 0..n - 1 {
            let (x1, x2) = (at(j), at(j + 1));
            let (y1, y2) = (buf.grid[j], buf.grid[j + 1]);
            if (y1 == 0.0 && y2 == 0.0) || x1 == x2 {
                continue;
            }
            let (c, a) = if y1 == y2 {
                (0.5 * (x1 + x2), (x2 - x1) * y1)
            } else if y1 == 0.0 {
                (2.0 / 3.0 * (x2 - x1) + x1, 0.5 * (x2 - x1) * y2)
            } else if y2 == 0.0 {
                (1.0 / 3.0 * (x2 - x1) + x1, 0.5 * (x2 - x1) * y1)
            } else {
                (
                    2.0 / 3.0 * (x2 - x1) * (y2 + 0.5 * y1) / (y1 + y2) + x1,
                    0.5 * (x2 - x1) * (y1 + y2),
                )
            };
            moment += c * a;
            area += a;
        }
        if area > 0.0 {
            moment / area
        } else {
            0.0
        }
    }
}

struct Buffers {
    e: Vec<f64>,
    z: Vec<f64>,
    w: Vec<f64>,
    grid: Vec<f64>,
}

struct FuzzyInstance<'a> {
    owner: &'a Fuzzy,
    buf: Buffers,
}

impl ControllerInstance for FuzzyInstance<'_> {
    fn reset(&mut self, _rollout: usize, _x0: &[f64]) {}
    fn control(&mut self, _k: usize, _t: f64, x: &[f64], u: &mut [f64]) {
        self.owner.evaluate(x, &mut self.buf, u);
    }
}

impl Controller for Fuzzy {
    fn nx(&self) -> usize {
        self.nx
    }
    fn nu(&self) -> usize {
        self.nu
    }
    fn instance(&self) -> Box<dyn ControllerInstance + '_> {
        let grid = self.mamdani.as_ref().map_or(0, |m| m.resolution);
        Box::new(FuzzyInstance {
            owner: self,
            buf: Buffers {
                e: vec![0.0; self.nx],
                z: vec![0.0; self.n_in],
                w: vec![0.0; self.n_rules],
                grid: vec![0.0; grid],
            },
        })
    }
}

/// Registry description of [`Fuzzy`].
pub const FUZZY: KindSpec = KindSpec {
    name: "fuzzy",
    doc: "Fuzzy-logic controller (Takagi-Sugeno or Mamdani) over inputs z = C (x - x_ref); rule bases as arrays.",
    needs_model: false,
    params: &[
        ParamSpec::new("nu", ParamType::Count, "", "input size of the plant (outputs)"),
        ParamSpec::new(
            "input_matrix",
            ParamType::Matrix,
            "",
            "C (n_in, nx): fuzzy inputs z = C (x - x_ref)",
        ),
        ParamSpec::new("x_ref", ParamType::Vector, "state units", "(nx,), default 0").optional(),
        ParamSpec::new("wrap", ParamType::Flags, "", "(nx,): wrap x - x_ref into [-pi, pi)")
            .optional(),
        ParamSpec::new(
            "sets",
            ParamType::Rows(&[
                ("input", ParamType::Count),
                ("shape", ParamType::Choice(&SHAPES)),
                ("points", ParamType::Vector),
            ]),
            "input units",
            "rows (input index, shape, points): the membership function of each set",
        ),
        ParamSpec::new(
            "rules",
            ParamType::Matrix,
            "",
            "(n_rules, n_in) antecedent set per input, -1 for none",
        ),
        ParamSpec::new(
            "method",
            ParamType::Choice(&["sugeno", "mamdani"]),
            "",
            "Takagi-Sugeno or Mamdani",
        )
        .default(ParamDefault::Choice("sugeno")),
        ParamSpec::new(
            "inference",
            ParamType::Choice(&["product", "min"]),
            "",
            "t-norm of the antecedents (and Mamdani implication)",
        )
        .default(ParamDefault::Choice("product")),
        ParamSpec::new(
            "defuzzification",
            ParamType::Choice(&["weighted_average", "centroid"]),
            "",
            "Sugeno: weighted_average; Mamdani: either",
        )
        .default(ParamDefault::Choice("weighted_average")),
        ParamSpec::new(
            "consequents",
            ParamType::Array,
            "N m",
            "Sugeno: (n_rules, nu, n_in + 1) linear consequents [coefficients..., constant]",
        )
        .optional(),
        ParamSpec::new(
            "out_sets",
            ParamType::Rows(&[
                ("output", ParamType::Count),
                ("shape", ParamType::Choice(&SHAPES)),
                ("points", ParamType::Vector),
            ]),
            "N m",
            "Mamdani: rows (output index, shape, points)",
        )
        .optional(),
        ParamSpec::new(
            "rule_outputs",
            ParamType::Matrix,
            "",
            "Mamdani: (n_rules, nu) output set per rule, -1 for none",
        )
        .optional(),
        ParamSpec::new("universe_min", ParamType::PerInput, "N m", "Mamdani centroid: (nu,)")
            .optional(),
        ParamSpec::new("universe_max", ParamType::PerInput, "N m", "Mamdani centroid: (nu,)")
            .optional(),
        ParamSpec::new("resolution", ParamType::Count, "", "Mamdani centroid: sample points")
            .default(ParamDefault::Count(201)),
        ParamSpec::new("u_max", ParamType::PerInput, "N m", "(nu,) torque limit, default inf")
            .optional(),
    ],
};

/// The membership shapes a set's row names, in the order of [`Membership::from_row`]'s codes.
pub const SHAPES: [&str; 3] = ["triangular", "trapezoidal", "gaussian"];

/// The sets of rows `name` (`(owner, shape, points)`, checked as [`FUZZY`] declares them),
/// each owner below `n_owner`; the points padded to four as [`Membership::from_row`] reads them.
fn membership_rows(
    p: &Params,
    name: &str,
    owner_name: &str,
    n_owner: usize,
) -> Result<Vec<(usize, Membership)>, ParamError> {
    let rows = p.rows(name)?;
    let mut out = Vec::with_capacity(rows.len());
    for (s, row) in rows.iter().enumerate() {
        let [Value::Count(owner), Value::Text(shape), Value::Array(points, shape_of_points)] =
            row.as_slice()
        else {
            // The registry checks every row's cells against the declaration first.
            return Err(ParamError::new(
                format!("{name}[{s}]"),
                "a row of other cells",
                format!("a row ({owner_name}, shape, points)"),
            ));
        };
        if *owner as usize >= n_owner {
            return Err(ParamError::new(
                format!("{name}[{s}].{owner_name}"),
                owner,
                format!("an index 0..{n_owner}"),
            ));
        }
        if points.len() > 4 {
            return Err(ParamError::new(
                format!("{name}[{s}].points"),
                format!("shape {}", shape_str(shape_of_points)),
                "at most 4 points",
            ));
        }
        let mut padded = [0.0; 4];
        padded[..points.len()].copy_from_slice(points);
        let code = SHAPES.iter().position(|n| n == shape).unwrap_or(0) as f64;
        let m = Membership::from_row(code, &padded, &format!("{name}[{s}]"))?;
        out.push((*owner as usize, m));
    }
    Ok(out)
}

/// Builds [`FUZZY`].
pub fn build_fuzzy(p: &Params) -> Result<Built, ParamError> {
    let nu = p.count("nu")? as usize;
    if nu == 0 {
        return Err(ParamError::new("nu", 0, "an integer >= 1"));
    }
    let (c, shape) = p.array("input_matrix")?;
    let [n_in, nx] = shape else {
        return Err(ParamError::new(
            "input_matrix",
            format!("shape {}", shape_str(shape)),
            "shape (n_in, nx)",
        ));
    };
    let (n_in, nx) = (*n_in, *nx);
    let x_ref = if p.has("x_ref") {
        p.vector("x_ref")?
    } else {
        vec![0.0; nx]
    };
    let wrap = if p.has("wrap") {
        p.flags("wrap")?
    } else {
        vec![false; nx]
    };
    let sets = membership_rows(p, "sets", "input", n_in.max(1))?;
    let (rule_data, rule_shape) = p.array("rules")?;
    match rule_shape {
        [_, c] if *c == n_in => {}
        _ => {
            return Err(ParamError::new(
                "rules",
                format!("shape {}", shape_str(rule_shape)),
                format!("shape (n_rules >= 1, n_in = {n_in})"),
            ))
        }
    }
    let mut rules = Vec::with_capacity(rule_data.len());
    for (i, v) in rule_data.iter().enumerate() {
        let field = format!("rules[{}, {}]", i / n_in.max(1), i % n_in.max(1));
        rules.push(index(*v, sets.len(), &field, "a set")?);
    }
    let tnorm = match p.text("inference")? {
        "min" => TNorm::Min,
        _ => TNorm::Product,
    };
    let method = match p.text("method")? {
        "mamdani" => FuzzyMethod::Mamdani,
        _ => FuzzyMethod::Sugeno,
    };
    let defuzz = match p.text("defuzzification")? {
        "centroid" => Defuzzification::Centroid,
        _ => Defuzzification::WeightedAverage,
    };
    let mut consequents = Vec::new();
    let mut mamdani = None;
    match method {
        FuzzyMethod::Sugeno => {
            if defuzz != Defuzzification::WeightedAverage {
                return Err(ParamError::new(
                    "defuzzification",
                    "'centroid'",
                    "'weighted_average' for a Takagi-Sugeno rule base",
                ));
            }
            if !p.has("consequents") {
                return Err(ParamError::new(
                    "consequents",
                    "missing",
                    "(n_rules, nu, n_in + 1) for a Takagi-Sugeno rule base",
                ));
            }
            let (d, s) = p.array("consequents")?;
            let n_rules = rules.len() / n_in.max(1);
            if s != [n_rules, nu, n_in + 1] {
                return Err(ParamError::new(
                    "consequents",
                    format!("shape {}", shape_str(s)),
                    format!("shape ({n_rules}, {nu}, {})", n_in + 1),
                ));
            }
            consequents = d.to_vec();
        }
        FuzzyMethod::Mamdani => {
            for name in ["out_sets", "rule_outputs"] {
                if !p.has(name) {
                    return Err(ParamError::new(
                        name,
                        "missing",
                        "a value for a Mamdani rule base",
                    ));
                }
            }
            let out = membership_rows(p, "out_sets", "output", nu)?;
            let (ro, ro_shape) = p.array("rule_outputs")?;
            let n_rules = rules.len() / n_in.max(1);
            if ro_shape != [n_rules, nu] {
                return Err(ParamError::new(
                    "rule_outputs",
                    format!("shape {}", shape_str(ro_shape)),
                    format!("shape ({n_rules}, {nu})"),
                ));
            }
            let mut rule_outputs = Vec::with_capacity(ro.len());
            for (i, v) in ro.iter().enumerate() {
                let field = format!("rule_outputs[{}, {}]", i / nu, i % nu);
                rule_outputs.push(index(*v, out.len(), &field, "an output set")?);
            }
            let mut universe = Vec::new();
            if defuzz == Defuzzification::Centroid {
                if !p.has("universe_min") || !p.has("universe_max") {
                    return Err(ParamError::new(
                        "universe_min, universe_max",
                        "missing",
                        "the output universe for centroid defuzzification",
                    ));
                }
                let lo = p.per_input("universe_min", nu, 0.0)?;
                let hi = p.per_input("universe_max", nu, 0.0)?;
                universe = lo.into_iter().zip(hi).collect();
            }
            mamdani = Some(MamdaniOutputs {
                set_output: out.iter().map(|(o, _)| *o).collect(),
                sets: out.into_iter().map(|(_, m)| m).collect(),
                rule_outputs,
                defuzzification: defuzz,
                universe,
                resolution: p.count("resolution")? as usize,
            });
        }
    }
    let c = Fuzzy::new(
        nx,
        nu,
        c.to_vec(),
        x_ref,
        wrap,
        sets,
        rules,
        tnorm,
        method,
        consequents,
        mamdani,
        p.per_input("u_max", nu, f64::INFINITY)?,
    )?;
    Ok(Built::new(c))
}

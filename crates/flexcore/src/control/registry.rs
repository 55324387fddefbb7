//! The controller registry: every native controller kind described once, next to its law.
//!
//! A kind is a [`KindSpec`]: its name (e.g. `joint_pd`), a doc line, and its parameters
//! ([`ParamSpec`]: name, unit, doc, [`ParamType`], default or required, lower bound). Its
//! family module also has a `build` function taking the validated [`Params`] (and the model,
//! for model-based laws). `control::KINDS` lists every kind and `control::build` /
//! `control::build_free` build one by name, so a binding needs one generic entry point and the
//! schema (`KindSpec`) is what documentation, the Python classes and the CLI read.
//!
//! [`Params::new`] validates what the description says (unknown and missing names, choices,
//! bounds); the law's constructor validates what needs the model or other parameters (sizes,
//! definiteness). Errors are [`ParamError`]s naming the field and the value.

use super::combinators::SwitchCondition;
use super::reference::Reference;
use super::shaping::Shaper;
use super::Controller;
use crate::error::ParamError;
use std::fmt::Write as _;
use std::sync::Arc;

/// What a parameter holds. Arrays are row-major `f64`; shapes are checked by the accessor
/// that reads them (the size often comes from the model).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ParamType {
    /// A number.
    Real,
    /// A non-negative integer (a size or a seed).
    Count,
    Bool,
    /// One of the listed strings.
    Choice(&'static [&'static str]),
    /// A number (broadcast) or one value per input, `(nu,)`.
    PerInput,
    /// A gain: a number (broadcast to a diagonal), a diagonal `(n,)` or a matrix `(n, n)`.
    Gain,
    /// A 1-D array.
    Vector,
    /// One flag per state component, `(nx,)`.
    Flags,
    /// A 2-D array.
    Matrix,
    /// An array of any rank (e.g. open-loop inputs `(N, T, nu)`).
    Array,
    /// A joint reference (`Reference`).
    Reference,
    /// An input shaper (`Shaper`).
    Shaper,
    /// A native controller (for combinators).
    Controller,
    /// A switching region (`SwitchCondition`).
    Region,
    /// A list of native controllers (a population).
    Controllers,
    /// A list of arrays (an MLP's layer weights): at least one entry, each checked against
    /// the declared dims, where [`Dim::Chain`] sizes chain from entry to entry.
    ArrayList,
    /// A list of rows, each a tuple of the named cells (a fuzzy controller's sets
    /// `(input, shape, points)`); every cell is checked as its type says.
    Rows(&'static [(&'static str, ParamType)]),
}

impl ParamType {
    /// The name used in schemas.
    pub fn name(&self) -> &'static str {
        match self {
            ParamType::Real => "real",
            ParamType::Count => "count",
            ParamType::Bool => "bool",
            ParamType::Choice(_) => "choice",
            ParamType::PerInput => "per_input",
            ParamType::Gain => "gain",
            ParamType::Vector => "vector",
            ParamType::Flags => "flags",
            ParamType::Matrix => "matrix",
            ParamType::Array => "array",
            ParamType::Reference => "reference",
            ParamType::Shaper => "shaper",
            ParamType::Controller => "controller",
            ParamType::Region => "region",
            ParamType::Controllers => "controllers",
            ParamType::ArrayList => "array_list",
            ParamType::Rows(_) => "rows",
        }
    }
}

/// The default of a parameter.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ParamDefault {
    /// Must be given.
    Required,
    /// May be omitted; the law then uses the value given in the doc.
    Optional,
    Real(f64),
    Count(u64),
    Bool(bool),
    Choice(&'static str),
}

/// A lower bound on every entry of a numeric parameter.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Bound {
    /// Any finite number.
    Finite,
    /// Finite and `>= value`.
    AtLeast(f64),
    /// Finite and `> value`.
    Above(f64),
}

impl Bound {
    fn holds(&self, v: f64) -> bool {
        match *self {
            Bound::Finite => v.is_finite(),
            Bound::AtLeast(b) => v.is_finite() && v >= b,
            Bound::Above(b) => v.is_finite() && v > b,
        }
    }
    /// What the bound expects, as in error messages (`"a finite number > 0"`).
    pub fn expected(&self) -> String {
        match *self {
            Bound::Finite => "a finite number".into(),
            Bound::AtLeast(b) => format!("a finite number >= {b}"),
            Bound::Above(b) => format!("a finite number > {b}"),
        }
    }
}

/// The size an array parameter must have along one axis: a size of the model the controller
/// meets, or a size of its own (named in messages, at least 1).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Dim {
    /// The model's state size.
    Nx,
    /// The model's input size.
    Nu,
    /// The model's coordinate count.
    Nq,
    /// A size the parameters choose (`"n_samples"`, `"ny"`).
    Free(&'static str),
    /// In an [`ParamType::ArrayList`], the size `n_{k+offset}` of entry `k`: layer `k`'s
    /// weight `(n_{k+1}, n_k)` is `[Chain(1), Chain(0)]`, so its columns must equal the rows
    /// of entry `k - 1`.
    Chain(usize),
}

impl Dim {
    /// The axis's name for entry `entry` of a list (`n_2`), or the generic one (`n_k+1`).
    fn label(&self, entry: Option<usize>) -> String {
        match (self, entry) {
            (Dim::Nx, _) => "nx".into(),
            (Dim::Nu, _) => "nu".into(),
            (Dim::Nq, _) => "nq".into(),
            (Dim::Free(name), _) => (*name).into(),
            (Dim::Chain(o), Some(k)) => format!("n_{}", k + o),
            (Dim::Chain(0), None) => "n_k".into(),
            (Dim::Chain(o), None) => format!("n_k+{o}"),
        }
    }
    fn name(&self) -> String {
        self.label(None)
    }
    /// The size the model asks for (`None` for a free size).
    fn of(&self, sizes: Sizes) -> Option<usize> {
        match self {
            Dim::Nx => Some(sizes.nx),
            Dim::Nu => Some(sizes.nu),
            Dim::Nq => Some(sizes.nq),
            Dim::Free(_) | Dim::Chain(_) => None,
        }
    }
}

/// The sizes of the model a controller is built for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Sizes {
    pub nx: usize,
    pub nq: usize,
    pub nu: usize,
}

/// One parameter of a controller kind.
#[derive(Debug, Clone, Copy)]
pub struct ParamSpec {
    pub name: &'static str,
    /// SI unit (`""` for dimensionless or non-numeric).
    pub unit: &'static str,
    pub doc: &'static str,
    pub ty: ParamType,
    pub default: ParamDefault,
    /// Checked on every entry by [`Params::new`] (`None`: not checked here).
    pub bound: Option<Bound>,
    /// The shape of an array parameter, axis by axis (empty: not declared). Its rank and free
    /// sizes are checked by [`Params::new`], its model sizes by [`Params::check_sizes`]. A
    /// number given for a `PerInput` or `Gain` parameter is broadcast, not checked here.
    pub dims: &'static [Dim],
}

impl ParamSpec {
    /// A parameter with no default and no bound; refine with the `const` builders below.
    pub const fn new(
        name: &'static str,
        ty: ParamType,
        unit: &'static str,
        doc: &'static str,
    ) -> Self {
        Self {
            name,
            unit,
            doc,
            ty,
            default: ParamDefault::Required,
            bound: None,
            dims: &[],
        }
    }
    pub const fn default(mut self, d: ParamDefault) -> Self {
        self.default = d;
        self
    }
    pub const fn optional(self) -> Self {
        self.default(ParamDefault::Optional)
    }
    pub const fn bound(mut self, b: Bound) -> Self {
        self.bound = Some(b);
        self
    }
    pub const fn dims(mut self, d: &'static [Dim]) -> Self {
        self.dims = d;
        self
    }
}

/// The upper input limit of the laws that saturate their output (read with
/// [`Params::input_limits`]).
pub const U_MAX: ParamSpec = ParamSpec::new(
    "u_max",
    ParamType::PerInput,
    "N m",
    "upper limit, a number or (nu,); +inf where omitted",
)
.optional();

/// The lower input limit, with [`U_MAX`].
pub const U_MIN: ParamSpec = ParamSpec::new(
    "u_min",
    ParamType::PerInput,
    "N m",
    "lower limit, a number or (nu,); -u_max where omitted",
)
.optional();

/// `(nu, nx)`: the names of declared axes (of entry `entry` of a list).
fn dims_str(dims: &[Dim], entry: Option<usize>) -> String {
    let names: Vec<String> = dims.iter().map(|d| d.label(entry)).collect();
    if names.len() == 1 {
        format!("({},)", names[0])
    } else {
        format!("({})", names.join(", "))
    }
}

/// A native controller kind.
#[derive(Debug, Clone, Copy)]
pub struct KindSpec {
    /// The registry name (`joint_pd`).
    pub name: &'static str,
    pub doc: &'static str,
    /// Whether the law is built for a model (`control::build`) or from its parameters alone
    /// (`control::build_free`).
    pub needs_model: bool,
    pub params: &'static [ParamSpec],
}

impl KindSpec {
    pub fn param(&self, name: &str) -> Option<&'static ParamSpec> {
        self.params.iter().find(|p| p.name == name)
    }
}

/// One array of a list: row-major data and shape.
pub type ArrayEntry = (Vec<f64>, Vec<usize>);

/// A parameter value, as converted by a binding.
#[derive(Clone)]
pub enum Value {
    Real(f64),
    Count(u64),
    Bool(bool),
    Text(String),
    /// Row-major data and shape (`[]` for a scalar).
    Array(Vec<f64>, Vec<usize>),
    Flags(Vec<bool>),
    Reference(Reference),
    Shaper(Shaper),
    Controller(Arc<dyn Controller>),
    Region(SwitchCondition),
    Controllers(Vec<Arc<dyn Controller>>),
    /// Row-major data and shape of each entry.
    Arrays(Vec<ArrayEntry>),
    /// The cells of each row, in the declared order.
    Rows(Vec<Vec<Value>>),
}

/// A scalar function of the state (a design's Lyapunov function).
pub type ScalarFn = Arc<dyn Fn(&[f64]) -> f64 + Send + Sync>;
/// A vector function of the state (a design's error coordinates) and its output size.
pub type VectorFn = (usize, Arc<dyn Fn(&[f64]) -> Vec<f64> + Send + Sync>);

/// A built controller with the diagnostics its design carries.
pub struct Built {
    pub controller: Arc<dyn Controller>,
    pub lyapunov: Option<ScalarFn>,
    pub errors: Option<VectorFn>,
}

impl Built {
    pub fn new(c: impl Controller + 'static) -> Self {
        Self {
            controller: Arc::new(c),
            lyapunov: None,
            errors: None,
        }
    }
}

/// The validated parameters of one kind: every declared name has a value or is optional.
pub struct Params {
    pub kind: &'static KindSpec,
    values: Vec<Option<Value>>,
}

fn unknown(kind: &KindSpec, name: &str) -> ParamError {
    let known: Vec<&str> = kind.params.iter().map(|p| p.name).collect();
    ParamError::new(
        name,
        "given",
        format!(
            "one of the parameters of {}: {}",
            kind.name,
            known.join(", ")
        ),
    )
}

fn type_error(name: &str, ty: ParamType, got: &str) -> ParamError {
    ParamError::new(name, got, format!("a value of type {}", ty.name()))
}

/// One array among the parameters: a parameter's value or an entry of a list.
struct Shaped<'a> {
    p: &'static ParamSpec,
    /// `K`, or `weights[1]` for an entry of a list.
    label: String,
    entry: Option<usize>,
    shape: &'a [usize],
}

/// The arrays `v` holds for `p`, each with its label (none for a non-array value).
fn shaped<'a>(p: &'static ParamSpec, v: &'a Value) -> Vec<Shaped<'a>> {
    match v {
        Value::Array(_, shape) => vec![Shaped {
            p,
            label: p.name.into(),
            entry: None,
            shape,
        }],
        Value::Arrays(list) => list
            .iter()
            .enumerate()
            .map(|(k, (_, shape))| Shaped {
                p,
                label: format!("{}[{k}]", p.name),
                entry: Some(k),
                shape,
            })
            .collect(),
        _ => Vec::new(),
    }
}

impl Params {
    /// Checks `given` against `kind`'s description: names known, required ones present,
    /// values of the declared type, choices among the listed ones, numbers within bounds.
    /// Missing parameters take their defaults.
    pub fn new(kind: &'static KindSpec, given: Vec<(String, Value)>) -> Result<Self, ParamError> {
        let mut values: Vec<Option<Value>> = vec![None; kind.params.len()];
        for (name, value) in given {
            let Some(i) = kind.params.iter().position(|p| p.name == name) else {
                return Err(unknown(kind, &name));
            };
            values[i] = Some(value);
        }
        for (p, v) in kind.params.iter().zip(values.iter_mut()) {
            if v.is_none() {
                *v = match p.default {
                    ParamDefault::Required => {
                        return Err(ParamError::new(p.name, "missing", "a value (required)"))
                    }
                    ParamDefault::Optional => None,
                    ParamDefault::Real(x) => Some(Value::Real(x)),
                    ParamDefault::Count(x) => Some(Value::Count(x)),
                    ParamDefault::Bool(x) => Some(Value::Bool(x)),
                    ParamDefault::Choice(x) => Some(Value::Text(x.into())),
                };
            }
            if let Some(v) = v {
                check(kind, p, v)?;
            }
        }
        let given: Vec<(&'static ParamSpec, &Value)> = kind
            .params
            .iter()
            .zip(&values)
            .filter_map(|(p, v)| v.as_ref().map(|v| (p, v)))
            .collect();
        // The model's sizes are compared with the model (`check_sizes`), which names the
        // parameter that does not fit it rather than the one that disagrees with it.
        agree(kind, &given, |d| matches!(d, Dim::Free(_) | Dim::Chain(_)))?;
        Ok(Self { kind, values })
    }

    /// Checks only the values in `given` (names, types, choices, bounds): what can be
    /// validated before the model is known, e.g. when a description object is made.
    pub fn check_given(
        kind: &'static KindSpec,
        given: &[(String, Value)],
    ) -> Result<(), ParamError> {
        let mut known = Vec::with_capacity(given.len());
        for (name, value) in given {
            match kind.param(name) {
                Some(p) => {
                    check(kind, p, value)?;
                    known.push((p, value));
                }
                None => return Err(unknown(kind, name)),
            }
        }
        // Before the model is known its sizes must at least agree between the parameters.
        agree(kind, &known, |_| true)
    }

    /// Checks every array parameter with declared [`Dim`]s against the model's `sizes`:
    /// `state_feedback.K = shape (1, 4) is invalid: expected the model's (nu, nx) = (1, 8)`.
    pub fn check_sizes(&self, sizes: Sizes) -> Result<(), ParamError> {
        for (p, v) in self.kind.params.iter().zip(&self.values) {
            let Some(Value::Array(_, shape)) = v else {
                continue;
            };
            if p.dims.is_empty() || shape.is_empty() {
                continue;
            }
            let fits = p
                .dims
                .iter()
                .zip(shape)
                .all(|(d, n)| d.of(sizes).is_none_or(|want| want == *n));
            if !fits {
                let wanted: Vec<String> = p
                    .dims
                    .iter()
                    .map(|d| d.of(sizes).map_or(d.name(), |n| n.to_string()))
                    .collect();
                let wanted = if wanted.len() == 1 {
                    format!("({},)", wanted[0])
                } else {
                    format!("({})", wanted.join(", "))
                };
                return Err(ParamError::new(
                    format!("{}.{}", self.kind.name, p.name),
                    format!("shape {}", shape_str(shape)),
                    format!("the model's {} = {wanted}", dims_str(p.dims, None)),
                ));
            }
        }
        Ok(())
    }

    /// The input limits `(u_min, u_max)` (N m, `(nu,)` each) from the optional parameters
    /// `u_min` and `u_max`: `u_max` is `+inf` where omitted, `u_min` is `-u_max`.
    pub fn input_limits(&self, nu: usize) -> Result<(Vec<f64>, Vec<f64>), ParamError> {
        let u_max = self.per_input("u_max", nu, f64::INFINITY)?;
        let u_min = if self.has("u_min") {
            self.per_input("u_min", nu, f64::NEG_INFINITY)?
        } else {
            u_max.iter().map(|v| -v).collect()
        };
        Ok((u_min, u_max))
    }

    fn get(&self, name: &str) -> Option<&Value> {
        let i = self.kind.params.iter().position(|p| p.name == name);
        // A law asking for a parameter its own description lacks is a bug of the registry.
        let i = i.unwrap_or_else(|| panic!("{} has no parameter {name}", self.kind.name));
        self.values[i].as_ref()
    }
    fn missing(&self, name: &str) -> ParamError {
        ParamError::new(name, "missing", "a value (required)")
    }
    pub fn has(&self, name: &str) -> bool {
        self.get(name).is_some()
    }
    pub fn real(&self, name: &str) -> Result<f64, ParamError> {
        match self.get(name) {
            Some(Value::Real(x)) => Ok(*x),
            _ => Err(self.missing(name)),
        }
    }
    pub fn count(&self, name: &str) -> Result<u64, ParamError> {
        match self.get(name) {
            Some(Value::Count(x)) => Ok(*x),
            _ => Err(self.missing(name)),
        }
    }
    pub fn flag(&self, name: &str) -> Result<bool, ParamError> {
        match self.get(name) {
            Some(Value::Bool(x)) => Ok(*x),
            _ => Err(self.missing(name)),
        }
    }
    pub fn text(&self, name: &str) -> Result<&str, ParamError> {
        match self.get(name) {
            Some(Value::Text(x)) => Ok(x),
            _ => Err(self.missing(name)),
        }
    }
    /// An array's data and shape.
    pub fn array(&self, name: &str) -> Result<(&[f64], &[usize]), ParamError> {
        match self.get(name) {
            Some(Value::Array(d, s)) => Ok((d, s)),
            _ => Err(self.missing(name)),
        }
    }
    /// An array's data, flat.
    pub fn vector(&self, name: &str) -> Result<Vec<f64>, ParamError> {
        Ok(self.array(name)?.0.to_vec())
    }
    /// A per-input value: a number broadcast to `n`, or `(n,)`; `fill` where omitted.
    pub fn per_input(&self, name: &str, n: usize, fill: f64) -> Result<Vec<f64>, ParamError> {
        if !self.has(name) {
            return Ok(vec![fill; n]);
        }
        let (d, s) = self.array(name)?;
        match s {
            [] => Ok(vec![d[0]; n]),
            [m] if *m == n => Ok(d.to_vec()),
            _ => Err(ParamError::new(
                name,
                format!("shape {}", shape_str(s)),
                format!("a number or shape ({n},)"),
            )),
        }
    }
    /// A gain: a number broadcast to `(n,)`, or `(n,)`, or `(n, n)`; flat.
    pub fn gain(&self, name: &str, n: usize) -> Result<Vec<f64>, ParamError> {
        let (d, s) = self.array(name)?;
        match s {
            [] => Ok(vec![d[0]; n]),
            [m] if *m == n => Ok(d.to_vec()),
            [r, c] if *r == n && *c == n => Ok(d.to_vec()),
            _ => Err(ParamError::new(
                name,
                format!("shape {}", shape_str(s)),
                format!("a number, shape ({n},) or ({n}, {n})"),
            )),
        }
    }
    pub fn flags(&self, name: &str) -> Result<Vec<bool>, ParamError> {
        match self.get(name) {
            Some(Value::Flags(x)) => Ok(x.clone()),
            _ => Err(self.missing(name)),
        }
    }
    pub fn reference(&self, name: &str) -> Result<Reference, ParamError> {
        match self.get(name) {
            Some(Value::Reference(x)) => Ok(x.clone()),
            _ => Err(self.missing(name)),
        }
    }
    pub fn shaper(&self, name: &str) -> Result<Shaper, ParamError> {
        match self.get(name) {
            Some(Value::Shaper(x)) => Ok(x.clone()),
            _ => Err(self.missing(name)),
        }
    }
    pub fn controller(&self, name: &str) -> Result<Arc<dyn Controller>, ParamError> {
        match self.get(name) {
            Some(Value::Controller(x)) => outermost_force(name, x).map(|_| x.clone()),
            _ => Err(self.missing(name)),
        }
    }
    pub fn controllers(&self, name: &str) -> Result<Vec<Arc<dyn Controller>>, ParamError> {
        match self.get(name) {
            Some(Value::Controllers(x)) => {
                for c in x {
                    outermost_force(name, c)?;
                }
                Ok(x.clone())
            }
            _ => Err(self.missing(name)),
        }
    }
    /// A list of arrays: each entry's data and shape.
    pub fn arrays(&self, name: &str) -> Result<&[ArrayEntry], ParamError> {
        match self.get(name) {
            Some(Value::Arrays(x)) => Ok(x),
            _ => Err(self.missing(name)),
        }
    }
    /// A list of rows, each with its cells in the declared order.
    pub fn rows(&self, name: &str) -> Result<&[Vec<Value>], ParamError> {
        match self.get(name) {
            Some(Value::Rows(x)) => Ok(x),
            _ => Err(self.missing(name)),
        }
    }
    pub fn region(&self, name: &str) -> Result<SwitchCondition, ParamError> {
        match self.get(name) {
            Some(Value::Region(x)) => Ok(x.clone()),
            _ => Err(self.missing(name)),
        }
    }
}

/// Only the batch engine applies a generalized-force disturbance, and only the outermost
/// controller's: a combinator would drop an inner one's silently, so it is refused.
fn outermost_force(name: &str, c: &Arc<dyn Controller>) -> Result<(), ParamError> {
    if c.has_generalized_force() {
        return Err(ParamError::new(
            name,
            "a controller with generalized-force disturbances (channel 2)",
            "a controller without them: disturb the coordinates in the outermost controller",
        ));
    }
    Ok(())
}

/// `(2, 3)`, `(2,)`, `()`: numpy's spelling of a shape.
pub fn shape_str(s: &[usize]) -> String {
    let mut out = String::from("(");
    for (i, n) in s.iter().enumerate() {
        let _ = write!(out, "{n}");
        if i + 1 < s.len() || s.len() == 1 {
            out.push(',');
        }
        if i + 1 < s.len() {
            out.push(' ');
        }
    }
    out.push(')');
    out
}

/// Checks that the sizes named alike (the `n` of `A (n, n)` and `B (n, nu)`, the chained
/// `n_k` of a list's entries) agree between the arrays `given`, for the dims `compared`
/// selects: `luenberger_observer.L = shape (4, 4) is invalid: expected (n, ny) with ny = 2, the
/// size C gives`, `mlp.weights[1] = shape (1, 3) is invalid: expected (n_2, n_1) with n_1 = 8,
/// the size weights[0] gives`. Lists whose dims chain must have as many entries each.
fn agree(
    kind: &KindSpec,
    given: &[(&'static ParamSpec, &Value)],
    compared: impl Fn(&Dim) -> bool,
) -> Result<(), ParamError> {
    let mut chained: Option<(&str, usize)> = None;
    for (p, v) in given {
        let Value::Arrays(list) = v else { continue };
        if !p.dims.iter().any(|d| matches!(d, Dim::Chain(_))) {
            continue;
        }
        match chained {
            Some((by, n)) if n != list.len() => {
                return Err(ParamError::new(
                    format!("{}.{}", kind.name, p.name),
                    format!("{} entries", list.len()),
                    format!("{n} entries, one per entry of {by}"),
                ))
            }
            Some(_) => {}
            None => chained = Some((p.name, list.len())),
        }
    }
    let mut seen: Vec<(String, usize, String)> = Vec::new();
    for a in given.iter().flat_map(|(p, v)| shaped(p, v)) {
        if a.p.dims.len() != a.shape.len() {
            continue; // a broadcast number, or a parameter without declared dims
        }
        for (d, &n) in a.p.dims.iter().zip(a.shape) {
            if !compared(d) {
                continue;
            }
            let name = d.label(a.entry);
            match seen.iter().find(|(s, ..)| *s == name) {
                Some((_, m, by)) if *m != n => {
                    return Err(ParamError::new(
                        format!("{}.{}", kind.name, a.label),
                        format!("shape {}", shape_str(a.shape)),
                        format!(
                            "{} with {name} = {m}, the size {by} gives",
                            dims_str(a.p.dims, a.entry)
                        ),
                    ))
                }
                Some(_) => {}
                None => seen.push((name, n, a.label.clone())),
            }
        }
    }
    Ok(())
}

/// `K[0, 1]`: the entry at flat index `i` of an array of shape `shape`, as numpy indexes it.
fn entry_name(name: &str, i: usize, shape: &[usize]) -> String {
    if shape.len() < 2 {
        return format!("{name}[{i}]");
    }
    let mut index = vec![0; shape.len()];
    let mut rest = i;
    for (axis, n) in shape.iter().enumerate().rev() {
        index[axis] = rest % n.max(&1);
        rest /= n.max(&1);
    }
    let index: Vec<String> = index.iter().map(|k| k.to_string()).collect();
    format!("{name}[{}]", index.join(", "))
}

/// The rank and free sizes of an array parameter with declared [`Dim`]s (a number for a
/// broadcast parameter passes).
fn check_rank(kind: &KindSpec, a: &Shaped<'_>) -> Result<(), ParamError> {
    let p = a.p;
    let broadcast = matches!(p.ty, ParamType::PerInput | ParamType::Gain) && a.shape.is_empty();
    if p.dims.is_empty() || broadcast {
        return Ok(());
    }
    let sized = |d: &Dim| matches!(d, Dim::Free(_) | Dim::Chain(_));
    let free_empty = p.dims.iter().zip(a.shape).any(|(d, n)| sized(d) && *n == 0);
    if a.shape.len() != p.dims.len() || free_empty {
        let free: Vec<String> = p
            .dims
            .iter()
            .filter(|d| sized(d))
            .map(|d| format!("{} >= 1", d.label(a.entry)))
            .collect();
        let mut expected = format!("shape {}", dims_str(p.dims, a.entry));
        if !free.is_empty() {
            expected = format!("{expected} with {}", free.join(", "));
        }
        return Err(ParamError::new(
            format!("{}.{}", kind.name, a.label),
            format!("shape {}", shape_str(a.shape)),
            expected,
        ));
    }
    Ok(())
}

/// Whether `v` is a value of type `ty` (the cells of rows are checked by [`check_cells`]).
fn fits_type(ty: ParamType, v: &Value) -> bool {
    matches!(
        (ty, v),
        (ParamType::Real, Value::Real(_))
            | (ParamType::Count, Value::Count(_))
            | (ParamType::Bool, Value::Bool(_))
            | (ParamType::Choice(_), Value::Text(_))
            | (
                ParamType::PerInput
                    | ParamType::Gain
                    | ParamType::Vector
                    | ParamType::Matrix
                    | ParamType::Array,
                Value::Array(..)
            )
            | (ParamType::Flags, Value::Flags(_))
            | (ParamType::Reference, Value::Reference(_))
            | (ParamType::Shaper, Value::Shaper(_))
            | (ParamType::Controller, Value::Controller(_))
            | (ParamType::Region, Value::Region(_))
            | (ParamType::Controllers, Value::Controllers(_))
            | (ParamType::ArrayList, Value::Arrays(_))
            | (ParamType::Rows(_), Value::Rows(_))
    )
}

/// A choice among the listed strings (`sets[0].shape = 'bell' is invalid: expected ...`).
fn check_choice(name: &str, ty: ParamType, v: &Value) -> Result<(), ParamError> {
    if let (ParamType::Choice(options), Value::Text(s)) = (ty, v) {
        if !options.contains(&s.as_str()) {
            let quoted: Vec<String> = options.iter().map(|o| format!("'{o}'")).collect();
            return Err(ParamError::new(name, format!("'{s}'"), quoted.join(" or ")));
        }
    }
    Ok(())
}

/// Every row of a [`ParamType::Rows`] parameter: the declared cells, each of its type.
fn check_cells(
    name: &str,
    columns: &[(&'static str, ParamType)],
    rows: &[Vec<Value>],
) -> Result<(), ParamError> {
    for (r, row) in rows.iter().enumerate() {
        if row.len() != columns.len() {
            let names: Vec<&str> = columns.iter().map(|(c, _)| *c).collect();
            return Err(ParamError::new(
                format!("{name}[{r}]"),
                format!("{} cells", row.len()),
                format!("a row ({})", names.join(", ")),
            ));
        }
        for ((cell, ty), v) in columns.iter().zip(row) {
            let field = format!("{name}[{r}].{cell}");
            if !fits_type(*ty, v) {
                return Err(type_error(&field, *ty, "a value of another type"));
            }
            check_choice(&field, *ty, v)?;
        }
    }
    Ok(())
}

fn check(kind: &KindSpec, p: &'static ParamSpec, v: &Value) -> Result<(), ParamError> {
    if !fits_type(p.ty, v) {
        return Err(type_error(p.name, p.ty, "a value of another type"));
    }
    check_choice(p.name, p.ty, v)?;
    match (p.ty, v) {
        (ParamType::Rows(columns), Value::Rows(rows)) => check_cells(p.name, columns, rows)?,
        (_, Value::Arrays(list)) if list.is_empty() => {
            return Err(ParamError::new(
                format!("{}.{}", kind.name, p.name),
                "an empty list",
                "at least one array",
            ))
        }
        _ => {}
    }
    for a in shaped(p, v) {
        check_rank(kind, &a)?;
    }
    if let Some(b) = p.bound {
        match v {
            Value::Real(x) if !b.holds(*x) => return Err(ParamError::new(p.name, x, b.expected())),
            Value::Array(d, shape) => check_entries(p.name, d, shape, b)?,
            Value::Arrays(list) => {
                for (k, (d, shape)) in list.iter().enumerate() {
                    check_entries(&format!("{}[{k}]", p.name), d, shape, b)?;
                }
            }
            _ => {}
        }
    }
    Ok(())
}

/// Every entry of one array within the bound `b`, the first one outside named numpy's way.
fn check_entries(name: &str, d: &[f64], shape: &[usize], b: Bound) -> Result<(), ParamError> {
    match d.iter().enumerate().find(|(_, x)| !b.holds(**x)) {
        Some((i, x)) => Err(ParamError::new(entry_name(name, i, shape), x, b.expected())),
        None => Ok(()),
    }
}

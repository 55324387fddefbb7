//! Parameters described once: a small description language for model parameters.
//!
//! Each model declares a [`Schema`] next to its parameter struct: its `kind`, a doc line, the
//! ordered [`Param`]s (name, unit, doc, [`Type`], [`Bound`], [`DefaultRule`]) and named
//! [`Preset`]s. Everything above the crate reads it: the Python binding builds any model from
//! a dict through one generic path (`flexarm._flexpy.build_model(kind, params)`), exports the
//! schema as a dict (`schema(kind)`) and the presets (`preset(kind, name)`), and the Python
//! classes and the command line take their defaults from it.
//!
//! # The parameter dict
//!
//! A model is described by a map from parameter names to values ([`Params`]):
//!
//! | [`Type`]      | value                                    | Python / TOML            |
//! |---------------|------------------------------------------|--------------------------|
//! | `Real`        | [`Value::Real`]                          | `float` (not `bool`)     |
//! | `Integer`     | [`Value::Integer`]                       | `int` (not `bool`)       |
//! | `Bool`        | [`Value::Bool`]                          | `bool`                   |
//! | `Choice`      | [`Value::Choice`], one of the options    | `str`                    |
//! | `Vector2`     | [`Value::Vector2`]                       | `[x, y]`                 |
//! | `BoolList`    | [`Value::Bools`]                         | `[bool, ...]`            |
//! | `RealOrList`  | [`Value::Real`] or [`Value::Reals`]      | `float` or `[float, ...]`|
//! | `Tables`      | [`Value::Tables`], each under a sub-schema | `[{...}, ...]`         |
//! | `Modal`       | [`Value::Modal`] (explicit modal arrays) | `{field: array}`         |
//!
//! [`Schema::resolve`] checks a given map against the schema and completes it: unknown names
//! are errors (with a did-you-mean), every value is type- and bound-checked, and a missing
//! parameter takes its default: a fixed value, a rule derived from earlier parameters (e.g.
//! `lc1 = l1 / 2`, computed exactly as the Python layer did before, so results are
//! bit-identical), nothing (an optional parameter, e.g. explicit modal arrays), or an error
//! (required). Errors have the form `field = value is invalid: expected ...` with the path
//! into nested tables (`links[1].length`). The resolved map is complete: building a model from
//! it again gives the same model bit for bit.

use crate::beam::ModalParts;
use crate::error::{require_finite, require_non_negative, require_positive, ParamError};
use std::fmt;

/// The type of a parameter's value.
#[derive(Debug, Clone, Copy)]
pub enum Type {
    /// A finite or infinite `f64` (bounds decide).
    Real,
    /// An integer.
    Integer,
    /// `true` or `false`.
    Bool,
    /// One of the listed strings.
    Choice(&'static [&'static str]),
    /// A vector in the plane `[x, y]`.
    Vector2,
    /// One flag per item (e.g. per joint).
    BoolList,
    /// One number for every mode, or one number per mode.
    RealOrList,
    /// A list of tables, each described by the sub-schema (links, joints).
    Tables(&'static Schema),
    /// Explicit modal arrays (the fields of [`ModalParts`]).
    Modal,
}

impl Type {
    /// Name of the type in [`Schema`] dicts (`"real"`, `"integer"`, ...).
    pub fn name(&self) -> &'static str {
        match self {
            Type::Real => "real",
            Type::Integer => "integer",
            Type::Bool => "bool",
            Type::Choice(_) => "choice",
            Type::Vector2 => "vector2",
            Type::BoolList => "bool_list",
            Type::RealOrList => "real_or_list",
            Type::Tables(_) => "tables",
            Type::Modal => "modal",
        }
    }

    /// What a value of this type looks like, for error messages.
    pub fn expected(&self) -> String {
        match self {
            Type::Real => "a number".into(),
            Type::Integer => "an integer >= 0".into(),
            Type::Bool => "True or False".into(),
            Type::Choice(options) => format!("a string: {}", options_text(options)),
            Type::Vector2 => "a 2-vector of numbers".into(),
            Type::BoolList => "a list of bools".into(),
            Type::RealOrList => "a number or one number per mode".into(),
            Type::Tables(s) => format!("a list of {} tables", s.kind),
            Type::Modal => "a mapping of ModalParts fields".into(),
        }
    }
}

/// `'a', 'b' or 'c'`.
pub fn options_text(options: &[&str]) -> String {
    let quoted: Vec<String> = options.iter().map(|o| format!("'{o}'")).collect();
    match quoted.split_last() {
        Some((last, rest)) if !rest.is_empty() => format!("{} or {last}", rest.join(", ")),
        _ => quoted.join(""),
    }
}

/// The admissible range of a parameter (every number must also be finite unless `None`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Bound {
    /// No check beyond the type.
    None,
    /// Finite.
    Finite,
    /// Finite and `> 0`.
    Positive,
    /// Finite and `>= 0`.
    NonNegative,
    /// Finite and in `[lo, hi]`.
    Range(f64, f64),
    /// Must equal the default (a parameter fixed by the kind, e.g. an Acrobot's actuation).
    Fixed,
}

impl Bound {
    /// `"> 0"`, `">= 0"`, `"[lo, hi]"`, `"finite"`, `"fixed"`, or `""`.
    pub fn text(&self) -> String {
        match self {
            Bound::None => String::new(),
            Bound::Finite => "finite".into(),
            Bound::Positive => "> 0".into(),
            Bound::NonNegative => ">= 0".into(),
            Bound::Range(lo, hi) => format!("[{lo}, {hi}]"),
            Bound::Fixed => "fixed".into(),
        }
    }

    fn check_real(&self, field: &str, v: f64) -> Result<(), ParamError> {
        match self {
            Bound::None | Bound::Fixed => Ok(()),
            Bound::Finite => require_finite(field, v),
            Bound::Positive => require_positive(field, v),
            Bound::NonNegative => require_non_negative(field, v),
            Bound::Range(lo, hi) => {
                if v.is_finite() && *lo <= v && v <= *hi {
                    Ok(())
                } else {
                    Err(ParamError::new(
                        field,
                        v,
                        format!("a finite number in [{lo}, {hi}]"),
                    ))
                }
            }
        }
    }
}

/// A default value that can live in a `static`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Fixed {
    Real(f64),
    Integer(i64),
    Bool(bool),
    Choice(&'static str),
    Vector2([f64; 2]),
    Bools(&'static [bool]),
}

impl Fixed {
    pub fn value(&self) -> Value {
        match *self {
            Fixed::Real(v) => Value::Real(v),
            Fixed::Integer(v) => Value::Integer(v),
            Fixed::Bool(v) => Value::Bool(v),
            Fixed::Choice(v) => Value::Choice(v.to_string()),
            Fixed::Vector2(v) => Value::Vector2(v),
            Fixed::Bools(v) => Value::Bools(v.to_vec()),
        }
    }
}

/// What a missing parameter becomes.
#[derive(Debug, Clone, Copy)]
pub enum DefaultRule {
    /// This value.
    Value(Fixed),
    /// Computed from the parameters before it; `doc` states the rule (`"l1 / 2"`). The rule
    /// returns `None` where it does not apply (e.g. `com` of a flexible link).
    Derived {
        doc: &'static str,
        rule: fn(&Params) -> Option<Value>,
    },
    /// Absent unless given; `doc` says what absence means.
    Optional(&'static str),
    /// Must be given.
    Required,
}

/// One parameter of a model.
#[derive(Debug, Clone, Copy)]
pub struct Param {
    pub name: &'static str,
    /// SI unit (`"kg"`, `"m/s^2"`, `""` for dimensionless or not a number).
    pub unit: &'static str,
    pub doc: &'static str,
    pub ty: Type,
    pub bound: Bound,
    pub default: DefaultRule,
}

impl Param {
    /// A parameter of any type (usable in `const` schema tables).
    pub const fn new(
        name: &'static str,
        unit: &'static str,
        doc: &'static str,
        ty: Type,
        bound: Bound,
        default: DefaultRule,
    ) -> Param {
        Param {
            name,
            unit,
            doc,
            ty,
            bound,
            default,
        }
    }

    /// A real-valued parameter.
    pub const fn real(
        name: &'static str,
        unit: &'static str,
        doc: &'static str,
        bound: Bound,
        default: DefaultRule,
    ) -> Param {
        Param::new(name, unit, doc, Type::Real, bound, default)
    }
}

/// A named parameter set of a model.
#[derive(Debug, Clone, Copy)]
pub struct Preset {
    pub name: &'static str,
    pub doc: &'static str,
    /// The complete parameter map.
    pub params: fn() -> Params,
}

/// The parameters of one model kind (or of a nested table: a link, a joint).
#[derive(Debug)]
pub struct Schema {
    /// `"two_link"`, `"acrobot"`, `"flexible_link"`, ... (or `"link"` for a sub-schema).
    pub kind: &'static str,
    /// The Python class that builds this kind (`"Acrobot"`), used in messages.
    pub title: &'static str,
    pub doc: &'static str,
    pub params: &'static [Param],
    pub presets: &'static [Preset],
    /// What the input at each joint is, in joint order (`"elbow torque"`), for labels; the
    /// last entry, when it contains `{joint}`, names every further joint (1-based number).
    /// Empty for a nested table. The instance's inputs are those of its actuated joints.
    pub input_names: &'static [&'static str],
}

/// A parameter value (see the module docs for the mapping to Python).
#[derive(Debug, Clone, PartialEq)]
pub enum Value {
    Real(f64),
    Integer(i64),
    Bool(bool),
    Choice(String),
    Vector2([f64; 2]),
    Bools(Vec<bool>),
    Reals(Vec<f64>),
    Tables(Vec<Params>),
    Modal(Box<ModalParts>),
}

impl fmt::Display for Value {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Value::Real(v) => write!(f, "{v}"),
            Value::Integer(v) => write!(f, "{v}"),
            Value::Bool(v) => write!(f, "{v}"),
            Value::Choice(v) => write!(f, "{v:?}"),
            Value::Vector2(v) => write!(f, "[{}, {}]", v[0], v[1]),
            Value::Bools(v) => write!(f, "{v:?}"),
            Value::Reals(v) => write!(f, "{v:?}"),
            Value::Tables(v) => write!(f, "{} tables", v.len()),
            Value::Modal(p) => write!(f, "modal data of {} modes", p.modal_integral.len()),
        }
    }
}

/// An ordered map of parameter values.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Params {
    entries: Vec<(String, Value)>,
}

impl Params {
    pub fn new() -> Self {
        Self::default()
    }

    /// Builder form of [`set`](Params::set).
    pub fn with(mut self, name: &str, value: Value) -> Self {
        self.set(name, value);
        self
    }

    /// Sets `name` (replacing an earlier value, keeping its position).
    pub fn set(&mut self, name: &str, value: Value) {
        match self.entries.iter_mut().find(|(k, _)| k == name) {
            Some(entry) => entry.1 = value,
            None => self.entries.push((name.to_string(), value)),
        }
    }

    pub fn get(&self, name: &str) -> Option<&Value> {
        self.entries.iter().find(|(k, _)| k == name).map(|(_, v)| v)
    }

    pub fn iter(&self) -> impl Iterator<Item = (&str, &Value)> {
        self.entries.iter().map(|(k, v)| (k.as_str(), v))
    }

    pub fn len(&self) -> usize {
        self.entries.len()
    }

    pub fn is_empty(&self) -> bool {
        self.entries.is_empty()
    }

    fn missing(name: &str) -> ParamError {
        ParamError::new(name, "missing", "a value (required)")
    }

    fn wrong(name: &str, v: &Value, expected: &str) -> ParamError {
        ParamError::new(name, v, expected)
    }

    /// A real parameter of a resolved map.
    pub fn real(&self, name: &str) -> Result<f64, ParamError> {
        match self.get(name) {
            Some(Value::Real(v)) => Ok(*v),
            Some(v) => Err(Self::wrong(name, v, "a number")),
            None => Err(Self::missing(name)),
        }
    }

    pub fn integer(&self, name: &str) -> Result<i64, ParamError> {
        match self.get(name) {
            Some(Value::Integer(v)) => Ok(*v),
            Some(v) => Err(Self::wrong(name, v, "an integer")),
            None => Err(Self::missing(name)),
        }
    }

    pub fn boolean(&self, name: &str) -> Result<bool, ParamError> {
        match self.get(name) {
            Some(Value::Bool(v)) => Ok(*v),
            Some(v) => Err(Self::wrong(name, v, "True or False")),
            None => Err(Self::missing(name)),
        }
    }

    pub fn choice(&self, name: &str) -> Result<&str, ParamError> {
        match self.get(name) {
            Some(Value::Choice(v)) => Ok(v),
            Some(v) => Err(Self::wrong(name, v, "a string")),
            None => Err(Self::missing(name)),
        }
    }

    pub fn vector2(&self, name: &str) -> Result<[f64; 2], ParamError> {
        match self.get(name) {
            Some(Value::Vector2(v)) => Ok(*v),
            Some(v) => Err(Self::wrong(name, v, "a 2-vector")),
            None => Err(Self::missing(name)),
        }
    }

    pub fn bools(&self, name: &str) -> Result<&[bool], ParamError> {
        match self.get(name) {
            Some(Value::Bools(v)) => Ok(v),
            Some(v) => Err(Self::wrong(name, v, "a list of bools")),
            None => Err(Self::missing(name)),
        }
    }

    /// A `RealOrList` parameter: `n` copies of a scalar, or the list as given.
    pub fn reals_for(&self, name: &str, n: usize) -> Result<Vec<f64>, ParamError> {
        match self.get(name) {
            Some(Value::Real(v)) => Ok(vec![*v; n]),
            Some(Value::Reals(v)) => Ok(v.clone()),
            Some(v) => Err(Self::wrong(name, v, "a number or a list")),
            None => Err(Self::missing(name)),
        }
    }

    pub fn tables(&self, name: &str) -> Result<&[Params], ParamError> {
        match self.get(name) {
            Some(Value::Tables(v)) => Ok(v),
            Some(v) => Err(Self::wrong(name, v, "a list of tables")),
            None => Err(Self::missing(name)),
        }
    }

    /// An optional explicit modal description.
    pub fn modal(&self, name: &str) -> Option<&ModalParts> {
        match self.get(name) {
            Some(Value::Modal(p)) => Some(p),
            _ => None,
        }
    }
}

impl Schema {
    /// The name of the input acting at joint `joint` (0-based; see
    /// [`Schema::input_names`]), or `None` for a schema without input names.
    pub fn input_name(&self, joint: usize) -> Option<String> {
        let last = self.input_names.len().checked_sub(1)?;
        let pattern = self.input_names[joint.min(last)];
        if joint > last && !pattern.contains("{joint}") {
            return None;
        }
        Some(pattern.replace("{joint}", &(joint + 1).to_string()))
    }

    /// The parameter called `name`.
    pub fn param(&self, name: &str) -> Option<&Param> {
        self.params.iter().find(|p| p.name == name)
    }

    /// The preset called `name`.
    pub fn preset(&self, name: &str) -> Option<&Preset> {
        self.presets.iter().find(|p| p.name == name)
    }

    /// The closest parameter name to a misspelt `name` (edit distance at most 2, or a name
    /// that differs only in case), if any.
    pub fn suggest(&self, name: &str) -> Option<&'static str> {
        self.params
            .iter()
            .map(|p| {
                (
                    edit_distance(&name.to_lowercase(), &p.name.to_lowercase()),
                    p.name,
                )
            })
            .filter(|(d, _)| *d <= 2)
            .min_by_key(|(d, _)| *d)
            .map(|(_, n)| n)
    }

    /// The error for an unknown parameter `prefix + name` given the value `shown`.
    pub fn unknown(&self, prefix: &str, name: &str, shown: impl fmt::Display) -> ParamError {
        let names: Vec<&str> = self.params.iter().map(|p| p.name).collect();
        let hint = match self.suggest(name) {
            Some(s) => format!("; did you mean '{s}'?"),
            None => String::new(),
        };
        ParamError::new(
            format!("{prefix}{name}"),
            shown,
            format!("a parameter of {} ({}){hint}", self.kind, names.join(", ")),
        )
    }

    /// Checks `given` and completes it with defaults, in schema order (see the module docs).
    /// `prefix` is put before every field name in errors (`"links[1]."`).
    pub fn resolve(&self, given: &Params, prefix: &str) -> Result<Params, ParamError> {
        for (name, value) in given.iter() {
            if self.param(name).is_none() {
                return Err(self.unknown(prefix, name, value));
            }
        }
        let mut out = Params::new();
        for p in self.params {
            let field = format!("{prefix}{}", p.name);
            let value = match given.get(p.name) {
                Some(v) => Some(self.check(p, &field, v)?),
                None => match p.default {
                    DefaultRule::Value(v) => Some(v.value()),
                    DefaultRule::Derived { rule, .. } => rule(&out),
                    DefaultRule::Optional(_) => None,
                    DefaultRule::Required => {
                        return Err(ParamError::new(field, "missing", "a value (required)"))
                    }
                },
            };
            if let Some(v) = value {
                out.set(p.name, v);
            }
        }
        Ok(out)
    }

    fn check(&self, p: &Param, field: &str, v: &Value) -> Result<Value, ParamError> {
        let wrong = || ParamError::new(field, v, p.ty.expected());
        match (p.ty, v) {
            (Type::Real, Value::Real(x)) => p.bound.check_real(field, *x)?,
            // An integer given for a real (e.g. from TOML) is the same number.
            (Type::Real, Value::Integer(i)) => {
                let x = *i as f64;
                p.bound.check_real(field, x)?;
                return Ok(Value::Real(x));
            }
            (Type::Integer, Value::Integer(i)) => {
                if *i < 0 && p.bound != Bound::None {
                    return Err(wrong());
                }
            }
            (Type::Bool, Value::Bool(_)) => {}
            (Type::Choice(options), Value::Choice(s)) => {
                if !options.contains(&s.as_str()) {
                    return Err(ParamError::new(field, v, options_text(options)));
                }
            }
            (Type::Vector2, Value::Vector2(x)) => {
                for (i, c) in x.iter().enumerate() {
                    p.bound.check_real(&format!("{field}[{i}]"), *c)?;
                }
            }
            (Type::BoolList, Value::Bools(_)) => {}
            (Type::RealOrList, Value::Real(x)) => p.bound.check_real(field, *x)?,
            (Type::RealOrList, Value::Reals(xs)) => {
                for (i, c) in xs.iter().enumerate() {
                    p.bound.check_real(&format!("{field}[{i}]"), *c)?;
                }
            }
            (Type::Tables(sub), Value::Tables(items)) => {
                let resolved = items
                    .iter()
                    .enumerate()
                    .map(|(i, t)| sub.resolve(t, &format!("{field}[{i}].")))
                    .collect::<Result<Vec<_>, _>>()?;
                return Ok(Value::Tables(resolved));
            }
            (Type::Modal, Value::Modal(_)) => {}
            _ => return Err(wrong()),
        }
        if p.bound == Bound::Fixed {
            if let DefaultRule::Value(d) = p.default {
                if d.value() != *v {
                    return Err(ParamError::new(
                        field,
                        v,
                        format!(
                            "{} (fixed: {} has {} = {})",
                            d.value(),
                            self.title,
                            p.name,
                            d.value()
                        ),
                    ));
                }
            }
        }
        Ok(v.clone())
    }
}

/// Levenshtein distance (for did-you-mean hints; names are short).
fn edit_distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut row: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut prev = row[0];
        row[0] = i + 1;
        for (j, &cb) in b.iter().enumerate() {
            let cur = row[j + 1];
            row[j + 1] = (prev + usize::from(ca != cb)).min(row[j] + 1).min(cur + 1);
            prev = cur;
        }
    }
    row[b.len()]
}

#[cfg(test)]
mod tests {
    use super::*;

    static SUB: Schema = Schema {
        kind: "joint",
        title: "Joint",
        doc: "a joint",
        params: &[Param {
            name: "stiffness",
            unit: "N m/rad",
            doc: "spring",
            ty: Type::Real,
            bound: Bound::Positive,
            default: DefaultRule::Required,
        }],
        presets: &[],
        input_names: &[],
    };

    fn half_l(p: &Params) -> Option<Value> {
        p.real("l").ok().map(|l| Value::Real(0.5 * l))
    }

    static S: Schema = Schema {
        kind: "toy",
        title: "Toy",
        doc: "a toy",
        params: &[
            Param {
                name: "l",
                unit: "m",
                doc: "length",
                ty: Type::Real,
                bound: Bound::Positive,
                default: DefaultRule::Value(Fixed::Real(2.0)),
            },
            Param {
                name: "lc",
                unit: "m",
                doc: "centre of mass",
                ty: Type::Real,
                bound: Bound::NonNegative,
                default: DefaultRule::Derived {
                    doc: "l / 2",
                    rule: half_l,
                },
            },
            Param {
                name: "joints",
                unit: "",
                doc: "joints",
                ty: Type::Tables(&SUB),
                bound: Bound::None,
                default: DefaultRule::Optional("none"),
            },
        ],
        presets: &[],
        input_names: &["base torque", "joint {joint} torque"],
    };

    #[test]
    fn input_names_per_joint_with_a_pattern_for_the_rest() {
        assert_eq!(S.input_name(0).as_deref(), Some("base torque"));
        assert_eq!(S.input_name(1).as_deref(), Some("joint 2 torque"));
        assert_eq!(S.input_name(6).as_deref(), Some("joint 7 torque"));
        assert_eq!(SUB.input_name(0), None);
        let fixed = Schema {
            input_names: &["shoulder torque", "elbow torque"],
            ..SUB
        };
        assert_eq!(fixed.input_name(1).as_deref(), Some("elbow torque"));
        assert_eq!(fixed.input_name(2), None);
    }

    #[test]
    fn every_model_names_the_input_of_each_of_its_joints() {
        use crate::model::{flexible_joint, flexible_link, planar_chain, two_link, SCHEMAS};
        let name = |s: &Schema, j: usize| s.input_name(j);
        assert_eq!(name(&two_link::ACROBOT, 1).as_deref(), Some("elbow torque"));
        assert_eq!(
            name(&two_link::PENDUBOT, 0).as_deref(),
            Some("shoulder torque")
        );
        assert_eq!(
            name(&flexible_link::FLEXIBLE_LINK, 0).as_deref(),
            Some("hub torque")
        );
        let chain = &planar_chain::PLANAR_CHAIN;
        assert_eq!(name(chain, 2).as_deref(), Some("joint 3 torque"));
        let arm = &flexible_joint::FLEXIBLE_JOINT_ARM;
        assert_eq!(name(arm, 0).as_deref(), Some("motor 1 torque"));
        // Every kind names at least the joints its models can have (two for the two-link
        // family, any number for the chains).
        for s in SCHEMAS {
            let joints = if s.kind == "flexible_link" { 1 } else { 2 };
            assert!((0..joints).all(|j| s.input_name(j).is_some()), "{}", s.kind);
        }
    }

    #[test]
    fn defaults_derived_rules_and_nested_paths() {
        let r = S
            .resolve(&Params::new().with("l", Value::Real(3.0)), "")
            .unwrap();
        assert_eq!(r.real("lc").unwrap(), 1.5);
        assert!(r.get("joints").is_none());
        let bad = Params::new().with(
            "joints",
            Value::Tables(vec![
                Params::new().with("stiffness", Value::Real(1.0)),
                Params::new().with("stiffness", Value::Real(-1.0)),
            ]),
        );
        let e = S.resolve(&bad, "").unwrap_err();
        assert_eq!(
            e.to_string(),
            "joints[1].stiffness = -1 is invalid: expected a finite number > 0"
        );
        let e = S
            .resolve(
                &Params::new().with("joints", Value::Tables(vec![Params::new()])),
                "",
            )
            .unwrap_err();
        assert_eq!(e.field, "joints[0].stiffness");
    }

    #[test]
    fn unknown_names_suggest_the_nearest() {
        let e = S
            .resolve(&Params::new().with("lcc", Value::Real(1.0)), "")
            .unwrap_err();
        assert_eq!(e.field, "lcc");
        assert!(e.expected.contains("did you mean 'lc'?"), "{e}");
        let e = S
            .resolve(&Params::new().with("zzzz", Value::Real(1.0)), "")
            .unwrap_err();
        assert!(!e.expected.contains("did you mean"), "{e}");
    }

    #[test]
    fn wrong_types_name_the_field() {
        let e = S
            .resolve(&Params::new().with("l", Value::Bool(true)), "")
            .unwrap_err();
        assert_eq!(e.to_string(), "l = true is invalid: expected a number");
    }
}

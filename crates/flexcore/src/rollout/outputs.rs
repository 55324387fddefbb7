//! Outputs recorded by the engine, as MuJoCo records `sensordata`: named functions of the state
//! evaluated at every record, so nobody has to call back into the model once per recorded
//! state afterwards.
//!
//! Names: every model output (`joint`, `tip_position`, `tip_angle`, `reflected_tip`,
//! `point:<alpha>` with `alpha` in [-1, 1]) and `energy` (kinetic, potential; J), each with an
//! optional component `:<i>` (`tip_angle:0`, `point:0.5:1`, `energy:0`). [`split_output`] is the
//! one parser of these names.
//!
//! The values are computed from the recorded states after a rollout ends, in the worker task
//! that ran it (the same model evaluation as [`output_value`](crate::linearize::output_value)
//! and [`Mechanism::state_energy`] on that state, so the bits equal a later call on the recorded
//! state), with buffers made once per worker. A failed rollout's outputs are NaN from the
//! record where its states are.

use super::{first_unwritten_record, RolloutConfig, RolloutStatus, StatusCode};
use crate::error::ParamError;
use crate::model::{Mechanism, OutputKind};

/// What an output name measures.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Quantity {
    /// A model output ([`Mechanism::output`]).
    Model(OutputKind),
    /// `(kinetic, potential)` energy (J).
    Energy,
}

const EXPECTED: &str = "joint, tip_position, tip_angle, reflected_tip, point:<alpha> \
                        (alpha in [-1, 1]) or energy, optionally followed by :<index>";

fn is_index(s: &str) -> bool {
    !s.is_empty() && s.bytes().all(|b| b.is_ascii_digit())
}

/// Splits an output name into its base and optional component:
/// `"joint:0"` -> `("joint", Some(0))`, `"point:0.5"` -> `("point:0.5", None)`,
/// `"point:0.5:1"` -> `("point:0.5", Some(1))`. `field` names the argument in errors.
pub fn split_output<'n>(
    field: &str,
    name: &'n str,
) -> Result<(&'n str, Option<usize>), ParamError> {
    let bad = || ParamError::new(field, format!("{name:?}"), EXPECTED);
    let parts: Vec<&str> = name.split(':').collect();
    let index = |s: &str| s.parse::<usize>().map_err(|_| bad());
    match parts.as_slice() {
        [base] if *base != "point" && quantity(base).is_some() => Ok((name, None)),
        [base, i] if *base != "point" && quantity(base).is_some() && is_index(i) => {
            Ok((base, Some(index(i)?)))
        }
        ["point", _] => Ok((name, None)),
        ["point", a, i] if is_index(i) => Ok((&name[..6 + a.len()], Some(index(i)?))),
        _ => Err(bad()),
    }
}

/// The quantity of a base name (`joint`, `point:0.5`, `energy`, ...), `None` if unknown.
fn quantity(base: &str) -> Option<Quantity> {
    Some(match base {
        "joint" => Quantity::Model(OutputKind::Joint),
        "tip_position" => Quantity::Model(OutputKind::TipPosition),
        "tip_angle" => Quantity::Model(OutputKind::TIP_ANGLE),
        "reflected_tip" => Quantity::Model(OutputKind::REFLECTED_TIP),
        "energy" => Quantity::Energy,
        _ => {
            let alpha: f64 = base.strip_prefix("point:")?.parse().ok()?;
            if !(-1.0..=1.0).contains(&alpha) {
                return None;
            }
            Quantity::Model(OutputKind::Point(alpha))
        }
    })
}

/// A parsed output name.
#[derive(Debug, Clone, PartialEq)]
pub struct OutputName {
    /// The base name as written (`"tip_angle"`, `"point:0.5"`).
    pub base: String,
    pub quantity: Quantity,
    /// The component, or `None` for every component.
    pub index: Option<usize>,
}

impl OutputName {
    /// Parses `name` (see the module docs); `field` names the argument in errors.
    pub fn parse(field: &str, name: &str) -> Result<Self, ParamError> {
        let (base, index) = split_output(field, name)?;
        let quantity = quantity(base).ok_or_else(|| {
            ParamError::new(
                field,
                format!("{name:?}"),
                if base.starts_with("point:") {
                    "point:<alpha> with alpha a number in [-1, 1]"
                } else {
                    EXPECTED
                },
            )
        })?;
        Ok(Self {
            base: base.to_string(),
            quantity,
            index,
        })
    }

    /// Length of the whole quantity for `model` (before picking a component), if it has it.
    pub fn full_len<M: Mechanism>(&self, model: &M) -> Option<usize> {
        match self.quantity {
            Quantity::Model(kind) => model.output_len(kind),
            Quantity::Energy => Some(2),
        }
    }

    /// Labels of the recorded columns of a quantity of length `len`: `tip_x`, `tip_y` for the
    /// tip position, `kinetic_energy`, `potential_energy`, else `<base>[i]`.
    pub fn labels(&self, len: usize) -> Vec<String> {
        let all: Vec<String> = match self.quantity {
            Quantity::Model(OutputKind::TipPosition) => vec!["tip_x".into(), "tip_y".into()],
            Quantity::Energy => vec!["kinetic_energy".into(), "potential_energy".into()],
            _ => (0..len).map(|i| format!("{}[{i}]", self.base)).collect(),
        };
        match self.index {
            Some(i) => vec![all[i].clone()],
            None => all,
        }
    }
}

#[derive(Debug, Clone)]
struct Entry {
    quantity: Quantity,
    index: Option<usize>,
    /// Length of the whole quantity.
    len: usize,
}

/// The outputs a batch records, resolved against its models: `ny` columns per record.
#[derive(Debug, Clone, Default)]
pub struct OutputSet {
    entries: Vec<Entry>,
    labels: Vec<String>,
    scratch_len: usize,
}

impl OutputSet {
    /// No outputs (`ny = 0`).
    pub fn none() -> Self {
        Self::default()
    }

    /// Parses `names` and checks each against every model of the batch (same length
    /// everywhere, component in range). Errors name the argument as `outputs[i]`.
    pub fn new<M: Mechanism, S: AsRef<str>>(names: &[S], models: &[M]) -> Result<Self, ParamError> {
        let first = models
            .first()
            .ok_or_else(|| ParamError::new("models", "[]", "at least one model"))?;
        let mut set = Self::none();
        for (i, name) in names.iter().enumerate() {
            let name = name.as_ref();
            let field = format!("outputs[{i}]");
            let parsed = OutputName::parse(&field, name)?;
            let len = parsed.full_len(first).ok_or_else(|| {
                ParamError::new(&field, format!("{name:?}"), "an output this model has")
            })?;
            if models.iter().any(|m| parsed.full_len(m) != Some(len)) {
                return Err(ParamError::new(
                    &field,
                    format!("{name:?}"),
                    "an output of one length for every model of the batch",
                ));
            }
            if let Some(k) = parsed.index {
                if k >= len {
                    return Err(ParamError::new(
                        &field,
                        format!("{name:?}"),
                        format!("a component index < {len} (the output's size)"),
                    ));
                }
            }
            set.labels.extend(parsed.labels(len));
            set.scratch_len = set.scratch_len.max(len);
            set.entries.push(Entry {
                quantity: parsed.quantity,
                index: parsed.index,
                len,
            });
        }
        Ok(set)
    }

    /// Recorded values per record.
    pub fn ny(&self) -> usize {
        self.labels.len()
    }

    /// One label per recorded column.
    pub fn labels(&self) -> &[String] {
        &self.labels
    }

    /// Length of the scratch buffer [`eval`](Self::eval) needs.
    pub fn scratch_len(&self) -> usize {
        self.scratch_len
    }

    /// Writes the outputs at state `x` into `y (ny,)`. Allocation-free.
    pub fn eval<M: Mechanism>(
        &self,
        model: &M,
        data: &mut M::Data<f64>,
        x: &[f64],
        scratch: &mut [f64],
        y: &mut [f64],
    ) {
        let q = &x[..model.nq()];
        let mut at = 0;
        for e in &self.entries {
            let full = &mut scratch[..e.len];
            match e.quantity {
                Quantity::Model(kind) => model.output(data, kind, q, full),
                Quantity::Energy => {
                    let energy = model.state_energy(data, x);
                    full[0] = energy.kinetic;
                    full[1] = energy.potential;
                }
            }
            match e.index {
                Some(k) => {
                    y[at] = full[k];
                    at += 1;
                }
                None => {
                    y[at..at + e.len].copy_from_slice(full);
                    at += e.len;
                }
            }
        }
    }

    /// Fills the outputs `y (T, ny)` of one finished rollout from its records `x (T, nx)`:
    /// evaluated where the states were recorded, NaN from the first unwritten record of a
    /// failed rollout on. Allocation-free.
    #[allow(clippy::too_many_arguments)]
    pub fn record<M: Mechanism>(
        &self,
        model: &M,
        data: &mut M::Data<f64>,
        scratch: &mut [f64],
        cfg: &RolloutConfig,
        status: RolloutStatus,
        x: &[f64],
        y: &mut [f64],
    ) {
        let ny = self.ny();
        // A cancelled batch is discarded by its caller: evaluating its outputs would only
        // delay the interrupt.
        if ny == 0 || status.code == StatusCode::Cancelled {
            return;
        }
        let nx = model.nx();
        let t = x.len() / nx;
        let written = if status.code == StatusCode::Ok {
            t
        } else {
            first_unwritten_record(cfg, status.step).min(t)
        };
        for j in 0..written {
            self.eval(
                model,
                data,
                &x[j * nx..(j + 1) * nx],
                scratch,
                &mut y[j * ny..(j + 1) * ny],
            );
        }
        y[written * ny..].fill(f64::NAN);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_split_like_the_python_parser() {
        fn ok(n: &str) -> (&str, Option<usize>) {
            split_output("output", n).unwrap()
        }
        assert_eq!(ok("joint"), ("joint", None));
        assert_eq!(ok("joint:1"), ("joint", Some(1)));
        assert_eq!(ok("tip_position:0"), ("tip_position", Some(0)));
        assert_eq!(ok("point:0.5"), ("point:0.5", None));
        assert_eq!(ok("point:-1:2"), ("point:-1", Some(2)));
        assert_eq!(ok("energy:1"), ("energy", Some(1)));
        for bad in [
            "",
            "tip",
            "joint:",
            "joint:+1",
            "joint:a",
            "joint:1:2",
            "point",
            "point:1:x",
        ] {
            let e = split_output("outputs[0]", bad).unwrap_err();
            assert_eq!(e.field, "outputs[0]");
            assert_eq!(e.value, format!("{bad:?}"));
        }
        assert!(OutputName::parse("o", "point:2").is_err());
        assert!(OutputName::parse("o", "point:x").is_err());
        assert_eq!(
            OutputName::parse("o", "point:0.25:1").unwrap().quantity,
            Quantity::Model(OutputKind::Point(0.25))
        );
    }
}

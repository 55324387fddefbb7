//! Small helpers shared by the model-based controllers: parameter checks, the
//! input-to-coordinate map of a model, and the per-instance model workspace. (The dense
//! factorizations are [`crate::linalg`].)

// Index loops read as the matrix algebra they implement.
#![allow(clippy::needless_range_loop)]

use crate::error::ParamError;
use crate::model::Mechanism;
use nalgebra::DMatrix;

/// `len == want`, else a `ParamError` naming `field` with the expected shape.
pub(crate) fn check_len(
    field: &str,
    len: usize,
    want: usize,
    what: &str,
) -> Result<(), ParamError> {
    if len == want {
        Ok(())
    } else {
        Err(ParamError::new(
            field,
            format!("length {len}"),
            format!("{what} ({want} values)"),
        ))
    }
}

/// Every value finite, else an error naming `field[i]`.
pub(crate) fn check_finite_all(field: &str, v: &[f64]) -> Result<(), ParamError> {
    match v.iter().position(|x| !x.is_finite()) {
        Some(i) => Err(ParamError::new(
            format!("{field}[{i}]"),
            v[i],
            "a finite number",
        )),
        None => Ok(()),
    }
}

/// Every value finite and `>= 0`, else an error naming `field[i]`.
pub(crate) fn check_non_negative_all(field: &str, v: &[f64]) -> Result<(), ParamError> {
    match v.iter().position(|x| !(x.is_finite() && *x >= 0.0)) {
        Some(i) => Err(ParamError::new(
            format!("{field}[{i}]"),
            v[i],
            "a finite number >= 0",
        )),
        None => Ok(()),
    }
}

/// A gain matrix `(n, n)` from `n` values (the diagonal) or `n * n` values (row-major).
pub(crate) fn gain_matrix(
    field: &str,
    values: &[f64],
    n: usize,
) -> Result<DMatrix<f64>, ParamError> {
    if values.len() == n {
        check_finite_all(field, values)?;
        Ok(DMatrix::from_diagonal(
            &nalgebra::DVector::from_column_slice(values),
        ))
    } else if values.len() == n * n {
        check_finite_all(field, values)?;
        Ok(DMatrix::from_row_slice(n, n, values))
    } else {
        Err(ParamError::new(
            field,
            format!("length {}", values.len()),
            format!(
                "the diagonal ({n} values) or a row-major ({n}, {n}) matrix ({} values)",
                n * n
            ),
        ))
    }
}

/// A row-major `(rows, cols)` matrix of finite values.
pub(crate) fn matrix(
    field: &str,
    values: &[f64],
    rows: usize,
    cols: usize,
) -> Result<DMatrix<f64>, ParamError> {
    check_len(
        field,
        values.len(),
        rows * cols,
        &format!("shape ({rows}, {cols})"),
    )?;
    if let Some(i) = values.iter().position(|x| !x.is_finite()) {
        return Err(ParamError::new(
            format!("{field}[{}, {}]", i / cols.max(1), i % cols.max(1)),
            values[i],
            "a finite number",
        ));
    }
    Ok(DMatrix::from_row_slice(rows, cols, values))
}

/// Lower and upper input limits: same lengths `nu`, no NaN, `lower <= upper`.
pub(crate) fn check_limits(lower: &[f64], upper: &[f64], nu: usize) -> Result<(), ParamError> {
    check_len("u_min", lower.len(), nu, "shape (nu,)")?;
    check_len("u_max", upper.len(), nu, "shape (nu,)")?;
    for i in 0..nu {
        if lower[i].is_nan() || upper[i].is_nan() || lower[i] > upper[i] {
            return Err(ParamError::new(
                format!("u_min[{i}], u_max[{i}]"),
                format!("{}, {}", lower[i], upper[i]),
                "u_min <= u_max (no NaN)",
            ));
        }
    }
    Ok(())
}

/// For each input `k`, the joint coordinate it drives and its gain: the model's `B` (at
/// `q = 0`) must have in each column one non-zero finite entry `g_k`, on a joint coordinate,
/// no joint twice. `g_k` is the joint torque per unit input: 1 for direct drive, the gear
/// ratio `n` for a geared motor, `n K_t / R` (N m/V) for a voltage-driven DC motor (whose
/// back-EMF is then part of the model's bias `h`). A model-based law that needs joint torque
/// `tau_k` on coordinate `act[k]` commands `u_k = tau_k / g_k`, so it acts on the geared or
/// voltage-driven arm exactly as on the direct-drive one. `B` is assumed constant.
///
/// Every model-based law (PFL, computed torque, backstepping, swing-up, joint PD, output
/// linearization) comes through here, and each commands joint torques from `x = [q, qdot]`:
/// a model with first-order states after them (motor currents, whose `B` maps currents, not
/// the input) is refused, naming the model parameter that made them.
pub(crate) fn actuated_inputs<M: Mechanism>(
    model: &M,
) -> Result<(Vec<usize>, Vec<f64>), ParamError> {
    if model.n_extra() > 0 {
        let (name, value) = model.extra_states_parameter();
        return Err(ParamError::new(
            name,
            value,
            format!(
                "none (0) for a model-based law: it commands joint torques from x = [q, qdot], \
                 and this model has {} more state(s) (nx = {}); use state feedback, e.g. LQR \
                 on the full linearization",
                model.n_extra(),
                model.nx()
            ),
        ));
    }
    let (nq, nu) = (model.nq(), model.nu());
    let mut data = model.make_data::<f64>();
    let mut b = DMatrix::zeros(nq, nu);
    model.input_matrix(&mut data, &vec![0.0; nq], &mut b);
    let mut act = Vec::with_capacity(nu);
    let mut gain = Vec::with_capacity(nu);
    for k in 0..nu {
        let nonzero: Vec<usize> = (0..nq).filter(|&i| b[(i, k)] != 0.0).collect();
        match nonzero.as_slice() {
            [i] if b[(*i, k)].is_finite() && *i < model.n_joints() && !act.contains(i) => {
                act.push(*i);
                gain.push(b[(*i, k)]);
            }
            _ => {
                return Err(ParamError::new(
                    "model",
                    format!("input matrix column {k} = {:?}", b.column(k).as_slice()),
                    "a joint-actuated model: each input drives one joint (through a gain)",
                ))
            }
        }
    }
    Ok((act, gain))
}

/// For each input `k`, the coordinate it drives, for laws whose gains are joint torques
/// per unit error (PD, IO linearization): `B` (at `q = 0`) must be a selection matrix (each
/// column a unit vector on a joint coordinate, no joint twice), so a geared or voltage model
/// is refused rather than given a torque as its input.
pub(crate) fn actuated_coordinates<M: Mechanism>(model: &M) -> Result<Vec<usize>, ParamError> {
    let (act, gain) = actuated_inputs(model)?;
    if let Some(k) = gain.iter().position(|&g| g != 1.0) {
        return Err(ParamError::new(
            "model",
            format!("input {k} drives joint {} with gain {}", act[k], gain[k]),
            "a joint-torque model whose B is a selection of joint coordinates (gain 1: no \
             gear, no motor model)",
        ));
    }
    Ok(act)
}

/// A model's per-instance workspace: its `Data` and the `M`, `h` buffers.
pub(crate) struct ModelWork<M: Mechanism> {
    pub data: M::Data<f64>,
    /// `(nq, nq)`.
    pub mass: DMatrix<f64>,
    /// `(nq,)`.
    pub bias: Vec<f64>,
}

impl<M: Mechanism> ModelWork<M> {
    pub fn new(model: &M) -> Self {
        let nq = model.nq();
        Self {
            data: model.make_data(),
            mass: DMatrix::zeros(nq, nq),
            bias: vec![0.0; nq],
        }
    }

    /// Evaluates `M(q)` and `h(q, qd)` into the buffers.
    #[inline]
    pub fn eval(&mut self, model: &M, q: &[f64], qd: &[f64]) {
        model.mass_matrix(&mut self.data, q, &mut self.mass);
        model.bias(&mut self.data, q, qd, &mut self.bias);
    }
}

//! Drawing geometry of a batch of configurations: the points of every link, from the model's
//! own kinematics, so that plots and animations never re-derive the chain in Python.

use crate::convert::flat_f64;
use crate::errors::{guard, value_error};
use crate::model::{AnyModel, Model};
use flexcore::model::two_link::TwoLinkArm;
use numpy::{PyArray1, PyArray4, PyArrayMethods};
use pyo3::prelude::*;

/// Points `(x, y)` (m) of the two straight links of a two-link arm, `k` per link equally
/// spaced from joint to tip (angles from the downward vertical, the second relative).
fn two_link_shape(arm: &TwoLinkArm, q: &[f64], k: usize) -> Vec<Vec<[f64; 2]>> {
    let p = arm.params();
    let (a1, a12) = (q[0], q[0] + q[1]);
    let straight = |base: [f64; 2], angle: f64, length: f64| -> Vec<[f64; 2]> {
        let (s, c) = angle.sin_cos();
        (0..k)
            .map(|j| {
                let x = length * j as f64 / (k - 1) as f64;
                [base[0] + x * s, base[1] - x * c]
            })
            .collect()
    };
    let first = straight([0.0, 0.0], a1, p.l1);
    let elbow = first[k - 1];
    vec![first, straight(elbow, a12, p.l2)]
}

/// One configuration's links, each `k` points from its joint to its tip (m).
fn shape_of(model: &AnyModel, q: &[f64], k: usize) -> Vec<Vec<[f64; 2]>> {
    match model {
        AnyModel::TwoLink(a) => two_link_shape(a, q, k),
        AnyModel::FlexibleLink(m) => vec![m.deformed_shape(q, k)],
        AnyModel::PlanarChain(c) => c.deformed_shape(q, k),
        AnyModel::FlexibleJointArm(a) => a.chain().deformed_shape(&q[..a.chain().n_links()], k),
    }
}

/// The deformed shapes of `M` configurations `q (M, nq)` of `model`: `(M, n_links, k, 2)`
/// points (m) in the base frame, `k = points_per_link >= 2` per link equally spaced in the
/// undeformed coordinate from the joint to the tip; rigid links (every link of a two-link arm)
/// are straight. Joint `i + 1` sits at point `k - 1` of link `i`.
#[pyfunction]
#[pyo3(signature = (model, q, points_per_link))]
pub fn deformed_shapes<'py>(
    py: Python<'py>,
    model: &Model,
    q: &Bound<'py, PyAny>,
    points_per_link: usize,
) -> PyResult<Bound<'py, PyArray4<f64>>> {
    let k = points_per_link;
    if k < 2 {
        return Err(value_error(format!(
            "points_per_link = {k} is invalid: expected an integer >= 2"
        )));
    }
    let nq = model.inner.nq();
    let (data, shape) = flat_f64(q, "q")?;
    if shape.len() != 2 || shape[1] != nq {
        return Err(value_error(format!(
            "q must have shape (M, {nq}) (configurations of this {} model), got {shape:?}",
            model.kind
        )));
    }
    let m = shape[0];
    guard(|| {
        let n_links = match &*model.inner {
            AnyModel::TwoLink(_) => 2,
            AnyModel::FlexibleLink(_) => 1,
            AnyModel::PlanarChain(c) => c.n_links(),
            AnyModel::FlexibleJointArm(a) => a.chain().n_links(),
        };
        let mut flat = Vec::with_capacity(m * n_links * k * 2);
        for row in data.chunks_exact(nq.max(1)).take(m) {
            for link in shape_of(&model.inner, row, k) {
                flat.extend(link.into_iter().flatten());
            }
        }
        PyArray1::from_vec(py, flat).reshape([m, n_links, k, 2])
    })
}

//! [`ModalData`]: the complete assumed-modes description of one flexible link.
//!
//! A flexible link of length `L` deflects transversally by `w(x, t) = sum_i phi_i(x) delta_i(t)`
//! in its own (rotating) frame, `x` measured from the joint along the undeformed link, `phi_i`
//! clamped at the joint (`phi_i(0) = phi_i'(0) = 0`). Every model needs only the integrals
//! below, computed once. The uniform-beam builder ([`super::UniformBeam`]) fills them from exact
//! modes; for non-uniform links they may come from a finite-element model (e.g. in Python) and
//! be passed in through [`ModalData::from_parts`].
//!
//! Concentrated masses (tip payload, hub) are **not** included: the models add them, so one
//! `ModalData` serves any payload. Units below are for dimensionless shapes `phi` (modal
//! coordinates `delta` in metres), which is what [`super::UniformBeam`] produces; any other
//! scaling of the shapes works too, with the units shifting accordingly.

use crate::error::{require_finite, require_non_negative, require_positive, ParamError};
use crate::linalg::cholesky_in_place;
use nalgebra::DMatrix;

/// Raw fields of a [`ModalData`], as computed by a beam builder or a finite-element model.
///
/// `n` is the number of modes (may be 0), `k` the number of sample nodes (`>= 2`).
/// `rho(x)` is the linear density (kg/m), `EI(x)` the flexural rigidity (N m^2).
#[derive(Debug, Clone, PartialEq)]
pub struct ModalParts {
    /// Link length `L` (m), `> 0`.
    pub length: f64,
    /// `int_0^L rho dx` (kg), `> 0`.
    pub mass: f64,
    /// `int_0^L rho x dx` (kg m), `> 0`.
    pub first_moment: f64,
    /// `int_0^L rho x^2 dx` (kg m^2), about the joint, `> 0`.
    pub inertia: f64,
    /// `(n,)`: `int rho phi_i dx` (kg).
    pub modal_integral: Vec<f64>,
    /// `(n,)`: `int rho x phi_i dx` (kg m).
    pub modal_first_moment: Vec<f64>,
    /// `(n, n)`: `int rho phi_i phi_j dx` (kg), symmetric positive definite.
    pub modal_mass: DMatrix<f64>,
    /// `(n, n)`: `int EI phi_i'' phi_j'' dx` (N/m), symmetric positive semidefinite.
    pub modal_stiffness: DMatrix<f64>,
    /// `(n, n)`: `int (int_x^L rho(s) s ds) phi_i' phi_j' dx` (kg), the geometric stiffening per
    /// unit `thetadot^2` from the centrifugal axial load of the beam's own mass, symmetric.
    pub centrifugal_stiffness: DMatrix<f64>,
    /// `(n, n)`: `int phi_i' phi_j' dx` (1/m), symmetric; times `m_p L thetadot^2` it is the
    /// stiffening due to a tip mass `m_p`.
    pub slope_gram: DMatrix<f64>,
    /// `(n,)`: `phi_i(L)` (dimensionless).
    pub tip_deflection: Vec<f64>,
    /// `(n,)`: `phi_i'(L)` (1/m).
    pub tip_slope: Vec<f64>,
    /// `(n,)`: natural frequencies of the eigenproblem the shapes come from (rad/s), `>= 0`.
    /// Informational (the models use `modal_stiffness` and `modal_mass`).
    pub frequencies: Vec<f64>,
    /// `(n,)`: modal damping ratios `zeta_i >= 0` (dimensionless).
    pub damping_ratio: Vec<f64>,
    /// `(k,)`: sample positions, strictly increasing, `nodes[0] = 0`, `nodes[k-1] = L` (m).
    pub nodes: Vec<f64>,
    /// `(k, n)`: `phi_i(nodes[j])` (dimensionless).
    pub node_values: DMatrix<f64>,
    /// `(k, n)`: `phi_i'(nodes[j])` (1/m).
    pub node_slopes: DMatrix<f64>,
}

/// The validated modal description of one flexible link (see [`ModalParts`] for every field's
/// meaning, units and shape). Immutable; shared by every model built from it.
#[derive(Debug, Clone, PartialEq)]
pub struct ModalData {
    parts: ModalParts,
}

fn check_vec(field: &str, v: &[f64], n: usize) -> Result<(), ParamError> {
    if v.len() != n {
        return Err(ParamError::new(
            field,
            format!("length {}", v.len()),
            format!("length n_modes = {n}"),
        ));
    }
    for (i, &x) in v.iter().enumerate() {
        require_finite(&format!("{field}[{i}]"), x)?;
    }
    Ok(())
}

fn check_mat(
    field: &str,
    m: &DMatrix<f64>,
    rows: usize,
    cols: usize,
    symmetric: bool,
) -> Result<(), ParamError> {
    if m.shape() != (rows, cols) {
        return Err(ParamError::new(
            field,
            format!("shape {:?}", m.shape()),
            format!("shape ({rows}, {cols})"),
        ));
    }
    if let Some(x) = m.iter().find(|x| !x.is_finite()) {
        return Err(ParamError::new(field, x, "finite entries"));
    }
    if symmetric {
        let scale = m.iter().fold(0.0_f64, |a, x| a.max(x.abs()));
        for i in 0..rows {
            for j in 0..i {
                if (m[(i, j)] - m[(j, i)]).abs() > 1e-9 * scale {
                    return Err(ParamError::new(
                        format!("{field}[{i}][{j}]"),
                        m[(i, j)],
                        format!("a symmetric matrix ([{j}][{i}] = {})", m[(j, i)]),
                    ));
                }
            }
        }
    }
    Ok(())
}

impl ModalData {
    /// Validates and wraps modal data. Checks: finite values everywhere; `length`, `mass`,
    /// `first_moment`, `inertia` `> 0`; every vector of length `n = modal_integral.len()`;
    /// `(n, n)` matrices symmetric (to `1e-9` relative); `modal_mass` positive definite;
    /// `modal_stiffness` with a non-negative diagonal; `frequencies`, `damping_ratio` `>= 0`;
    /// `nodes` strictly increasing from `0` to `L` (`1e-9 L`); node tables `(k, n)` with
    /// `k >= 2`; the last node row equal to `tip_deflection` / `tip_slope` (to `1e-8`).
    pub fn from_parts(parts: ModalParts) -> Result<Self, ParamError> {
        let p = &parts;
        require_positive("length", p.length)?;
        require_positive("mass", p.mass)?;
        require_positive("first_moment", p.first_moment)?;
        require_positive("inertia", p.inertia)?;
        let n = p.modal_integral.len();
        check_vec("modal_integral", &p.modal_integral, n)?;
        check_vec("modal_first_moment", &p.modal_first_moment, n)?;
        check_vec("tip_deflection", &p.tip_deflection, n)?;
        check_vec("tip_slope", &p.tip_slope, n)?;
        check_vec("frequencies", &p.frequencies, n)?;
        check_vec("damping_ratio", &p.damping_ratio, n)?;
        for i in 0..n {
            require_non_negative(&format!("frequencies[{i}]"), p.frequencies[i])?;
            require_non_negative(&format!("damping_ratio[{i}]"), p.damping_ratio[i])?;
        }
        check_mat("modal_mass", &p.modal_mass, n, n, true)?;
        check_mat("modal_stiffness", &p.modal_stiffness, n, n, true)?;
        check_mat(
            "centrifugal_stiffness",
            &p.centrifugal_stiffness,
            n,
            n,
            true,
        )?;
        check_mat("slope_gram", &p.slope_gram, n, n, true)?;
        if cholesky_in_place(&mut p.modal_mass.clone()).is_err() {
            return Err(ParamError::new(
                "modal_mass",
                "an indefinite matrix",
                "a positive definite matrix",
            ));
        }
        for i in 0..n {
            require_non_negative(
                &format!("modal_stiffness[{i}][{i}]"),
                p.modal_stiffness[(i, i)],
            )?;
        }
        let k = p.nodes.len();
        if k < 2 {
            return Err(ParamError::new(
                "nodes",
                format!("{k} nodes"),
                "at least 2 nodes",
            ));
        }
        for (j, &x) in p.nodes.iter().enumerate() {
            require_finite(&format!("nodes[{j}]"), x)?;
            if j > 0 && x <= p.nodes[j - 1] {
                return Err(ParamError::new(
                    format!("nodes[{j}]"),
                    x,
                    "strictly increasing nodes",
                ));
            }
        }
        if p.nodes[0].abs() > 1e-9 * p.length {
            return Err(ParamError::new("nodes[0]", p.nodes[0], "0 (the joint)"));
        }
        if (p.nodes[k - 1] - p.length).abs() > 1e-9 * p.length {
            return Err(ParamError::new(
                format!("nodes[{}]", k - 1),
                p.nodes[k - 1],
                "the link length",
            ));
        }
        check_mat("node_values", &p.node_values, k, n, false)?;
        check_mat("node_slopes", &p.node_slopes, k, n, false)?;
        for i in 0..n {
            let (t, s) = (p.tip_deflection[i], p.tip_slope[i]);
            if (p.node_values[(k - 1, i)] - t).abs() > 1e-8 * t.abs().max(1.0) {
                return Err(ParamError::new(
                    format!("node_values[{}][{i}]", k - 1),
                    p.node_values[(k - 1, i)],
                    "tip_deflection",
                ));
            }
            if (p.node_slopes[(k - 1, i)] - s).abs()
                > 1e-8 * (s * p.length).abs().max(1.0) / p.length
            {
                return Err(ParamError::new(
                    format!("node_slopes[{}][{i}]", k - 1),
                    p.node_slopes[(k - 1, i)],
                    "tip_slope",
                ));
            }
        }
        Ok(Self { parts })
    }

    /// The raw fields.
    pub fn parts(&self) -> &ModalParts {
        &self.parts
    }

    /// Replaces the modal damping ratios (`(n,)`, each `>= 0`).
    pub fn with_damping_ratios(mut self, ratios: &[f64]) -> Result<Self, ParamError> {
        check_vec("damping_ratio", ratios, self.n_modes())?;
        for (i, &z) in ratios.iter().enumerate() {
            require_non_negative(&format!("damping_ratio[{i}]"), z)?;
        }
        self.parts.damping_ratio = ratios.to_vec();
        Ok(self)
    }

    /// Number of modes `n`.
    pub fn n_modes(&self) -> usize {
        self.parts.modal_integral.len()
    }
    /// `L` (m).
    pub fn length(&self) -> f64 {
        self.parts.length
    }
    /// `int rho` (kg).
    pub fn mass(&self) -> f64 {
        self.parts.mass
    }
    /// `int rho x` (kg m).
    pub fn first_moment(&self) -> f64 {
        self.parts.first_moment
    }
    /// `int rho x^2` (kg m^2).
    pub fn inertia(&self) -> f64 {
        self.parts.inertia
    }
    /// `(n,)` `int rho phi_i` (kg).
    pub fn modal_integral(&self) -> &[f64] {
        &self.parts.modal_integral
    }
    /// `(n,)` `int rho x phi_i` (kg m).
    pub fn modal_first_moment(&self) -> &[f64] {
        &self.parts.modal_first_moment
    }
    /// `(n, n)` `int rho phi_i phi_j` (kg).
    pub fn modal_mass(&self) -> &DMatrix<f64> {
        &self.parts.modal_mass
    }
    /// `(n, n)` `int EI phi_i'' phi_j''` (N/m).
    pub fn modal_stiffness(&self) -> &DMatrix<f64> {
        &self.parts.modal_stiffness
    }
    /// `(n, n)` `int (int_x^L rho s ds) phi_i' phi_j'` (kg).
    pub fn centrifugal_stiffness(&self) -> &DMatrix<f64> {
        &self.parts.centrifugal_stiffness
    }
    /// `(n, n)` `int phi_i' phi_j'` (1/m).
    pub fn slope_gram(&self) -> &DMatrix<f64> {
        &self.parts.slope_gram
    }
    /// `(n,)` `phi_i(L)`.
    pub fn tip_deflection(&self) -> &[f64] {
        &self.parts.tip_deflection
    }
    /// `(n,)` `phi_i'(L)` (1/m).
    pub fn tip_slope(&self) -> &[f64] {
        &self.parts.tip_slope
    }
    /// `(n,)` natural frequencies of the shapes' own eigenproblem (rad/s).
    pub fn frequencies(&self) -> &[f64] {
        &self.parts.frequencies
    }
    /// `(n,)` modal damping ratios.
    pub fn damping_ratio(&self) -> &[f64] {
        &self.parts.damping_ratio
    }

    /// `(n, n)` modal mass including a tip payload: `modal_mass + m_p t t^T + J_p s s^T` with
    /// `t = tip_deflection`, `s = tip_slope` (kg).
    pub fn loaded_modal_mass(&self, tip_mass: f64, tip_inertia: f64) -> DMatrix<f64> {
        let n = self.n_modes();
        let (t, s) = (&self.parts.tip_deflection, &self.parts.tip_slope);
        DMatrix::from_fn(n, n, |i, j| {
            self.parts.modal_mass[(i, j)] + tip_mass * (t[i] * t[j]) + tip_inertia * (s[i] * s[j])
        })
    }

    /// `(n,)` diagonal modal damping coefficients `d_i = 2 zeta_i sqrt(K_ii Mbar_ii)` (kg/s) with
    /// `Mbar` the modal mass loaded by the given payload. For eigenmodes of the clamped link with
    /// that payload `sqrt(K_ii / Mbar_ii) = omega_i` and this is the classical `2 zeta_i omega_i
    /// m_i`, so `zeta_i` is the damping ratio of mode `i` with the joint locked.
    pub fn modal_damping(&self, tip_mass: f64, tip_inertia: f64) -> Vec<f64> {
        let mbar = self.loaded_modal_mass(tip_mass, tip_inertia);
        (0..self.n_modes())
            .map(|i| {
                2.0 * self.parts.damping_ratio[i]
                    * (self.parts.modal_stiffness[(i, i)] * mbar[(i, i)]).sqrt()
            })
            .collect()
    }

    /// Interval index `j` and Hermite basis at `x` (clamped to `[0, L]`).
    fn hermite(&self, x: f64) -> (usize, f64, [f64; 4], [f64; 4]) {
        let nodes = &self.parts.nodes;
        let k = nodes.len();
        let x = x.clamp(0.0, self.parts.length);
        let j = nodes.partition_point(|&v| v <= x).clamp(1, k - 1) - 1;
        let h = nodes[j + 1] - nodes[j];
        let t = (x - nodes[j]) / h;
        let (t2, t3) = (t * t, t * t * t);
        let basis = [
            2.0 * t3 - 3.0 * t2 + 1.0,
            (t3 - 2.0 * t2 + t) * h,
            -2.0 * t3 + 3.0 * t2,
            (t3 - t2) * h,
        ];
        let dbasis = [
            (6.0 * t2 - 6.0 * t) / h,
            3.0 * t2 - 4.0 * t + 1.0,
            (-6.0 * t2 + 6.0 * t) / h,
            3.0 * t2 - 2.0 * t,
        ];
        (j, h, basis, dbasis)
    }

    /// `(phi_i(x), phi_i'(x))` by cubic Hermite interpolation of the node tables
    /// (error `~ h^4 max|phi''''| / 384`, `h` the node spacing).
    pub fn mode_at(&self, i: usize, x: f64) -> (f64, f64) {
        let (j, _, b, db) = self.hermite(x);
        let (v, s) = (&self.parts.node_values, &self.parts.node_slopes);
        let f = [v[(j, i)], s[(j, i)], v[(j + 1, i)], s[(j + 1, i)]];
        let value = b.iter().zip(&f).map(|(a, c)| a * c).sum();
        let slope = db.iter().zip(&f).map(|(a, c)| a * c).sum();
        (value, slope)
    }

    /// Deflection `w(x) = sum_i phi_i(x) delta_i` (m for dimensionless shapes), `x` in `[0, L]`.
    pub fn deflection_at(&self, x: f64, delta: &[f64]) -> f64 {
        delta
            .iter()
            .enumerate()
            .map(|(i, d)| self.mode_at(i, x).0 * d)
            .sum()
    }

    /// Slope `w'(x) = sum_i phi_i'(x) delta_i` (rad), `x` in `[0, L]`.
    pub fn slope_at(&self, x: f64, delta: &[f64]) -> f64 {
        delta
            .iter()
            .enumerate()
            .map(|(i, d)| self.mode_at(i, x).1 * d)
            .sum()
    }
}

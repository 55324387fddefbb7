//! Integral action: LQI state feedback with an integrator on a regulated output,
//! `u = clamp(u_ff - K (x - x_ref) - K_i z, u_min, u_max)`, `z' = C x - r`.
//!
//! A constant input disturbance shifts the equilibrium of plain state feedback by the closed
//! loop's DC gain; the integrator removes that offset from the regulated output `C x`. The
//! integrator is advanced at each control call with the error of the previous call over the
//! elapsed time (forward Euler on the control grid, exact for a piecewise-constant error), and
//! stops (conditional integration, `anti_windup = "clamp"`) for an input that is saturated in
//! the direction the update would push it: the standard anti-windup for LQI/PID.

// Index loops read as the matrix algebra they implement.
#![allow(clippy::needless_range_loop)]

use super::linalg::{check_finite_all, check_len, check_limits};
use super::registry::{
    shape_str, Bound, Built, Dim, KindSpec, ParamDefault, ParamSpec, ParamType, Params, U_MAX,
    U_MIN,
};
use super::{Controller, ControllerInstance};
use crate::error::ParamError;

/// What the integrator does while an input is saturated.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum AntiWindup {
    /// Integrate regardless (windup).
    None,
    /// Skip an update that would push a saturated input further out.
    Clamp,
}

/// LQI: state feedback with integral action on `C x` (see the module docs).
#[derive(Debug, Clone)]
pub struct Lqi {
    nx: usize,
    nu: usize,
    ny: usize,
    /// `(nu, nx)`, `(nu, ny)`, `(ny, nx)` row-major.
    k: Vec<f64>,
    ki: Vec<f64>,
    c: Vec<f64>,
    x_ref: Vec<f64>,
    r: Vec<f64>,
    u_ff: Vec<f64>,
    u_min: Vec<f64>,
    u_max: Vec<f64>,
    anti_windup: AntiWindup,
}

impl Lqi {
    /// Gains `k` `(nu, nx)`, `ki` `(nu, ny)`, output map `c` `(ny, nx)` (row-major), `x_ref`
    /// `(nx,)`, set point `r` `(ny,)` of `C x`, `u_ff` `(nu,)`, limits `(nu,)`.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        nx: usize,
        nu: usize,
        ny: usize,
        k: Vec<f64>,
        ki: Vec<f64>,
        c: Vec<f64>,
        x_ref: Vec<f64>,
        r: Vec<f64>,
        u_ff: Vec<f64>,
        u_min: Vec<f64>,
        u_max: Vec<f64>,
        anti_windup: AntiWindup,
    ) -> Result<Self, ParamError> {
        check_len("K", k.len(), nu * nx, &format!("shape ({nu}, {nx})"))?;
        check_len("Ki", ki.len(), nu * ny, &format!("shape ({nu}, {ny})"))?;
        check_len("C", c.len(), ny * nx, &format!("shape ({ny}, {nx})"))?;
        check_len("x_ref", x_ref.len(), nx, "shape (nx,)")?;
        check_len("reference", r.len(), ny, "one value per row of C")?;
        check_len("u_ff", u_ff.len(), nu, "shape (nu,)")?;
        for (name, v) in [
            ("K", &k),
            ("Ki", &ki),
            ("C", &c),
            ("x_ref", &x_ref),
            ("reference", &r),
            ("u_ff", &u_ff),
        ] {
            check_finite_all(name, v)?;
        }
        check_limits(&u_min, &u_max, nu)?;
        Ok(Self {
            nx,
            nu,
            ny,
            k,
            ki,
            c,
            x_ref,
            r,
            u_ff,
            u_min,
            u_max,
            anti_windup,
        })
    }
}

struct LqiInstance<'a> {
    c: &'a Lqi,
    /// Integrator state `(ny,)` (output units times s).
    z: Vec<f64>,
    /// Error `C x - r` of the previous call `(ny,)`.
    e_prev: Vec<f64>,
    /// Input change the next update would make `(nu,)`.
    du: Vec<f64>,
    /// Which side each input was saturated on at the previous call: -1, 0, +1.
    sat: Vec<i8>,
    t_prev: f64,
    started: bool,
}

impl ControllerInstance for LqiInstance<'_> {
    fn reset(&mut self, _rollout: usize, _x0: &[f64]) {
        self.z.fill(0.0);
        self.e_prev.fill(0.0);
        self.sat.fill(0);
        self.started = false;
    }
    fn control(&mut self, _k: usize, t: f64, x: &[f64], u: &mut [f64]) {
        let c = self.c;
        let (nx, nu, ny) = (c.nx, c.nu, c.ny);
        if self.started {
            let h = t - self.t_prev;
            for r in 0..nu {
                let mut d = 0.0;
                for j in 0..ny {
                    d -= c.ki[r * ny + j] * h * self.e_prev[j];
                }
                self.du[r] = d;
            }
            let blocked = c.anti_windup == AntiWindup::Clamp
                && (0..nu).any(|r| {
                    (self.sat[r] > 0 && self.du[r] > 0.0) || (self.sat[r] < 0 && self.du[r] < 0.0)
                });
            if !blocked {
                for j in 0..ny {
                    self.z[j] += h * self.e_prev[j];
                }
            }
        }
        for j in 0..ny {
            let mut y = -c.r[j];
            for i in 0..nx {
                y += c.c[j * nx + i] * x[i];
            }
            self.e_prev[j] = y;
        }
        for r in 0..nu {
            let mut acc = c.u_ff[r];
            for i in 0..nx {
                acc -= c.k[r * nx + i] * (x[i] - c.x_ref[i]);
            }
            for j in 0..ny {
                acc -= c.ki[r * ny + j] * self.z[j];
            }
            let v = acc.clamp(c.u_min[r], c.u_max[r]);
            self.sat[r] = if acc > c.u_max[r] {
                1
            } else if acc < c.u_min[r] {
                -1
            } else {
                0
            };
            u[r] = v;
        }
        self.t_prev = t;
        self.started = true;
    }
}

impl Controller for Lqi {
    fn nx(&self) -> usize {
        self.nx
    }
    fn nu(&self) -> usize {
        self.nu
    }
    fn instance(&self) -> Box<dyn ControllerInstance + '_> {
        Box::new(LqiInstance {
            c: self,
            z: vec![0.0; self.ny],
            e_prev: vec![0.0; self.ny],
            du: vec![0.0; self.nu],
            sat: vec![0; self.nu],
            t_prev: 0.0,
            started: false,
        })
    }
}

/// Registry description of [`Lqi`].
pub const LQI: KindSpec = KindSpec {
    name: "lqi",
    doc: "LQI: u = clamp(u_ff - K (x - x_ref) - Ki z, u_min, u_max) with z' = C x - reference \
          integrated on the control grid; conditional-integration anti-windup.",
    needs_model: false,
    params: &[
        ParamSpec::new(
            "K",
            ParamType::Matrix,
            "N m per state unit",
            "state gain (nu, nx)",
        )
        .dims(&[Dim::Nu, Dim::Nx])
        .bound(Bound::Finite),
        ParamSpec::new(
            "Ki",
            ParamType::Matrix,
            "N m per (output unit s)",
            "integral gain (nu, ny)",
        )
        .dims(&[Dim::Nu, Dim::Free("ny")])
        .bound(Bound::Finite),
        ParamSpec::new(
            "C",
            ParamType::Matrix,
            "output units per state unit",
            "regulated output map (ny, nx)",
        )
        .dims(&[Dim::Free("ny"), Dim::Nx])
        .bound(Bound::Finite),
        ParamSpec::new(
            "reference",
            ParamType::Vector,
            "output units",
            "set point of C x (ny,)",
        )
        .dims(&[Dim::Free("ny")])
        .bound(Bound::Finite),
        ParamSpec::new(
            "x_ref",
            ParamType::Vector,
            "state units",
            "(nx,); 0 where omitted",
        )
        .dims(&[Dim::Nx])
        .optional(),
        ParamSpec::new("u_ff", ParamType::Vector, "N m", "(nu,); 0 where omitted")
            .dims(&[Dim::Nu])
            .optional(),
        U_MAX,
        U_MIN,
        ParamSpec::new(
            "anti_windup",
            ParamType::Choice(&["clamp", "none"]),
            "",
            "clamp: no integration that pushes a saturated input further out",
        )
        .default(ParamDefault::Choice("clamp")),
    ],
};

/// Builds [`LQI`].
pub fn build_lqi(p: &Params) -> Result<Built, ParamError> {
    let (k, ks) = p.array("K")?;
    let (ki, kis) = p.array("Ki")?;
    let (c, cs) = p.array("C")?;
    let (&[nu, nx], &[nu2, ny], &[ny2, nx2]) = (ks, kis, cs) else {
        return Err(ParamError::new(
            "K, Ki, C",
            format!(
                "shapes {}, {}, {}",
                shape_str(ks),
                shape_str(kis),
                shape_str(cs)
            ),
            "shapes (nu, nx), (nu, ny), (ny, nx)",
        ));
    };
    if nu2 != nu || ny2 != ny || nx2 != nx {
        return Err(ParamError::new(
            "K, Ki, C",
            format!(
                "shapes {}, {}, {}",
                shape_str(ks),
                shape_str(kis),
                shape_str(cs)
            ),
            "shapes (nu, nx), (nu, ny), (ny, nx) with matching sizes",
        ));
    }
    let (u_min, u_max) = p.input_limits(nu)?;
    let anti_windup = match p.text("anti_windup")? {
        "none" => AntiWindup::None,
        _ => AntiWindup::Clamp,
    };
    Ok(Built::new(Lqi::new(
        nx,
        nu,
        ny,
        k.to_vec(),
        ki.to_vec(),
        c.to_vec(),
        if p.has("x_ref") {
            p.vector("x_ref")?
        } else {
            vec![0.0; nx]
        },
        p.vector("reference")?,
        if p.has("u_ff") {
            p.vector("u_ff")?
        } else {
            vec![0.0; nu]
        },
        u_min,
        u_max,
        anti_windup,
    )?))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn integrates_the_error_and_stops_when_saturated() {
        // x is held at 1 with reference 0: z grows by h per call, u = -Ki z.
        let c = Lqi::new(
            1,
            1,
            1,
            vec![0.0],
            vec![1.0],
            vec![1.0],
            vec![0.0],
            vec![0.0],
            vec![0.0],
            vec![-0.25],
            vec![0.25],
            AntiWindup::Clamp,
        )
        .unwrap();
        let mut inst = c.instance();
        inst.reset(0, &[1.0]);
        let mut u = [0.0];
        for k in 0..3 {
            inst.control(k, 0.1 * k as f64, &[1.0], &mut u);
        }
        assert!((u[0] + 0.2).abs() < 1e-12, "{}", u[0]);
        for k in 3..10 {
            inst.control(k, 0.1 * k as f64, &[1.0], &mut u);
        }
        assert_eq!(u[0], -0.25);
        // Clamped at -0.3 (the update from -0.2 was taken before saturation, then frozen): the
        // error reversing unwinds at once.
        for k in 10..12 {
            inst.control(k, 0.1 * k as f64, &[-1.0], &mut u);
        }
        assert!(u[0] > -0.25, "{}", u[0]);
    }
}

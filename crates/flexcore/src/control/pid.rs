//! PID control, one loop per input: input `i` regulates the measured output `y_i = C_i x` to
//! `reference_i`,
//!
//! `u_i = clamp(u_ff_i + kp_i e_i + ki_i z_i - kd_i d_i, u_min_i, u_max_i)`, `e = reference - C x`,
//!
//! with `z_i` the integral of `e_i` and `d_i` the rate of `y_i` (derivative on the measurement,
//! so a set-point step gives no derivative kick). The rate is read from the state, `d = C_rate
//! x`, when `C_rate` is given (e.g. the joint velocities: exact and unfiltered); otherwise it is
//! the measured output differentiated through the first-order filter `s / (tf s + 1)`,
//! discretised by backward Euler on the control grid (`tf = 0`: the plain backward difference).
//!
//! The integrator is advanced at each call with the previous call's error over the elapsed
//! time (forward Euler on the control grid, exact for a piecewise-constant error). Anti-windup
//! is per input: with `anti_windup = "clamp"` (conditional integration) input `i`'s integrator
//! skips an update while that input is saturated in the direction the update would push it.

// Index loops read as the matrix algebra they implement.
#![allow(clippy::needless_range_loop)]

use super::integral::AntiWindup;
use super::linalg::{check_finite_all, check_len, check_limits};
use super::registry::{
    shape_str, Bound, Built, Dim, KindSpec, ParamDefault, ParamSpec, ParamType, Params, U_MAX,
    U_MIN,
};
use super::{Controller, ControllerInstance};
use crate::error::ParamError;

/// Per-input PID with a derivative filter and anti-windup (see the module docs).
#[derive(Debug, Clone)]
pub struct Pid {
    nx: usize,
    nu: usize,
    /// `(nu, nx)` row-major: measured outputs.
    c: Vec<f64>,
    /// `(nu, nx)` row-major: their rates, if measured.
    c_rate: Option<Vec<f64>>,
    r: Vec<f64>,
    kp: Vec<f64>,
    ki: Vec<f64>,
    kd: Vec<f64>,
    /// Derivative filter time constants (s), used without `c_rate`.
    tf: Vec<f64>,
    u_ff: Vec<f64>,
    u_min: Vec<f64>,
    u_max: Vec<f64>,
    anti_windup: AntiWindup,
}

impl Pid {
    /// `c` `(nu, nx)` and optional `c_rate` `(nu, nx)` row-major, then `(nu,)` each: the set
    /// point `r` of `C x`, gains `kp`, `ki`, `kd` (>= 0), filter time constants `tf` (s, >= 0),
    /// `u_ff`, limits.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        nx: usize,
        nu: usize,
        c: Vec<f64>,
        c_rate: Option<Vec<f64>>,
        r: Vec<f64>,
        kp: Vec<f64>,
        ki: Vec<f64>,
        kd: Vec<f64>,
        tf: Vec<f64>,
        u_ff: Vec<f64>,
        u_min: Vec<f64>,
        u_max: Vec<f64>,
        anti_windup: AntiWindup,
    ) -> Result<Self, ParamError> {
        let shape = format!("shape ({nu}, {nx}): one row per input");
        check_len("C", c.len(), nu * nx, &shape)?;
        check_finite_all("C", &c)?;
        if let Some(cr) = &c_rate {
            check_len("C_rate", cr.len(), nu * nx, &shape)?;
            check_finite_all("C_rate", cr)?;
        }
        check_len("reference", r.len(), nu, "one value per row of C")?;
        check_finite_all("reference", &r)?;
        check_len("u_ff", u_ff.len(), nu, "shape (nu,)")?;
        check_finite_all("u_ff", &u_ff)?;
        for (name, v) in [("kp", &kp), ("ki", &ki), ("kd", &kd), ("tf", &tf)] {
            check_len(name, v.len(), nu, "a number or shape (nu,)")?;
            for &g in v.iter() {
                if !(g.is_finite() && g >= 0.0) {
                    return Err(ParamError::new(name, g, "a finite number >= 0"));
                }
            }
        }
        check_limits(&u_min, &u_max, nu)?;
        Ok(Self {
            nx,
            nu,
            c,
            c_rate,
            r,
            kp,
            ki,
            kd,
            tf,
            u_ff,
            u_min,
            u_max,
            anti_windup,
        })
    }
}

struct PidInstance<'a> {
    c: &'a Pid,
    /// Integrals of the errors `(nu,)` (output units times s).
    z: Vec<f64>,
    /// Errors of the previous call `(nu,)`.
    e_prev: Vec<f64>,
    /// Measured outputs of the previous call `(nu,)`, for the filtered derivative.
    y_prev: Vec<f64>,
    /// Filtered output rates `(nu,)`.
    d: Vec<f64>,
    /// Which side each input was saturated on at the previous call: -1, 0, +1.
    sat: Vec<i8>,
    t_prev: f64,
    started: bool,
}

impl ControllerInstance for PidInstance<'_> {
    fn reset(&mut self, _rollout: usize, _x0: &[f64]) {
        self.z.fill(0.0);
        self.e_prev.fill(0.0);
        self.y_prev.fill(0.0);
        self.d.fill(0.0);
        self.sat.fill(0);
        self.started = false;
    }
    fn control(&mut self, _k: usize, t: f64, x: &[f64], u: &mut [f64]) {
        let c = self.c;
        let nx = c.nx;
        let h = if self.started { t - self.t_prev } else { 0.0 };
        for i in 0..c.nu {
            let row = &c.c[i * nx..(i + 1) * nx];
            let y: f64 = row.iter().zip(x).map(|(a, b)| a * b).sum();
            if self.started {
                let dz = h * self.e_prev[i];
                let push = c.ki[i] * dz;
                let blocked = c.anti_windup == AntiWindup::Clamp
                    && ((self.sat[i] > 0 && push > 0.0) || (self.sat[i] < 0 && push < 0.0));
                if !blocked {
                    self.z[i] += dz;
                }
            }
            let rate = match &c.c_rate {
                Some(cr) => cr[i * nx..(i + 1) * nx]
                    .iter()
                    .zip(x)
                    .map(|(a, b)| a * b)
                    .sum(),
                None if self.started && c.tf[i] + h > 0.0 => {
                    (c.tf[i] * self.d[i] + (y - self.y_prev[i])) / (c.tf[i] + h)
                }
                // The first call (or a repeated time with tf = 0) has no difference yet.
                None => self.d[i],
            };
            self.d[i] = rate;
            self.y_prev[i] = y;
            let e = c.r[i] - y;
            self.e_prev[i] = e;
            let acc = c.u_ff[i] + c.kp[i] * e + c.ki[i] * self.z[i] - c.kd[i] * rate;
            self.sat[i] = if acc > c.u_max[i] {
                1
            } else if acc < c.u_min[i] {
                -1
            } else {
                0
            };
            u[i] = acc.clamp(c.u_min[i], c.u_max[i]);
        }
        self.t_prev = t;
        self.started = true;
    }
}

impl Controller for Pid {
    fn nx(&self) -> usize {
        self.nx
    }
    fn nu(&self) -> usize {
        self.nu
    }
    fn instance(&self) -> Box<dyn ControllerInstance + '_> {
        let n = self.nu;
        Box::new(PidInstance {
            c: self,
            z: vec![0.0; n],
            e_prev: vec![0.0; n],
            y_prev: vec![0.0; n],
            d: vec![0.0; n],
            sat: vec![0; n],
            t_prev: 0.0,
            started: false,
        })
    }
}

/// Registry description of [`Pid`].
pub const PID: KindSpec = KindSpec {
    name: "pid",
    doc: "Per-input PID on measured outputs C x: u = clamp(u_ff + kp e + ki z - kd d, u_min, \
          u_max), e = reference - C x, z the integral of e on the control grid, d the rate of \
          C x (C_rate x if given, else filtered by s/(tf s + 1)); per-input conditional \
          integration anti-windup.",
    needs_model: false,
    params: &[
        ParamSpec::new(
            "C",
            ParamType::Matrix,
            "output units per state unit",
            "measured outputs (nu, nx), one per input",
        )
        .dims(&[Dim::Nu, Dim::Nx])
        .bound(Bound::Finite),
        ParamSpec::new(
            "reference",
            ParamType::PerInput,
            "output units",
            "set point of C x, (nu,)",
        )
        .dims(&[Dim::Nu])
        .bound(Bound::Finite),
        ParamSpec::new(
            "kp",
            ParamType::PerInput,
            "N m per output unit",
            "proportional gain, >= 0",
        )
        .default(ParamDefault::Real(0.0))
        .bound(Bound::AtLeast(0.0)),
        ParamSpec::new(
            "ki",
            ParamType::PerInput,
            "N m per (output unit s)",
            "integral gain, >= 0",
        )
        .default(ParamDefault::Real(0.0))
        .bound(Bound::AtLeast(0.0)),
        ParamSpec::new(
            "kd",
            ParamType::PerInput,
            "N m s per output unit",
            "derivative gain, >= 0",
        )
        .default(ParamDefault::Real(0.0))
        .bound(Bound::AtLeast(0.0)),
        ParamSpec::new(
            "tf",
            ParamType::PerInput,
            "s",
            "derivative filter time constant, >= 0 (unused with C_rate)",
        )
        .default(ParamDefault::Real(0.0))
        .bound(Bound::AtLeast(0.0)),
        ParamSpec::new(
            "C_rate",
            ParamType::Matrix,
            "output units/s per state unit",
            "(nu, nx): the rates of C x read from the state; filtered differences of C x \
             where omitted",
        )
        .dims(&[Dim::Nu, Dim::Nx])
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
            "clamp: an input's integrator stops while it would push that saturated input \
             further out",
        )
        .default(ParamDefault::Choice("clamp")),
    ],
};

/// Builds [`PID`].
pub fn build_pid(p: &Params) -> Result<Built, ParamError> {
    let (c, cs) = p.array("C")?;
    let &[nu, nx] = cs else {
        return Err(ParamError::new(
            "C",
            format!("shape {}", shape_str(cs)),
            "shape (nu, nx)",
        ));
    };
    let c_rate = if p.has("C_rate") {
        let (cr, crs) = p.array("C_rate")?;
        if crs != [nu, nx] {
            return Err(ParamError::new(
                "C_rate",
                format!("shape {}", shape_str(crs)),
                format!("shape ({nu}, {nx}), the shape of C"),
            ));
        }
        Some(cr.to_vec())
    } else {
        None
    };
    let (u_min, u_max) = p.input_limits(nu)?;
    let anti_windup = match p.text("anti_windup")? {
        "none" => AntiWindup::None,
        _ => AntiWindup::Clamp,
    };
    Ok(Built::new(Pid::new(
        nx,
        nu,
        c.to_vec(),
        c_rate,
        p.per_input("reference", nu, 0.0)?,
        p.per_input("kp", nu, 0.0)?,
        p.per_input("ki", nu, 0.0)?,
        p.per_input("kd", nu, 0.0)?,
        p.per_input("tf", nu, 0.0)?,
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

    /// Exact zero-order-hold discretisation of `y' = -a y + b u` over `h`.
    fn plant_step(y: f64, u: f64, a: f64, b: f64, h: f64) -> f64 {
        let phi = (-a * h).exp();
        phi * y + b * (1.0 - phi) / a * u
    }

    #[test]
    fn pi_on_a_first_order_plant_matches_the_closed_form() {
        // y' = -a y + b u under u = kp e + ki z with z' = e, e = 1 - y: in continuous time
        // y'' + (a + b kp) y' + b ki y = b ki; the discrete loop approaches it as h -> 0.
        let (a, b, kp, ki) = (1.0, 2.0, 1.5, 4.0);
        let pid = Pid::new(
            1,
            1,
            vec![1.0],
            None,
            vec![1.0],
            vec![kp],
            vec![ki],
            vec![0.0],
            vec![0.0],
            vec![0.0],
            vec![f64::NEG_INFINITY],
            vec![f64::INFINITY],
            AntiWindup::Clamp,
        )
        .unwrap();
        let mut inst = pid.instance();
        inst.reset(0, &[0.0]);
        let h = 1e-4;
        let (mut y, mut u) = (0.0, [0.0]);
        // Characteristic roots of s^2 + 4 s + 8: -2 +- 2i; y(0) = 0, y'(0) = b kp.
        let (sig, om) = (2.0, 2.0);
        let mut worst: f64 = 0.0;
        for k in 0..100_000 {
            let t = k as f64 * h;
            inst.control(k, t, &[y], &mut u);
            let exact =
                1.0 - (-sig * t).exp() * ((om * t).cos() + (sig - b * kp) / om * (om * t).sin());
            worst = worst.max((y - exact).abs());
            y = plant_step(y, u[0], a, b, h);
        }
        // The ZOH and the one-step integrator delay cost O(h) (here ~ 3e-4).
        assert!(worst < 1e-3, "{worst}");
        // Integral action: no steady error (10 s, e^{-20} of the transient left).
        assert!((y - 1.0).abs() < 1e-6, "{y}");
    }

    #[test]
    fn windup_is_per_input_and_the_derivative_is_filtered() {
        // Two inputs, the first saturated: its integrator stops, the second's goes on.
        let pid = Pid::new(
            2,
            2,
            vec![1.0, 0.0, 0.0, 1.0],
            None,
            vec![1.0, 1.0],
            vec![0.0, 0.0],
            vec![1.0, 1.0],
            vec![0.0, 0.0],
            vec![0.0, 0.0],
            vec![0.0, 0.0],
            vec![-0.1, -10.0],
            vec![0.1, 10.0],
            AntiWindup::Clamp,
        )
        .unwrap();
        let mut inst = pid.instance();
        inst.reset(0, &[0.0, 0.0]);
        let mut u = [0.0; 2];
        for k in 0..11 {
            inst.control(k, 0.1 * k as f64, &[0.0, 0.0], &mut u);
        }
        assert_eq!(u[0], 0.1);
        assert!((u[1] - 1.0).abs() < 1e-12, "{}", u[1]);
        // Its integral stopped at 0.2 (without anti-windup it would be 1.0): the error
        // reversing brings the input off its limit one update later.
        inst.control(11, 1.1, &[3.0, 0.0], &mut u);
        inst.control(12, 1.2, &[3.0, 0.0], &mut u);
        assert!(u[0].abs() < 1e-12, "{}", u[0]);

        // D on a ramp y = t with tf: d follows 1 - exp(-t/tf) to O(h).
        let tf = 0.05;
        let pid = Pid::new(
            1,
            1,
            vec![1.0],
            None,
            vec![0.0],
            vec![0.0],
            vec![0.0],
            vec![1.0],
            vec![tf],
            vec![0.0],
            vec![f64::NEG_INFINITY],
            vec![f64::INFINITY],
            AntiWindup::None,
        )
        .unwrap();
        let mut inst = pid.instance();
        inst.reset(0, &[0.0]);
        let h = 1e-4;
        for k in 0..2000 {
            let t = k as f64 * h;
            inst.control(k, t, &[t], &mut u);
            let exact = -(1.0 - (-t / tf).exp());
            assert!((u[0] - exact).abs() < 5e-3, "t = {t}: {} vs {exact}", u[0]);
        }
    }
}

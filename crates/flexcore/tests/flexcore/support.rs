//! The one helper module of the integration tests: a counting global allocator, a seeded
//! generator, a batch runner, an LQR design (Riccati by the matrix sign function), a
//! fixed-step RK4, generalized eigenvalues, and finite-difference-free checks of the models.

use flexcore::control::Controller;
use flexcore::integrate::IntegratorKind;
use flexcore::rollout::{run_batch, BatchOutput, RolloutConfig, RolloutStatus};
use flexcore::Mechanism;
use nalgebra::DMatrix;
use num_dual::Dual64;
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::sync::atomic::{AtomicBool, AtomicUsize};

/// Counts allocations per thread, so tests running in parallel do not see each other's.
struct Counting;

thread_local! {
    static ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.with(|c| c.set(c.get() + 1));
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCATIONS.with(|c| c.set(c.get() + 1));
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// Allocations (and reallocations) made so far by the calling thread.
pub fn allocations() -> usize {
    ALLOCATIONS.with(|c| c.get())
}

/// One classical RK4 step of `xdot = f(x, u)` with constant `u`.
pub fn rk4_step<M: Mechanism>(m: &M, data: &mut M::Data<f64>, x: &mut [f64], u: &[f64], h: f64) {
    let n = x.len();
    let mut k = vec![vec![0.0; n]; 4];
    let mut tmp = x.to_vec();
    for stage in 0..4 {
        if stage > 0 {
            let c = if stage == 3 { 1.0 } else { 0.5 };
            for i in 0..n {
                tmp[i] = x[i] + c * h * k[stage - 1][i];
            }
        }
        m.state_derivative(data, &tmp, u, &mut k[stage]).unwrap();
    }
    for i in 0..n {
        x[i] += h / 6.0 * (k[0][i] + 2.0 * k[1][i] + 2.0 * k[2][i] + k[3][i]);
    }
}

/// Ascending generalized eigenvalues `lambda` of `K v = lambda M v` (`M` SPD).
pub fn generalized_eigenvalues(k: &DMatrix<f64>, m: &DMatrix<f64>) -> Vec<f64> {
    let l = m.clone().cholesky().expect("M must be SPD").l();
    let linv = l.clone().try_inverse().unwrap();
    let a = &linv * k * linv.transpose();
    let a = (&a + a.transpose()) * 0.5;
    let mut ev: Vec<f64> = a.symmetric_eigen().eigenvalues.iter().copied().collect();
    ev.sort_by(|a, b| a.partial_cmp(b).unwrap());
    ev
}

/// `dE/dt` along the motion at `(q, qd)` with input `u`, exactly by one forward-mode dual
/// evaluation of the energy in the direction `(qd, qdd)`; returns `(dE/dt, qd^T B u - P_diss)`.
pub fn power_balance<M: Mechanism>(m: &M, q: &[f64], qd: &[f64], u: &[f64]) -> (f64, f64) {
    let nq = m.nq();
    let mut d = m.make_data::<f64>();
    let mut qdd = vec![0.0; nq];
    m.forward_dynamics(&mut d, q, qd, u, &mut qdd).unwrap();
    let mut dd = m.make_data::<Dual64>();
    let qq: Vec<Dual64> = (0..nq).map(|i| Dual64::new(q[i], qd[i])).collect();
    let vv: Vec<Dual64> = (0..nq).map(|i| Dual64::new(qd[i], qdd[i])).collect();
    let de = m.energy(&mut dd, &qq, &vv).total().eps;
    let mut b = DMatrix::zeros(nq, m.nu());
    m.input_matrix(&mut d, q, &mut b);
    let mut input_power = 0.0;
    for i in 0..nq {
        for j in 0..m.nu() {
            input_power += qd[i] * b[(i, j)] * u[j];
        }
    }
    (de, input_power - m.dissipated_power(&mut d, q, qd))
}

/// Largest `|A_ij - A_ji|` relative to the largest entry, and whether Cholesky succeeds.
pub fn symmetric_positive_definite(a: &DMatrix<f64>) -> (f64, bool) {
    let scale = a.iter().fold(0.0_f64, |s, x| s.max(x.abs()));
    let asym = (a - a.transpose())
        .iter()
        .fold(0.0_f64, |s, x| s.max(x.abs()))
        / scale;
    (asym, a.clone().cholesky().is_some())
}

/// `h(q, qd)` rebuilt independently from the energies by Lagrange's equations with exact dual
/// derivatives: `h = Mdot qd - grad_q T + grad_q V + 1/2 grad_qd P_diss`, where
/// `Mdot qd = (d/ds M(q + s qd)) qd` (Christoffel form of the Coriolis terms).
pub fn bias_from_lagrange<M: Mechanism>(m: &M, q: &[f64], qd: &[f64]) -> Vec<f64> {
    let nq = m.nq();
    let mut dd = m.make_data::<Dual64>();
    let re = |v: &[f64]| v.iter().map(|&x| Dual64::from_re(x)).collect::<Vec<_>>();
    // Mdot qd.
    let qq: Vec<Dual64> = (0..nq).map(|i| Dual64::new(q[i], qd[i])).collect();
    let mut md = DMatrix::from_element(nq, nq, Dual64::from_re(0.0));
    m.mass_matrix(&mut dd, &qq, &mut md);
    let mut h: Vec<f64> = (0..nq)
        .map(|r| (0..nq).map(|c| md[(r, c)].eps * qd[c]).sum())
        .collect();
    for j in 0..nq {
        let mut qj = re(q);
        qj[j].eps = 1.0;
        let e = m.energy(&mut dd, &qj, &re(qd));
        h[j] += e.potential.eps - e.kinetic.eps;
        let mut vj = re(qd);
        vj[j].eps = 1.0;
        h[j] += 0.5 * m.dissipated_power(&mut dd, &re(q), &vj).eps;
    }
    h
}

/// Max relative difference `max |a - b| / max(1, max |b|)`.
pub fn rel_diff(a: &[f64], b: &[f64]) -> f64 {
    let scale = b.iter().fold(1.0_f64, |s, x| s.max(x.abs()));
    a.iter()
        .zip(b)
        .fold(0.0_f64, |s, (x, y)| s.max((x - y).abs()))
        / scale
}

/// A tiny deterministic generator (SplitMix64): tests must not depend on an external random
/// source.
pub struct SplitMix(pub u64);

impl SplitMix {
    pub fn new(seed: u64) -> Self {
        Self(seed)
    }
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in [lo, hi).
    pub fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * ((self.next_u64() >> 11) as f64 / (1u64 << 53) as f64)
    }
}

/// Batch results, C-contiguous as the engine writes them.
pub struct Batch {
    pub t: usize,
    pub nx: usize,
    pub nu: usize,
    pub x: Vec<f64>,
    pub u: Vec<f64>,
    pub x_final: Vec<f64>,
    pub status: Vec<RolloutStatus>,
}

impl Batch {
    /// State record `j` of rollout `i`.
    pub fn x_at(&self, i: usize, j: usize) -> &[f64] {
        let s = (i * self.t + j) * self.nx;
        &self.x[s..s + self.nx]
    }
    pub fn u_at(&self, i: usize, j: usize) -> &[f64] {
        let s = (i * self.t + j) * self.nu;
        &self.u[s..s + self.nu]
    }
    pub fn final_state(&self, i: usize) -> &[f64] {
        &self.x_final[i * self.nx..(i + 1) * self.nx]
    }
}

pub fn config(dt: f64, steps: usize, record_every: usize, control_every: usize) -> RolloutConfig {
    let mut cfg = RolloutConfig::new(dt, steps, IntegratorKind::Rk4);
    cfg.record_every = record_every;
    cfg.control_every = control_every;
    cfg
}

/// Runs a batch through the engine (`threads = None`: global pool).
pub fn run<M: Mechanism>(
    model: &M,
    controller: &dyn Controller,
    x0: &[f64],
    cfg: &RolloutConfig,
    threads: Option<usize>,
) -> Batch {
    let nx = model.nx();
    let nu = controller.nu();
    let n = x0.len() / nx;
    let t = cfg.n_records();
    let mut b = Batch {
        t,
        nx,
        nu,
        x: vec![0.0; n * t * nx],
        u: vec![0.0; n * t * nu],
        x_final: vec![0.0; n * nx],
        status: vec![RolloutStatus::OK; n],
    };
    let cancel = AtomicBool::new(false);
    let progress = AtomicUsize::new(0);
    run_batch(
        std::slice::from_ref(model),
        controller,
        x0,
        cfg,
        BatchOutput {
            x: &mut b.x,
            u: &mut b.u,
            x_final: &mut b.x_final,
            status: &mut b.status,
        },
        threads,
        &cancel,
        &progress,
    )
    .expect("batch parameters");
    b
}

/// Stabilizing solution of `A'P + PA - P B R^-1 B' P + Q = 0` by the matrix sign function of
/// the Hamiltonian (Roberts 1971; determinant scaling, Byers 1987). `P` solves
/// `[W12; W22 + I] P = -[W11 + I; W21]` with `W = sign(H)` (least squares).
pub fn care(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
) -> DMatrix<f64> {
    let n = a.nrows();
    let g = b * r.clone().try_inverse().unwrap() * b.transpose();
    let mut z = DMatrix::zeros(2 * n, 2 * n);
    z.view_mut((0, 0), (n, n)).copy_from(a);
    z.view_mut((0, n), (n, n)).copy_from(&(-&g));
    z.view_mut((n, 0), (n, n)).copy_from(&(-q));
    z.view_mut((n, n), (n, n)).copy_from(&(-a.transpose()));
    for _ in 0..100 {
        let inv = z
            .clone()
            .try_inverse()
            .expect("Hamiltonian has eigenvalues on the axis");
        let c = z.determinant().abs().powf(1.0 / (2.0 * n as f64));
        let next = (&z / c + &inv * c) * 0.5;
        let change = (&next - &z).norm() / next.norm();
        z = next;
        if change < 1e-13 {
            break;
        }
    }
    let w11 = z.view((0, 0), (n, n)).into_owned();
    let w12 = z.view((0, n), (n, n)).into_owned();
    let w21 = z.view((n, 0), (n, n)).into_owned();
    let w22 = z.view((n, n), (n, n)).into_owned();
    let eye = DMatrix::<f64>::identity(n, n);
    let mut lhs = DMatrix::zeros(2 * n, n);
    lhs.view_mut((0, 0), (n, n)).copy_from(&w12);
    lhs.view_mut((n, 0), (n, n)).copy_from(&(w22 + &eye));
    let mut rhs = DMatrix::zeros(2 * n, n);
    rhs.view_mut((0, 0), (n, n)).copy_from(&(-(w11 + &eye)));
    rhs.view_mut((n, 0), (n, n)).copy_from(&(-w21));
    let p = lhs.svd(true, true).solve(&rhs, 1e-14).unwrap();
    (&p + p.transpose()) * 0.5
}

/// Residual `|A'P + PA - P B R^-1 B' P + Q|_F / |Q|_F`.
pub fn care_residual(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
    p: &DMatrix<f64>,
) -> f64 {
    let g = b * r.clone().try_inverse().unwrap() * b.transpose();
    (a.transpose() * p + p * a - p * g * p + q).norm() / q.norm()
}

/// LQR gain `K = R^-1 B' P` `(nu, nx)` and the Riccati solution `P`.
pub fn lqr(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
) -> (DMatrix<f64>, DMatrix<f64>) {
    let p = care(a, b, q, r);
    assert!(
        care_residual(a, b, q, r, &p) < 1e-8,
        "CARE did not converge"
    );
    let k = r.clone().try_inverse().unwrap() * b.transpose() * &p;
    (k, p)
}

/// Largest real part of the eigenvalues of a real square matrix.
pub fn max_real_eig(m: &DMatrix<f64>) -> f64 {
    m.complex_eigenvalues()
        .iter()
        .map(|z| z.re)
        .fold(f64::NEG_INFINITY, f64::max)
}

/// Row-major copy of a matrix.
pub fn row_major(m: &DMatrix<f64>) -> Vec<f64> {
    let mut v = Vec::with_capacity(m.len());
    for i in 0..m.nrows() {
        for j in 0..m.ncols() {
            v.push(m[(i, j)]);
        }
    }
    v
}

/// The modal data of a uniform clamped-free beam (m, kg/m, N m^2; `n` modes, damping ratio
/// `zeta`): the links of the chain tests.
pub fn clamped_free_modal(
    l: f64,
    rho: f64,
    ei: f64,
    n: usize,
    zeta: f64,
) -> flexcore::beam::ModalData {
    flexcore::beam::UniformBeam::new(l, rho, ei)
        .unwrap()
        .modal_data(n, flexcore::beam::BoundaryCondition::ClampedFree, zeta)
        .unwrap()
}

/// A random chain state `(q, qd)` of `nq` coordinates: the `n_joints` joint angles in
/// [-3.2, 3.2] rad, the modal coordinates small (tip deflections of a few % of the length),
/// every rate in [-3, 3] per s.
pub fn chain_state(rng: &mut SplitMix, n_joints: usize, nq: usize) -> (Vec<f64>, Vec<f64>) {
    let q = (0..nq)
        .map(|i| {
            if i < n_joints {
                rng.uniform(-3.2, 3.2)
            } else {
                rng.uniform(-0.02, 0.02)
            }
        })
        .collect();
    let qd = (0..nq).map(|_| rng.uniform(-3.0, 3.0)).collect();
    (q, qd)
}

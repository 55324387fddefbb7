"""Batch rollout speed of the flexible models (not a test: timings are never asserted).

Models: the single flexible link of docs/design.md (L = 1 m, rho = 1 kg/m, EI = 10 N m^2, hub
0.1 kg m^2, tip 0.1 kg, clamped-mass modes, 1 % modal damping) with 1, 2, 3, 4, 6 and 8 modes,
a two-link flexible chain (2 modes per link, gravity), and a stiff link (EI = 1000 N m^2,
3 and 6 modes: highest mode ~3e3 and ~9e3 rad/s). Batch N = 1024 from random initial
hub angles, 1 s of simulated time under a PD hub law, final states only (`record_every=0`, so
memory traffic does not enter), all cores.

* `rk4` at a stable step: `dt = min(2 ms, 2.5 / omega_max)` (RK4's limit on the imaginary axis
  is 2.83), `omega_max` the highest frequency of the linearization at rest;
* `rosenbrock` (RODAS3) at the control rate, `dt = 2 ms`, whatever the modes.

Except the two-link chain: there both methods run at 1 ms. At 2 ms its sampled PD under
gravity ends far from the converged motion (largest final state 2.5 with RK4 and 24.7 with
RODAS3 against 0.33 for 64 rollouts; reference RK4 at 0.125 ms), although RK4's limit at rest
allows 7.8 ms: in motion the links' coupling, not the modes at rest, sets the step. At 1 ms
both end within 5e-4 of the reference, the error of the PD's sampling (first order: 2.1e-4 at
0.5 ms), and the row times a converged run.

Prints steps/s (sample intervals of one rollout x N per wall second), the cost ratio of a
RODAS3 step to an RK4 step, the wall time of one simulated second of the whole batch, and a
least-squares fit `cost ~ n_modes^p` for each method: the per-step cost exponent and, for RK4,
the per-simulated-second exponent (which includes the step shrinking with the highest mode,
omega_max ~ n^2). The 2 cores are shared: expect +-30 % between runs.

Then, side by side in one run, the single link with 3 and 8 modes at N = 256 (RK4 at the stable
step above, the same PD law, final states only): flexarm on 1 and 2 threads, a hand-written
scalar C reference of the same work (the same modal matrices, exported from flexarm's
`mass_matrix` and `bias`, the same Schur-complement solve, RK4 and PD law, one rollout after the
other), compiled here with `gcc -O3 -march=native` into a temporary directory, and numpy RK4
vectorised over the batch. The final states of the three are compared (the largest difference
is printed), so the three do the same work; 4 s simulated (`SIDE_BY_SIDE_TIME`), and the fixed
cost of one call (a one-step batch) on 1 and 2 threads. Targets (issue 19, idle machine): 3 modes
>= 3 M steps/s per thread, 8 modes >= 1 M, 2 threads >= 1.8x one.

Usage: python benchmarks/rollout_flexible.py [--repeat R] [--batch N] [--quick]
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np

import flexarm as fa

T_END, DT_CONTROL = 1.0, 0.002
DT_CHAIN = 0.001  # the two-link chain's step (module docs)
SIDE_BY_SIDE_BATCH = 256
# Simulated time of the side-by-side batches: 25-75 ms of work each, so that the fixed cost of
# one `fa.rollout` call (about 0.3 ms: argument checks, the memory query, waking the second
# thread), printed beside them, does not decide the thread scaling.
SIDE_BY_SIDE_TIME = 4.0


def single_link(modes: int, ei: float = 10.0) -> fa.FlexibleLink:
    return fa.FlexibleLink(
        length=1.0, linear_density=1.0, flexural_rigidity=ei, hub_inertia=0.1, tip_mass=0.1,
        modes=modes, damping_ratio=0.01,
    )  # fmt: skip


def two_link_chain() -> fa.PlanarChain:
    return fa.PlanarChain(
        [fa.Link.flexible(1.0, 1.0, 10.0, modes=2, damping_ratio=0.01, joint_inertia=0.1),
         fa.Link.flexible(0.8, 0.8, 6.0, modes=2, damping_ratio=0.01, tip_mass=0.1)],
        gravity=(0.0, -9.81),
    )  # fmt: skip


def pd(model: fa.Model) -> fa.controllers.StateFeedback:
    """Hub PD towards 0.5 rad on every joint: `u = -K (x - x_ref)`."""
    gain = np.zeros((model.nu, model.nx))
    for i in range(model.nu):
        gain[i, i], gain[i, model.nq + i] = 2.0, 0.5
    x_ref = np.zeros(model.nx)
    x_ref[: model.n_joints] = 0.5
    return fa.controllers.StateFeedback(gain, x_ref=x_ref)


def timed(model: fa.Model, integrator: str, dt: float, n: int, repeat: int) -> float:
    """Best wall time (s) of one batch over `T_END`."""
    rng = np.random.default_rng(0)
    x0 = np.zeros((n, model.nx))
    x0[:, 0] = rng.uniform(-0.3, 0.3, n)
    steps = round(T_END / dt)
    ctrl = pd(model)
    best = np.inf
    for _ in range(repeat):
        start = time.perf_counter()
        res = fa.rollout(model, ctrl, x0, dt=dt, steps=steps, integrator=integrator,
                         record_every=0)  # fmt: skip
        best = min(best, time.perf_counter() - start)
        if not res.ok.all():
            raise RuntimeError(f"{integrator} at dt={dt}: {res.summary()}")
    return best


def fit_exponent(x: list[float], y: list[float]) -> float:
    return float(np.polyfit(np.log(x), np.log(y), 1)[0])


# ---------------------------------------------------------------------------------------------
# Side by side: flexarm, scalar C and numpy on the same single-link work.


class LinkConstants:
    """The single link's equations of motion read back from flexarm's `mass_matrix` and `bias`.

    `M(q) = [[J_T + d^T Phi d, m^T], [m, M22]]` and
    `h = [2 thd d^T Phi dd + g (S' s + a^T d c) + b thd + g_x (a^T d s - S' c),
          K d + D dd - thd^2 Phi d + g a s - g_x a c]` (the flexible_link module docs) are
    polynomial in `d`, `dd`, so unit probes give the constants exactly (to rounding). Stored as
    the Schur-complement solve uses them: `M22^-1`, `W = M22^-1 m`, `J_s = J_T - m^T W`.
    """

    def __init__(self, model: fa.FlexibleLink, gravity: tuple[float, float]) -> None:
        n = model.n_modes
        nq = n + 1
        zero = np.zeros(nq)
        m0 = model.mass_matrix(zero)
        j_t, m, m22 = m0[0, 0], m0[1:, 0], m0[1:, 1:]

        def unit(*idx: int) -> np.ndarray:
            q = np.zeros(nq)
            for i in idx:
                q[1 + i] += 1.0
            return q

        m11 = [[model.mass_matrix(unit(i, j))[0, 0] for j in range(n)] for i in range(n)]
        diag = [model.mass_matrix(unit(i))[0, 0] - j_t for i in range(n)]
        self.phi = np.array(
            [[diag[i] if i == j else 0.5 * (m11[i][j] - j_t - diag[i] - diag[j])
              for j in range(n)] for i in range(n)]
        )  # fmt: skip
        self.k = np.array([model.bias(unit(j), zero)[1:] for j in range(n)]).T
        qd = np.zeros(nq)
        self.d = np.empty(n)
        for i in range(n):
            qd[:] = 0.0
            qd[1 + i] = 1.0
            self.d[i] = model.bias(zero, qd)[1 + i]
        qd[:] = 0.0
        qd[0] = 1.0
        self.b = model.bias(zero, qd)[0]
        # Gravity integrals from a copy under unit downward gravity, hub at pi / 2.
        probe = model.replace(gravity=(0.0, -1.0))
        q = zero.copy()
        q[0] = np.pi / 2
        h = probe.bias(q, zero)
        self.sf, self.a = h[0], h[1:]
        self.g, self.gx = -gravity[1], gravity[0]
        self.m22_inv = np.linalg.inv(m22)
        self.m22_inv = 0.5 * (self.m22_inv + self.m22_inv.T)
        self.w = self.m22_inv @ m
        self.js = j_t - m @ self.w
        self.n = n


C_SOURCE = r"""
/* Single flexible link, NM modes, under u = u_ff - K (x - x_ref), RK4: one rollout after the
   other, as a hand-written scalar reference would do it. Constants and initial states are read
   from argv[1]; final states are written to argv[2]; the wall time of the loop goes to stdout. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
#define NQ (NM + 1)
#define NX (2 * NQ)
static double PHI[NM][NM], K[NM][NM], MINV[NM][NM], W[NM], D[NM], A[NM], GAIN[NX], XREF[NX];
static double JS, SF, B, G, GX, DT, UFF;

static void deriv(const double *x, double u, double *xd) {
    const double *de = x + 1, *ded = x + NQ + 1;
    double th = x[0], thd = x[NQ], s = sin(th), c = cos(th), thd2 = thd * thd;
    double quad = 0, cor = 0, ad = 0, r1[NM];
    for (int i = 0; i < NM; i++) {
        double pd = 0, kd = 0;
        for (int j = 0; j < NM; j++) { pd += PHI[i][j] * de[j]; kd += K[i][j] * de[j]; }
        quad += de[i] * pd; cor += pd * ded[i]; ad += A[i] * de[i];
        r1[i] = A[i] * (GX * c - G * s) + thd2 * pd - (kd + D[i] * ded[i]);
    }
    double h0 = 2 * thd * cor + G * (SF * s + ad * c) + B * thd + GX * (ad * s - SF * c);
    double sigma = JS + quad, wr = 0;
    for (int i = 0; i < NM; i++) wr += W[i] * r1[i];
    double thdd = (u - h0 - wr) / sigma;
    for (int i = 0; i < NQ; i++) xd[i] = x[NQ + i];
    xd[NQ] = thdd;
    for (int i = 0; i < NM; i++) {
        double v = 0;
        for (int j = 0; j < NM; j++) v += MINV[i][j] * r1[j];
        xd[NQ + 1 + i] = v - W[i] * thdd;
    }
}

static double rd(FILE *f) { double v; if (fscanf(f, "%lf", &v) != 1) exit(2); return v; }

int main(int argc, char **argv) {
    FILE *f = fopen(argv[1], "r");
    int n = (int)rd(f), steps = (int)rd(f);
    for (int i = 0; i < NM; i++) for (int j = 0; j < NM; j++) PHI[i][j] = rd(f);
    for (int i = 0; i < NM; i++) for (int j = 0; j < NM; j++) K[i][j] = rd(f);
    for (int i = 0; i < NM; i++) for (int j = 0; j < NM; j++) MINV[i][j] = rd(f);
    for (int i = 0; i < NM; i++) W[i] = rd(f);
    for (int i = 0; i < NM; i++) D[i] = rd(f);
    for (int i = 0; i < NM; i++) A[i] = rd(f);
    JS = rd(f); SF = rd(f); B = rd(f); G = rd(f); GX = rd(f); DT = rd(f); UFF = rd(f);
    for (int i = 0; i < NX; i++) GAIN[i] = rd(f);
    for (int i = 0; i < NX; i++) XREF[i] = rd(f);
    double *x0 = malloc(sizeof(double) * n * NX);
    for (int i = 0; i < n * NX; i++) x0[i] = rd(f);
    fclose(f);
    struct timespec t0, t1;
    clock_gettime(CLOCK_MONOTONIC, &t0);
    for (int r = 0; r < n; r++) {
        double *x = x0 + r * NX, k1[NX], k2[NX], k3[NX], k4[NX], y[NX];
        for (int step = 0; step < steps; step++) {
            double u = UFF;
            for (int i = 0; i < NX; i++) u -= GAIN[i] * (x[i] - XREF[i]);
            deriv(x, u, k1);
            for (int i = 0; i < NX; i++) y[i] = x[i] + 0.5 * DT * k1[i];
            deriv(y, u, k2);
            for (int i = 0; i < NX; i++) y[i] = x[i] + 0.5 * DT * k2[i];
            deriv(y, u, k3);
            for (int i = 0; i < NX; i++) y[i] = x[i] + DT * k3[i];
            deriv(y, u, k4);
            for (int i = 0; i < NX; i++)
                x[i] += DT * (k1[i] / 6 + k2[i] / 3 + k3[i] / 3 + k4[i] / 6);
        }
    }
    clock_gettime(CLOCK_MONOTONIC, &t1);
    printf("%.9f\n", (t1.tv_sec - t0.tv_sec) + 1e-9 * (t1.tv_nsec - t0.tv_nsec));
    FILE *o = fopen(argv[2], "w");
    for (int i = 0; i < n * NX; i++) fprintf(o, "%.17g\n", x0[i]);
    fclose(o);
    return 0;
}
"""


def c_reference(
    c: LinkConstants,
    gain: np.ndarray,
    x_ref: np.ndarray,
    x0: np.ndarray,
    dt: float,
    steps: int,
    repeat: int,
    workdir: Path,
) -> tuple[float, np.ndarray] | None:
    """Best wall time (s) and final states of the C reference, or None without gcc."""
    gcc = shutil.which("gcc")
    if gcc is None:
        return None
    src, exe = workdir / "flexible_link.c", workdir / f"flexible_link_{c.n}"
    src.write_text(C_SOURCE)
    subprocess.run(
        [gcc, "-O3", "-march=native", f"-DNM={c.n}", str(src), "-o", str(exe), "-lm"], check=True
    )
    values = [x0.shape[0], steps, *c.phi.ravel(), *c.k.ravel(), *c.m22_inv.ravel(), *c.w, *c.d,
              *c.a, c.js, c.sf, c.b, c.g, c.gx, dt, 0.0, *gain, *x_ref, *x0.ravel()]  # fmt: skip
    data, out = workdir / f"in_{c.n}.txt", workdir / f"out_{c.n}.txt"
    data.write_text("\n".join(repr(float(v)) for v in values))
    best = np.inf
    for _ in range(repeat):
        run = subprocess.run([str(exe), str(data), str(out)], check=True, capture_output=True)
        best = min(best, float(run.stdout))
    return best, np.loadtxt(out).reshape(x0.shape)


def numpy_reference(
    c: LinkConstants,
    gain: np.ndarray,
    x_ref: np.ndarray,
    x0: np.ndarray,
    dt: float,
    steps: int,
) -> tuple[float, np.ndarray]:
    """Wall time (s) and final states of RK4 vectorised over the batch, stages in place."""
    nq = c.n + 1
    phi_t, k_t, minv_t = c.phi.T.copy(), c.k.T.copy(), c.m22_inv.T.copy()
    n = x0.shape[0]
    pd, kd, r1 = np.empty((n, c.n)), np.empty((n, c.n)), np.empty((n, c.n))

    def f(x: np.ndarray, u: np.ndarray, out: np.ndarray) -> np.ndarray:
        th, de, thd, ded = x[:, 0], x[:, 1:nq], x[:, nq], x[:, nq + 1 :]
        s, co = np.sin(th), np.cos(th)
        np.matmul(de, phi_t, out=pd)
        np.matmul(de, k_t, out=kd)
        quad = np.einsum("ij,ij->i", de, pd)
        cor = np.einsum("ij,ij->i", pd, ded)
        ad = de @ c.a
        np.multiply(c.a, (c.gx * co - c.g * s)[:, None], out=r1)
        np.add(r1, (thd * thd)[:, None] * pd, out=r1)
        np.subtract(r1, kd, out=r1)
        np.subtract(r1, c.d * ded, out=r1)
        h0 = 2 * thd * cor + c.g * (c.sf * s + ad * co) + c.b * thd + c.gx * (ad * s - c.sf * co)
        thdd = (u - h0 - r1 @ c.w) / (c.js + quad)
        out[:, :nq] = x[:, nq:]
        out[:, nq] = thdd
        np.matmul(r1, minv_t, out=out[:, nq + 1 :])
        out[:, nq + 1 :] -= c.w * thdd[:, None]
        return out

    x = x0.copy()
    k1, k2, k3, k4, y = (np.empty_like(x) for _ in range(5))
    start = time.perf_counter()
    for _ in range(steps):
        u = -((x - x_ref) @ gain)
        f(x, u, k1)
        np.multiply(k1, 0.5 * dt, out=y)
        y += x
        f(y, u, k2)
        np.multiply(k2, 0.5 * dt, out=y)
        y += x
        f(y, u, k3)
        np.multiply(k3, dt, out=y)
        y += x
        f(y, u, k4)
        k1 /= 6
        k2 /= 3
        k3 /= 3
        k4 /= 6
        k1 += k2
        k1 += k3
        k1 += k4
        k1 *= dt
        x += k1
    return time.perf_counter() - start, x


def flexarm_final(
    model: fa.Model, x0: np.ndarray, dt: float, steps: int, threads: int, repeat: int
) -> tuple[float, np.ndarray]:
    ctrl = pd(model)
    best, res, spent = np.inf, None, 0.0
    fa.rollout(model, ctrl, x0[:8], dt=dt, steps=10, record_every=0, threads=threads)  # pool
    # Best of `repeat` and at least 0.5 s of batches: a batch of 256 takes 10-50 ms, where one
    # preemption by the host moves a single figure by 10 % or more.
    while (repeat := repeat - 1) >= 0 or spent < 0.5:
        start = time.perf_counter()
        res = fa.rollout(model, ctrl, x0, dt=dt, steps=steps, record_every=0, threads=threads)
        took = time.perf_counter() - start
        best, spent = min(best, took), spent + took
    assert res is not None and res.ok.all(), res.summary() if res is not None else ""
    return best, res.x_final


def side_by_side(n: int, repeat: int, sim_time: float) -> None:
    print(
        f"\nside by side: single link, N = {n}, RK4, final states only, best of {repeat} "
        "batches and of 0.5 s"
    )
    header = (
        f"{'modes':>5}{'dt ms':>8}{'flexarm 1 thr':>15}{'flexarm 2 thr':>15}{'2/1':>6}"
        f"{'scalar C':>12}{'numpy':>12}{'fa1/C':>7}{'fa1/np':>8}{'max |dx|':>10}"
    )
    print(header)
    print("-" * len(header))
    with tempfile.TemporaryDirectory() as tmp:
        for modes in (3, 8):
            model = single_link(modes)
            w_max = float(model.natural_frequencies().max())
            dt = min(DT_CONTROL, 2.5 / w_max)
            steps = int(np.ceil(sim_time / dt))
            rng = np.random.default_rng(1)
            x0 = np.zeros((n, model.nx))
            x0[:, 0] = rng.uniform(-0.3, 0.3, n)
            ctrl_gain = np.zeros(model.nx)
            ctrl_gain[0], ctrl_gain[model.nq] = 2.0, 0.5
            x_ref = np.zeros(model.nx)
            x_ref[0] = 0.5
            consts = LinkConstants(model, (0.0, 0.0))
            work = n * steps
            t1, xf1 = flexarm_final(model, x0, dt, steps, 1, repeat)
            t2, xf2 = flexarm_final(model, x0, dt, steps, 2, repeat)
            c_run = c_reference(consts, ctrl_gain, x_ref, x0, dt, steps, repeat, Path(tmp))
            t_np, xf_np = numpy_reference(consts, ctrl_gain, x_ref, x0, dt, steps)
            diffs = [np.abs(xf_np - xf1).max(), np.abs(xf2 - xf1).max()]
            c_sps = "n/a (no gcc)"
            ratio_c = ""
            if c_run is not None:
                diffs.append(np.abs(c_run[1] - xf1).max())
                c_sps = f"{work / c_run[0]:.3g}"
                ratio_c = f"{c_run[0] / t1:.2f}"
            print(f"{modes:>5}{1e3 * dt:>8.3f}{work / t1:>15.3g}{work / t2:>15.3g}{t1 / t2:>6.2f}"
                  f"{c_sps:>12}{work / t_np:>12.3g}{ratio_c:>7}{t_np / t1:>8.1f}"
                  f"{max(diffs):>10.1e}")  # fmt: skip
    print("steps/s = sample intervals of one rollout x N per wall second; max |dx| = largest "
          "difference of the final states from flexarm's 1-thread run")  # fmt: skip
    model = single_link(3)
    x0 = np.zeros((n, model.nx))
    fixed = [1e3 * flexarm_final(model, x0, DT_CONTROL, 1, t, 20)[0] for t in (1, 2)]
    print(f"fixed cost of one call (a one-step batch of {n}, best of 20 and of 0.5 s): "
          f"{fixed[0]:.3f} ms on 1 thread, {fixed[1]:.3f} ms on 2")  # fmt: skip


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--batch", type=int, default=1024)
    ap.add_argument("--quick", action="store_true", help="batch 64, one repeat")
    args = ap.parse_args()
    n, repeat = (64, 1) if args.quick else (args.batch, args.repeat)
    print(f"batch N = {n}, {T_END:g} s simulated, cores = {os.cpu_count()}, best of {repeat}\n")
    # (name, model, modes, largest step s: the control period, 1 ms for the chain, see above)
    cases: list[tuple[str, fa.Model, int, float]] = [
        (f"link, {m} mode{'s' if m > 1 else ''}", single_link(m), m, DT_CONTROL)
        for m in (1, 2, 3, 4, 6, 8)
    ]
    cases.append(("2-link chain, 2+2 modes", two_link_chain(), 4, DT_CHAIN))
    # Stiff links: the highest mode far above the control rate, where RK4's step must shrink.
    cases += [(f"stiff link EI=1e3, {m} modes", single_link(m, 1e3), m, DT_CONTROL) for m in (3, 6)]
    header = (
        f"{'model':<28}{'nx':>4}{'w_max rad/s':>13}{'rk4 dt ms':>11}{'rk4 steps/s':>14}"
        f"{'ros steps/s':>14}{'ros/rk4':>9}{'rk4 s/sim-s':>13}{'ros s/sim-s':>13}"
    )
    print(header)
    print("-" * len(header))
    fit: dict[str, list[float]] = {"modes": [], "rk4_step": [], "ros_step": [], "rk4_sim": []}
    ratios: list[float] = []
    for name, model, modes, dt_max in cases:
        w_max = float(model.natural_frequencies().max())
        dt_rk4 = min(dt_max, 2.5 / w_max)
        dt_rk4 = T_END / np.ceil(T_END / dt_rk4)
        t_rk4 = timed(model, "rk4", dt_rk4, n, repeat)
        t_ros = timed(model, "rosenbrock", dt_max, n, repeat)
        sps_rk4 = n * round(T_END / dt_rk4) / t_rk4
        sps_ros = n * round(T_END / dt_max) / t_ros
        print(
            f"{name:<28}{model.nx:>4}{w_max:>13.0f}{1e3 * dt_rk4:>11.3f}{sps_rk4:>14.3g}"
            f"{sps_ros:>14.3g}{sps_rk4 / sps_ros:>9.1f}{t_rk4 / T_END:>13.4f}"
            f"{t_ros / T_END:>13.4f}"
        )
        ratios.append(sps_rk4 / sps_ros)
        if name.startswith("link"):
            fit["modes"].append(modes)
            fit["rk4_step"].append(1 / sps_rk4)
            fit["ros_step"].append(1 / sps_ros)
            fit["rk4_sim"].append(t_rk4)
    print()
    print("single link, least-squares fit cost ~ n_modes^p over n = 1..8:")
    print(f"  rk4 per step           p = {fit_exponent(fit['modes'], fit['rk4_step']):.2f}")
    print(f"  rosenbrock per step    p = {fit_exponent(fit['modes'], fit['ros_step']):.2f}")
    print(f"  rk4 per simulated s    p = {fit_exponent(fit['modes'], fit['rk4_sim']):.2f}"
          "  (stable dt shrinks as 1/omega_max ~ 1/n^2 once omega_max dt > 2.5)")  # fmt: skip
    print("  rosenbrock per sim. s  = per step (dt fixed at 2 ms)")
    print(
        "break-even: rosenbrock at 2 ms beats rk4 once omega_max > 2.5 x (ros/rk4 step cost) /"
        f" 2 ms, i.e. ~{2.5 * np.median(ratios) / DT_CONTROL:.0f} rad/s at the median ratio"
        f" {np.median(ratios):.1f}"
    )
    side_by_side(
        n if args.quick else SIDE_BY_SIDE_BATCH, repeat, 0.1 if args.quick else SIDE_BY_SIDE_TIME
    )


if __name__ == "__main__":
    main()

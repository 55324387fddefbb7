"""Batch rollout speed, side by side in one run (not a test: timings are never asserted).

The seed Acrobot under `tau = -K (x - x_up)` (LQR, Q = I, R = 1), RK4, dt = 0.002 s, 2500
steps, every step recorded (`x (N, 2501, 4)`, `u (N, 2501, 1)`), for N = 1, 64, 1024, 4096
rollouts. Rows of one run:

- flexarm on 1 thread and on all cores, at the SIMD level it picks at run time
  (`flexarm.build_info()["simd_level"]`), and at each lower level (`FLEXARM_SIMD`, in a
  subprocess) for N = 4096;
- a scalar C reference of the same work (the same closed form, RK4, LQR, every step recorded
  into arrays allocated once), written here into a temporary folder and compiled by
  `gcc -O3 -march=native` (the row is skipped without gcc);
- numpy RK4 vectorised over the batch, in place (preallocated stage buffers and records, `out=`);
- `scipy.integrate.solve_ivp` (RK45, one rollout, scaled to N);
- the records at the largest N from the record cache (the default) and fresh, with small and
  with huge pages (`FLEXARM_RECORD_CACHE_MB=0`, `FLEXARM_HUGEPAGES=1`, in subprocesses, 1 and 2
  threads): steps/s and, per batch, CPU time, its system part and minor page faults
  (docs/performance.md, "Records");
- with `FLEXARM_PORTABLE_PYTHON=/path/to/other/venv/bin/python` (a venv with flexarm installed
  as a wheel built without `-C target-cpu=native`: `pip install .`, docs/performance.md,
  "Measuring"), that build's flexarm rows too, measured in a subprocess.

"Steps" are sample intervals of one rollout (N rollouts x 2500 steps per batch), in million
per second (best of `--repeat`). Targets (issue 19, idle 2-core AVX-512 machine, portable and
native build alike): N = 4096 flexarm per thread >= 2x scalar C, >= 8x numpy; 2 threads >= 1.8x
one. The machine's load average is printed: figures from a loaded machine are not comparable.

Usage: python benchmarks/rollout_acrobot.py [--repeat R] [--quick] [--sizes N ...]
"""

from __future__ import annotations

import argparse
import ctypes
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

# The LQR design (scipy's LAPACK) starts OpenBLAS's thread pool, whose threads spin on the
# cores for a while after each call: on this 2-core machine they took CPU from the timed
# rollouts (3-6 % of a profile's samples). No timed code uses BLAS, so one BLAS thread is fair
# to every implementation. Set before numpy loads OpenBLAS; the subprocesses inherit it.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402
from scipy.integrate import solve_ivp

import flexarm as fa

DT, STEPS = 0.002, 2500

# The seed Acrobot's closed form (point masses 8 kg at 1 m, g = 10; see `numpy_dynamics`) and
# the same zero-order hold and RK4 as flexarm. One rollout at a time: the scalar baseline.
C_SOURCE = r"""
#include <math.h>
static void f(const double *x, double tau, double *d) {
    double s1 = sin(x[0]), s2 = sin(x[1]), c2 = cos(x[1]);
    double s12 = sin(x[0] + x[1]);
    double m11 = 12.0 + 8.0 * c2, m12 = 8.0 + 4.0 * c2, m22 = 8.0;
    double h1 = -4.0 * s2 * x[3] * (2.0 * x[2] + x[3]) + 80.0 * s1 + 80.0 * s12;
    double h2 = 4.0 * s2 * x[2] * x[2] + 80.0 * s12;
    double r1 = -h1, r2 = tau - h2, det = m11 * m22 - m12 * m12;
    d[0] = x[2]; d[1] = x[3];
    d[2] = (m22 * r1 - m12 * r2) / det; d[3] = (m11 * r2 - m12 * r1) / det;
}
void rollout(long n, long steps, double dt, const double *x0, const double *k,
             const double *xup, double *xs, double *us) {
    for (long r = 0; r < n; r++) {
        double x[4], k1[4], k2[4], k3[4], k4[4], s[4];
        for (int i = 0; i < 4; i++) x[i] = x0[4 * r + i];
        double *xr = xs + r * (steps + 1) * 4, *ur = us + r * (steps + 1);
        for (long t = 0;; t++) {
            double tau = 0.0;
            for (int i = 0; i < 4; i++) tau -= k[i] * (x[i] - xup[i]);
            for (int i = 0; i < 4; i++) xr[4 * t + i] = x[i];
            ur[t] = tau;
            if (t == steps) break;
            f(x, tau, k1);
            for (int i = 0; i < 4; i++) s[i] = x[i] + 0.5 * dt * k1[i];
            f(s, tau, k2);
            for (int i = 0; i < 4; i++) s[i] = x[i] + 0.5 * dt * k2[i];
            f(s, tau, k3);
            for (int i = 0; i < 4; i++) s[i] = x[i] + dt * k3[i];
            f(s, tau, k4);
            for (int i = 0; i < 4; i++)
                x[i] += dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        }
    }
}
"""


def numpy_dynamics(x: np.ndarray, tau: np.ndarray) -> np.ndarray:
    """Seed Acrobot xdot for a batch `x (N, 4)`, `tau (N,)` (point masses 8 kg, g = 10)."""
    th1, th2, w1, w2 = x.T
    s1, s2, c2 = np.sin(th1), np.sin(th2), np.cos(th2)
    s12 = np.sin(th1 + th2)
    m11 = 12.0 + 8.0 * c2
    m12 = 8.0 + 4.0 * c2
    m22 = 8.0
    h1 = -4.0 * s2 * w2 * (2.0 * w1 + w2) + 80.0 * s1 + 80.0 * s12
    h2 = 4.0 * s2 * w1 * w1 + 80.0 * s12
    r1, r2 = -h1, tau - h2
    det = m11 * m22 - m12 * m12
    return np.stack([w1, w2, (m22 * r1 - m12 * r2) / det, (m11 * r2 - m12 * r1) / det], axis=1)


class NumpyInPlace:
    """numpy RK4 over the batch with preallocated buffers (`out=` everywhere), the records
    included and touched once before the first run: numpy's best. (flexarm reuses a freed
    batch's record memory, its record cache; so the references write into records whose pages
    are mapped too, and all three do the same work.)"""

    def __init__(self, n: int) -> None:
        self.t = np.empty((12, n))
        self.k = np.empty((4, 4, n))
        self.s = np.empty((4, n))
        self.xs = np.zeros((n, STEPS + 1, 4))
        self.us = np.zeros((n, STEPS + 1, 1))
        self.xs.fill(0.0)
        self.us.fill(0.0)

    def f(self, x: np.ndarray, tau: np.ndarray, d: np.ndarray) -> None:
        s1, s2, c2, s12, m11, m12, h1, h2, det, a, b, c = self.t
        np.sin(x[0], out=s1)
        np.sin(x[1], out=s2)
        np.cos(x[1], out=c2)
        np.add(x[0], x[1], out=s12)
        np.sin(s12, out=s12)
        np.multiply(c2, 8.0, out=m11)
        np.add(m11, 12.0, out=m11)
        np.multiply(c2, 4.0, out=m12)
        np.add(m12, 8.0, out=m12)
        # h1 = -4 s2 w2 (2 w1 + w2) + 80 s1 + 80 s12
        np.multiply(x[2], 2.0, out=a)
        np.add(a, x[3], out=a)
        np.multiply(a, x[3], out=a)
        np.multiply(a, s2, out=a)
        np.multiply(a, -4.0, out=h1)
        np.add(s1, s12, out=b)
        np.multiply(b, 80.0, out=b)
        np.add(h1, b, out=h1)
        # h2 = 4 s2 w1^2 + 80 s12
        np.multiply(x[2], x[2], out=a)
        np.multiply(a, s2, out=a)
        np.multiply(a, 4.0, out=h2)
        np.multiply(s12, 80.0, out=b)
        np.add(h2, b, out=h2)
        # det = 8 m11 - m12^2; r1 = -h1, r2 = tau - h2
        np.multiply(m12, m12, out=a)
        np.multiply(m11, 8.0, out=det)
        np.subtract(det, a, out=det)
        np.subtract(tau, h2, out=c)  # r2
        np.copyto(d[0], x[2])
        np.copyto(d[1], x[3])
        np.multiply(h1, -8.0, out=a)
        np.multiply(m12, c, out=b)
        np.subtract(a, b, out=a)
        np.divide(a, det, out=d[2])
        np.multiply(m11, c, out=a)
        np.multiply(m12, h1, out=b)
        np.add(a, b, out=a)
        np.divide(a, det, out=d[3])

    def rollout(self, x0: np.ndarray, gain: np.ndarray, x_up: np.ndarray):
        n = x0.shape[0]
        xs, us = self.xs, self.us
        # A copy: for N = 1, `ascontiguousarray(x0.T)` would be a view and the loop would
        # overwrite the caller's `x0`.
        x = np.array(x0.T, order="C")
        tau = np.empty(n)
        e = np.empty((4, n))
        k1, k2, k3, k4 = self.k
        s = self.s
        dx = x_up[:, None]
        for t in range(STEPS + 1):
            np.subtract(x, dx, out=e)
            np.dot(-gain[0], e, out=tau)
            xs[:, t] = x.T
            us[:, t, 0] = tau
            if t == STEPS:
                break
            self.f(x, tau, k1)
            np.multiply(k1, 0.5 * DT, out=s)
            np.add(s, x, out=s)
            self.f(s, tau, k2)
            np.multiply(k2, 0.5 * DT, out=s)
            np.add(s, x, out=s)
            self.f(s, tau, k3)
            np.multiply(k3, DT, out=s)
            np.add(s, x, out=s)
            self.f(s, tau, k4)
            np.add(k2, k3, out=s)
            np.multiply(s, 2.0, out=s)
            np.add(s, k1, out=s)
            np.add(s, k4, out=s)
            np.multiply(s, DT / 6.0, out=s)
            np.add(x, s, out=x)
        return xs, us


def build_c(tmp: Path):
    """The C reference as a ctypes function, or None without gcc."""
    gcc = shutil.which("gcc")
    if gcc is None:
        return None
    src, lib = tmp / "acrobot_ref.c", tmp / "acrobot_ref.so"
    src.write_text(C_SOURCE)
    cmd = [gcc, "-O3", "-march=native", "-shared", "-fPIC", str(src), "-o", str(lib), "-lm"]
    subprocess.run(cmd, check=True)
    fn = ctypes.CDLL(str(lib)).rollout
    ptr = np.ctypeslib.ndpointer(np.float64, flags="C_CONTIGUOUS")
    fn.argtypes = [ctypes.c_long, ctypes.c_long, ctypes.c_double, ptr, ptr, ptr, ptr, ptr]
    fn.restype = None

    records: dict[int, tuple[np.ndarray, np.ndarray]] = {}

    def run(x0: np.ndarray, gain: np.ndarray, x_up: np.ndarray):
        n = x0.shape[0]
        if n not in records:  # allocated and touched once, as numpy's (see NumpyInPlace)
            records[n] = (np.ones((n, STEPS + 1, 4)), np.ones((n, STEPS + 1, 1)))
        xs, us = records[n]
        fn(n, STEPS, DT, np.ascontiguousarray(x0), np.ascontiguousarray(gain[0]), x_up, xs, us)
        return xs, us

    return run


def scipy_rollout(x0: np.ndarray, gain: np.ndarray, x_up: np.ndarray) -> np.ndarray:
    def f(_t: float, x: np.ndarray) -> np.ndarray:
        tau = -(x - x_up) @ gain[0]
        return numpy_dynamics(x[None, :], np.array([tau]))[0]

    t_eval = np.arange(STEPS + 1) * DT
    sol = solve_ivp(f, (0.0, STEPS * DT), x0, method="RK45", t_eval=t_eval, rtol=1e-8, atol=1e-10)
    return sol.y.T


def best_time(fn, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return min(times)


def problem():
    model = fa.Acrobot.seed()
    x_up = np.asarray(model.upright(), dtype=float)
    gain = np.asarray(fa.lqr(model, x_up, Q=np.eye(4), R=np.eye(1)))
    ctrl = fa.controllers.StateFeedback(gain, x_ref=x_up)
    return model, ctrl, gain, x_up


def initial_states(n: int, x_up: np.ndarray) -> np.ndarray:
    rng = np.random.default_rng(n)
    return x_up + np.hstack([rng.uniform(-0.05, 0.05, (n, 2)), rng.uniform(-0.1, 0.1, (n, 2))])


def flexarm_rates(n: int, repeat: int) -> dict[str, float]:
    """Million steps/s of flexarm at N on 1 thread and on all cores (this process's build)."""
    model, ctrl, _, x_up = problem()
    x0 = initial_states(n, x_up)
    work = n * STEPS / 1e6
    one = best_time(lambda: fa.rollout(model, ctrl, x0, dt=DT, steps=STEPS, threads=1), repeat)
    every = best_time(lambda: fa.rollout(model, ctrl, x0, dt=DT, steps=STEPS), repeat)
    info = fa.build_info()
    return {"one": work / one, "all": work / every, "level": info["simd_level"]}


def measure(n: int, c_ref, repeat: int) -> dict[str, float]:
    """Million steps/s of every implementation at batch size `n` (in this process)."""
    model, ctrl, gain, x_up = problem()
    x0 = initial_states(n, x_up)
    work = n * STEPS / 1e6
    one = best_time(lambda: fa.rollout(model, ctrl, x0, dt=DT, steps=STEPS, threads=1), repeat)
    every = best_time(lambda: fa.rollout(model, ctrl, x0, dt=DT, steps=STEPS), repeat)
    c = best_time(lambda: c_ref(x0, gain, x_up), repeat) if c_ref else float("nan")
    nb = NumpyInPlace(n)
    t_np = best_time(lambda: nb.rollout(x0, gain, x_up), repeat)
    # scipy integrates one rollout at a time: time one and scale (its cost is linear in N).
    t_sp = best_time(lambda: scipy_rollout(x0[0], gain, x_up), 1) * n
    return {
        "one": work / one,
        "all": work / every,
        "c": work / c,
        "numpy": work / t_np,
        "scipy": work / t_sp,
    }


def record_costs(n: int, threads: int, repeat: int) -> dict[str, float]:
    """One build's batch at N on `threads` threads, every step recorded: million steps/s (best
    of `repeat`) and, per batch (mean), process CPU time, its system part (s) and minor page
    faults (`getrusage`: the records' first touch is most of the system time). Each batch is
    freed before the next, as a loop of batches does (the record cache then serves the next)."""
    import resource

    model, ctrl, _, x_up = problem()
    x0 = initial_states(n, x_up)
    fa.rollout(model, ctrl, x0, dt=DT, steps=STEPS, threads=threads)  # pools, code pages
    best, cpu, sys_time, faults = float("inf"), 0.0, 0.0, 0
    for _ in range(repeat):
        r0, t0 = resource.getrusage(resource.RUSAGE_SELF), time.perf_counter()
        res = fa.rollout(model, ctrl, x0, dt=DT, steps=STEPS, threads=threads)
        t1, r1 = time.perf_counter(), resource.getrusage(resource.RUSAGE_SELF)
        del res
        best = min(best, t1 - t0)
        cpu += r1.ru_utime + r1.ru_stime - r0.ru_utime - r0.ru_stime
        sys_time += r1.ru_stime - r0.ru_stime
        faults += r1.ru_minflt - r0.ru_minflt
    return {
        "rate": n * STEPS / best / 1e6,
        "cpu": cpu / repeat,
        "sys": sys_time / repeat,
        "faults": faults / repeat,
    }


def in_subprocess(
    python: str, n: int, repeat: int, env_extra: dict[str, str], call: str = "flexarm_rates"
):
    """`flexarm_rates(n, repeat)` (or `call`, a call's text) in another interpreter (another
    build, a capped SIMD level, the records' huge pages switched off)."""
    here = str(Path(__file__).parent)
    if call == "flexarm_rates":
        call = f"flexarm_rates({n}, {repeat})"
    code = (
        f"import json, sys; sys.path.insert(0, {here!r}); import rollout_acrobot as b; "
        f"print(json.dumps(b.{call}))"
    )
    env = {**os.environ, **env_extra}
    out = subprocess.run([python, "-c", code], env=env, capture_output=True, text=True)
    if out.returncode != 0:
        print(f"  (subprocess failed: {out.stderr.strip().splitlines()[-1:]})")
        return None
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--quick", action="store_true", help="N = 1, 64, 1024 only")
    parser.add_argument("--sizes", type=int, nargs="*", help="batch sizes (default 1 64 1024 4096)")
    args = parser.parse_args()

    model, ctrl, gain, x_up = problem()
    sizes = args.sizes or ([1, 64, 1024] if args.quick else [1, 64, 1024, 4096])
    info = fa.build_info()
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(
        f"cores: {os.cpu_count()}, load average {load:.2f}; RK4, dt = {DT}, {STEPS} steps, "
        f"every step recorded; flexarm SIMD level {info['simd_level']} for the arm "
        f"({info['simd_lanes']} lanes; CPU best {info['simd_detected']}), compiled with "
        f"{'+'.join(info['cpu_features']) or 'baseline x86-64'}"
    )
    with tempfile.TemporaryDirectory() as tmp:
        c_ref = build_c(Path(tmp))
        header = (
            f"{'N':>6} {'flexarm 1 thr':>14} {'flexarm all':>12} {'C scalar':>10} "
            f"{'numpy':>9} {'scipy':>9} {'1thr/C':>7} {'all/numpy':>9} {'all/1thr':>8}"
        )
        print(header)
        rows = {}
        for n in sizes:
            row = rows[n] = measure(n, c_ref, args.repeat)
            print(
                f"{n:>6} {row['one']:>12.2f} M {row['all']:>10.2f} M {row['c']:>8.2f} M "
                f"{row['numpy']:>7.3f} M {row['scipy']:>7.4f} M {row['one'] / row['c']:>7.2f} "
                f"{row['all'] / row['numpy']:>9.1f} {row['all'] / row['one']:>8.2f}"
            )
        big = max(rows)
        r = rows[big]
        # The best numpy: numpy is single-threaded, so flexarm per thread is compared with it.
        checks = [
            (f"N = {big}: flexarm 1 thread / scalar C >= 2", r["one"] / r["c"], 2.0),
            (f"N = {big}: flexarm 1 thread / numpy >= 8", r["one"] / r["numpy"], 8.0),
            (f"N = {big}: 2 threads / 1 thread >= 1.8", r["all"] / r["one"], 1.8),
        ]
        print("targets:")
        for label, value, target in checks:
            print(f"  {label:<46} {value:8.2f}  {'met' if value >= target else 'NOT met'}")

        print(f"flexarm at each SIMD level (N = {big}, FLEXARM_SIMD in a subprocess), M steps/s:")
        levels = ["baseline", "avx2", "avx512"]
        top = levels.index(info["simd_detected"]) if info["simd_detected"] in levels else 0
        builds = [("this build", sys.executable)]
        portable = os.environ.get("FLEXARM_PORTABLE_PYTHON")
        if portable:
            builds.append(("portable build", portable))
        for name, python in builds:
            for level in levels[: top + 1]:
                got = in_subprocess(python, big, args.repeat, {"FLEXARM_SIMD": level})
                if got is not None:
                    print(
                        f"  {name:<15} {got['level']:<9} 1 thread {got['one']:7.2f}  "
                        f"all {got['all']:7.2f}  1 thread / C {got['one'] / r['c']:5.2f}"
                    )

        # Side by side in subprocesses: the records' memory from the record cache (the default:
        # a batch reuses the pages the previous one freed), fresh with small pages (no cache,
        # every page faulted in) and fresh with huge pages.
        print(
            f"records (N = {big}, x and u: {big * (STEPS + 1) * 5 * 8 / 2**20:.0f} MiB), "
            "per batch after a first one:"
        )
        variants = [
            ("record cache (default)", {}),
            ("fresh, small pages", {"FLEXARM_RECORD_CACHE_MB": "0", "FLEXARM_HUGEPAGES": "0"}),
            ("fresh, huge pages", {"FLEXARM_RECORD_CACHE_MB": "0", "FLEXARM_HUGEPAGES": "1"}),
        ]
        for threads in (1, 2):
            for name, env in variants:
                call = f"record_costs({big}, {threads}, {args.repeat})"
                got = in_subprocess(sys.executable, big, args.repeat, env, call)
                if got is not None:
                    print(
                        f"  {threads} thr, {name:<23}: {got['rate']:7.2f} M steps/s  CPU "
                        f"{got['cpu']:.3f} s (system {got['sys']:.3f})  "
                        f"faults {got['faults']:8.0f}"
                    )

        # Agreement, so the comparison is of equal work: flexarm against C and numpy.
        x0 = x_up + np.array([[0.05, -0.05, 0.0, 0.1]])
        ours = fa.rollout(model, ctrl, x0, dt=DT, steps=STEPS).x[0]
        ref, _ = NumpyInPlace(1).rollout(x0, gain, x_up)
        line = f"max |flexarm - numpy RK4| over the trajectory: {np.abs(ours - ref[0]).max():.2e}"
        if c_ref:
            cx, _ = c_ref(x0, gain, x_up)
            line += f", |flexarm - C|: {np.abs(ours - cx[0]).max():.2e}"
        print(line)


if __name__ == "__main__":
    main()

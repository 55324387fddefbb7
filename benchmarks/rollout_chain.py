"""Batch rollout speed of the planar chain and the flexible-joint arm (not a test: timings are
never asserted), side by side in one run.

Models: the two-link flexible chain of `benchmarks/rollout_flexible.py` (L = 1 and 0.8 m,
rho = 1 and 0.8 kg/m, EI = 10 and 6 N m^2, 2 clamped-mass modes per link, 1 % modal damping,
shoulder inertia 0.1 kg m^2, payload 0.1 kg, in the horizontal plane: under gravity this weak
PD lets the arm flail chaotically, and final states could not be compared) and a two-link
flexible-joint arm (rigid links 1 kg x 0.8 m and 0.6 kg x 0.6 m, motors 0.3 and 0.1 kg m^2
through springs of 80 and 40 N m/rad, gravity). Batch N = 256 from random joint angles, RK4
at dt = 0.5 ms (the chain's linearization at rest allows 7 ms, but in motion its second link's
modes blow up RK4 at 2 ms), 0.5 s simulated, a joint PD towards 0.5 rad
(`u = -K (x - x_ref)`), final states only (`record_every=0`, so memory traffic does not enter).

Side by side: flexarm's scalar engine on 1 thread (one rollout after the other:
`FLEXARM_LANES=off`), flexarm's lane path (`W` rollouts at a time in SIMD
lanes) on 1 and 2 threads with the lane/scalar ratio (the two give the same bits: checked and
printed), and a numpy RK4 vectorised over the batch that
assembles `M` and `h` from the same modal data (`Model.modal_parts`) by the Kane-form
formulas of the planar chain's module docs, written independently here, and solves with
`numpy.linalg.solve`. The final states are compared (the largest difference is printed), so
the two do the same work. The 2 cores are shared: state the load (`uptime`) with the figures.

Usage: python benchmarks/rollout_chain.py [--repeat R] [--batch N] [--quick]
"""

from __future__ import annotations

import argparse
import os
import time
from dataclasses import dataclass

import numpy as np

import flexarm as fa

T_END, DT = 0.5, 5e-4
GRAVITY = (0.0, -9.81)


def flexible_chain() -> fa.PlanarChain:
    return fa.PlanarChain(
        [fa.Link.flexible(1.0, 1.0, 10.0, modes=2, damping_ratio=0.01, joint_inertia=0.1),
         fa.Link.flexible(0.8, 0.8, 6.0, modes=2, damping_ratio=0.01, tip_mass=0.1)],
        gravity=(0.0, 0.0),
    )  # fmt: skip


RIGID = [(1.0, 0.8, 0.4, 0.05), (0.6, 0.6, 0.3, 0.02)]  # mass kg, length m, com m, I_c kg m^2
JOINTS = [(0.3, 80.0), (0.1, 40.0)]  # motor inertia kg m^2, stiffness N m/rad


def flexible_joint_arm() -> fa.FlexibleJointArm:
    return fa.FlexibleJointArm(
        [fa.Link.rigid(m, length, com=c, inertia=i) for m, length, c, i in RIGID],
        [fa.ElasticJoint(j, k) for j, k in JOINTS],
        gravity=GRAVITY,
    )


def pd(model: fa.Model, offset: int) -> tuple[np.ndarray, np.ndarray]:
    """Gain `(nu, nx)` and reference `(nx,)` of a PD towards 0.5 rad on the coordinates
    `offset .. offset + nu` (the chain's joints; the arm's motors, whose links follow)."""
    gain = np.zeros((model.nu, model.nx))
    for i in range(model.nu):
        gain[i, offset + i], gain[i, model.nq + offset + i] = 2.0, 0.5
    x_ref = np.zeros(model.nx)
    x_ref[: offset + model.nu] = 0.5
    return gain, x_ref


# ---------------------------------------------------------------------------------------------
# The numpy reference: the planar chain's equations, vectorised over the batch.


@dataclass
class Body:
    """One link's constants (units of the planar chain's module docs)."""

    length: float
    mass: float
    first_moment: float
    inertia: float  # about the joint, plus the joint's rotary inertia
    a: np.ndarray  # (n,) int rho phi
    c: np.ndarray  # (n,) int rho x phi
    mb: np.ndarray  # (n, n) modal mass
    k: np.ndarray  # (n, n) modal stiffness
    d: np.ndarray  # (n,) modal damping
    tip: np.ndarray  # (n,) phi(L)
    slope: np.ndarray  # (n,) phi'(L)
    tip_mass: float
    tip_inertia: float
    offset: int = 0

    @property
    def n(self) -> int:
        return len(self.a)


def flexible_body(parts: dict, joint_inertia: float, tip_mass: float) -> Body:
    k = np.asarray(parts["modal_stiffness"])
    mb = np.asarray(parts["modal_mass"])
    tip = np.asarray(parts["tip_deflection"])
    loaded = mb + tip_mass * np.outer(tip, tip)
    d = 2.0 * np.asarray(parts["damping_ratio"]) * np.sqrt(np.diag(k) * np.diag(loaded))
    return Body(parts["length"], parts["mass"], parts["first_moment"],
                parts["inertia"] + joint_inertia, np.asarray(parts["modal_integral"]),
                np.asarray(parts["modal_first_moment"]), mb, k, d, tip,
                np.asarray(parts["tip_slope"]), tip_mass, 0.0)  # fmt: skip


def rigid_body(mass: float, length: float, com: float, inertia: float) -> Body:
    empty = np.zeros(0)
    return Body(length, mass, mass * com, inertia + mass * com * com, empty, empty,
                np.zeros((0, 0)), np.zeros((0, 0)), empty, empty, empty, 0.0, 0.0)  # fmt: skip


class NumpyChain:
    """`M(q)`, `h(q, qdot)` of a planar chain for a batch `q, qd (N, nq)`."""

    def __init__(self, bodies: list[Body], gravity: tuple[float, float]) -> None:
        self.bodies, self.gravity = bodies, np.asarray(gravity)
        n_links = len(bodies)
        offset = n_links
        for b in bodies:
            b.offset = offset
            offset += b.n
        self.nq = offset
        self.jphi = np.zeros((n_links, self.nq))
        for i in range(n_links):
            if i > 0:
                prev = bodies[i - 1]
                self.jphi[i] = self.jphi[i - 1]
                self.jphi[i, prev.offset : prev.offset + prev.n] += prev.slope
            self.jphi[i, i] = 1.0

    def mass_and_bias(self, q: np.ndarray, qd: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        n_batch, nq = q.shape[0], self.nq
        m = np.zeros((n_batch, nq, nq))
        h = np.zeros((n_batch, nq))
        jp = np.zeros((n_batch, 2, nq))
        acc = np.broadcast_to(-self.gravity, (n_batch, 2)).copy()
        for i, b in enumerate(self.bodies):
            f, sl = self.jphi[i], slice(b.offset, b.offset + b.n)
            phi, phid = q @ f, qd @ f
            s, c = np.sin(phi), np.cos(phi)
            e1, e2 = np.stack([s, -c], 1), np.stack([c, s], 1)
            delta, deltad = q[:, sl], qd[:, sl]
            ad, add, wt, wdt = delta @ b.a, deltad @ b.a, delta @ b.tip, deltad @ b.tip
            mbd = delta @ b.mb
            dmbd, dmbdd = np.einsum("nk,nk->n", delta, mbd), np.einsum("nk,nk->n", mbd, deltad)
            g = -ad[:, None] * e1 + b.first_moment * e2
            gj = np.einsum("nd,ndq->nq", g, jp)
            e2j = np.einsum("nd,ndq->nq", e2, jp)
            m += b.mass * np.einsum("ndr,ndc->nrc", jp, jp)
            m += gj[:, :, None] * f + f[:, None] * gj[:, None, :]
            m += (b.inertia + dmbd)[:, None, None] * np.outer(f, f)
            v = e2j[:, :, None] * b.a + np.outer(f, b.c)  # (N, nq, n): rows r, columns modes
            m[:, :, sl] += v
            m[:, sl, :] += v.transpose(0, 2, 1)
            m[:, sl, sl] += b.mb
            ph2 = phid * phid
            force = (b.mass * acc - ph2[:, None] * (b.first_moment * e1 + ad[:, None] * e2)
                     - 2 * (phid * add)[:, None] * e1)  # fmt: skip
            e1a, e2a = np.einsum("nd,nd->n", e1, acc), np.einsum("nd,nd->n", e2, acc)
            torque = -ad * e1a + b.first_moment * e2a + 2 * phid * dmbdd
            h += np.einsum("ndq,nd->nq", jp, force) + torque[:, None] * f
            h[:, sl] += (np.outer(e2a, b.a) - ph2[:, None] * mbd + delta @ b.k.T
                         + b.d * deltad)  # fmt: skip
            acc = acc - ph2[:, None] * (b.length * e1 + wt[:, None] * e2)
            acc -= 2 * (phid * wdt)[:, None] * e1
            lever = -wt[:, None] * e1 + b.length * e2
            jp = jp + lever[:, :, None] * f
            jp[:, :, sl] += e2[:, :, None] * b.tip
            if b.tip_mass or b.tip_inertia:
                row = f.copy()
                row[sl] += b.slope
                m += b.tip_mass * np.einsum("ndr,ndc->nrc", jp, jp)
                m += b.tip_inertia * np.outer(row, row)
                h += b.tip_mass * np.einsum("ndq,nd->nq", jp, acc)
        return m, h


def numpy_rk4(deriv, x0: np.ndarray, gain: np.ndarray, x_ref: np.ndarray, dt: float,
              steps: int) -> tuple[float, np.ndarray]:  # fmt: skip
    """Wall time (s) and final states of RK4 over the batch, the input held over each step."""
    x = x0.copy()
    start = time.perf_counter()
    for _ in range(steps):
        u = -((x - x_ref) @ gain.T)
        k1 = deriv(x, u)
        k2 = deriv(x + 0.5 * dt * k1, u)
        k3 = deriv(x + 0.5 * dt * k2, u)
        k4 = deriv(x + dt * k3, u)
        x += dt * (k1 / 6 + k2 / 3 + k3 / 3 + k4 / 6)
    return time.perf_counter() - start, x


def chain_deriv(ref: NumpyChain, inputs: np.ndarray):
    nq = ref.nq

    def deriv(x: np.ndarray, u: np.ndarray) -> np.ndarray:
        q, qd = x[:, :nq], x[:, nq:]
        m, h = ref.mass_and_bias(q, qd)
        rhs = -h
        rhs[:, inputs] += u
        return np.concatenate([qd, np.linalg.solve(m, rhs[:, :, None])[:, :, 0]], 1)

    return deriv


def joint_arm_deriv(ref: NumpyChain):
    n = ref.nq
    j = np.array([v[0] for v in JOINTS])
    k = np.array([v[1] for v in JOINTS])

    def deriv(x: np.ndarray, u: np.ndarray) -> np.ndarray:
        q1, q2, q1d, q2d = x[:, :n], x[:, n : 2 * n], x[:, 2 * n : 3 * n], x[:, 3 * n :]
        m, h = ref.mass_and_bias(q1, q1d)
        tau = k * (q1 - q2)
        q1dd = np.linalg.solve(m, (-h - tau)[:, :, None])[:, :, 0]
        return np.concatenate([q1d, q2d, q1dd, (u + tau) / j], 1)

    return deriv


# ---------------------------------------------------------------------------------------------


def flexarm_final(
    model: fa.Model,
    gain: np.ndarray,
    x_ref: np.ndarray,
    x0: np.ndarray,
    dt: float,
    steps: int,
    threads: int,
    repeat: int,
    scalar: bool = False,
) -> tuple[float, np.ndarray]:
    """Best wall time (s) and final states `(N, nx)`; `scalar`: through the scalar engine."""
    ctrl = fa.controllers.StateFeedback(gain, x_ref=x_ref)
    best, res = np.inf, None
    os.environ["FLEXARM_LANES"] = "off" if scalar else "on"
    for _ in range(repeat):
        start = time.perf_counter()
        res = fa.rollout(model, ctrl, x0, dt=dt, steps=steps, record_every=0, threads=threads)
        best = min(best, time.perf_counter() - start)
    os.environ.pop("FLEXARM_LANES")
    assert res is not None and res.ok.all(), res.summary() if res is not None else ""
    return best, res.x_final


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--batch", type=int, default=256)
    ap.add_argument("--quick", action="store_true", help="batch 32, 0.1 s, one repeat")
    args = ap.parse_args()
    n, repeat, sim = (32, 1, 0.1) if args.quick else (args.batch, args.repeat, T_END)
    print(f"batch N = {n}, {sim:g} s simulated, RK4, final states only, cores = "
          f"{os.cpu_count()}, best of {repeat}, load {os.getloadavg()[0]:.1f}\n")  # fmt: skip
    chain = flexible_chain()
    chain_ref = NumpyChain(
        [flexible_body(chain.modal_parts(0), 0.1, 0.0),
         flexible_body(chain.modal_parts(1), 0.0, 0.1)], (0.0, 0.0),
    )  # fmt: skip
    arm = flexible_joint_arm()
    arm_ref = NumpyChain([rigid_body(*p) for p in RIGID], GRAVITY)
    cases = [
        ("2-link flexible chain, 2+2 modes", chain, chain.n_joints,
         chain_deriv(chain_ref, np.arange(chain.nu))),
        ("2-link flexible-joint arm", arm, arm.nu, joint_arm_deriv(arm_ref)),
    ]  # fmt: skip
    header = (f"{'model':<34}{'nx':>4}{'dt ms':>8}{'scalar 1 thr':>14}{'lanes 1 thr':>13}"
              f"{'lanes/scalar':>14}{'lanes 2 thr':>13}{'2/1':>6}{'numpy':>12}{'fa1/np':>8}"
              f"{'max |dx|':>10}{'same bits':>11}")  # fmt: skip
    print(header)
    print("-" * len(header))
    for name, model, joints, deriv in cases:
        dt = DT
        steps = int(np.ceil(sim / dt))
        rng = np.random.default_rng(1)
        x0 = np.zeros((n, model.nx))
        x0[:, :joints] = rng.uniform(-0.3, 0.3, (n, joints))
        if model is arm:
            x0[:, joints : 2 * joints] = x0[:, :joints]
        gain, x_ref = pd(model, 0 if model is chain else joints)
        ts, xfs = flexarm_final(model, gain, x_ref, x0, dt, steps, 1, repeat, scalar=True)
        t1, xf1 = flexarm_final(model, gain, x_ref, x0, dt, steps, 1, repeat)
        t2, xf2 = flexarm_final(model, gain, x_ref, x0, dt, steps, 2, repeat)
        t_np, xf_np = numpy_rk4(deriv, x0, gain, x_ref, dt, steps)
        diff = max(np.abs(xf_np - xf1).max(), np.abs(xf2 - xf1).max())
        same = "yes" if np.array_equal(xfs, xf1) and np.array_equal(xf2, xf1) else "NO"
        work = n * steps
        print(f"{name:<34}{model.nx:>4}{1e3 * dt:>8.3f}{work / ts:>14.3g}{work / t1:>13.3g}"
              f"{ts / t1:>14.2f}{work / t2:>13.3g}{t1 / t2:>6.2f}{work / t_np:>12.3g}"
              f"{t_np / t1:>8.1f}{diff:>10.1e}{same:>11}")  # fmt: skip
    print("steps/s = sample intervals of one rollout x N per wall second; max |dx| = largest "
          "difference of the final states from flexarm's 1-thread lane run; same bits: the "
          "scalar engine and the lanes on 1 and 2 threads give identical final states")  # fmt: skip


if __name__ == "__main__":
    main()

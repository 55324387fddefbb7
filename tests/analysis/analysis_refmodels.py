"""Independent pure-numpy reference models implementing the analysis model protocol.

* :class:`SeedAcrobot` -- the seed text's Acrobot (point masses m1 = m2 = 8 kg at the link ends,
  l1 = 0.5 m, l2 = 1 m, g = 10 m/s^2), angles from hanging down (docs/design.md convention), so the
  seed's example equilibrium is the upright ``theta = (pi, 0)``.
* :class:`LumpedBeam` -- a linear fake flexible link: a pinned (hub-actuated) beam of length L
  lumped into ``n_seg`` rigid segments with point masses at their ends joined by torsional
  springs, linearized about the straight configuration (so M, K are constant).  It has one
  rigid-body mode and ``n_seg - 1`` flexible modes.

Jacobians are by complex step (``Im f(x + i h e_k) / h`` with h = 1e-30: exact to rounding,
no subtractive cancellation), an independent route from the dual numbers of the Rust models.
"""

from __future__ import annotations

import numpy as np

_CS = 1e-30  # complex-step size; any h << sqrt(eps) gives full double precision


class _ComplexStepModel:
    """Shared protocol plumbing: forward dynamics and complex-step Jacobians."""

    def forward_dynamics(self, x, u):
        x = np.asarray(x)
        q, qd = x[: self.nq], x[self.nq :]
        u = np.atleast_1d(np.asarray(u))
        rhs = self.input_matrix(q) @ u - self.bias(q, qd)
        qdd = np.linalg.solve(self.mass_matrix(q), rhs)
        return np.concatenate([qd, qdd])

    def linearization(self, x, u):
        x = np.asarray(x, dtype=float)
        u = np.atleast_1d(np.asarray(u, dtype=float))
        A = np.empty((self.nx, self.nx))
        B = np.empty((self.nx, self.nu))
        for k in range(self.nx):
            xc = x.astype(complex)
            xc[k] += 1j * _CS
            A[:, k] = self.forward_dynamics(xc, u.astype(complex)).imag / _CS
        for k in range(self.nu):
            uc = u.astype(complex)
            uc[k] += 1j * _CS
            B[:, k] = self.forward_dynamics(x.astype(complex), uc).imag / _CS
        return A, B

    def output_jacobian(self, x, name):
        x = np.asarray(x, dtype=float)
        ny = np.size(self.output(x, name))
        J = np.empty((ny, self.nx))
        for k in range(self.nx):
            xc = x.astype(complex)
            xc[k] += 1j * _CS
            J[:, k] = np.imag(self.output(xc, name)) / _CS
        return J

    def _point_alpha(self, name):
        return float(name.split(":", 1)[1])


class SeedAcrobot(_ComplexStepModel):
    """The seed Acrobot: ``M qdd + h = B u`` with ``B = [0, 1]^T`` (torque at the elbow, N m).

    ``M = [[12 + 8 cos th2, 8 + 4 cos th2], [8 + 4 cos th2, 8]]`` kg m^2,
    ``h = [-4 th2d (2 th1d + th2d) sin th2 + 80 sin th1 + 80 sin(th1 + th2),
           4 th1d^2 sin th2 + 80 sin(th1 + th2)]`` N m.
    """

    nq, nu, nx, n_joints = 2, 1, 4, 2
    m1 = m2 = 8.0
    l1, l2, g = 0.5, 1.0, 10.0

    def mass_matrix(self, q):
        c2 = np.cos(q[1])
        return np.array([[12 + 8 * c2, 8 + 4 * c2], [8 + 4 * c2, 8 + 0 * c2]])

    def bias(self, q, qd):
        s2 = np.sin(q[1])
        s12 = np.sin(q[0] + q[1])
        return np.array(
            [
                -4 * qd[1] * (2 * qd[0] + qd[1]) * s2 + 80 * np.sin(q[0]) + 80 * s12,
                4 * qd[0] ** 2 * s2 + 80 * s12,
            ]
        )

    def input_matrix(self, q):
        return np.array([[0.0], [1.0]])

    def output(self, x, name):
        q = np.asarray(x)[:2]
        if name in ("joint", "tip_angle", "reflected_tip") or name.startswith("point:"):
            return q.copy()  # rigid links: w_i(L_i) = 0, so every "point" output is the joint
        if name.startswith("joint:"):
            return q[[int(name.split(":")[1])]].copy()
        if name == "tip_position":
            a, b = q[0], q[0] + q[1]
            return np.array(
                [
                    self.l1 * np.sin(a) + self.l2 * np.sin(b),
                    -self.l1 * np.cos(a) - self.l2 * np.cos(b),
                ]
            )
        raise KeyError(name)

    def output_names(self, name):
        if name == "tip_position":
            return ["tip_x", "tip_y"]
        if name.startswith("joint:"):
            return [f"theta{int(name.split(':')[1]) + 1}"]
        tag = "" if name == "joint" else f"{name}:"
        return [f"{tag}theta1", f"{tag}theta2"]

    def state_names(self):
        return ["theta1", "theta2", "dtheta1", "dtheta2"]

    def input_names(self):
        return ["tau2"]

    def upright(self):
        return np.array([np.pi, 0.0, 0.0, 0.0])


class LumpedBeam(_ComplexStepModel):
    """Linear pinned flexible link: hub inertia ``J_h`` (kg m^2), ``n_seg`` rigid segments of
    length ``L / n_seg`` with point masses ``m`` (kg) at their ends, torsional springs ``k``
    (N m / rad) between segments, stiffness-proportional damping ``D = beta K`` (s).

    ``q = [theta, phi_2, .., phi_n]`` (hub angle, relative spring angles).  Node transverse
    displacements ``w = W q`` with ``W = l * tril(1) @ S``; ``M = J_h e1 e1^T + W^T m W``,
    ``K = k diag(0, 1, .., 1)``, torque at the hub (``B = e1``).  Horizontal plane, no gravity.
    Outputs (small-deflection, exactly linear): ``joint`` = theta, ``tip_angle`` = w_N / L,
    ``reflected_tip`` = 2 theta - w_N / L, ``point:a`` = theta + a (w_N / L - theta),
    ``tip_position`` = (w_N, -L).
    """

    n_joints = 1
    nu = 1

    def __init__(self, n_seg=3, L=1.0, mass=1.0, J_h=0.1, k=10.0, beta=0.0):
        self.nq = n_seg
        self.nx = 2 * n_seg
        self.L = L
        ell = L / n_seg
        m = np.full(n_seg, mass / n_seg)
        S = np.tril(np.ones((n_seg, n_seg)))  # psi_j = theta + sum_{i<=j} phi_i
        self.W = ell * np.tril(np.ones((n_seg, n_seg))) @ S
        self.M = J_h * np.outer(np.eye(n_seg)[0], np.eye(n_seg)[0]) + self.W.T @ np.diag(m) @ self.W
        self.K = k * np.diag([0.0] + [1.0] * (n_seg - 1))
        self.D = beta * self.K
        self.Bq = np.eye(n_seg)[:, [0]]

    def mass_matrix(self, q):
        return self.M.copy()

    def bias(self, q, qd):
        return self.K @ q + self.D @ qd

    def input_matrix(self, q):
        return self.Bq.copy()

    def _c_point(self, alpha):
        c_tip = self.W[-1] / self.L
        e1 = np.eye(self.nq)[0]
        return e1 + alpha * (c_tip - e1)

    def output(self, x, name):
        q = np.asarray(x)[: self.nq]
        if name in ("joint", "joint:0"):
            return q[[0]].copy()
        if name == "tip_angle":
            return np.array([self._c_point(1.0) @ q])
        if name == "reflected_tip":
            return np.array([self._c_point(-1.0) @ q])
        if name.startswith("point:"):
            return np.array([self._c_point(self._point_alpha(name)) @ q])
        if name == "tip_position":
            return np.array([self.W[-1] @ q, -self.L + 0 * q[0]])
        raise KeyError(name)

    def output_names(self, name):
        return ["tip_x", "tip_y"] if name == "tip_position" else [name]

    def state_names(self):
        names = ["theta1"] + [f"phi{i + 2}" for i in range(self.nq - 1)]
        return names + ["d" + s for s in names]

    def input_names(self):
        return ["tau1"]

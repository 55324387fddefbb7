"""Equilibria, exact linearization to `control.StateSpace` and the nonlinear I/O wrapper."""

from __future__ import annotations

import re
from collections.abc import Sequence

import control
import numpy as np
from scipy import optimize

from ._model import (
    as_input_vector,
    input_labels,
    output_labels,
    stacked_output,
    stacked_output_jacobian,
    state_labels,
)

__all__ = ["linearize", "equilibrium", "nonlinear_iosystem", "combine_outputs"]

_COMPONENT = re.compile(r"\[(\d+)\]$")


def _signal_names(labels: Sequence[str]) -> list[str]:
    """Output labels spelled as output names: a component `tip_angle[0]` is `tip_angle:0`
    (what `model.output(x, "tip_angle:0")` takes)."""
    return [_COMPONENT.sub(r":\1", lab) for lab in labels]


def _system_name(model, name: str | None) -> str:
    """`name`, else the model's kind (`acrobot`, `flexible_link`, ...)."""
    if name is not None:
        return name
    kind = getattr(model, "kind", None)
    return str(kind) if isinstance(kind, str) else type(model).__name__


def linearize(
    model,
    x_eq,
    u_eq=0.0,
    outputs: Sequence[str] | str | None = None,
    *,
    u=None,
    name: str | None = None,
) -> control.StateSpace:
    """Linearize `xdot = f(x, u)`, `y = c(x)` about `(x_eq, u_eq)`.

    Uses the model's exact Jacobians (`model.linearization` for `A = df/dx` (nx, nx) and
    `B = df/du` (nx, nu); `model.output_jacobian` for `C = dc/dx` (ny, nx)); `D = 0`
    because the outputs of a mechanical model do not feed through the input.

    The result is in deviation coordinates `dx = x - x_eq`, `du = u - u_eq`,
    `dy = y - c(x_eq)`; if `x_eq` is not an equilibrium the constant drift `f(x_eq, u_eq)`
    is dropped (use `equilibrium` first).

    **Parameters**

    - `model`: duck-typed mechanical model (see `flexarm.analysis.MechanicalModel`).
    - `x_eq`: `(nx,)` state, rad and rad/s (or m, m/s for modal coordinates).
    - `u_eq`: scalar or `(nu,)` input, N m.  `u` is accepted as an alias (the spelling of
      `docs/design.md`).
    - `outputs`: output names (`"joint"`, `"joint:0"`, `"tip_position"`, `"point:0.5"`..),
      stacked in order.  `None` gives the full state as output (`C = I`).
    - `name`: the system name (default: the model kind, `"acrobot"`, ...).

    **Returns**

    control.StateSpace with named states (`model.state_names()`), inputs and outputs.
    """
    if u is not None:
        u_eq = u
    x_eq = np.asarray(x_eq, dtype=float).reshape(-1)
    if x_eq.shape != (model.nx,):
        raise ValueError(f"x_eq has shape {x_eq.shape}, expected ({model.nx},)")
    u_vec = as_input_vector(model, u_eq)
    A, B = model.linearization(x_eq, u_vec)
    A = np.asarray(A, dtype=float).reshape(model.nx, model.nx)
    B = np.asarray(B, dtype=float).reshape(model.nx, model.nu)
    states = state_labels(model)
    if outputs is None:
        C = np.eye(model.nx)
        out_names = list(states)
    else:
        C = stacked_output_jacobian(model, x_eq, outputs)
        out_names = _signal_names(output_labels(model, outputs, x_eq))
    D = np.zeros((C.shape[0], model.nu))
    kwargs = {"states": states, "inputs": input_labels(model), "outputs": out_names,
              "name": _system_name(model, name)}  # fmt: skip
    return control.ss(A, B, C, D, **kwargs)


def combine_outputs(
    sys: control.StateSpace, weights, names: Sequence[str] | None = None
) -> control.StateSpace:
    """New system with outputs `W y` (`weights` of shape (p_new, p)), e.g. `[[1, 1]]` on
    `"joint"` gives `theta1 + theta2` (the absolute angle of link 2)."""
    W = np.atleast_2d(np.asarray(weights, dtype=float))
    if W.shape[1] != sys.noutputs:
        raise ValueError(f"weights have {W.shape[1]} columns, system has {sys.noutputs} outputs")
    if names is None:
        names = [f"w{i}" for i in range(W.shape[0])]
    return control.ss(
        sys.A,
        sys.B,
        W @ sys.C,
        W @ sys.D,
        states=sys.state_labels,
        inputs=sys.input_labels,
        outputs=list(names),
    )


def equilibrium(model, q_guess, u=0.0, *, tol: float = 1e-10, maxfev: int = 200) -> np.ndarray:
    """Find a rest configuration: solve `qdd(q, qd=0, u) = 0` by `scipy.optimize.root`.
    A model with states after the velocities (motor currents `i`) is solved for them too,
    `zdot = 0` (at rest a current is `V / R`).

    The Jacobian `d (qdd, zdot) / d (q, z)` is taken from the exact `model.linearization`.

    **Parameters**

    - `q_guess`: `(nq,)` initial configuration, rad (modal coordinates in m).
    - `u`: scalar or (nu,) constant input, N m.
    - `tol`: accepted residual `||qdd||_inf` in rad/s^2.

    **Returns**

    - `x_eq`: `(nx,)` state `[q_eq, 0]` (`[q_eq, 0, z_eq]` with states after the velocities).

    **Raises**

    RuntimeError if the root finder does not reach the tolerance.
    """
    nq, nx = model.nq, model.nx
    u_vec = as_input_vector(model, u)
    q0 = np.asarray(q_guess, dtype=float).reshape(-1)
    if q0.shape != (nq,):
        raise ValueError(f"q_guess has shape {q0.shape}, expected ({nq},)")
    # The unknowns: q, then the states after the velocities (none for most models).
    unknowns = np.r_[0:nq, 2 * nq : nx]
    y0 = np.concatenate([q0, np.zeros(nx - 2 * nq)])

    def xfull(y):
        return np.concatenate([y[:nq], np.zeros(nq), y[nq:]])

    def fun(y):
        return np.asarray(model.forward_dynamics(xfull(y), u_vec), dtype=float)[nq:]

    def jac(y):
        A, _ = model.linearization(xfull(y), u_vec)
        return np.asarray(A, dtype=float)[nq:][:, unknowns]

    sol = optimize.root(fun, y0, jac=jac, method="hybr", options={"xtol": 1e-13, "maxfev": maxfev})
    res = np.max(np.abs(fun(sol.x))) if nq else 0.0
    if not np.isfinite(res) or res > tol:
        raise RuntimeError(
            f"equilibrium not found from q_guess={q0}: residual {res:.3e} ({sol.message})"
        )
    return xfull(sol.x)


def nonlinear_iosystem(
    model, outputs: Sequence[str] | str | None = None, *, name: str | None = None
) -> control.NonlinearIOSystem:
    """Wrap the model as a `control.NonlinearIOSystem` (continuous time).

    `updfcn(t, x, u, params) = model.forward_dynamics(x, u)` and the output function stacks
    `model.output(x, name)` over `outputs` (`None`: the full state).  `control.linearize`
    then works on it (by forward differences; `linearize` is exact).
    """
    outs = None if outputs is None else ([outputs] if isinstance(outputs, str) else list(outputs))

    def updfcn(t, x, u, params):
        return np.asarray(
            model.forward_dynamics(np.asarray(x, dtype=float), as_input_vector(model, u)),
            dtype=float,
        )

    if outs is None:

        def outfcn(t, x, u, params):
            return np.asarray(x, dtype=float)

        out_names = state_labels(model)
    else:

        def outfcn(t, x, u, params):
            return stacked_output(model, np.asarray(x, dtype=float), outs)

        out_names = _signal_names(output_labels(model, outs))
    kwargs = {"states": state_labels(model), "inputs": input_labels(model), "outputs": out_names,
              "name": _system_name(model, name)}  # fmt: skip
    return control.nlsys(updfcn, outfcn, **kwargs)

"""Control and observation spillover of a reduced-model controller (Balas 1978).

The full model is given in coordinates `x = [x_r; x_e]` where `x_r` (the first `n_r`
states, or the states listed in `reduced`) are the modes the controller was designed on and
`x_e` the residual modes (use `flexarm.analysis.modal_state_space` to get modal
coordinates):

```
x_r' = A_rr x_r + A_re x_e + B_r u,   x_e' = A_er x_r + A_ee x_e + B_e u,
y = C_r x_r + C_e x_e.
```

The controller acts on an estimate `xh_r` of the reduced state: `u = -K_r xh_r` with either

* a static map `xh_r = S y` (`state_map` S, (n_r, p)); e.g. a rigid-model PD reading the
  tip angle and rate as if they were the rigid angle and rate; or
* a reduced-order observer `xh_r' = A_rr xh_r + B_r u + L (y - C_r xh_r)`.

`B_e u` is the **control spillover** (the controller drives residual modes) and `C_e x_e`
the **observation spillover** (residual modes pollute the measurement).  With either one
removed the closed loop is block triangular and its spectrum is the design spectrum plus the
open-loop residual spectrum, so an instability needs both; the report evaluates the closed
loop with each coupling removed in turn to attribute it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ._lti import abcd

__all__ = ["SpilloverReport", "spillover_analysis"]


@dataclass
class SpilloverReport:
    """Closed-loop spectra (complex arrays, rad/s).

    `full`: the actual closed loop; `no_control_spillover`: `B_e = 0`;
    `no_observation_spillover`: `C_e = 0`; `no_spillover`: both removed (design spectrum
    plus open-loop residual modes); `design`: the reduced closed loop (`A_rr - B_r K_r S C_r`
    or the separated observer spectrum); `residual_open_loop`: eigenvalues of `A_ee`.
    `tol` is the real-part threshold (1/s) used for "unstable".
    """

    full: np.ndarray
    no_control_spillover: np.ndarray
    no_observation_spillover: np.ndarray
    no_spillover: np.ndarray
    design: np.ndarray
    residual_open_loop: np.ndarray
    tol: float

    def unstable(self, which: str = "full") -> np.ndarray:
        """Eigenvalues of a spectrum with real part `> tol`."""
        ev = getattr(self, which)
        return ev[ev.real > self.tol]

    def destabilized_modes(self, which: str = "full") -> np.ndarray:
        """The open-loop residual eigenvalues (upper half plane, rad/s) nearest to the unstable
        eigenvalues of `which` with `Im >= 0`, one per unstable one, ascending in
        `|Im|`: which residual modes a spillover instability came from (meaningful while
        the feedback moves them less than their spacing; empty when stable)."""
        bad = self.unstable(which)
        bad = bad[bad.imag >= 0]
        res = self.residual_open_loop[self.residual_open_loop.imag >= 0]
        if bad.size == 0 or res.size == 0:
            return np.zeros(0, dtype=complex)
        near = res[np.argmin(np.abs(bad[:, None] - res[None, :]), axis=1)]
        near = np.unique(near)
        return near[np.argsort(np.abs(near.imag))]

    @property
    def stable(self) -> bool:
        return self.unstable("full").size == 0

    @property
    def diagnosis(self) -> str:
        """One-line attribution of an instability."""
        if self.stable:
            return "stable"
        u_c = self.unstable("no_control_spillover").size
        u_o = self.unstable("no_observation_spillover").size
        u_d = self.unstable("design").size
        if u_d:
            return "unstable: the reduced design itself is unstable"
        if u_c == 0 and u_o == 0:
            return (
                "unstable through spillover: removing either control or observation "
                "spillover restores stability"
            )
        if u_c == 0:
            return "unstable: removing control spillover restores stability"
        if u_o == 0:
            return "unstable: removing observation spillover restores stability"
        return "unstable even with either spillover removed (residual coupling in A)"


def _sorted(ev):
    ev = np.asarray(ev, dtype=complex)
    return ev[np.lexsort((ev.imag, ev.real))]


def spillover_analysis(
    plant, B=None, C=None, *, reduced, K_r, state_map=None, observer_gain=None, tol: float = 1e-9
) -> SpilloverReport:
    """Evaluate a reduced-model controller on the full model and attribute instabilities.

    **Parameters**

    - `plant`: `control.StateSpace` or `A` (n, n) (then give `B` (n, m), `C` (p, n)).
    - `reduced`: int `n_r` (the first `n_r` states) or a sequence of state indices.
    - `K_r`: `(m, n_r)` reduced-state feedback gain, `u = -K_r xh_r`.
    - `state_map`: `(n_r, p)` static estimate `xh_r = S y` (give this or `observer_gain`).
      For a map from the full state, `xh_r = R x`, pass `C = I` and `state_map = R`;
      the observation spillover is then `R`'s action on the residual states.
    - `observer_gain`: `(n_r, p)` gain `L` of an observer built on `(A_rr, B_r, C_r)`.
    - `tol`: real part (1/s) above which an eigenvalue is reported unstable.
    """
    A, B, C, _ = abcd(plant, B, C)
    n, m = B.shape
    p = C.shape[0]
    r_idx = np.arange(reduced) if np.isscalar(reduced) else np.asarray(reduced, dtype=int)
    e_idx = np.setdiff1d(np.arange(n), r_idx)
    perm = np.concatenate([r_idx, e_idx])
    A, B, C = A[np.ix_(perm, perm)], B[perm], C[:, perm]
    nr = r_idx.size
    K_r = np.atleast_2d(np.asarray(K_r, dtype=float)).reshape(m, nr)
    if (state_map is None) == (observer_gain is None):
        raise ValueError("give exactly one of state_map or observer_gain")

    Arr, Br, Cr = A[:nr, :nr], B[:nr], C[:, :nr]

    def closed(Bx, Cx):
        if state_map is not None:
            S = np.atleast_2d(np.asarray(state_map, dtype=float)).reshape(nr, p)
            return np.linalg.eigvals(A - Bx @ K_r @ S @ Cx)
        L = np.atleast_2d(np.asarray(observer_gain, dtype=float)).reshape(nr, p)
        top = np.hstack([A, -Bx @ K_r])
        bot = np.hstack([L @ Cx, Arr - Br @ K_r - L @ Cr])
        return np.linalg.eigvals(np.vstack([top, bot]))

    B0 = B.copy()
    B0[nr:] = 0.0
    C0 = C.copy()
    C0[:, nr:] = 0.0
    if state_map is not None:
        S = np.atleast_2d(np.asarray(state_map, dtype=float)).reshape(nr, p)
        design = np.linalg.eigvals(Arr - Br @ K_r @ S @ Cr)
    else:
        L = np.atleast_2d(np.asarray(observer_gain, dtype=float)).reshape(nr, p)
        design = np.concatenate(
            [np.linalg.eigvals(Arr - Br @ K_r), np.linalg.eigvals(Arr - L @ Cr)]
        )
    resid = np.linalg.eigvals(A[nr:, nr:]) if nr < n else np.zeros(0)
    return SpilloverReport(
        _sorted(closed(B, C)),
        _sorted(closed(B0, C)),
        _sorted(closed(B, C0)),
        _sorted(closed(B0, C0)),
        _sorted(design),
        _sorted(resid),
        tol,
    )

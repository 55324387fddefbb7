r"""flexarm.analysis -- linear and nonlinear analysis of flexible and underactuated arms.

Models are duck-typed (`MechanicalModel`): `M(q) qdd + h(q, qd) = B(q) u` with state
`x = [q, qd]` and exact Jacobians (`model.linearization`, `model.output_jacobian`).
Everything here is SI (rad, rad/s, N m); frequencies and zeros are in rad/s.

**Linearization**

`linearize(model, x_eq, u_eq, outputs)` returns `dx' = A dx + B du`, `dy = C dx`
(`D = 0`) as a named `control.StateSpace`; `equilibrium` finds `q` with
`qdd(q, 0, u) = 0`; `nonlinear_iosystem` wraps the model for `control.linearize`.

**Transmission zeros**

`z` is a zero when the Rosenbrock matrix `P(s) = [[A - sI, B], [C, D]]` loses rank
below its normal rank.  `transmission_zeros` reduces the system orthogonally
(Emami-Naeini & Van Dooren 1982) until `D` is square and invertible, then takes the finite
generalized eigenvalues of the reduced pencil (`scipy.linalg.eig`); infinite eigenvalues
are dropped by count, not by a magnitude threshold.  A degenerate output (`C = 0`, or
`P(s)` rank deficient for every `s`) raises `DegenerateSystemError`
(a `ValueError`).

**Relative degree and normal form**

Linear: `r_i = min{k : C_i A^(k-1) B != 0}`; vector relative degree when the decoupling
matrix (rows `C_i A^(r_i-1) B`) is nonsingular; then `n - sum r_i` finite zeros.
Nonlinear, mechanical output `y = c(q)`: `L_g h = 0`, `y' = J qd`,
`y'' = J qdd + Jdot qd`, so `L_g L_f h = J M^-1 B`; higher `L_g L_f^k h` numerically.
`normal_form` builds `xi = [y, y', .., y^(r-1)]`, `eta = N x` (`N B = 0`) and
the zero-dynamics matrix `A_zd`, whose eigenvalues are the transmission zeros.

**Zero dynamics (nonlinear)**

For `y = C_q (q - q_eq)` held at zero, `q = q_eq + N eta` and
`[[M, -B], [C_q, 0]] [qdd; u] = [-h; 0]` gives `eta'' = f_zd(eta, eta')`
(`zero_dynamics`).  Minimum-phase = asymptotically stable zero dynamics.

**High gain**

`u = -g y` closes the loop `A - g B C`; as `g -> inf`, `n_z` eigenvalues tend to
the zeros and `n - n_z` to infinity along `s^r ~ -g C A^(r-1) B` (SISO).  A right-half
plane zero therefore caps the stable gain range of static output feedback.

**Spillover and modes**

`spillover_analysis` evaluates a reduced-model controller on the full model and
removes the control spillover (`B_e`) or the observation spillover (`C_e`) in turn;
`modal_analysis` solves `K phi = omega^2 M phi`.

**The seed text (Part III, "Control strategies") and what is right**

1. The seed's gravity vector `G = [-80 (sin th1 + sin(th1 + th2)), -80 sin(th1 + th2)]`
   holds for angles measured from upright while its potential `V = -m g l cos(..)`
   measures them from hanging down.  flexarm measures from hanging down (0 = down,
   pi = up), so `h = c(q, qd) + [80 sin th1 + 80 sin(th1 + th2), 80 sin(th1 + th2)]`
   (`c` the Coriolis/centrifugal vector) and the
   seed's example equilibrium "theta = (0, 0)" is the upright `theta = (pi, 0)`; `M`
   and the Coriolis vector are unchanged by the shift.
2. The zero dynamics of `y = theta1` come from the *unactuated first row*
   `M12 th2dd + c1 + G1 = 0` (with th1 held), not the second row as the seed says (the
   second row only determines the torque that holds `y = 0`).  The seed's result
   `(8 + 4 cos th2) th2dd - 4 th2d^2 sin th2 - 80 sin th2 = 0`, linearized
   `12 th2dd - 80 th2 = 0`, is right: zeros `+-sqrt(80/12) = +-2.582` rad/s, so the
   upright Acrobot with output `theta1` is non-minimum phase.
3. With static output feedback `u = -g y` the closed loop is `A - g B C` (the seed
   writes `A + g B C`).  The finite eigenvalues tend to the zeros for either sign, but the
   sign decides where the other `n - n_z` go: for `y = theta1` (`r = 2`,
   `C A B = -0.75`) `A - g B C` sends one branch to `+inf` on the real axis, while
   `A + g B C` sends the pair up the imaginary axis (`s^2 ~ -0.75 g`).
4. (controllers, not here) `Comp = -M^-1 (C thd + G)` is an acceleration, not a torque.
Also: the seed's "if CB is invertible, the zeros are the finite eigenvalues of the
closed loop as g -> inf" is right but narrower than needed.  The finite limits are the
zeros for any square system with an invertible transfer matrix; `CB` invertible
(relative degree one) only fixes the infinite part (m branches along `-g eig(CB)`).
Mechanical outputs `y = c(q)` always have `C B = 0` (relative degree >= 2), so the
seed's condition never applies to them; for SISO with relative degree `r` the condition
is `C A^(r-1) B != 0` and `r` branches leave along `s^r = -g C A^(r-1) B`.
Likewise "rank of P(lambda) less than n + m" is the zero test only when the normal rank is
`n + m` (square, invertible G(s)); in general a zero is a drop below the normal rank.

**Seed Acrobot at the upright equilibrium (m1 = m2 = 8 kg, l1 = 0.5 m, l2 = 1 m, g = 10):**

`theta1`: r = 2, zeros +-2.582 = sqrt(80/12); `theta2` (collocated): r = 2, zeros
+-2.828 = sqrt(160/20) (locked-elbow pendulum); `theta1 + theta2`: r = 2, zeros
+-3.162 = sqrt(10); tip x: r = 2, zeros +-4.472 = sqrt(20) (tip y is stationary to first
order at upright: degenerate); `theta1 + 0.6 theta2` (`M12/M11 = 0.6`): linear r = 4,
no zeros (a linearizing output), but the nonlinear relative degree is not defined there.

**Flexible link (measured; `tests/analysis/test_analysis_flexible.py`)**

`fa.FlexibleLink(L=1, rho=1, EI=10, hub_inertia=0.1, tip_mass=0.1)`, horizontal, at rest,
clamped-mass assumed modes, undamped unless said; exact continuum values from the
Euler-Bernoulli boundary-value problems in `tests/analysis/beam_exact.py` (holding
`point(alpha) = 0` frees the hub torque, so the hub inertia drops out of every zero).
All three outputs below are linear in `q` and have relative degree 2 (linear and
nonlinear); `total inertia J = 0.1 + 1/3 + 0.1 = 0.5333 kg m^2`.

* `joint`: zeros `+-j 9.3851, 61.208, 175.56, 350.09, 586.12` rad/s (5 modes) = the
  clamped-mass frequencies `modal_frequencies()` (2e-15) = the exact roots of
  `1 + cos b cosh b + mu b (cos b sinh b - sin b cosh b) = 0` (4e-16): exact for every mode
  count.  With 1 % damping they are the damped clamped poles `-zeta w +- j w sqrt(1 -
  zeta^2)` (1e-15).  Zero dynamics: marginal undamped, minimum phase damped.
* `tip_angle`: real pairs: non-minimum phase.  `+-35.373` (5 modes; exact `35.3753`,
  tip pinned), further pairs and complex quadruples that are truncation artefacts.  With
  1 % damping (3 modes) the pair splits to `-33.522, +37.347`.
  `zero_convergence` over modes 2..8: with rtol 1e-3 only `+-35.3754` is converged (7 vs
  8 modes differ by 1e-5; 3e-6 from exact); with rtol 1e-2 also `+-190.68` (7 modes:
  192.41; exact 191.165); the second pair wanders 98.0, (complex), 169.4, 209.0, 188.1,
  192.4, 190.7 for 2..8 modes.  Spurious at 8 modes: the quadruples `438.9 +- 120.0 j`,
  `535.5 +- 544.1 j`, `517.7 +- 1189.7 j` (each mirrored), moving by far more than 1 %
  per added mode.  The exact problem has no zero on the imaginary axis below 1000 rad/s.
  The sign of `C A B` of the tip alternates with the mode count (`-0.103` for 3 modes,
  positive for 2): the `alpha` where `C_q M^-1 B` of `point(alpha)` vanishes is
  1.0273, 0.9898, 1.0050, 0.9972, 1.0017, 0.9989, 1.0008 for 2..8 modes, tending to the
  tip itself (`C A B -> 0` in the continuum).
* `reflected_tip`: zeros `+-j 6.4726, 63.182, 173.93` (exact `u(L) = 2 L u'(0)`
  problem; 5 modes within 7e-7): minimum phase (marginal undamped; 1 % damping: in the LHP).
* `DegenerateSystemError`: `tip_y` at rest (`C = 0`), and the same output twice on a
  two-input chain (Rosenbrock matrix singular for every s).

Output redefinition `point(alpha)`: minimum phase (marginal) for `alpha <= 0.7`,
non-minimum phase from `0.8` (3 modes, sweep of [-1, 1] in steps of 0.1).  The crossing is a
collision of the two lowest imaginary pairs near 35 rad/s into a complex quadruple, as in
the exact problem.  `critical_alpha` for modes 2..8: 0.7981194, 0.7990905, 0.7989915,
0.7990094, 0.7990049, 0.7990063, 0.7990057; exact 0.7990059 (collision at 34.961 rad/s):
errors alternate and shrink ~3.5x per mode (-1.5e-7 at 8 modes).  With 1 % damping the
zeros reach the right half plane earlier: `alpha_c = 0.76514` (8 modes).

High gain `u = -g y` (3 modes): tip angle unstable from `g ~ 46` N m/rad, branches end
on the zeros including `+35.323` (1.9e-5 relative at `g = 1e10`) and one goes to
`+inf` (`C A B < 0`).  Joint and reflected tip: every branch in the closed left half
plane for `g` in [1e-2, 1e8] (undamped max Re 4e-14 / 3e-12; 1 % damping max Re -3e-9).

Spillover: LQR on the rigid model `J theta'' = u` (Q = diag(100, 1), R = 1:
`K = [10, 3.416]`, design poles `-3.20 +- 2.91 j`) on the 3-mode model.  Reading the tip
angle and rate: unstable, the first hub-pinned mode (20.38 rad/s) goes to
`+4.82 +- 20.53 j` and the third (176.69) to `+0.635 +- 176.69 j` (undamped); with 1 %
damping only the first, `+4.39 +- 20.63 j`.  Removing either the control spillover
(`B_e = 0`) or the observation spillover (`C_e = 0`) restores stability; per mode the
first-order shift `-kd b_k c_k / 2` (`b_k c_k = -2.87, +1.26, -0.37`) predicts which
modes go (the tip swinging against the hub: modes 1 and 3) and mode 1's rate (+4.90 vs
+4.82).  Reading the joint (collocated, `b_k c_k = b_k^2 > 0`): stable for 1x, 10x and
100x the gain, damped or not.

Modes: `modal_analysis_at` = `natural_frequencies()` (4e-14): 20.383, 64.491, 176.69
rad/s (5 modes), from above the exact hub-pinned 20.38297, 64.49068, 176.69044 (1.3e-7,
2.0e-7, 1.9e-7).  `plot_mode_shapes` draws the linearized displacement fields (rigid
rotation included) on the equilibrium shape.

Nonlinear zero dynamics (3 modes, start 1 mm in each mode): `reflected_tip` stays within
1.19x of the start over 5 s undamped and decays with damping; `tip_angle` from 1e-4 on the
unstable eigenvector grows at 35.324 1/s (the zero, 2e-5) and leaves 0.1 m at 0.156 s.

Exact Jacobians vs central differences (h = 1e-6) at random states, every output, for
`FlexibleLink`, `PlanarChain` (flexible + rigid; rigid + passive flexible),
`FlexibleJointArm` and `TwoLinkArm`: <= 4.4e-9 relative (A), 1.4e-10 (outputs).
"""

from ._model import MechanicalModel
from .high_gain import HighGainLocus, high_gain_locus
from .linearize import combine_outputs, equilibrium, linearize, nonlinear_iosystem
from .modal import ModalResult, modal_analysis, modal_analysis_at, modal_state_space
from .normal_form import LinearNormalForm, normal_form
from .output_sweep import (
    PointSweep,
    ZeroConvergence,
    critical_alpha,
    output_point_sweep,
    point_output_name,
    point_zeros,
    zero_convergence,
)
from .plots import (
    bode_data,
    mode_shapes,
    plot_bode,
    plot_mode_shapes,
    plot_nyquist,
    plot_pzmap,
    plot_root_locus,
    plot_time_response,
)
from .relative_degree import RelativeDegree, relative_degree, relative_degree_at
from .spillover import SpilloverReport, spillover_analysis
from .zero_dynamics import MechanicalZeroDynamics, classify_zero_dynamics, zero_dynamics
from .zeros import DegenerateSystemError, normal_rank, system_matrix, transmission_zeros

__all__ = [
    "DegenerateSystemError",
    "HighGainLocus",
    "LinearNormalForm",
    "MechanicalModel",
    "MechanicalZeroDynamics",
    "ModalResult",
    "PointSweep",
    "RelativeDegree",
    "SpilloverReport",
    "ZeroConvergence",
    "classify_zero_dynamics",
    "combine_outputs",
    "critical_alpha",
    "equilibrium",
    "high_gain_locus",
    "linearize",
    "modal_analysis",
    "modal_analysis_at",
    "modal_state_space",
    "mode_shapes",
    "nonlinear_iosystem",
    "normal_form",
    "normal_rank",
    "output_point_sweep",
    "bode_data",
    "plot_bode",
    "plot_nyquist",
    "plot_time_response",
    "plot_mode_shapes",
    "plot_pzmap",
    "plot_root_locus",
    "point_output_name",
    "point_zeros",
    "relative_degree",
    "relative_degree_at",
    "spillover_analysis",
    "system_matrix",
    "transmission_zeros",
    "zero_dynamics",
    "zero_convergence",
]

"""flexarm.design: non-uniform flexible links, their modes, and link-shape optimization.

Modules (one concept each):

* `flexarm.design.materials` -- `Material` (density kg/m^3, Young's modulus Pa).
* `flexarm.design.sections` -- rectangular and tubular cross-sections varying along x.
* `flexarm.design.link` -- `LinkProperties`: `rho(x)` (kg/m), `EI(x)` (N m^2),
  uniform / tapered / stepped / from-section constructors.
* `flexarm.design.fem` -- cubic Hermite Euler-Bernoulli elements, Gauss-quadrature
  element matrices (property variation inside an element is integrated).
* `flexarm.design.modes` -- clamped(-with-tip-load) and hub-pinned eigenproblems.
* `flexarm.design.modal` -- `ModalData`, the reduced link description the Rust
  assumed-modes model will consume, and `to_modal_data_dict`.
* `flexarm.design.analytic` -- uniform-beam closed forms (reference values).
* `flexarm.design.study` -- `LinkDesign`, a link parametrized by a few
  thicknesses.
* `flexarm.design.optimize` -- `optimize_shape`: maximize the first structural
  frequency at fixed total inertia about the joint.
* `flexarm.design.to_model` -- `design_to_model`: a designed link as a native
  `flexarm.FlexibleLink` (through `FlexibleLink.from_modal`) for simulation, control
  design and batch rollouts; `modal_parts_from_design` gives the Rust `ModalParts` dict.

Design-study result (seed question: shape the link for a high first structural frequency at a
fixed total inertia). Default `LinkDesign`: aluminium, L = 1 m, b = 50 mm, hub
J_h = 0.05 kg m^2, payload 0.1 kg, reference uniform thickness 5 mm (link 0.675 kg, total inertia
0.375 kg m^2), thickness control values bounded to [1, 15] mm, SLSQP with exact gradients; the
reference is always the uniform link of the same total inertia:

* five piecewise-linear control points, hub-pinned objective: first hub-pinned frequency
  51.23 -> 124.81 rad/s (**+143.6 %**), total inertia held to rounding (relative error 0). The
  optimizer thickens the root to the 15 mm bound and thins the tip to 1 mm
  (t = [15.0, 12.5, 8.37, 5.37, 1.0] mm); the link gets heavier, 0.675 -> 1.156 kg, because
  material near the joint costs little inertia;
* clamped-with-payload objective: 20.43 -> 76.30 rad/s (+273.4 %);
* other parametrizations: 8 linear points +144.3 %, a Bernstein quadratic (3 values) +143.0 %,
  5 stepped segments +114.4 % -- the gain comes from the root-thick / tip-thin trend, not from
  fine detail;
* capping the link mass trades the gain away: cap 0.675 kg (= uniform) +2.0 %, 0.75 kg +31.2 %,
  0.85 kg +73.5 %, 0.95 kg +113.6 %, 1.05 kg +136.6 %. At fixed inertia AND mass there is little
  left to redistribute, so "low mass" and "high frequency at fixed inertia" pull apart.

These numbers are asserted in `tests/design/test_design_study.py` and reproduced by
`examples/link_design.py`.

Does the higher frequency buy simpler control? (`examples/link_design_rollouts.py`, asserted
in `tests/design/test_design_rollouts.py`.) The uniform 5 mm link and the hub-pinned optimum
above, both at total inertia 0.375 kg m^2, as native models (`design_to_model`, 4 modes,
0.5 % modal damping), under the SAME controller designed on the common rigid body
`J thetadd = u`: hub PD with rigid-body feed-forward, wn = 15 rad/s, zeta = 1, identical gains,
no flexible-mode feedback; a quintic 1 rad hub move in 0.5 s; 64 rollouts per link with
payloads drawn log-normally around 0.1 kg (seed 0, sigma_ln 0.3; 0.05 .. 0.18 kg) that the
controller does not know; RK4 at 0.5 ms, control at 1 kHz, 2 s. Medians over the payloads:

* residual tip vibration (RMS of w(L) over 1 .. 2 s): 1.01 mm -> 1.2e-4 mm (**8.8e3x lower**;
  the ratio depends on the window since both decay exponentially: 112x over 0.5 .. 2 s), lower
  for every payload;
* peak tip deflection 96 -> 6.0 mm; tip-angle settling into +-1 mrad 1.25 -> 0.66 s (into
  +-2 %: 0.71 -> 0.43 s); peak torque 17.1 -> 11.1 N m.

The mechanism: the PD stiffens the hub, pulling the uniform link's first flexible mode from
51 rad/s (hub-pinned) towards its clamped frequency 20.4 rad/s: closed loop 18.2 rad/s, 30 %
damping, at the control bandwidth. The optimum's clamped frequency is 71 rad/s and its
closed-loop flexible modes stay at >= 124 rad/s, so the rigid-body controller is enough for it
and not for the uniform link. The FE frequencies behind them are checked against closed forms,
published factors and independent solvers in `tests/design`.
"""

from .analytic import clamped_free_beta_l, pinned_free_beta_l, uniform_frequencies
from .link import LinkProperties
from .materials import ALUMINIUM, STEEL, Material
from .modal import ModalData, hub_beam_matrices, modal_data, to_modal_data_dict
from .modes import (
    BeamModes,
    clamped_frequencies,
    clamped_modes,
    hub_pinned_frequencies,
    hub_pinned_modes,
)
from .optimize import ShapeOptimum, optimize_shape
from .sections import RectangularSection, TubularSection
from .study import DesignPoint, LinkDesign
from .to_model import design_to_model, modal_parts_from_design

__all__ = [
    "ALUMINIUM",
    "STEEL",
    "BeamModes",
    "DesignPoint",
    "LinkDesign",
    "LinkProperties",
    "Material",
    "ModalData",
    "RectangularSection",
    "ShapeOptimum",
    "TubularSection",
    "clamped_free_beta_l",
    "clamped_frequencies",
    "clamped_modes",
    "design_to_model",
    "hub_beam_matrices",
    "hub_pinned_frequencies",
    "hub_pinned_modes",
    "modal_data",
    "modal_parts_from_design",
    "optimize_shape",
    "pinned_free_beta_l",
    "to_modal_data_dict",
    "uniform_frequencies",
]

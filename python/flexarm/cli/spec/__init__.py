"""Run specifications: the TOML schema, its validation and its resolution into flexarm objects.

A spec is read in three stages, all before any simulation starts:

1. `read_spec(path)`: the file is read and parsed (`tomllib`).
2. `validate(raw)`: every key is checked against the schema below (unknown keys, types,
   ranges, required keys); defaults are filled in. Nothing depends on the model yet.
3. `resolve(spec)`: the model, the per-rollout models of a sweep, the reference, the controller
   (LQR gains are computed here), the initial states and the simulation settings become flexarm
   objects and arrays; state-sized values are checked against the model's `nx`.

Every problem is a `SpecError(key, message)`; the command line prints it as one line
`flexarm: error: SPEC.toml: key 'model.m1': expected a number > 0, got -1`.

Schema (sections and keys; `|` separates alternatives; units SI):

```toml
description = "free text"            # optional

[model]                              # required
preset = "acrobot.seed"              # "<kind>.<name>", name: seed | spong1995 | gymnasium;
                                     # flexible_link.classic
kind = "acrobot"                     # acrobot | pendubot | two_link | flexible_link |
                                     # planar_chain (implied by a preset)
m1 = 8.0                             # parameters override the preset: m1 m2 (kg) > 0, l1 l2
                                     # (m) > 0, lc1 lc2 (m) >= 0, I1 I2 (kg m^2) >= 0, b1 b2
                                     # (N m s/rad) >= 0, gravity = [gx, gy] (m/s^2);
                                     # two_link also actuated = [bool, bool]
# flexible_link: length, linear_density, flexural_rigidity, hub_inertia, tip_mass,
#   tip_inertia, modes, damping_ratio, gravity (along -y), boundary, hub_friction
# planar_chain: gravity = [gx, gy] (default [0, -9.81]) and the links, base to tip:
# [[model.links]]
# kind = "flexible"                  # rigid: mass, length (required), com (default l/2),
# length = 1.0                       #   inertia (default m l^2 / 12, about the centre of mass)
# linear_density = 1.0               # flexible: length, linear_density, flexural_rigidity
# flexural_rigidity = 10.0           #   (required), modes = 2, boundary = "clamped_free" |
# modes = 2                          #   "clamped_mass", damping_ratio = 0
# joint_inertia = 0.1                # both: joint_inertia, tip_mass, tip_inertia,
#                                    #   joint_friction (default 0), actuated (default true)

[reference]                          # optional (default: controller.equilibrium, else upright)
kind = "setpoint"                    # setpoint (default) | step | quintic | sinusoid
state = "upright"                    # setpoint: upright | hanging | [x1, ..., x_nx]
# Joint references (one value per joint, n_joints; controllers that drive only the actuated
# joints use those entries): step: before, after, t_step = 0; quintic: q0, q1, duration,
# t0 = 0; sinusoid: amplitude, omega (number or per joint), offset, phase (default 0).
# The target of the metrics is where the reference ends (setpoint: its state; step: after;
# quintic: q1; sinusoid: offset), at rest with undeformed links.
shaper = {kind = "zv", omega_n = 8.93, zeta = 0.05}   # optional input shaper: zv | zvd,
                                     # omega_n (rad/s) > 0, zeta in [0, 0.99] (default 0)

[controller]                         # required; kind = zero | open_loop | state_feedback |
                                     # joint_pd | computed_torque | collocated_pfl |
                                     # joint_pd_strain | swing_up
kind = "state_feedback"              # u = clamp(u_ff - K (x - reference), u_min, u_max)
lqr = {Q = [1, 1, 1, 1], R = [1]}    # or K = [[...]] (nu x nx); Q, R: diagonal or matrix
equilibrium = "upright"              # LQR linearization point (default: the reference)
u_max = 100.0                        # number | [per input] (N m); u_min defaults to -u_max
u_ff = [0.0]                         # feedforward (N m)
wrap_angles = true                   # default true
# kind = "open_loop": u = [u0, u1, ...] | [[...], ...] per control period, last one held
# kind = "joint_pd" (JointPD on the actuated joints), "computed_torque" (every joint
#   actuated), "collocated_pfl" (Spong 1994): track the [reference]; gains kp, kd (number or
#   per driven joint; joint_pd: N m/rad, N m s/rad; the others: 1/s^2, 1/s) or computed from
#   natural_frequency = w (rad/s) and damping_ratio = z (default 1): kp = J w^2, kd = 2 z w J
#   with J = 1, or for joint_pd the joint's diagonal entry of M at the target; u_max optional
#   (a Saturated limit); joint_pd also gravity_compensation = false.
# kind = "joint_pd_strain" (one flexible link, set-point reference): kp, kd (required), ks,
#   ksd (default 0), u_max: u = kp (r - theta) - kd theta' - ks d - ksd d', d = w(L) / L.
# kind = "swing_up" (Acrobot): energy swing-up + LQR catch at the reference (default
#   upright), recoverable: the swing-up takes over again when dx' P dx > 2000 (leave_level);
#   swing_up_and_balance's defaults: u_max = 20, k1 = 20, k2 = 5, k3 = 10,
#   Q = [10, 10, 1, 1], R = [1], level = 600.
# kind = "pid" (set-point reference): per actuated joint kp, ki, kd (default 0, >= 0), tf
#   (derivative filter, s; the rate is read from the joint velocity), u_max, anti_windup =
#   "clamp" (default) | "none".
# kind = "lqi" (set-point reference): lqr = {Q, R} at the set point, Qi (default [1]) on
#   the joint-angle integrators, u_max, anti_windup.
# kind = "disturbed": inner = {kind = ..., its keys} (any other kind) with steps = [[channel,
#   index, t_on, amplitude], ...], pulses = [[channel, index, t_on, duration, amplitude]],
#   noise = [[channel, index, std, bandwidth]] (channel 0: input torque, N m; 1: measured
#   state component; 2: generalized force on coordinate index of q, joint or modal), seed = 0.
# kind = "trajectory_tracking" (one input): trajectory = {output = "tip_angle", y0 = 0, y1,
#   duration, smoothness = 3, accuracy = 1e-6, dt = 1e-3}: the stable inverse of that
#   rest-to-rest move (flexarm.inversion), plus lqr = {Q, R} around x_d(t), time_varying =
#   false (true: time_varying_lqr), u_max. Rollout time 0 is the trajectory's -t_pre; the
#   [reference] state is the move's end rest state.
# kind = "output_linearization": y'' = v on output = "reflected_tip" (or point:<alpha>, one
#   per input; minimum phase) to its value at the set point; natural_frequency (rad/s),
#   damping_ratio = 1, u_max.

[simulation]                         # required
integrator = "rk4"                   # euler | semi_implicit_euler | rk4 (default) | dopri5
dt = 0.002                           # sample interval (s) > 0
duration = 5.0                       # (s), a whole number of dt; or steps = 2500
record_every = 1                     # a divisor of steps
control_every = 1
rtol = 1e-8                          # dopri5 tolerances
atol = 1e-10
state_bound = 1e6                    # a rollout beyond this is "diverged"

[initial]                            # required; kind = list | grid | uniform | normal
kind = "uniform"                     # x0 = center + U(-1, 1) * half_width, per component
center = "upright"                   # default: the reference
half_width = [0.05, 0.05, 0.1, 0.1]  # normal: std = [...] (x0 = center + N(0, 1) * std)
n = 64
seed = 1                             # numpy default_rng(seed)
# kind = "list": states = [[...], ...]
# kind = "grid": center, axes = {theta1 = {offset = [lo, hi], n = 5}, dtheta2 = {...}}
#   (state names; offsets from the center; product over the axes in state order)

[sweep]                              # optional: one model per rollout
parameter = "m2"                     # any numeric model parameter
kind = "values"                      # values (default) | linspace | uniform | normal
values = [4.0, 8.0, 12.0]            # linspace: start, stop, n; uniform: low, high, n, seed;
                                     # normal: mean, std, n, seed
combine = "product"                  # product (value outer, initial state inner) | zip

[metrics]                            # optional (see metrics.py)
angle_tol = 0.05                     # success region: |wrapped joint-angle error| (rad)
velocity_tol = 0.1                   #   and |joint-velocity error| (rad/s) at the end
settle_band = 0.02                   # settling band on the joint-angle error (rad)
tip_window = 0.2                     # final fraction of the run for tip vibration
tip_deflection_tol = 0.005           # flexible models, success also needs |w(L)| (m)
tip_rate_tol = 0.05                  #   and |dw(L)/dt| (m/s) of every flexible link at the end

[output]                             # optional
path = "results.npz"                 # default SPEC.npz; -o overrides; metrics table next to
format = "npz"                       #   it as results.metrics.parquet; "dataset": the folder
                                     #   results.metrics/, one Parquet file per chunk
chunk = 1024                         # rollouts per part file (results.npz.parts/, --resume)
keep_trajectories = [0, 5]           # x, u, y of these rollouts only (or a count: the first k)

[execution]                          # optional: where the batch runs (same results anywhere)
backend = "local"                    # local (default: threads in Rust) | dask (one task per chunk)
scheduler = "tcp://host:8786"        # dask: a running scheduler (or --scheduler on the command
                                     #   line); local_workers = N starts a LocalCluster instead
chunk = 1024                         # rollouts per task (default: output.chunk)
retries = 2                          # re-runs of a chunk task that raised
connect_timeout = 10.0               # (s) an unreachable scheduler fails after this

[analysis]                           # optional, for `flexarm analyze`
equilibrium = "upright"              # default: the reference
outputs = ["joint:0", "tip_position"]  # also tip_angle, reflected_tip, point:<alpha>
```

The gains are computed once, on the nominal `[model]`; a sweep runs that one controller on
every rollout's model (a robustness study).

Models and controllers are looked up in the registries `MODELS` and `CONTROLLERS`; a new model or
controller plugs in by adding an entry with its accepted keys (`Field`s) and a builder.

The package, one concept a module, in the order they build on each other: `fields` (reading the
file, `SpecError`, the field types), `models` (`MODELS`), `references` (the `[reference]` section
and named states), `controllers` (`CONTROLLERS` and their builders), `sections` (the other
sections and `validate`), `resolve` (`resolve`, `load`, `Resolved`).
"""

from __future__ import annotations

from .controllers import (
    CONTROLLERS,
    BuildContext,
    ControllerEntry,
)
from .fields import (
    NAMED_STATES,
    Field,
    SpecError,
    boolean,
    check_table,
    choice,
    integer,
    is_number,
    join,
    matrix,
    number,
    number_list,
    number_or_list,
    read_spec,
    show,
    state,
    string,
    string_list,
    table,
    tomllib,
    unknown_key,
)
from .models import (
    LINK_KINDS,
    MODELS,
    ModelEntry,
    cli_defaults,
    schema_fields,
)
from .references import (
    REFERENCE_COMMON,
    REFERENCE_KINDS,
    reference_from_resolved,
    reference_state,
    resolve_state,
)
from .resolve import (
    Resolved,
    build_model,
    load,
    model_from_resolved,
    resolve,
    resolve_target,
    spec_digest,
    versions,
)
from .sections import (
    ANALYSIS_FIELDS,
    INITIAL_KINDS,
    METRICS_FIELDS,
    OUTPUT_FIELDS,
    REQUIRED_SECTIONS,
    SIMULATION_FIELDS,
    SWEEP_COMMON,
    SWEEP_KINDS,
    TOP_LEVEL,
    validate,
)

__all__ = [
    "ANALYSIS_FIELDS",
    "BuildContext",
    "CONTROLLERS",
    "ControllerEntry",
    "Field",
    "INITIAL_KINDS",
    "LINK_KINDS",
    "METRICS_FIELDS",
    "MODELS",
    "ModelEntry",
    "NAMED_STATES",
    "OUTPUT_FIELDS",
    "REFERENCE_COMMON",
    "REFERENCE_KINDS",
    "REQUIRED_SECTIONS",
    "Resolved",
    "SIMULATION_FIELDS",
    "SWEEP_COMMON",
    "SWEEP_KINDS",
    "SpecError",
    "TOP_LEVEL",
    "boolean",
    "build_model",
    "cli_defaults",
    "check_table",
    "choice",
    "integer",
    "is_number",
    "join",
    "load",
    "matrix",
    "model_from_resolved",
    "number",
    "number_list",
    "number_or_list",
    "read_spec",
    "reference_from_resolved",
    "reference_state",
    "resolve",
    "resolve_state",
    "resolve_target",
    "schema_fields",
    "show",
    "spec_digest",
    "state",
    "string",
    "string_list",
    "table",
    "tomllib",
    "unknown_key",
    "validate",
    "versions",
]

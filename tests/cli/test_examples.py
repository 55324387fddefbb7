"""Each example spec runs through the real command and writes readable files; the stored
trajectories equal an in-process `fa.rollout` with the same resolved inputs bit for bit, and
the stored metrics equal values recomputed here, independently, from the stored trajectories."""

from __future__ import annotations

import math

import numpy as np
import pyarrow.parquet as pq
import pytest
from helpers import EXAMPLES, PASSIVE, run_cli

import flexarm as fa
from flexarm._io import load_npz
from flexarm.cli.spec import read_spec  # the TOML parser (tomllib or tomli)

CLASSES = {
    "acrobot": fa.Acrobot,
    "pendubot": fa.Pendubot,
    "two_link": fa.TwoLinkArm,
    "flexible_link": fa.FlexibleLink,
}
EXAMPLE_NAMES = sorted(p.stem for p in EXAMPLES.glob("*.toml"))
# Metric tolerance: the test sums in a different order than the command (e.g. mean of a
# sum vs sum of a mean), so values agree to rounding, ~1e-15 relative; 1e-12 leaves room.
RTOL = 1e-12


def chain_from_meta(params: dict) -> fa.PlanarChain:
    links = []
    for link in params["links"]:
        common = {k: link[k] for k in ("joint_inertia", "tip_mass", "tip_inertia",
                                      "joint_friction", "actuated")}  # fmt: skip
        if link["kind"] == "rigid":
            links.append(fa.Link.rigid(link["mass"], link["length"], link["com"], link["inertia"],
                                       **common))  # fmt: skip
        else:
            links.append(fa.Link.flexible(
                link["length"], link["linear_density"], link["flexural_rigidity"], link["modes"],
                boundary=link["boundary"], damping_ratio=link["damping_ratio"], **common,
            ))  # fmt: skip
    return fa.PlanarChain(links, gravity=tuple(params["gravity"]))


def reference_from_meta(r: dict) -> fa.references.Reference:
    R = fa.references
    if r["kind"] == "setpoint":
        ref = R.setpoint(r["q"])
    elif r["kind"] == "step":
        ref = R.step(r["before"], r["after"], r["t_step"])
    elif r["kind"] == "quintic":
        ref = R.quintic(r["q0"], r["q1"], r["duration"], t0=r["t0"])
    else:
        assert r["kind"] == "sinusoid"
        ref = R.sinusoid(r["amplitude"], r["omega"], r["offset"], r["phase"])
    if r["shaper"] is not None:
        sh = r["shaper"]
        shaper = {"zv": fa.controllers.ZVShaper, "zvd": fa.controllers.ZVDShaper}[sh["kind"]]
        ref = ref.shaped(shaper(sh["omega_n"], sh["zeta"]))
    return ref


def per_input(value, nu: int):
    """A scalar torque limit as one per input (the library reads a float as one input)."""
    return value if value is None or isinstance(value, list) else [value] * nu


def saturated(ctrl, c: dict, nu: int):
    if c["u_max"] is None:
        return ctrl
    return fa.controllers.Saturated(ctrl, per_input(c["u_max"], nu))


def rebuild(meta: dict, arrays: dict):
    """Model(s) and controller from the metadata alone (not through flexarm.cli.spec)."""
    if meta["model"]["kind"] == "planar_chain":
        model = chain_from_meta(meta["model"]["params"])
    else:
        params = {k: tuple(v) if isinstance(v, list) else v
                  for k, v in meta["model"]["params"].items()}  # fmt: skip
        model = CLASSES[meta["model"]["kind"]](**params)
    models = model
    if meta["sweep"] is not None:
        name = meta["sweep"]["parameter"]
        models = [model.replace(**{name: float(v)}) for v in arrays["sweep_values"]]
    c = meta["controller"]
    C = fa.controllers
    if c["kind"] == "zero":
        ctrl = C.ZeroInput()
    elif c["kind"] == "joint_pd":
        ref = reference_from_meta(c["reference"])
        ctrl = saturated(C.JointPD(ref, c["kp"], c["kd"], c["gravity_compensation"]), c, model.nu)
    elif c["kind"] == "computed_torque":
        ctrl = saturated(C.ComputedTorque(reference_from_meta(c["reference"]), c["kp"], c["kd"]),
                         c, model.nu)  # fmt: skip
    elif c["kind"] == "collocated_pfl":
        ctrl = saturated(C.CollocatedPFL(reference_from_meta(c["reference"]), c["kp"], c["kd"]),
                         c, model.nu)  # fmt: skip
    elif c["kind"] == "pid":
        gains = {k: per_input(c[k], model.nu) for k in ("kp", "ki", "kd", "tf")}
        ctrl = C.PID.on_joints(model, c["reference"], **gains,
                               u_max=per_input(c["u_max"], model.nu),
                               anti_windup=c["anti_windup"])  # fmt: skip
    elif c["kind"] == "trajectory_tracking":
        from flexarm import inversion as inv

        tr = c["trajectory"]
        A, B, Cm = inv.linear_system(model, tr["output"])
        move = inv.RestToRest(tr["y0"], tr["y1"], tr["duration"], smoothness=tr["smoothness"])
        res = inv.stable_inversion(A, B, Cm, move, dt=tr["dt"], accuracy=tr["accuracy"])
        q, r = np.array(c["lqr"]["Q"]), np.array(c["lqr"]["R"])
        K = (inv.time_varying_lqr(model, res.x, res.u, tr["dt"], q, r) if c["time_varying"]
             else fa.lqr(model, np.zeros(model.nx), q, r))  # fmt: skip
        ctrl = C.TrajectoryTracking.from_inversion(res, K, u_max=per_input(c["u_max"], model.nu))
    elif c["kind"] == "joint_pd_strain":
        ctrl = C.JointPDStrainFeedback(c["setpoint"], c["kp"], c["kd"], c["ks"], c["ksd"],
                                       u_max=c["u_max"])  # fmt: skip
        assert np.array_equal(ctrl.gain(model), np.array(c["K"]))
    elif c["kind"] == "swing_up":
        # From the stored gains: energy swing-up, then the LQR catch inside x' P x <= level.
        x_top = np.array(c["x_top"])
        swing = C.EnergySwingUp(c["k1"], c["k2"], c["k3"], c["u_max"], q_top=x_top[: model.nq])
        catch = C.StateFeedback(np.array(c["K"]), x_ref=x_top, u_max=c["u_max"], wrap_angles=True)
        ctrl = C.Switching(swing, catch, C.quadratic(x_top, np.array(c["P"]), c["level"]))
        # ... and the stored gains are the library's own design with those weights.
        again = C.swing_up_and_balance(
            model, u_max=c["u_max"], k1=c["k1"], k2=c["k2"], k3=c["k3"], Q=np.array(c["Q"]),
            R=np.array(c["R"]), level=c["level"], x_top=x_top,
        )  # fmt: skip
        assert np.array_equal(again.K, np.array(c["K"])) and np.array_equal(again.P, c["P"])
    else:
        assert c["kind"] == "state_feedback"
        ctrl = C.StateFeedback(
            np.array(c["K"]), x_ref=np.array(c["x_ref"]), u_ff=c["u_ff"],
            u_max=per_input(c["u_max"], model.nu), u_min=per_input(c["u_min"], model.nu),
            wrap_angles=c["wrap_angles"],
        )  # fmt: skip
    return model, models, ctrl


def expected_x0(raw: dict, model: fa.Model, target: np.ndarray) -> np.ndarray:
    """The initial states, recomputed from the spec text."""
    init = raw["initial"]
    named = {k: getattr(model, k)() for k in ("upright", "hanging") if hasattr(model, k)}
    center = target if "center" not in init else (
        np.array(init["center"], dtype=float) if isinstance(init["center"], list)
        else named[init["center"]]
    )  # fmt: skip
    if init["kind"] == "list":
        return np.array(init["states"], dtype=float)
    if init["kind"] == "uniform":
        rng = np.random.default_rng(init["seed"])
        return center + rng.uniform(-1.0, 1.0, (init["n"], model.nx)) * np.array(init["half_width"])
    if init["kind"] == "normal":
        rng = np.random.default_rng(init["seed"])
        return center + rng.standard_normal((init["n"], model.nx)) * np.array(init["std"])
    assert init["kind"] == "grid"
    names = model.state_names()
    axes = sorted(init["axes"].items(), key=lambda kv: names.index(kv[0]))
    grids = np.meshgrid(*[np.linspace(*a["offset"], a["n"]) for _, a in axes], indexing="ij")
    x0 = np.tile(center, (grids[0].size, 1))
    for (name, _), g in zip(axes, grids, strict=True):
        x0[:, names.index(name)] += g.ravel()
    return x0


def wrapped(a):
    return np.mod(a + math.pi, 2 * math.pi) - math.pi


def _tip_shapes(model):
    """Per flexible link: the offset of its modal coordinates in q and phi_j(L) (m per unit)."""
    try:
        info = model.native.modal_info()
    except ValueError:
        return None
    out, offset = [], model.n_joints
    for link in info:
        if link["n_modes"]:
            out.append((offset, list(link["tip_deflection"])))
        offset += link["n_modes"]
    return out


def recompute_metrics(t, x, u, status, target, model_of, opts, passive):
    """The metric definitions of flexarm.cli.metrics, written out again row by row: the tip
    metrics and the tip bands of success for flexible models only, overshoot only from a
    start within a quarter turn of the target (and the column only if some rollout has one)."""
    nq, nj = model_of(0).nq, model_of(0).n_joints
    flexible = _tip_shapes(model_of(0)) is not None
    names = ("success", "settling_time", "overshoot", "peak_torque", "rms_torque",
             "control_energy", "final_error")  # fmt: skip
    names += ("tip_vibration", "final_tip_deflection", "final_tip_rate") if flexible else ()
    out = {k: [] for k in names}
    if passive:
        out["energy_drift"] = []
    for i in range(x.shape[0]):
        xi, ui = x[i], u[i]
        ea = wrapped(xi[:, :nj] - target[:nj])
        ev = xi[:, nq : nq + nj] - target[nq : nq + nj]
        ok = status[i] == "ok"
        inside = (
            ok
            and bool(np.all(np.abs(ea[-1]) <= opts["angle_tol"]))
            and bool(np.all(np.abs(ev[-1]) <= opts["velocity_tol"]))
        )
        if flexible:
            w = wd = 0.0
            for offset, phi in _tip_shapes(model_of(i)):
                w = max(w, abs(sum(p * xi[-1, offset + j] for j, p in enumerate(phi))))
                wd = max(wd, abs(sum(p * xi[-1, nq + offset + j] for j, p in enumerate(phi))))
            out["final_tip_deflection"].append(w)
            out["final_tip_rate"].append(wd)
            inside = inside and w <= opts["tip_deflection_tol"] and wd <= opts["tip_rate_tol"]
        out["success"].append(inside)
        err = np.max(np.abs(ea), axis=1)
        inside = err < opts["settle_band"]
        settle = math.nan
        for k in range(len(t)):
            if inside[k:].all():
                settle = t[k]
                break
        out["settling_time"].append(settle)
        over = 0.0
        for j in range(nj):
            s = np.sign(ea[0, j])
            over = max(over, float(np.max(-s * ea[:, j])))
        if np.any(np.abs(ea[0]) > math.pi / 2):
            over = math.nan
        out["overshoot"].append(over)
        out["peak_torque"].append(np.max(np.abs(ui)))
        p = np.sum(ui**2, axis=1)
        out["rms_torque"].append(math.sqrt(np.mean(p)))
        out["control_energy"].append(sum((p[k] + p[k + 1]) / 2 * (t[k + 1] - t[k])
                                         for k in range(len(t) - 1)))  # fmt: skip
        e = xi[-1] - target
        e[:nj] = wrapped(e[:nj])
        out["final_error"].append(math.sqrt(np.sum(e**2)))
        if flexible:
            start = int(math.floor((1 - opts["tip_window"]) * (len(t) - 1)))
            tips = np.array([model_of(i).output(s, "tip_position") for s in xi[start:]])
            dev = tips - tips.mean(axis=0)
            out["tip_vibration"].append(math.sqrt(np.mean(np.sum(dev**2, axis=1))))
        if passive:
            energy = np.array([sum(model_of(i).energy(s)) for s in xi])
            out["energy_drift"].append(np.max(np.abs(energy - energy[0])) / abs(energy[0]))
    result = {k: np.array(v, dtype=float) for k, v in out.items()}
    if np.isnan(result["overshoot"]).all():
        del result["overshoot"]
    return result


def check_results(out, spec_path, stdout):
    arrays, meta = load_npz(out)
    table = pq.read_table(out.with_name(out.stem + ".metrics.parquet")).to_pydict()
    raw = read_spec(spec_path)
    model, models, ctrl = rebuild(meta, arrays)
    target = arrays["target"]
    n = arrays["x"].shape[0]
    assert meta["n_rollouts"] == n == len(table["rollout"])
    assert set(meta["versions"]) >= {"flexarm", "numpy", "python"}

    # The LQR gain is python-control's on the nominal model at the named equilibrium.
    c = raw["controller"]
    if "lqr" in c:
        eq = {"upright": model.upright(), "hanging": model.hanging()}[c["equilibrium"]] if (
            "equilibrium" in c) else target  # fmt: skip
        q, r = np.array(c["lqr"]["Q"], float), np.array(c["lqr"]["R"], float)
        q = np.diag(q) if q.ndim == 1 else q
        r = np.diag(r) if r.ndim == 1 else r
        assert np.array_equal(np.array(meta["controller"]["K"]), fa.lqr(model, eq, q, r))

    # A time-varying joint reference: the stored one is the spec's (restricted to the joints
    # the controller drives), and the target is where it ends, at rest, links undeformed.
    ref = raw.get("reference", {})
    if ref.get("kind", "setpoint") != "setpoint":
        stored = meta["controller"]["reference"]
        joints = stored["joints"]
        for key, value in ref.items():
            if key == "shaper":
                assert stored["shaper"] == {"zeta": 0.0, **value}
            elif isinstance(value, list):
                assert stored[key] == [float(value[j]) for j in joints], key
            else:
                assert stored[key] == value, key
        final = {"quintic": "q1", "step": "after", "sinusoid": "offset"}[ref["kind"]]
        expect = np.zeros(model.nx)
        expect[: model.n_joints] = ref.get(final, 0.0)
        assert np.array_equal(target, expect)
    # Gains from a closed-loop natural frequency w and damping ratio z: w^2, 2 z w, times the
    # driven joint's diagonal inertia at the target for the torque-level joint PD.
    if "natural_frequency" in c:
        w, z = c["natural_frequency"], c.get("damping_ratio", 1.0)
        joints = meta["controller"]["reference"]["joints"]
        m = model.mass_matrix(target[: model.nq])
        inertia = np.array([m[j, j] for j in joints]) if c["kind"] == "joint_pd" else 1.0
        np.testing.assert_allclose(meta["controller"]["kp"], inertia * w**2, rtol=1e-15)
        np.testing.assert_allclose(meta["controller"]["kd"], inertia * 2 * z * w, rtol=1e-15)

    # Initial states, and the per-rollout parameter of a sweep (value outer, state inner).
    x0 = expected_x0(raw, model, target)
    if "sweep" in raw:
        sw = raw["sweep"]
        if sw["kind"] == "linspace":
            values = np.linspace(sw["start"], sw["stop"], sw["n"])
        else:
            values = np.array(sw["values"], float)
        assert np.array_equal(arrays["sweep_values"], np.repeat(values, x0.shape[0]))
        assert np.array_equal(np.array(table[sw["parameter"]]), arrays["sweep_values"])
        x0 = np.tile(x0, (values.size, 1))
    assert np.array_equal(arrays["x0"], x0)

    # Bit for bit against the in-process engine.
    res = fa.rollout(models, ctrl, arrays["x0"], **meta["rollout"])
    for key in ("t", "x", "u", "x_final", "fail_step"):
        assert np.array_equal(arrays[key], getattr(res, key), equal_nan=True), key
    assert arrays["status"].tolist() == res.status.tolist() == table["status"]
    assert np.array_equal(arrays["x"][:, 0], arrays["x0"])

    # Metrics, recomputed from the stored trajectories.
    def model_of(i):
        return models[i] if isinstance(models, list) else model

    opts = {
        "angle_tol": 0.05,
        "velocity_tol": 0.1,
        "settle_band": 0.02,
        "tip_window": 0.2,
        "tip_deflection_tol": 0.005,
        "tip_rate_tol": 0.05,
    }
    opts.update(raw.get("metrics", {}))
    expect = recompute_metrics(arrays["t"], arrays["x"], arrays["u"], arrays["status"],
                               target, model_of, opts, meta["passive"])  # fmt: skip
    assert sorted(k[7:] for k in arrays if k.startswith("metric_")) == sorted(expect)
    for name, values in expect.items():
        stored = np.array(table[name], dtype=float)
        np.testing.assert_allclose(stored, values, rtol=RTOL, atol=0, equal_nan=True,
                                   err_msg=name)  # fmt: skip
        assert np.array_equal(arrays[f"metric_{name}"].astype(float), stored, equal_nan=True)
    k = int(expect["success"].sum())
    assert f"success rate: {k / n:.1%} ({k} of {n})" in stdout
    return arrays, meta, expect


@pytest.mark.parametrize("name", EXAMPLE_NAMES)
def test_example_runs_and_round_trips(tmp_path, name):
    spec = EXAMPLES / f"{name}.toml"
    out = tmp_path / f"{name}.npz"
    proc = run_cli("rollout", spec, "-o", out, "--plot", tmp_path / f"{name}.png")
    assert proc.returncode == 0, proc.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(
        [f"{name}.npz", f"{name}.metrics.parquet", f"{name}.png"]
    )
    arrays, meta, metrics = check_results(out, spec, proc.stdout)
    assert meta["spec_path"] == str(spec)


def test_examples_exist():
    assert {
        "acrobot_balance",
        "payload_sweep",
        "acrobot_grid",
        "spong_swing_up",
        "flexible_link_point_to_point",
        "flexible_link_point_to_point_zv",
        "flexible_link_point_to_point_strain",
        "two_link_flexible",
    } <= set(EXAMPLE_NAMES)


def test_balance_example_balances(tmp_path):
    """The LQR balance example's rollouts all end in the terminal region."""
    out = tmp_path / "b.npz"
    proc = run_cli("rollout", EXAMPLES / "acrobot_balance.toml", "-o", out, "--quiet")
    assert proc.returncode == 0, proc.stderr
    arrays, _ = load_npz(out)
    assert arrays["metric_success"].all()


def test_passive_run_reports_energy_drift(tmp_path):
    """A zero-input run of a frictionless arm: energy drift is reported, and small for RK4
    at dt = 1 ms over 2 s (values seen ~2e-12; the bound 1e-9 flags an integrator or
    energy bug, not rounding)."""
    spec = tmp_path / "passive.toml"
    spec.write_text(PASSIVE)
    out = tmp_path / "passive.npz"
    proc = run_cli("rollout", spec, "-o", out)
    assert proc.returncode == 0, proc.stderr
    arrays, meta, metrics = check_results(out, spec, proc.stdout)
    assert meta["passive"] and "energy_drift" in metrics
    assert np.all(metrics["energy_drift"] < 1e-9)
    assert np.all(arrays["u"] == 0)


PFL_SINE = """
[model]
preset = "acrobot.spong1995"

[reference]
kind = "sinusoid"
amplitude = [0.0, 0.5]
omega = [0.0, 4.0]
offset = [0.0, 0.0]

[controller]
kind = "collocated_pfl"
natural_frequency = 10.0
damping_ratio = 0.7
u_max = 20.0

[simulation]
dt = 0.002
duration = 2.0
record_every = 10

[initial]
kind = "normal"
center = "hanging"
std = [0.05, 0.05, 0.0, 0.0]
n = 6
seed = 3
"""

PD_STEP_ZVD = """
[model]
preset = "pendubot.gymnasium"

[reference]
kind = "step"
before = [0.0, 0.0]
after = [0.3, 0.0]
t_step = 0.1
shaper = { kind = "zvd", omega_n = 3.0, zeta = 0.02 }

[controller]
kind = "joint_pd"
kp = 40.0
kd = 8.0
gravity_compensation = true

[simulation]
dt = 0.002
duration = 3.0
record_every = 10

[initial]
kind = "list"
states = [[0.0, 0.0, 0.0, 0.0], [0.1, -0.1, 0.0, 0.0]]
"""


@pytest.mark.parametrize("text", [PFL_SINE, PD_STEP_ZVD], ids=["pfl_sinusoid", "pd_step_zvd"])
def test_kinds_without_an_example_round_trip(tmp_path, text):
    """Collocated PFL along a sinusoid (the Acrobot's elbow) and gravity-compensated joint PD
    along a ZVD-shaped step (the Pendubot's shoulder) round-trip like the examples."""
    spec = tmp_path / "s.toml"
    spec.write_text(text)
    out = tmp_path / "s.npz"
    proc = run_cli("rollout", spec, "-o", out)
    assert proc.returncode == 0, proc.stderr
    arrays, meta, _ = check_results(out, spec, proc.stdout)
    assert meta["controller"]["reference"]["joints"] == ([1] if "acrobot" in text else [0])
    assert np.all(arrays["status"] == "ok")

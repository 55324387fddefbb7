"""`flexarm analyze`: poles and transmission zeros of the linearization at an equilibrium."""

from __future__ import annotations

import json
import math

import numpy as np
from helpers import EXAMPLES, run_cli

import flexarm as fa


def analyze(tmp_path, text, *extra):
    spec = tmp_path / "a.toml"
    spec.write_text(text)
    return run_cli("analyze", spec, *extra)


def test_seed_acrobot_upright(tmp_path):
    """docs/design.md (2): with y = theta1 the seed Acrobot's zeros are +-sqrt(80/12) = +-2.582
    (non-minimum phase); relative degree 2; poles those of the exact linearization."""
    text = '[model]\npreset = "acrobot.seed"\n[analysis]\nequilibrium = "upright"\n'
    proc = analyze(tmp_path, text + 'outputs = ["joint:0", "tip_position"]\n', "--json")
    assert proc.returncode == 0, proc.stderr
    rep = json.loads(proc.stdout)
    ch = {c["output"]: c for c in rep["channels"]}
    z = sorted((complex(*v) for v in ch["joint:0"]["zeros"]), key=lambda c: c.real)
    r = math.sqrt(80 / 12)
    # Tolerance 1e-9: the linearization is exact (dual numbers); zeros come from an
    # eigenvalue problem of size 5 at rounding level.
    assert abs(z[0] - (-r)) < 1e-9 and abs(z[1] - r) < 1e-9, z
    assert ch["joint:0"]["relative_degree"] == 2
    assert ch["joint:0"]["verdict"] == "non-minimum-phase"
    # tip_y is stationary at the upright: its Jacobian vanishes, so no transfer at all.
    assert ch["tip_position:1"]["verdict"] == "zero transfer function"
    acro = fa.Acrobot.seed()
    a, _ = acro.linearization(acro.upright())
    poles = np.sort_complex(np.array([complex(*p) for p in rep["poles"]]))
    np.testing.assert_allclose(poles, np.sort_complex(np.linalg.eigvals(a)), atol=1e-9)
    assert rep["equilibrium_residual"] < 1e-12


def test_pendubot_hanging_is_marginal(tmp_path):
    """Collocated output of the hanging Pendubot: the zeros are the locked-shoulder passive
    pendulum's, +-j sqrt(m2 g lc2 / (m2 lc2^2 + I2)) (gymnasium parameters: sqrt(3.92))."""
    proc = analyze(tmp_path, '[model]\npreset = "pendubot.gymnasium"\n[reference]\n'
                   'state = "hanging"\n', "--json")  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    (ch,) = json.loads(proc.stdout)["channels"]
    z = sorted((complex(*v) for v in ch["zeros"]), key=lambda c: c.imag)
    w = math.sqrt(1.0 * 9.8 * 0.5 / (1.0 * 0.25 + 1.0))
    assert abs(z[0] - (-1j * w)) < 1e-9 and abs(z[1] - 1j * w) < 1e-9, z
    assert ch["verdict"] == "marginal"
    modes = json.loads(proc.stdout)["modes"]
    assert all(m["kind"] == "pair" for m in modes) and len(modes) == 2


def test_table_output(tmp_path):
    proc = analyze(tmp_path, '[model]\npreset = "acrobot.seed"\n')
    assert proc.returncode == 0, proc.stderr
    assert "an equilibrium" in proc.stdout
    assert "joint:0" in proc.stdout and "non-minimum-phase" in proc.stdout
    assert "-2.582, +2.582" in proc.stdout


def test_bad_output_name(tmp_path):
    proc = analyze(tmp_path, '[model]\npreset = "acrobot.seed"\n[analysis]\noutputs = ["elbow"]\n')
    assert proc.returncode == 2
    assert proc.stderr.startswith("flexarm: error: ")
    assert """a.toml: key 'analysis.outputs[0]': output = "elbow" is invalid""" in proc.stderr


def test_closed_loop_poles_of_the_spec_gain(tmp_path):
    """With a state-feedback controller in the spec, the closed-loop poles eig(A - B K) of its
    LQR gain are reported; they are stable and match an in-process computation (1e-9)."""
    text = (EXAMPLES / "acrobot_balance.toml").read_text()
    proc = analyze(tmp_path, text, "--json")
    assert proc.returncode == 0, proc.stderr
    rep = json.loads(proc.stdout)
    acro = fa.Acrobot.seed()
    x = acro.upright()
    a, b = acro.linearization(x)
    k = fa.lqr(acro, x, np.eye(4), np.eye(1))
    expect = np.sort_complex(np.linalg.eigvals(a - b @ k))
    got = np.sort_complex(np.array([complex(*p) for p in rep["closed_loop_poles"]]))
    np.testing.assert_allclose(got, expect, atol=1e-9)
    assert np.all(got.real < 0)


def test_flexible_link_outputs_collocated_vs_tip(tmp_path):
    """The classic flexible link (examples/flexible_link_pd.toml's [analysis]): the tip angle
    is non-minimum phase, the joint angle and the reflected tip minimum phase (or marginal),
    by the zeros and by the nonlinear zero dynamics alike; the zero-dynamics eigenvalues are
    the transmission zeros (tolerance 1e-5 relative: the zero dynamics are linearized by
    central differences, step 1e-6); modal frequencies are the model's own."""
    proc = run_cli("analyze", EXAMPLES / "flexible_link_pd.toml", "--json")
    assert proc.returncode == 0, proc.stderr
    rep = json.loads(proc.stdout)
    ch = {c["output"]: c for c in rep["channels"]}
    outs = {o["output"]: o for o in rep["outputs"]}
    assert ch["tip_angle"]["verdict"] == "non-minimum-phase"
    assert outs["tip_angle"]["zero_dynamics"]["verdict"] == "non-minimum-phase"
    for name in ("joint", "reflected_tip"):
        assert ch[name]["verdict"] in ("minimum-phase", "marginal"), name
        assert outs[name]["zero_dynamics"]["verdict"] in ("minimum-phase", "marginal"), name
    for name in ("joint", "tip_angle", "reflected_tip", "point:0.5"):
        assert ch[name]["relative_degree"] == 2
        z = np.array([complex(*v) for v in ch[name]["zeros"]])
        ev = np.array([complex(*v) for v in outs[name]["zero_dynamics"]["eigenvalues"]])
        assert z.size == ev.size == 6
        # Matched as sets (conjugate pairs may come in either order).
        dist = np.abs(z[:, None] - ev[None, :]).min(axis=1)
        assert np.all(dist <= 1e-5 * np.maximum(1.0, np.abs(z))), (name, z, ev)
    link = fa.FlexibleLink(length=1.0, linear_density=1.0, flexural_rigidity=10.0,
                           hub_inertia=0.1, tip_mass=0.1, modes=3, damping_ratio=0.01)  # fmt: skip
    np.testing.assert_allclose(rep["modal"]["clamped_frequencies"][0],
                               link.modal_frequencies()[0], rtol=1e-12)  # fmt: skip
    x = np.zeros(link.nx)
    x[0] = 0.5
    np.testing.assert_allclose(rep["modal"]["natural_frequencies"],
                               link.natural_frequencies(x), rtol=1e-12)  # fmt: skip
    # Undamped modal analysis: one rigid-body mode (0), then near the damped frequencies.
    w = rep["modal"]["modal_analysis"]
    assert w[0] == 0.0 and np.allclose(w[1:], rep["modal"]["natural_frequencies"], rtol=1e-3)


def test_two_link_chain_square_outputs(tmp_path):
    """A two-input chain: `joint` and `tip_angle` are square outputs; their MIMO zeros are
    flexarm.analysis's in process, and the zero dynamics of the joints are (marginally)
    stable while the tips' are not."""
    proc = run_cli("analyze", EXAMPLES / "two_link_flexible.toml", "--json")
    assert proc.returncode == 0, proc.stderr
    rep = json.loads(proc.stdout)
    outs = {o["output"]: o for o in rep["outputs"]}
    assert outs["joint"]["square"] and outs["joint"]["relative_degree"] == [2, 2]
    assert outs["joint"]["zero_dynamics"]["verdict"] in ("minimum-phase", "marginal")
    assert outs["tip_angle"]["zero_dynamics"]["verdict"] == "non-minimum-phase"
    from flexarm import analysis
    from flexarm.cli import spec as sp

    model = sp.load(EXAMPLES / "two_link_flexible.toml").model
    x = np.zeros(model.nx)
    a, b = model.linearization(x)
    expect = np.sort_complex(analysis.transmission_zeros(a, b, model.output_jacobian(x, "joint")))
    got = np.sort_complex(np.array([complex(*v) for v in outs["joint"]["zeros"]]))
    np.testing.assert_allclose(got, expect, rtol=1e-12, atol=1e-12)
    assert len(rep["modal"]["clamped_frequencies"]) == 2

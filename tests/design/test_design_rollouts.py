"""The worked example examples/link_design_rollouts.py: uniform vs shape-optimized link of equal
total inertia under the same rigid-body hub PD, payload Monte Carlo in batch rollouts."""

import importlib.util
import pathlib

import matplotlib.image
import numpy as np
import pytest

import flexarm as fa

ROOT = pathlib.Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def example(tmp_path_factory):
    spec = importlib.util.spec_from_file_location(
        "link_design_rollouts", ROOT / "examples" / "link_design_rollouts.py"
    )
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    out = tmp_path_factory.mktemp("rollouts") / "rollouts.png"
    return mod, out, mod.main([str(out)])


def test_figure_is_written_and_not_blank(example):
    _, out, _ = example
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert out.stat().st_size > 50_000
    img = matplotlib.image.imread(out)[..., :3]
    assert img.shape[0] > 500 and img.shape[1] > 800
    # Mostly white background, but a few per cent of the pixels carry ink of both colours.
    ink = img.min(axis=2) < 0.8
    assert 0.02 < ink.mean() < 0.6
    red = (img[..., 0] > 0.6) & (img[..., 2] < 0.4)
    blue = (img[..., 2] > 0.5) & (img[..., 0] < 0.3)
    assert red.mean() > 1e-3 and blue.mean() > 1e-3


def test_equal_inertia_same_controller(example):
    mod, _, study = example
    uni, opt = study["candidates"]
    assert (uni.name, opt.name) == ("uniform", "optimized")
    # Same rigid-body inertia about the joint (the controller's model): M[0, 0] at rest.
    j = [c.model.mass_matrix(np.zeros(c.model.nq))[0, 0] for c in (uni, opt)]
    assert j[0] == pytest.approx(study["optimum"].target_inertia, rel=1e-12)
    assert j[1] == pytest.approx(j[0], rel=1e-9)
    runs = study["runs"]
    assert runs["uniform"]["gains"] == runs["optimized"]["gains"]
    # The first hub-pinned frequency of the native models is the design's (FE, same mesh).
    for c, point in ((uni, study["optimum"].uniform), (opt, study["optimum"].optimum)):
        f_model = c.model.natural_frequencies()[0]
        assert f_model == pytest.approx(point.hub_pinned_frequencies[0], rel=1e-3)
    # 64 per-rollout payloads, seeded, around the nominal 0.1 kg.
    p = study["payloads"]
    assert p.shape == (64,) and 0.03 < p.min() < p.max() < 0.3
    assert np.median(p) == pytest.approx(0.1, rel=0.15)


def rerun(mod, study, name, rows):
    """Rollouts `rows` of candidate `name` run again, alone, with the engine recording the
    tip angle and the hub angle (`outputs`, evaluated in Rust from each recorded state): an
    independent source for what the example derives from its states."""
    c = next(c for c in study["candidates"] if c.name == name)
    models = [c.model.replace(tip_mass=float(m)) for m in study["payloads"][rows]]
    ctrl, _, _ = mod.hub_pd(study["optimum"].target_inertia, c.model.nq)
    return c, fa.rollout(
        models,
        ctrl,
        np.zeros((len(rows), c.model.nx)),
        dt=mod.DT,
        steps=int(round(mod.DURATION / mod.DT)),
        control_every=mod.CONTROL_EVERY,
        record_every=mod.CONTROL_EVERY,
        outputs=["tip_angle", "joint"],
    )


def median_rows(values):
    """The two rollouts whose mean is the median of 64 values."""
    return np.argsort(values, kind="stable")[31:33]


@pytest.fixture(scope="module")
def reruns(example):
    mod, _, study = example
    out = {}
    for name in ("uniform", "optimized"):
        rows = median_rows(study["runs"][name]["residual"])
        out[name] = (rows, *rerun(mod, study, name, rows))
    return out


def test_tip_angle_map_matches_the_engine_output(example, reruns):
    # The example gets the tip angle from the exact Jacobian of the (linear) output
    # theta + w(L)/L applied to its recorded states, and the deflection as (tip angle -
    # hub angle) L. The engine's own `tip_angle` and `joint` outputs of the same rollouts run
    # again must agree: the rows of a batch are independent (same law, same RK4 steps), so
    # to rounding (1e-12 rad; the angles are O(1) rad).
    mod, _, study = example
    for name, (rows, c, res) in reruns.items():
        r = study["runs"][name]
        assert res.ok.all()
        tip, hub = res.output("tip_angle:0"), res.output("joint:0")
        np.testing.assert_allclose(r["tip_angle"][rows], tip, rtol=0, atol=1e-12)
        deflection = (tip - hub) * c.modal.length
        np.testing.assert_allclose(r["deflection"][rows], deflection, rtol=0, atol=1e-12)
        assert np.isfinite(r["tip_angle"]).all()
        assert r["tip_angle"][:, -1] == pytest.approx(mod.MOVE, abs=mod.BAND)


def test_median_residual_ratio_from_the_engine_outputs(example, reruns):
    # The reported ratio of median residual vibrations, recomputed from an independent
    # source: the two median rollouts of each link run again with the deflection taken
    # from the engine's outputs, the RMS over the residual window done here. Agreement to
    # 1e-9 relative (rounding of the tip angle, 1e-12 rad, against a residual deflection of
    # 1e-7 .. 1e-3 m times the 1 m link).
    mod, _, study = example
    medians = {}
    for name, (rows, c, res) in reruns.items():
        defl = (res.output("tip_angle:0") - res.output("joint:0")) * c.modal.length
        window = res.t >= mod.RESIDUAL_FROM
        rms = np.sqrt(np.mean(defl[:, window] ** 2, axis=1))
        np.testing.assert_allclose(rms, study["runs"][name]["residual"][rows], rtol=1e-9)
        medians[name] = rms.mean()
    assert study["residual_ratio"] == pytest.approx(
        medians["uniform"] / medians["optimized"], rel=1e-8
    )


def test_optimized_link_vibrates_less_and_settles_faster(example):
    # Measured (see the example's docstring): median residual tip vibration (RMS of w(L) over
    # 1 .. 2 s) 1.01 mm uniform vs 1.15e-4 mm optimized, ratio 8.8e3; median tip-angle
    # settling (1 mrad) 1.25 s vs 0.66 s; median peak tip deflection 96 mm vs 6.0 mm. Bounds
    # leave a factor ~2 (ratio > 4e3) and ~10 % (times) of room for platform differences.
    _, _, study = example
    uni, opt = study["runs"]["uniform"], study["runs"]["optimized"]
    res_u, res_o = np.median(uni["residual"]), np.median(opt["residual"])
    print("median residual [mm]", 1e3 * res_u, 1e3 * res_o, "ratio", res_u / res_o)
    assert study["residual_ratio"] == pytest.approx(res_u / res_o)
    assert res_o < res_u
    assert res_u / res_o > 4e3
    assert 0.8e-3 < res_u < 1.3e-3
    assert np.median(opt["settling"]) < 0.75 < 1.1 < np.median(uni["settling"])
    assert np.median(opt["peak_deflection"]) < 0.1 * np.median(uni["peak_deflection"])
    # Every payload, not just the median: the optimized link is better in each rollout.
    assert np.all(opt["residual"] < uni["residual"])
    # The mechanism: the uniform link's first closed-loop flexible mode sits near the
    # control bandwidth, the optimized link's far above it.
    assert uni["closed_loop"][0, 0] < 25.0 < 100.0 < opt["closed_loop"][0, 0]

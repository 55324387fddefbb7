"""`flexarm plot` and `flexarm animate` produce images that are not blank, and the arm drawn
from the stored states (the model rebuilt from the metadata, its links' points from the Rust
binding `deformed_shapes`) is the model's own geometry."""

from __future__ import annotations

import numpy as np
import pytest
from helpers import EXAMPLES, SMALL, run_cli
from PIL import Image

import flexarm as fa
from flexarm._io import load_npz
from flexarm.cli import plots


@pytest.fixture(scope="module")
def results(tmp_path_factory):
    folder = tmp_path_factory.mktemp("plots")
    out = folder / "sweep.npz"
    proc = run_cli("rollout", EXAMPLES / "payload_sweep.toml", "-o", out, "--quiet")
    assert proc.returncode == 0, proc.stderr
    return out


def image_stats(img: Image.Image) -> tuple[float, int]:
    rgb = np.asarray(img.convert("RGB"))
    colors = np.unique(rgb.reshape(-1, 3), axis=0).shape[0]
    return float(rgb.std()), colors


def test_plot_png(results, tmp_path):
    png = tmp_path / "overview.png"
    proc = run_cli("plot", results, "-o", png)
    assert proc.returncode == 0, proc.stderr
    with Image.open(png) as img:
        assert img.format == "PNG" and img.size[0] >= 800
        std, colors = image_stats(img)
    # A blank or single-colour figure has std 0 and a handful of colours; lines in a
    # colormap, text and histograms give thousands of distinct colours.
    assert std > 20 and colors > 100, (std, colors)


def test_plot_default_name(results):
    proc = run_cli("plot", results)
    assert proc.returncode == 0, proc.stderr
    assert results.with_suffix(".png").is_file()


def test_animate_gif(results, tmp_path):
    gif = tmp_path / "arm.gif"
    proc = run_cli("animate", results, "-o", gif, "--rollouts", "0,40,71", "--frames", "30")
    assert proc.returncode == 0, proc.stderr
    assert "(30 frames)" in proc.stdout
    with Image.open(gif) as img:
        assert img.format == "GIF" and img.n_frames == 30
        frames = []
        for k in (0, img.n_frames - 1):
            img.seek(k)
            frames.append(np.asarray(img.convert("RGB")).astype(int))
            std, colors = image_stats(img)
            assert std > 10 and colors >= 5, (k, std, colors)
    assert np.abs(frames[0] - frames[1]).sum() > 0, "the arm does not move"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["arm.gif"]


def test_animate_needs_gif_and_valid_index(results, tmp_path):
    proc = run_cli("animate", results, "-o", tmp_path / "arm.png")
    assert proc.returncode == 2 and "expected a path ending in .gif" in proc.stderr
    proc = run_cli("animate", results, "-o", tmp_path / "arm.gif", "--rollouts", "999")
    assert proc.returncode == 2 and "index 999 out of range" in proc.stderr
    assert list(tmp_path.iterdir()) == []


def test_drawn_tip_is_the_model_tip(tmp_path):
    """The animation's geometry (joint angles + link lengths from the metadata) puts the tip
    where the model's `tip_position` output does, to rounding (1e-12 m)."""
    spec = tmp_path / "s.toml"
    spec.write_text(SMALL.replace('preset = "acrobot.seed"', 'preset = "acrobot.seed"\nl2 = 0.7'))
    out = tmp_path / "s.npz"
    assert run_cli("rollout", spec, "-o", out, "--quiet").returncode == 0
    arrays, meta = load_npz(out)
    model = fa.Acrobot.seed(l2=0.7)
    for i in (0, 5):
        tip = plots.tip_trajectory(meta, arrays, i)
        expect = np.array([model.output(s, "tip_position") for s in arrays["x"][i]])
        np.testing.assert_allclose(tip, expect, rtol=0, atol=1e-12)


def test_flexible_link_is_drawn_deformed_through_its_tip(tmp_path) -> None:
    # The deformed-beam drawer ends exactly at the model's tip (the last station is x = L,
    # where the sampled mode values are the exact tip deflections): 1e-12 m.
    out = tmp_path / "flex.npz"
    done = run_cli("rollout", EXAMPLES / "flexible_link_pd.toml", "-o", out, "--quiet")
    assert done.returncode == 0, done.stderr
    arrays, meta = load_npz(out)
    # Rollout 0's own payload (the spec sweeps it; the clamped-mass shapes depend on it).
    params = dict(meta["model"]["params"], tip_mass=float(arrays["sweep_values"][0]))
    model = fa.FlexibleLink(**params)
    drawn = plots.tip_trajectory(meta, arrays, 0)
    exact = np.array([model.output(x, "tip_position") for x in arrays["x"][0]])
    np.testing.assert_allclose(drawn, exact, atol=1e-12)
    # And the beam is visibly bent somewhere (max deflection of the drawn polyline off the
    # chord, in m): the move excites the first mode by about a centimetre.
    pts = plots.arm_points(plots.model_of(meta, arrays, 0), arrays["x"][0])
    chord = pts[:, -1] - pts[:, 0]
    normal = np.stack([-chord[:, 1], chord[:, 0]], axis=1) / np.linalg.norm(chord, axis=1)[:, None]
    off = np.abs(np.einsum("tpk,tk->tp", pts - pts[:, :1], normal)).max()
    assert 1e-3 < off < 0.1


def test_planar_chain_is_drawn_through_its_tip(tmp_path) -> None:
    """The two-link flexible chain: the drawer (per link the deformed beam, the next joint
    angle relative to the deformed tip tangent) ends at the model's tip_position (1e-12 m),
    and the GIF draws it."""
    out = tmp_path / "chain.npz"
    done = run_cli("rollout", EXAMPLES / "two_link_flexible.toml", "-o", out, "--quiet")
    assert done.returncode == 0, done.stderr
    arrays, meta = load_npz(out)
    from flexarm.cli import spec as sp

    model = sp.load(EXAMPLES / "two_link_flexible.toml").model
    for i in (0, 7):
        drawn = plots.tip_trajectory(meta, arrays, i)
        exact = np.array([model.output(x, "tip_position") for x in arrays["x"][i]])
        np.testing.assert_allclose(drawn, exact, rtol=0, atol=1e-12)
    gif = tmp_path / "chain.gif"
    proc = run_cli("animate", out, "-o", gif, "--rollouts", "0,7", "--frames", "10")
    assert proc.returncode == 0, proc.stderr
    with Image.open(gif) as img:
        assert img.n_frames == 10


def test_deformed_shapes_batch_matches_the_model():
    """`deformed_shapes` on a batch equals the per-configuration `Model.deformed_shape` of the
    flexible models bit for bit, and for a two-link arm gives straight links whose joint is
    at `l1 (sin th1, -cos th1)` and whose end is the model's `tip_position` (1e-15 m)."""
    rng = np.random.default_rng(3)
    acro = fa.Acrobot.seed(l2=0.7)
    q = rng.uniform(-3, 3, (5, 2))
    pts = fa._flexpy.deformed_shapes(acro.native, q, 4)
    assert pts.shape == (5, 2, 4, 2)
    elbow = 0.5 * np.stack([np.sin(q[:, 0]), -np.cos(q[:, 0])], axis=1)
    np.testing.assert_allclose(pts[:, 0, -1], elbow, rtol=0, atol=1e-15)
    np.testing.assert_array_equal(pts[:, 1, 0], pts[:, 0, -1])
    for i in range(5):
        x = np.concatenate([q[i], [0.0, 0.0]])
        np.testing.assert_allclose(pts[i, 1, -1], acro.output(x, "tip_position"), atol=1e-15)
    # Straight: the middle points lie on the chord at equal spacing.
    np.testing.assert_allclose(pts[:, :, 1], (2 * pts[:, :, 0] + pts[:, :, 3]) / 3, atol=1e-15)
    link = fa.FlexibleLink.classic()
    qf = rng.normal(0, 0.01, (3, link.nq))
    batch = fa._flexpy.deformed_shapes(link.native, qf, 9)
    for i in range(3):
        assert np.array_equal(batch[i], link.native.deformed_shape(qf[i], 9))
    with pytest.raises(ValueError, match=r"q must have shape \(M, 2\)"):
        fa._flexpy.deformed_shapes(acro.native, np.zeros((3, 4)), 4)
    with pytest.raises(ValueError, match="points_per_link = 1"):
        fa._flexpy.deformed_shapes(acro.native, q, 1)


def test_tracking_overview_draws_reference_every_input_and_tip_deflection(tmp_path, monkeypatch):
    """The overview of a tracking task (the two-link flexible chain following a quintic)
    draws each joint with the reference it tracked (the spec's quintic, evaluated at the
    record times), every input (both torques), and the tip deflection of both flexible links
    (`w(L) = phi(L) . delta` from the stored modal coordinates); a batch also gets its
    distributions row, a single rollout does not."""
    run = fa.run_spec(EXAMPLES / "two_link_flexible.toml")
    path = run.save(tmp_path / "chain.npz")
    arrays, meta = load_npz(path)
    figures = []
    monkeypatch.setattr(plots, "_save", lambda fig, p, dpi=100: figures.append(fig) or p)
    plots.overview(arrays, meta, tmp_path / "o.png")
    axes = np.array(figures[0].axes[: 3 * 3]).reshape(3, 3)
    ref = fa.references.quintic([0.0, 0.0], [1.0, -0.8], 1.5)
    for j in (0, 1):
        lines = {ln.get_label(): ln for ln in axes[0, j].lines}
        assert "reference" in lines
        expect = ref.eval(arrays["t"])[0][:, j]
        np.testing.assert_allclose(lines["reference"].get_ydata(), expect, rtol=0, atol=1e-12)
    labels = [ln.get_label() for ln in axes[0, 2].lines]
    n_drawn = len(np.unique(np.linspace(0, arrays["x"].shape[0] - 1, 16).round()))
    # Every input, named after its joint (the Rust schema's input names).
    assert len(axes[0, 2].lines) == 2 * n_drawn
    assert {"joint 1 torque", "joint 2 torque"} <= set(labels)
    model = plots.model_of(meta, arrays, 0)
    info = model.modal_info()
    w1 = arrays["x"][0, :, 2:4] @ np.asarray(info[0]["tip_deflection"])
    np.testing.assert_allclose(axes[1, 1].lines[0].get_ydata(), 1e3 * w1, rtol=1e-12)
    # One rollout: no histograms, no success map.
    single = {k: (v[:1] if v.ndim and v.shape[0] == arrays["x"].shape[0] else v)
              for k, v in arrays.items()}  # fmt: skip
    single["t"], single["target"] = arrays["t"], arrays["target"]
    plots.overview(single, dict(meta, n_rollouts=1), tmp_path / "one.png")
    assert len(figures[1].axes) == 6

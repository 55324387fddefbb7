"""Results files and the Python conveniences around `fa.rollout`: `res.save` / `fa.load` round
trips (bit for bit), the CLI tools on every kind of file flexarm writes, bounded and validated
reading of bad files (one-line errors naming the file and the key), `to_dataframe` /
`to_xarray`, `output(name)`, the result's `repr`, `progress=True`, `run_spec`, `dir(flexarm)`
and `flexarm --version`."""

from __future__ import annotations

import inspect
import io
import json
import pickle
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest

import flexarm as fa
from flexarm.results import ResultsFileError, read_results

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"


def cli(*args):
    """`flexarm ARGS` in process (the command's `main`), stdout and stderr captured."""
    import contextlib

    from flexarm.cli import main

    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code = main([str(a) for a in args])
        except SystemExit as exc:  # argparse: --version, usage errors
            code = int(exc.code or 0)
    return subprocess.CompletedProcess(args, code, out.getvalue(), err.getvalue())


@pytest.fixture(scope="module")
def small():
    """8 seed-Acrobot rollouts under LQR, 0.4 s, with two recorded outputs."""
    acro = fa.Acrobot.seed()
    x_up = acro.upright()
    k = fa.lqr(acro, x_up, Q=np.eye(4), R=np.eye(1))
    x0 = x_up + np.random.default_rng(1).uniform(-0.05, 0.05, (8, 4))
    ctrl = fa.controllers.StateFeedback(k, x_ref=x_up)
    res = fa.rollout(
        acro, ctrl, x0, dt=0.002, steps=200, record_every=2, outputs=["tip_position", "joint:1"]
    )
    return acro, x_up, res


def test_save_load_round_trip_is_exact(small, tmp_path):
    acro, x_up, res = small
    path = res.save(tmp_path / "run.npz", target=x_up)
    back = fa.load(path)
    for key in ("t", "x", "u", "x_final", "fail_step", "y"):
        assert np.array_equal(getattr(back, key), getattr(res, key)), key
    assert back.status.tolist() == res.status.tolist()
    assert back.output_names == res.output_names
    assert (back.dt, back.record_every) == (res.dt, res.record_every)
    # The model comes back as the same model (every parameter, bit for bit).
    assert back.model.kind == "acrobot" and back.model.parameters() == acro.parameters()
    assert isinstance(back.model, fa.Acrobot)
    with pytest.raises(ValueError, match=r"\.npz"):
        res.save(tmp_path / "run.txt")


def test_output_by_name(small):
    _, _, res = small
    tip = res.output("tip_position")
    assert tip.shape == (8, res.t.size, 2)
    assert np.array_equal(res.output("tip_x"), tip[..., 0])
    acro = res.model
    k = 17
    assert np.array_equal(tip[3, k], acro.output(res.x[3, k], "tip_position"))
    assert np.array_equal(res.output("joint:1"), res.x[..., 1])
    with pytest.raises(ValueError, match="'tip_angle:0' was not recorded"):
        res.output("tip_angle:0")


def test_repr_is_short_and_says_shapes_status_timing(small):
    _, _, res = small
    text = repr(res)
    assert len(text.splitlines()) <= 5
    assert "8 rollouts" in text and "(8, 101, 4)" in text and "ok 8" in text
    assert "wall time" in text and "tip_x" in text


def test_to_dataframe_and_xarray(small):
    pd = pytest.importorskip("pandas")
    _, _, res = small
    df = res.to_dataframe()
    assert isinstance(df, pd.DataFrame)
    n, t_count, _ = res.x.shape
    assert len(df) == n * t_count
    assert list(df.columns[:6]) == ["rollout", "t", "theta1", "theta2", "dtheta1", "dtheta2"]
    row = df[(df.rollout == 5)].iloc[7]
    assert row.t == res.t[7] and row.theta2 == res.x[5, 7, 1] and row.u0 == res.u[5, 7, 0]
    assert row.tip_y == res.y[5, 7, 1]
    xr = pytest.importorskip("xarray")
    ds = res.to_xarray()
    assert isinstance(ds, xr.Dataset)
    assert ds.x.dims == ("rollout", "t", "state")
    assert float(ds.x.sel(rollout=5, state="theta2").isel(t=7)) == res.x[5, 7, 1]


def test_progress_true_shows_a_tqdm_bar(small, capsys):
    acro, x_up, _ = small
    res = fa.rollout(
        acro, fa.controllers.ZeroInput(), np.tile(x_up, (3, 1)), dt=0.01, steps=5, progress=True
    )
    err = capsys.readouterr().err
    assert "rollouts" in err and "3/3" in err
    assert res.ok.all()


def test_public_dir_and_rollout_names():
    names = dir(fa)
    assert "rollout" in names and "load" in names and "run_spec" in names
    assert not [n for n in names if n.startswith("_") and n != "__version__"]
    assert "np" not in names and "importlib" not in names
    # `flexarm.rollout` is the module (as `import flexarm.rollout` gives it), callable as the
    # function it holds, with the function's signature; the module's names import from it.
    import flexarm.rollout as rollout_module
    from flexarm.rollout import INTEGRATORS, STATUS_NAMES

    assert rollout_module is fa.rollout is sys.modules["flexarm.rollout"]
    assert isinstance(fa.rollout, type(sys)) and callable(fa.rollout)
    assert "rk4" in INTEGRATORS and STATUS_NAMES[0] == "ok"
    assert inspect.signature(fa.rollout) == inspect.signature(rollout_module.rollout)
    assert pickle.loads(pickle.dumps(fa.rollout)) is fa.rollout
    acro = fa.Acrobot.seed()
    x0 = acro.upright() + np.array([0.05, -0.02, 0.0, 0.1])
    via_module = fa.rollout(acro, fa.controllers.ZeroInput(), x0, dt=0.01, steps=20)
    via_function = rollout_module.rollout(acro, fa.controllers.ZeroInput(), x0, dt=0.01, steps=20)
    assert np.array_equal(via_module.x, via_function.x)


def test_version_flag():
    proc = cli("--version")
    assert proc.returncode == 0 and proc.stdout.strip() == f"flexarm {fa.__version__}"


def test_run_spec_matches_the_command_line(tmp_path):
    """`fa.run_spec` gives the arrays and metrics `flexarm rollout` writes, bit for bit."""
    spec = tmp_path / "s.toml"
    spec.write_text((EXAMPLES / "acrobot_balance.toml").read_text().replace("n = 64", "n = 4"))
    run = fa.run_spec(spec)
    assert run.result.n_rollouts == 4 and run.metrics["success"].all()
    out = tmp_path / "s.npz"
    proc = cli("rollout", spec, "-o", out, "--quiet")
    assert proc.returncode == 0, proc.stderr
    arrays, _ = read_results(out)
    for key in ("x", "u", "x_final"):
        assert np.array_equal(arrays[key], getattr(run.result, key)), key
    for name, values in run.metrics.items():
        assert np.array_equal(arrays[f"metric_{name}"], values, equal_nan=True), name
    saved = run.save(tmp_path / "again.npz")
    assert cli("plot", saved, "-o", tmp_path / "again.png").returncode == 0


# --- every results file flexarm writes is read by load, plot, animate and analyze ----------
def _files(tmp_path, small):
    acro, x_up, res = small
    files = {"save": res.save(tmp_path / "saved.npz", target=x_up)}
    proc = cli("demo", "-n", "4", "-o", tmp_path / "demo", "--no-plot")
    assert proc.returncode == 0, proc.stderr
    files["demo"] = tmp_path / "demo" / "demo.npz"
    spec = tmp_path / "bal.toml"
    spec.write_text((EXAMPLES / "acrobot_balance.toml").read_text().replace("n = 64", "n = 3"))
    proc = cli("rollout", spec, "-o", tmp_path / "bal.npz", "--quiet")
    assert proc.returncode == 0, proc.stderr
    files["rollout"] = tmp_path / "bal.npz"
    return files


def test_every_results_file_reads_with_load_plot_animate_analyze(tmp_path, small):
    files = _files(tmp_path, small)
    for kind, path in files.items():
        res = fa.load(path)
        assert res.x.ndim == 3 and res.model.kind == "acrobot", kind
        png, gif = tmp_path / f"{kind}.png", tmp_path / f"{kind}.gif"
        proc = cli("plot", path, "-o", png)
        assert proc.returncode == 0 and png.stat().st_size > 10_000, (kind, proc.stderr)
        proc = cli("animate", path, "-o", gif, "--frames", "3")
        assert proc.returncode == 0 and gif.is_file(), (kind, proc.stderr)
        proc = cli("analyze", path, "--json")
        assert proc.returncode == 0, (kind, proc.stderr)
        report = json.loads(proc.stdout)
        # The seed Acrobot's theta1 zeros at the upright, +-sqrt(80/12).
        zeros = sorted(z[0] for z in report["channels"][0]["zeros"])
        np.testing.assert_allclose(zeros, [-np.sqrt(80 / 12), np.sqrt(80 / 12)], rtol=1e-9)
        assert report["channels"][0]["verdict"] == "non-minimum-phase"
        if kind != "save":  # LQR gain known: the closed loop is stable
            assert max(p[0] for p in report["closed_loop_poles"]) < 0


# --- bad files ---------------------------------------------------------------------------
def _write_npz(path: Path, arrays: dict, metadata) -> Path:
    payload = dict(arrays)
    if metadata is not None:
        payload["metadata"] = np.array(
            metadata if isinstance(metadata, str) else json.dumps(metadata)
        )
    np.savez_compressed(path, **payload)
    return path


def _good(n=2, t=5):
    acro = fa.Acrobot.seed()
    meta = {
        "model": {
            "kind": "acrobot",
            "native": True,
            "params": acro.parameters(),
            "nq": 2,
            "nu": 1,
            "n_joints": 2,
            "state_names": acro.state_names(),
        },
        "controller": {"kind": "unknown"},
    }
    arrays = {
        "t": np.arange(t) * 0.01,
        "x": np.zeros((n, t, 4)),
        "u": np.zeros((n, t, 1)),
        "x_final": np.zeros((n, 4)),
        "status": np.array(["ok"] * n),
        "fail_step": -np.ones(n, dtype=np.int64),
    }
    return arrays, meta


def _npy_header_bomb(path: Path, shape) -> Path:
    """An .npz whose `x.npy` header claims `shape` (float64) with almost no data."""
    arrays, meta = _good()
    _write_npz(path, arrays, meta)
    buf = io.BytesIO()
    np.lib.format.write_array_header_1_0(
        buf, {"descr": "<f8", "fortran_order": False, "shape": shape}
    )
    with zipfile.ZipFile(path, "a") as zf:
        zf.writestr("x_big.npy", buf.getvalue() + b"\0" * 64)
    return path


def _compression_bomb(path: Path, nbytes: int) -> Path:
    arrays, meta = _good()
    arrays["u"] = np.zeros((2, 5, 1))
    _write_npz(path, arrays, meta)
    with zipfile.ZipFile(path, "a", compression=zipfile.ZIP_DEFLATED) as zf:
        buf = io.BytesIO()
        np.lib.format.write_array_header_1_0(
            buf, {"descr": "<f8", "fortran_order": False, "shape": (nbytes // 8,)}
        )
        zf.writestr("y.npy", buf.getvalue() + bytes(nbytes))
    return path


def _variants(tmp: Path):
    a, m = _good()

    def with_(name, **changes):
        arrays, meta = _good()
        for k, v in changes.items():
            if k.startswith("meta_"):
                meta["model"][k[5:]] = v
            elif v is None:
                arrays.pop(k)
            else:
                arrays[k] = v
        return _write_npz(tmp / f"{name}.npz", arrays, meta)

    empty = tmp / "empty.npz"
    empty.write_bytes(b"")
    text = tmp / "text.npz"
    text.write_text("not a zip")
    return [
        (empty, "empty file"),
        (text, "not an .npz archive"),
        (_write_npz(tmp / "nometa.npz", a, None), "metadata: missing"),
        (_write_npz(tmp / "badjson.npz", a, "{not json"), "metadata: not JSON"),
        (_write_npz(tmp / "list.npz", a, [1, 2]), "metadata: expected a JSON object"),
        (_write_npz(tmp / "nomodel.npz", a, {"x": 1}), "metadata.model: missing"),
        (with_("kind", meta_kind="spaceship"), "metadata.model.kind: unknown model kind"),
        (with_("params", meta_params=[1, 2]), "metadata.model.params: expected a dict"),
        (with_("params2", meta_params={"l1": -1.0}), "metadata.model.params: do not build"),
        (with_("nq", meta_nq="two"), "metadata.model.nq: expected a count"),
        (with_("nox", x=None), "x: missing"),
        (with_("x1d", x=np.zeros(10)), "x: expected shape (N, T, 4)"),
        (with_("xwide", x=np.zeros((2, 5, 6))), "x: expected shape (N, T, 4)"),
        (with_("tlen", t=np.arange(4.0)), "t: 4 record times for 5 records"),
        (with_("ushape", u=np.zeros((2, 5, 2))), "u: expected shape (2, 5, 1)"),
        (with_("xstr", x=np.full((2, 5, 4), "a")), "x: dtype <U1 where a float array"),
        (with_("status", status=np.zeros(2)), "status: dtype float64 where a text array"),
        (
            _npy_header_bomb(tmp / "huge.npz", (4_000_000_000_000,)),
            "x_big: the header claims 4e+12",
        ),
        (_compression_bomb(tmp / "bomb.npz", 64 * 2**20), "more than"),
    ]


def test_bad_results_files_give_one_line_errors(tmp_path, monkeypatch):
    """19 kinds of bad file: each is refused by `read_results` with a `ResultsFileError`
    naming the file and the key, before anything big is allocated (the compression bomb, 64
    MiB of zeros in a few kB, against a 16 MiB budget: refused from the zip entry's declared
    size; the 4e12-element header from the .npy header alone)."""
    import flexarm.results as results

    monkeypatch.setattr(results, "_memory_limit", lambda: 16 * 2**20)
    cases = _variants(tmp_path)
    assert len(cases) == 19
    for path, message in cases:
        with pytest.raises(ResultsFileError) as info:
            read_results(path)
        text = str(info.value)
        assert text.startswith(f"{path}: ") and message in text, (path.name, text)
        assert "\n" not in text


def test_cli_tools_refuse_bad_files_in_one_line(tmp_path):
    cases = _variants(tmp_path)
    for path, _ in cases[:2] + cases[6:7] + cases[-2:-1]:
        for cmd in (
            ("plot", path, "-o", tmp_path / "p.png"),
            ("animate", path, "-o", tmp_path / "a.gif"),
            ("analyze", path),
        ):
            proc = cli(*cmd)
            assert proc.returncode == 2, (cmd, proc.stderr)
            lines = proc.stderr.strip().splitlines()
            assert len(lines) == 1 and lines[0].startswith(f"flexarm: error: {path}"), lines
    assert not (tmp_path / "p.png").exists() and not (tmp_path / "a.gif").exists()


def test_controller_repr_gives_kind_and_parameters():
    k = np.array([[-1.5, -2.0, -0.5, -0.25]])
    text = repr(fa.controllers.StateFeedback(k, x_ref=np.zeros(4), u_max=[5.0]))
    assert text.startswith("StateFeedback [state_feedback](K=[[-1.5")
    assert "u_max=[5.0]" in text and "object at" not in text
    inner = repr(fa.controllers.Saturated(fa.controllers.ZeroInput(), 3.0))
    assert inner == "Saturated [saturated](inner=ZeroInput [zero_input](), u_max=3.0, u_min=None)"

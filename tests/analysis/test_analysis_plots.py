"""Plot helpers write non-blank PNGs (Agg canvas, no display needed)."""

import numpy as np
import pytest
from matplotlib import image

import flexarm.analysis as fa


def _check_png(path):
    assert path.exists() and path.stat().st_size > 1000
    img = image.imread(path)
    assert img.ndim == 3 and img.shape[0] > 100 and img.shape[1] > 100
    assert float(np.std(img)) > 0.0  # not a blank canvas


@pytest.fixture
def sys_theta1(acrobot, x_up):
    return fa.linearize(acrobot, x_up, outputs="joint:0")


def test_pzmap_png(tmp_path, sys_theta1):
    p = tmp_path / "pz.png"
    fig = fa.plot_pzmap(sys_theta1, p)
    _check_png(p)
    ax = fig.axes[0]
    assert ax.get_xlabel().startswith("Re s")


def test_root_locus_png(tmp_path, sys_theta1):
    p = tmp_path / "sub" / "rl.png"  # parent directories are created
    fa.plot_root_locus(sys_theta1, p, g_max=1e4, num=100)
    _check_png(p)
    loc = fa.high_gain_locus(sys_theta1, sign=+1, num=50)
    p2 = tmp_path / "rl_seed_sign.png"
    fig = fa.plot_root_locus(loc, p2)
    _check_png(p2)
    assert "A + g B C" in fig.axes[0].get_title()


def test_bode_png(tmp_path, damped_beam):
    sys = fa.linearize(damped_beam, np.zeros(damped_beam.nx), outputs=["joint", "tip_angle"])
    p = tmp_path / "bode.png"
    fig = fa.plot_bode(sys, p, omega=np.logspace(-1, 2.5, 300), deg=False)
    _check_png(p)
    assert len(fig.axes) == 2 and fig.axes[1].get_ylabel() == "phase (rad)"
    assert len(fig.axes[0].lines) == 2  # one curve per input-output pair


def test_bode_phase_is_continuous_in_degrees(tmp_path, damped_beam):
    """The default Bode phase is in degrees and unwrapped: the plotted curve never jumps by a
    turn between neighbouring frequencies, although it falls through -180 deg (the tip
    output's phase passes several modes: more than a whole turn in total), and the plotted
    data equal python-control's own phase (`control.frequency_response(...).phase`, rad,
    unwrapped along omega) in degrees to rounding, up to whole turns."""
    import control

    sys = fa.linearize(damped_beam, np.zeros(damped_beam.nx), outputs=["joint", "tip_angle"])
    w = np.logspace(-1, 2.5, 600)
    fig = fa.plot_bode(sys, tmp_path / "bode.png", omega=w)
    assert fig.axes[1].get_ylabel() == "phase (deg)"
    resp = control.frequency_response(sys, w)
    theirs = np.degrees(np.unwrap(np.asarray(resp.phase).reshape(2, 1, -1), axis=-1))
    for k, line in enumerate(fig.axes[1].lines):
        ph = np.asarray(line.get_ydata())
        steps = np.abs(np.diff(ph))
        assert steps.max() < 90, steps.max()  # no wrap of 360 deg
        turns = (ph - theirs[k, 0]) / 360
        np.testing.assert_allclose(turns, np.round(turns[0]), atol=1e-9)
    # The tip channel goes through more than a half turn of phase.
    tip = np.asarray(fig.axes[1].lines[1].get_ydata())
    assert np.ptp(tip) > 180


def test_nyquist_and_step_plots(tmp_path, sys_theta1):
    """The Nyquist curve is G(j omega) itself (python-control's frequency response at the
    plotted omega), and the step response's lines are python-control's step response."""
    import control

    w = np.logspace(-2, 2, 400)
    fig = fa.plot_nyquist(sys_theta1, tmp_path / "nyq.png", omega=w)
    _check_png(tmp_path / "nyq.png")
    g = np.asarray(control.frequency_response(sys_theta1, w).complex).reshape(-1)
    line = fig.axes[0].lines[0]
    np.testing.assert_allclose(line.get_xdata(), g.real, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(line.get_ydata(), g.imag, rtol=1e-12, atol=1e-12)
    t = np.linspace(0, 2, 201)
    for kind, fn in (("step", control.step_response), ("impulse", control.impulse_response)):
        fig = fa.plot_time_response(sys_theta1, tmp_path / f"{kind}.png", T=t, kind=kind)
        _check_png(tmp_path / f"{kind}.png")
        expect = np.asarray(fn(sys_theta1, T=t).outputs).reshape(-1)
        np.testing.assert_allclose(fig.axes[0].lines[0].get_ydata(), expect, rtol=1e-12)
    with pytest.raises(ValueError, match="kind"):
        fa.plot_time_response(sys_theta1, kind="ramp")

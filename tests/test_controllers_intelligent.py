"""The MLP policy and the fuzzy controller (issue 15) against independent implementations:
numpy's forward pass (1e-12), a direct Python fuzzy inference, and scikit-fuzzy where the
method matches (Mamdani, min inference, max aggregation, centroid)."""

from __future__ import annotations

import numpy as np
import pytest

import flexarm as fa
from flexarm import controllers as C

ACRO = fa.Acrobot.spong1995()
LINK = fa.FlexibleLink.classic(modes=2)


def numpy_mlp(x, weights, biases, act, out, mean, scale, wrap, out_scale, u_max):
    e = x - mean
    e = np.where(wrap, (e + np.pi) % (2 * np.pi) - np.pi, e)
    h = e / scale
    for i, (w, b) in enumerate(zip(weights, biases, strict=True)):
        h = h @ w.T + b
        if i + 1 < len(weights):
            h = np.tanh(h) if act == "tanh" else np.maximum(h, 0.0)
    y = np.tanh(h) if out == "tanh" else h
    return np.clip(out_scale * y, -u_max, u_max)


@pytest.mark.parametrize("act", ["tanh", "relu"])
@pytest.mark.parametrize("out", ["tanh", "linear"])
@pytest.mark.parametrize("hidden", [[], [7], [16, 5]], ids=["affine", "one", "two"])
def test_mlp_equals_numpy_forward_pass(act, out, hidden) -> None:
    rng = np.random.default_rng(len(hidden) * 10 + (act == "relu") * 2 + (out == "tanh"))
    model = LINK
    sizes = [model.nx, *hidden, model.nu]
    weights = [rng.normal(size=(b, a)) for a, b in zip(sizes[:-1], sizes[1:], strict=False)]
    biases = [rng.normal(size=b) for b in sizes[1:]]
    mean = rng.normal(size=model.nx)
    scale = rng.uniform(0.5, 2.0, model.nx)
    wrap = np.arange(model.nx) == 0
    opts = dict(
        activation=act,
        output=out,
        input_mean=mean,
        input_scale=scale,
        wrap=list(wrap),
        output_scale=3.0,
        u_max=2.5,
    )
    ctrl = C.MLP(weights, biases, **opts)
    x = rng.normal(scale=3.0, size=(200, model.nx))
    got = ctrl.build(model).control(0.0, x)
    want = numpy_mlp(x, weights, biases, act, out, mean, scale, wrap, 3.0, 2.5)
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-12)
    np.testing.assert_allclose(ctrl.forward(x), want, rtol=0, atol=1e-12)
    # Flattened and rebuilt (what a tuner does) gives the same network.
    again = C.MLP.from_flat(sizes, ctrl.flat(), **opts)
    np.testing.assert_array_equal(again.build(model).control(0.0, x), got)


def test_mlp_npz_round_trip(tmp_path) -> None:
    rng = np.random.default_rng(3)
    ctrl = C.MLP(
        [rng.normal(size=(8, 4)), rng.normal(size=(1, 8))],
        activation="relu",
        input_mean=[np.pi, 0, 0, 0],
        wrap=[True, True, False, False],
        u_max=20.0,
    )
    ctrl.save(tmp_path / "policy.npz")
    back = C.MLP.load(tmp_path / "policy.npz")
    x = rng.normal(size=(50, 4))
    np.testing.assert_array_equal(
        back.build(ACRO).control(0.0, x), ctrl.build(ACRO).control(0.0, x)
    )
    assert back.activation == "relu" and back.wrap == ctrl.wrap


def test_mlp_rejects_bad_weight_shapes() -> None:
    rng = np.random.default_rng(0)
    with pytest.raises(
        ValueError,
        match=r"mlp\.weights\[1\] = shape \(1, 3\) is invalid: expected \(n_2, n_1\) with "
        r"n_1 = 8, the size weights\[0\] gives",
    ):
        C.MLP([rng.normal(size=(8, 4)), rng.normal(size=(1, 3))])
    with pytest.raises(ValueError, match=r"mlp\.biases\[0\] = shape \(3,\) is invalid"):
        C.MLP([rng.normal(size=(8, 4))], [np.zeros(3)])
    with pytest.raises(ValueError, match=r"mlp\.weights = an empty list is invalid"):
        C.MLP([])
    # Sizes against the model and the native checks (Rust names the field).
    with pytest.raises(ValueError, match=r"input_mean"):
        C.MLP([np.ones((1, 4))], input_mean=[0.0, 0.0]).build(ACRO)
    with pytest.raises(ValueError, match=r"input_scale\[1\]"):
        C.MLP([np.ones((1, 4))], input_scale=[1.0, 0.0, 1.0, 1.0]).build(ACRO)
    with pytest.raises(ValueError, match="activation"):
        C.MLP([np.ones((1, 4))], activation="sigmoid")
    with pytest.raises(ValueError, match=r"flat has 3 values; sizes \[4, 1\] need 5"):
        C.MLP.from_flat([4, 1], [1.0, 2.0, 3.0])
    with pytest.raises(ValueError, match=r"N = 4 is invalid|nx"):
        fa.rollout(LINK, C.MLP([np.ones((1, 4))]), np.zeros(LINK.nx), dt=1e-3, steps=2)


# --- fuzzy --------------------------------------------------------------------------------


def mf(shape, p, x):
    """Membership degrees written directly from the definitions."""
    x = np.asarray(x, dtype=np.float64)
    if shape == "gaussian":
        return np.exp(-((x - p[0]) ** 2) / (2 * p[1] ** 2))
    if shape == "triangular":
        a, b, c = p[:3]
        d = b
        b = c = d
        a_, d_ = a, p[2]
        a, b, c, d = a_, d, d, d_
    else:
        a, b, c, d = p
    out = np.zeros_like(x)
    with np.errstate(invalid="ignore", divide="ignore"):
        rise = (x - a) / (b - a)
        fall = (d - x) / (d - c)
    out = np.where((x > a) & (x < b), rise, out)
    out = np.where((x > c) & (x < d), fall, out)
    out = np.where((x >= b) & (x <= c), 1.0, out)
    return out


def random_rule_base(rng, n_in, n_sets):
    sets = []
    for i in range(n_in):
        for _ in range(n_sets):
            kind = rng.choice(["triangular", "trapezoidal", "gaussian"])
            if kind == "gaussian":
                p = [rng.normal(), rng.uniform(0.3, 1.5)]
            elif kind == "triangular":
                p = sorted(rng.normal(scale=1.5, size=3))
            else:
                p = sorted(rng.normal(scale=1.5, size=4))
            sets.append((i, str(kind), list(p)))
    n_rules = 7
    rules = np.full((n_rules, n_in), -1.0)
    for r in range(n_rules):
        used = rng.random(n_in) < 0.8
        used[rng.integers(n_in)] = True
        for i in range(n_in):
            if used[i]:
                rules[r, i] = i * n_sets + rng.integers(n_sets)
    return sets, rules


def direct_firing(sets, rules, z, tnorm):
    n = z.shape[0]
    w = np.ones((n, rules.shape[0]))
    for r, row in enumerate(rules):
        for i, s in enumerate(row):
            if s >= 0:
                _, shape, p = sets[int(s)]
                deg = mf(shape, p, z[:, i])
                w[:, r] = w[:, r] * deg if tnorm == "product" else np.minimum(w[:, r], deg)
    return w


@pytest.mark.parametrize("tnorm", ["product", "min"])
def test_sugeno_equals_a_direct_implementation(tnorm) -> None:
    rng = np.random.default_rng(11 if tnorm == "min" else 12)
    nx, n_in, nu = 4, 3, 1
    c_mat = rng.normal(size=(n_in, nx))
    x_ref = rng.normal(size=nx)
    sets, rules = random_rule_base(rng, n_in, 3)
    cons = rng.normal(size=(rules.shape[0], nu, n_in + 1))
    ctrl = C.Fuzzy(c_mat, sets, rules, inference=tnorm, consequents=cons, x_ref=x_ref, nu=nu)
    x = x_ref + rng.normal(scale=0.8, size=(300, nx))
    got = ctrl.build(ACRO).control(0.0, x)
    z = (x - x_ref) @ c_mat.T
    w = direct_firing(sets, rules, z, tnorm)
    y = np.einsum("ri,ni->nr", cons[:, 0, :n_in], z) + cons[:, 0, n_in]
    total = w.sum(axis=1)
    want = np.where(total > 0, (w * y).sum(axis=1) / np.where(total > 0, total, 1), 0.0)
    assert (total > 0).mean() > 0.5  # the comparison is not only the "nothing fires" branch
    np.testing.assert_allclose(got[:, 0], want, rtol=0, atol=1e-12)


@pytest.mark.parametrize("tnorm", ["product", "min"])
@pytest.mark.parametrize("defuzz", ["centroid", "weighted_average"])
def test_mamdani_equals_a_direct_implementation(tnorm, defuzz) -> None:
    rng = np.random.default_rng({"product": 1, "min": 2}[tnorm] + 10 * (defuzz == "centroid"))
    nx, n_in = 4, 2
    c_mat = rng.normal(size=(n_in, nx))
    sets, rules = random_rule_base(rng, n_in, 3)
    out_sets = [
        (0, "triangular", [-3.0, -2.0, 0.0]),
        (0, "gaussian", [0.5, 0.7]),
        (0, "trapezoidal", [0.0, 1.0, 2.0, 3.5]),
    ]
    rule_outputs = rng.integers(0, 3, size=(rules.shape[0], 1)).astype(float)
    ctrl = C.Fuzzy(
        c_mat,
        sets,
        rules,
        method="mamdani",
        inference=tnorm,
        defuzzification=defuzz,
        out_sets=out_sets,
        rule_outputs=rule_outputs,
        universe=[-4.0, 4.0],
        resolution=401,
    )
    x = rng.normal(scale=0.8, size=(100, nx))
    got = ctrl.build(ACRO).control(0.0, x)[:, 0]
    z = x @ c_mat.T
    w = direct_firing(sets, rules, z, tnorm)
    if defuzz == "weighted_average":
        centres = np.array([-2.0, 0.5, 1.5])[rule_outputs[:, 0].astype(int)]
        total = w.sum(axis=1)
        want = np.where(total > 0, (w * centres).sum(axis=1) / np.where(total > 0, total, 1), 0)
    else:
        grid = np.linspace(-4.0, 4.0, 401)
        want = np.empty(x.shape[0])
        for n in range(x.shape[0]):
            agg = np.zeros_like(grid)
            for r in range(rules.shape[0]):
                _, shape, p = out_sets[int(rule_outputs[r, 0])]
                m = mf(shape, p, grid)
                agg = np.maximum(agg, w[n, r] * m if tnorm == "product" else np.minimum(w[n, r], m))
            # the exact centroid of the piecewise-linear aggregate
            x1, x2, y1, y2 = grid[:-1], grid[1:], agg[:-1], agg[1:]
            area = 0.5 * (x2 - x1) * (y1 + y2)
            with np.errstate(invalid="ignore", divide="ignore"):
                cx = np.where(y1 + y2 > 0, x1 + (x2 - x1) * (y1 + 2 * y2) / (3 * (y1 + y2)), 0)
            want[n] = (cx * area).sum() / area.sum() if area.sum() > 0 else 0.0
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-12)


def test_mamdani_min_centroid_equals_scikit_fuzzy() -> None:
    fuzz = pytest.importorskip("skfuzzy")
    rng = np.random.default_rng(5)
    universe = np.linspace(-4.0, 4.0, 161)
    sets = [
        (0, "triangular", [-2.0, -1.0, 0.5]),
        (0, "trapezoidal", [-0.5, 0.0, 0.5, 1.5]),
        (0, "gaussian", [1.2, 0.6]),
        (1, "triangular", [-1.5, 0.0, 1.5]),
        (1, "gaussian", [0.8, 0.5]),
    ]
    rules = np.array([[0, 3], [1, 4], [2, -1], [1, 3], [0, 4]], dtype=float)
    out_sets = [
        (0, "triangular", [-3.0, -2.0, 0.0]),
        (0, "trapezoidal", [-1.0, 0.0, 0.5, 1.0]),
        (0, "gaussian", [2.0, 0.8]),
    ]
    rule_outputs = np.array([[0], [1], [2], [1], [0]], dtype=float)
    ctrl = C.Fuzzy(
        np.eye(2, 4),
        sets,
        rules,
        method="mamdani",
        inference="min",
        defuzzification="centroid",
        out_sets=out_sets,
        rule_outputs=rule_outputs,
        universe=[-4.0, 4.0],
        resolution=161,
    )
    x = np.zeros((60, 4))
    x[:, :2] = rng.uniform(-1.5, 1.5, size=(60, 2))
    got = ctrl.build(ACRO).control(0.0, x)[:, 0]

    def sk(shape, p, v):
        v = np.atleast_1d(v)
        if shape == "triangular":
            return fuzz.trimf(v, p[:3])
        if shape == "trapezoidal":
            return fuzz.trapmf(v, p)
        return fuzz.gaussmf(v, p[0], p[1])

    for n in range(x.shape[0]):
        agg = np.zeros_like(universe)
        for r, row in enumerate(rules):
            w = 1.0
            for i, s in enumerate(row):
                if s >= 0:
                    _, shape, p = sets[int(s)]
                    w = min(w, float(sk(shape, p, x[n, i])[0]))
            _, shape, p = out_sets[int(rule_outputs[r, 0])]
            agg = np.fmax(agg, np.fmin(w, sk(shape, p, universe)))
        assert abs(got[n] - fuzz.defuzz(universe, agg, "centroid")) < 1e-12


def test_fuzzy_rejects_an_empty_rule_base_and_bad_arrays() -> None:
    sets = C.triangular_partition(0, [-1.0, 0.0, 1.0])
    with pytest.raises(ValueError, match=r"rules = an empty rule base is invalid"):
        C.Fuzzy(np.eye(1, 4), sets, np.zeros((0, 1)), consequents=np.zeros((0, 1, 2))).build(ACRO)
    with pytest.raises(ValueError, match=r"consequents = shape \(3, 1, 1\) is invalid"):
        C.Fuzzy(np.eye(1, 4), sets, [[0], [1], [2]], consequents=np.zeros((3, 1, 1))).build(ACRO)
    with pytest.raises(ValueError, match=r"rules\[0, 0\] = 5 is invalid"):
        C.Fuzzy(np.eye(1, 4), sets, [[5]], consequents=np.zeros((1, 1, 2))).build(ACRO)
    with pytest.raises(ValueError, match=r"sets\[0\] = \[2.0, 1.0, 0.0\] is invalid"):
        C.Fuzzy(
            np.eye(1, 4), [(0, "triangular", [2, 1, 0])], [[0]], consequents=np.zeros((1, 1, 2))
        ).build(ACRO)
    with pytest.raises(ValueError, match=r"shape = 'bell' is invalid"):
        C.Fuzzy(np.eye(1, 4), [(0, "bell", [0, 1])], [[0]])
    with pytest.raises(ValueError, match=r"defuzzification"):
        C.Fuzzy(
            np.eye(1, 4), sets, [[0]], defuzzification="centroid", consequents=np.zeros((1, 1, 2))
        ).build(ACRO)


def test_triangular_partition_sums_to_one_and_runs_in_a_rollout() -> None:
    sets = C.triangular_partition(0, [-1.0, 0.0, 0.5, 2.0])
    z = np.linspace(-3, 3, 61)
    total = sum(mf(shape, p, z) for _, shape, p in sets)
    np.testing.assert_allclose(total, 1.0, atol=1e-15)
    # A fuzzy PD on the link: e, edot partitions with constant consequents.
    nx = LINK.nx
    c_mat = np.zeros((2, nx))
    c_mat[0, 0], c_mat[1, LINK.nq] = 1.0, 1.0
    sets = C.triangular_partition(0, [-1, 0, 1]) + C.triangular_partition(1, [-2, 0, 2])
    rules = np.array([[a, 3 + b] for a in range(3) for b in range(3)], dtype=float)
    cons = np.zeros((9, 1, 3))
    cons[:, 0, 2] = [-(a - 1) * 2.0 - (b - 1) * 0.5 for a in range(3) for b in range(3)]
    x_ref = np.zeros(nx)
    x_ref[0] = 0.5
    res = fa.rollout(
        LINK,
        C.Fuzzy(c_mat, sets, rules, consequents=cons, x_ref=x_ref, u_max=2.0),
        np.zeros(nx),
        dt=1e-3,
        steps=3000,
    )
    assert res.ok.all()
    # The hub moves toward the set point (the fuzzy PD's sign and scale are right).
    assert abs(res.x[0, -1, 0] - 0.5) < 0.5 * 0.5


def test_population_drives_each_group_with_its_member_bit_for_bit() -> None:
    gains = [[[1.0, 0.0, 0.5, 0.0, 0.0, 0.0]], [[3.0, 0.0, 1.0, 0.0, 0.0, 0.0]]]
    gains = [np.asarray(k)[:, : LINK.nx] for k in gains]
    members = [C.StateFeedback(k, x_ref=np.r_[0.5, np.zeros(LINK.nx - 1)]) for k in gains]
    x0 = np.zeros((3, LINK.nx))
    x0[:, 0] = [0.0, 0.1, -0.1]
    pop = C.Population(members, 3)
    res = fa.rollout(LINK, pop, np.tile(x0, (2, 1)), dt=1e-3, steps=200, threads=2)
    for j, m in enumerate(members):
        alone = fa.rollout(LINK, m, x0, dt=1e-3, steps=200, threads=1)
        np.testing.assert_array_equal(res.x[3 * j : 3 * j + 3], alone.x)
    with pytest.raises(ValueError, match=r"N = 5 is invalid: expected 6 rollouts"):
        fa.rollout(LINK, pop, np.zeros((5, LINK.nx)), dt=1e-3, steps=2)
    with pytest.raises(ValueError, match=r"members\[1\] = nx = 4, nu = 1 is invalid"):
        C.Population([C.ZeroInput(), C.MLP([np.ones((1, 4))])], 1).build(LINK)
    with pytest.raises(ValueError, match="members = empty is invalid"):
        C.Population([], 1).build(LINK)
    with pytest.raises(ValueError, match="rollouts_per_member = 0 is invalid"):
        C.Population([C.ZeroInput()], 0).build(LINK)

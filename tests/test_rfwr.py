"""RFWR: accuracy on the cross function, distance-metric learning that follows curvature, exact
local least squares, forgetting, Jacobians, determinism, persistence and refusals."""

from __future__ import annotations

import copy
import re

import numpy as np
import pytest

from lab.learners.rfwr import RFWR

UNIT_STD = 1.0 / np.sqrt(3.0)  # standard deviation of U[-1, 1]: norm_in for inputs on [-1, 1]


def cross(X: np.ndarray) -> np.ndarray:
    """The 2-D cross function of Schaal & Atkeson's RFWR benchmark."""
    x1, x2 = X[:, 0], X[:, 1]
    return np.maximum.reduce([np.exp(-10 * x1**2), np.exp(-50 * x2**2), 1.25 * np.exp(-5 * (x1**2 + x2**2))])


def grid(n: int = 41) -> np.ndarray:
    g = np.linspace(-1.0, 1.0, n)
    return np.stack(np.meshgrid(g, g), axis=-1).reshape(-1, 2)


def nmse(pred: np.ndarray, truth: np.ndarray) -> float:
    return float(np.mean((pred - truth) ** 2) / np.var(truth))


@pytest.fixture(scope="module")
def cross_model() -> tuple[RFWR, np.ndarray, np.ndarray]:
    """500 noisy samples (σ = 0.1) presented 50 times in random order; every hyperparameter at
    its default except norm_in (unit-variance inputs, the scale init_D = 25 refers to)."""
    rng = np.random.default_rng(0)
    X = rng.uniform(-1.0, 1.0, (500, 2))
    Y = cross(X) + 0.1 * rng.standard_normal(500)
    model = RFWR(2, norm_in=UNIT_STD, seed=0)
    for _ in range(50):
        model.update_batch(X, Y, shuffle=True)
    return model, X, Y


def state(model: RFWR) -> np.ndarray:
    return model.fields.rows[: model.n_fields].copy()


def stored_slices(model: RFWR):
    """The learned quantities' columns (not the activation box the compiled engine derives)."""
    lay = model.settings.layout
    return [(name, sl) for name, sl in lay.slices.items() if sl.start < lay.stored_width]


# ---------------------------------------------------------------------------------- learning


def test_cross_function_is_learned_with_a_bounded_number_of_fields(cross_model):
    model, _, _ = cross_model
    G = grid()
    error = nmse(model.predict(G)[:, 0], cross(G))
    print(f"cross: nMSE {error:.4f} on the 41x41 grid with {model.n_fields} fields "
          f"({int(model.trustworthy_.sum())} trustworthy)")
    assert error < 0.05
    assert 20 <= model.n_fields <= 150
    # Fixed metrics at the initial width do markedly worse: the learned D carries the result.
    rng = np.random.default_rng(0)
    X = rng.uniform(-1.0, 1.0, (500, 2))
    Y = cross(X) + 0.1 * rng.standard_normal(500)
    frozen = RFWR(2, norm_in=UNIT_STD, update_D=False, seed=0)
    for _ in range(20):
        frozen.update_batch(X, Y, shuffle=True)
    assert nmse(frozen.predict(G)[:, 0], cross(G)) > 1.3 * error


def test_learned_metrics_are_narrower_where_curvature_is_high():
    # Straight line for x < 0, 0.4 sin²(6x) added for x > 0 (curvature up to ~29).
    def f(x):
        return np.where(x < 0, 0.5 * x, 0.5 * x + 0.4 * np.sin(6 * x) ** 2)

    rng = np.random.default_rng(1)
    X = rng.uniform(-1.0, 1.0, (5000, 1))
    Y = f(X[:, 0]) + 0.05 * rng.standard_normal(5000)
    model = RFWR(1, norm_in=UNIT_STD)
    model.update_batch(X, Y)
    c, D = model.centers_[:, 0], model.metrics_[:, 0, 0]
    D0 = 25.0 / UNIT_STD**2  # init_D in input units
    flat, curved = np.median(D[c < -0.2]), np.median(D[c > 0.2])
    print(f"median D: {flat:.0f} on the line, {curved:.0f} on the curve (initial {D0:.0f})")
    assert curved > 1.5 * flat
    assert curved > 1.5 * D0  # the curved region's fields narrowed from their initial width
    frozen = RFWR(1, norm_in=UNIT_STD, update_D=False)
    frozen.update_batch(X, Y)
    np.testing.assert_allclose(frozen.metrics_[:, 0, 0], D0)


def test_linear_target_is_fitted_by_few_fields_with_accurate_slopes():
    rng = np.random.default_rng(2)
    A = np.array([2.0, -3.0])
    X = rng.uniform(-1.0, 1.0, (500, 2))
    Y = X @ A + 1.0 + 0.1 * rng.standard_normal(500)
    model = RFWR(2, init_D=1.0)  # wide fields suit a plane
    for _ in range(10):
        model.update_batch(X, Y, shuffle=True)
    assert model.n_fields <= 3
    Xt = rng.uniform(-0.9, 0.9, (200, 2))
    slopes = model.predict_jacobian(Xt)[:, 0, :]
    assert np.max(np.abs(slopes / A - 1.0)) < 0.01
    np.testing.assert_allclose(model.predict(Xt)[:, 0], Xt @ A + 1.0, atol=0.03)


def test_rls_with_offset_is_exact_weighted_least_squares():
    # One field, fixed metric, no forgetting: β and b0 must be the batch weighted LS solution.
    rng = np.random.default_rng(3)
    X = rng.uniform(-1.0, 1.0, (300, 2))
    Y = np.c_[np.sin(2 * X[:, 0]) + X[:, 1] ** 2, X[:, 0] * X[:, 1]] + 0.05 * rng.standard_normal((300, 2))
    model = RFWR(2, 2, init_D=1.0, w_gen=1e-12, update_D=False, lambda_init=1.0, lambda_final=1.0)
    model.update_batch(X, Y)
    assert model.n_fields == 1
    c, D = model.centers_[0], model.metrics_[0]
    w = np.exp(-0.5 * np.einsum("ni,ij,nj->n", X - c, D, X - c))
    assert w.min() > 0.01  # every sample was learned (w > 0.001), most with weight well below 1
    Z = np.c_[X, np.ones(len(X))]
    coef = np.linalg.solve(Z.T @ (w[:, None] * Z), Z.T @ (w[:, None] * Y))
    f = model.settings.layout.row(model.fields.rows[0])
    # Exact but for rounding: the first updates of P (from 1e10 I) cost ~8 digits.
    np.testing.assert_allclose(f.beta, coef[:2], rtol=1e-7, atol=1e-9)
    np.testing.assert_allclose(f.b0 - f.mean @ f.beta, coef[2], rtol=1e-7, atol=1e-9)
    np.testing.assert_allclose(f.W, w.sum(), rtol=1e-12)


def test_forgetting_recovers_from_a_drifting_target():
    rng = np.random.default_rng(4)

    def before(x):
        return np.sin(3 * x)

    def after(x):
        return np.sin(3 * x) + 0.5 * np.cos(2 * x)

    X1, X2 = rng.uniform(-1, 1, (2000, 1)), rng.uniform(-1, 1, (2000, 1))
    Y1 = before(X1[:, 0]) + 0.05 * rng.standard_normal(2000)
    Y2 = after(X2[:, 0]) + 0.05 * rng.standard_normal(2000)
    g = np.linspace(-0.95, 0.95, 101)[:, None]

    def rmse_on_new_target(lam: float) -> tuple[float, float]:
        model = RFWR(1, lambda_init=lam, lambda_final=lam)
        model.update_batch(X1, Y1)
        at_switch = np.sqrt(np.mean((model.predict(g)[:, 0] - after(g[:, 0])) ** 2))
        model.update_batch(X2, Y2)
        return at_switch, np.sqrt(np.mean((model.predict(g)[:, 0] - after(g[:, 0])) ** 2))

    at_switch, forgetting = rmse_on_new_target(0.995)
    _, remembering = rmse_on_new_target(1.0)
    assert at_switch > 0.25
    assert forgetting < 0.04
    assert remembering > 3 * forgetting  # without forgetting the old target keeps its pull


def test_an_input_that_never_varies_neither_winds_up_p_nor_blocks_predictions():
    rng = np.random.default_rng(10)
    t = rng.uniform(-1.0, 1.0, 5000)
    X = np.c_[t, np.full_like(t, 0.3)]  # the second input is constant
    model = RFWR(2, lambda_init=0.99, lambda_final=0.99)  # strong forgetting: fast wind-up
    model.update_batch(X, np.sin(3 * t))
    P = model.fields.rows[: model.n_fields, model.settings.layout.slices["P"]]
    assert np.all(np.isfinite(P)) and np.abs(P).max() <= 1e10 * (1 + 1e-12)
    assert model.trustworthy_.all()
    np.testing.assert_allclose(model.predict(X[:200])[:, 0], np.sin(3 * t[:200]), atol=0.05)


def test_update_returns_the_prediction_made_before_learning_the_sample(cross_model):
    model = copy.deepcopy(cross_model[0])
    x, y = np.array([0.3, -0.2]), np.array([2.0])
    expected = model.predict(x)
    np.testing.assert_allclose(model.update(x, y), expected, rtol=1e-12, atol=1e-14)
    assert not np.allclose(model.predict(x), expected)
    X = np.array([[0.1, 0.1], [0.5, -0.5]])
    preds = model.update_batch(X, [1.0, 0.0])
    assert preds.shape == (2, 1)


def test_empty_model_predicts_zero_with_infinite_uncertainty():
    model = RFWR(3, 2)
    y, std = model.predict(np.zeros((4, 3)), return_confidence=True)
    assert y.shape == (4, 2) and np.all(y == 0) and np.all(np.isinf(std))
    assert model.n_fields == 0 and model.centers_.shape == (0, 3) and model.metrics_.shape == (0, 3, 3)
    np.testing.assert_array_equal(model.predict_jacobian(np.zeros(3)), np.zeros((2, 3)))


# ---------------------------------------------------------------------------------- prediction


def test_predict_with_jacobian_is_predict_and_jacobian_in_one_pass(cross_model):
    base = cross_model[0]
    for x in (np.array([0.1, -0.3]), np.array([0.8, 0.8]), np.array([40.0, 40.0])):
        y, J, active = base.predict_with_jacobian(x)
        np.testing.assert_array_equal(y, base.predict(x))
        np.testing.assert_array_equal(J, base.predict_jacobian(x))
        assert active == bool(np.isfinite(base.predict(x, return_confidence=True)[1][0]))
    assert base.predict_with_jacobian(np.array([40.0, 40.0]))[2] is False  # far outside every field
    assert base.predict_with_jacobian(np.array([0.1, -0.3]))[2] is True


def test_jacobian_matches_finite_differences_of_predict(cross_model):
    base, X, Y = cross_model
    # Two outputs and a full (non-diagonal) metric, so every term of the derivative counts.
    rng = np.random.default_rng(5)
    model = RFWR(2, 2, norm_in=UNIT_STD, init_D=[[30.0, 10.0], [10.0, 20.0]])
    Y2 = np.c_[Y, np.sin(3 * X[:, 0]) * X[:, 1]]
    for _ in range(5):
        model.update_batch(X, Y2, shuffle=True)
    for m in (base, model):
        pts = rng.uniform(-0.9, 0.9, (50, 2))
        J = m.predict_jacobian(pts)
        h = 1e-6
        for i in range(2):
            e = np.zeros(2)
            e[i] = h
            fd = (m.predict(pts + e) - m.predict(pts - e)) / (2 * h)
            np.testing.assert_allclose(J[:, :, i], fd, rtol=1e-5, atol=1e-5)
        np.testing.assert_allclose(m.predict_jacobian(pts[0]), J[0])


def test_confidence_is_about_the_noise_inside_the_data_and_infinite_outside(cross_model):
    model, _, _ = cross_model
    G = grid(21) * 0.9
    y, std = model.predict(G, return_confidence=True)
    np.testing.assert_array_equal(y, model.predict(G))
    assert np.all(np.isfinite(std))
    assert 0.07 < np.median(std) < 0.2  # the noise is 0.1
    _, far = model.predict(np.array([[10.0, 10.0]]), return_confidence=True)
    assert np.isinf(far).all()


def test_learned_arrays_are_read_only_copies(cross_model):
    model = cross_model[0]
    for arr in (model.centers_, model.metrics_, model.trustworthy_):
        with pytest.raises(ValueError):
            arr[0] = 0
    assert model.centers_.shape == (model.n_fields, 2)
    assert model.metrics_.shape == (model.n_fields, 2, 2)
    np.testing.assert_allclose(model.metrics_, np.swapaxes(model.metrics_, 1, 2))


# ---------------------------------------------------------------------------------- engines


ENGINE_OPTIONS = [{}, {"meta": True}, {"diag_only": True, "kernel": "bisquare"}]


@pytest.mark.parametrize("engine", ["compiled", "vectorized"])
@pytest.mark.parametrize("kw", ENGINE_OPTIONS)
def test_fast_engines_learn_as_the_per_field_reference_does(kw, engine):
    rng = np.random.default_rng(6)
    X = rng.uniform(-1.0, 1.0, (400, 2))
    Y = np.c_[cross(X), X[:, 0] * X[:, 1]] + 0.1 * rng.standard_normal((400, 2))
    fast, slow = RFWR(2, 2, init_D=10.0, **kw), RFWR(2, 2, init_D=10.0, **kw)
    fast.engine, slow.engine = engine, "reference"
    p_fast, p_slow = fast.update_batch(X, Y), slow.update_batch(X, Y)
    assert fast.n_fields == slow.n_fields >= 8
    learned = np.abs(fast.metrics_ - 10.0 * np.eye(2)).max(axis=(1, 2)) > 1e-3
    assert learned.sum() >= fast.n_fields - 2  # D was learned in (nearly) every field
    # Over 400 updates the engines differ only by rounding, which the first P updates of each
    # new field magnify: P starts at 1e10 I, so its first updates cancel ~10 digits (1 ulp in x̃
    # moves P by 1e-8 relative). Hence 1e-8 here; one update agrees to 1e-10 (next test).
    np.testing.assert_allclose(p_fast, p_slow, rtol=0, atol=1e-8)
    a, b = state(fast), state(slow)
    for name, sl in stored_slices(fast):
        scale = np.max(np.abs(b[:, sl]), axis=1, keepdims=True) + 1e-300
        assert np.max(np.abs(a[:, sl] - b[:, sl]) / scale) < 1e-7, name


@pytest.mark.parametrize("kw", ENGINE_OPTIONS)
def test_one_compiled_update_agrees_with_the_reference_to_1e_10(kw):
    """From the same learned state, one sample: every field quantity and the prediction agree
    to 1e-10 relative to the quantity's scale in its field before or after the update (the
    magnitudes the update computed with: a young field's P falls from its 1e10 prior to ~1e3
    in one update, cancelling ~7 digits, so its size after is the wrong yardstick); creation
    and pruning alike."""
    rng = np.random.default_rng(9)
    # The last 200 samples reach beyond the first 500's square, so some of them add fields.
    X = np.vstack([rng.uniform(-1.0, 1.0, (500, 2)), rng.uniform(-1.6, 1.6, (200, 2))])
    Y = np.c_[cross(X), X[:, 0] * X[:, 1]] + 0.1 * rng.standard_normal((700, 2))
    base = RFWR(2, 2, init_D=10.0, **kw)
    base.update_batch(X[:500], Y[:500])
    changed = 0
    for i in range(500, 700):  # 200 independent one-step comparisons from base's state
        fast, slow = copy.deepcopy(base), copy.deepcopy(base)
        slow.engine = "reference"
        np.testing.assert_allclose(fast.update(X[i], Y[i]), slow.update(X[i], Y[i]), rtol=1e-10, atol=1e-12)
        assert fast.n_fields == slow.n_fields
        changed += fast.n_fields != base.n_fields
        a, b, before = state(fast), state(slow), state(base)
        for name, sl in stored_slices(fast):
            scale = np.max(np.abs(b[:, sl]), axis=1, keepdims=True) + 1e-300
            if len(b) >= len(before):  # no field pruned: the old rows are still in place
                k = len(before)
                scale[:k] = np.maximum(scale[:k], np.max(np.abs(before[:, sl]), axis=1, keepdims=True))
            assert np.max(np.abs(a[:, sl] - b[:, sl]) / scale) < 1e-10, (i, name)
        base.update(X[i], Y[i])
    assert changed >= 1  # the comparisons include field creation or pruning


@pytest.mark.parametrize("kind", ["gaussian", "bisquare"])
def test_activation_box_holds_every_point_a_field_weighs(kind):
    """The compiled kernels skip a field outside its box: every point with q = |M (x − c)|²
    below the kernel's zero-weight cut (14 Gaussian, 4 bisquare) must lie inside it, for
    arbitrary upper-triangular metrics, however elongated, and a singular M's box is all space."""
    from lab.learners.rfwr import compiled

    rng = np.random.default_rng(3)
    n = 3
    model = RFWR(n, 1, kernel=kind)
    S, ints = model.fields.rows, model.settings.packed[0]
    oM, oC, oBox = (model.settings.layout.slices[k].start for k in ("M", "c", "box"))
    cut = 14.0 if kind == "gaussian" else 4.0
    for trial in range(200):
        M = np.triu(rng.normal(size=(n, n)) * np.exp(rng.uniform(-3, 3, (n, n))))
        c = rng.normal(size=n)
        S[0, oM : oM + n * n], S[0, oC : oC + n] = M.ravel(), c
        compiled.refresh_boxes(S, 1, ints)
        lo, hi = S[0, oBox : oBox + n], S[0, oBox + n : oBox + 2 * n]
        # Points on the ellipsoid q = cut (the extreme ones) and inside it, mapped from a ball.
        z = rng.normal(size=(500, n))
        z *= (np.sqrt(cut) * rng.uniform(0.9, 1.0, (500, 1)) ** (1 / n)) / np.linalg.norm(z, axis=1, keepdims=True)
        X = c + np.linalg.solve(M, z.T).T
        assert np.all((X >= lo) & (X <= hi)), trial
    S[0, oM : oM + n * n] = np.diag([1.0, 0.0, 2.0]).ravel()
    compiled.refresh_boxes(S, 1, ints)
    assert np.all(np.isinf(S[0, oBox : oBox + 2 * n]))


@pytest.mark.parametrize("kw", ENGINE_OPTIONS)
def test_compiled_engine_keeps_the_activation_boxes_current(kw, tmp_path):
    """Boxes the kernels maintain (on creation, on every metric step) equal those recomputed
    from scratch; after the NumPy engine learned or a load they are recomputed before use."""
    from lab.learners.rfwr import compiled

    rng = np.random.default_rng(4)
    X = rng.uniform(-1.0, 1.0, (600, 2))
    Y = np.c_[cross(X), X[:, 0] * X[:, 1]]
    model = RFWR(2, 2, init_D=10.0, **kw)
    model.update_batch(X[:300], Y[:300], shuffle=True)
    box = model.settings.layout.slices["box"]
    kept = model.fields.rows[: model.n_fields, box].copy()
    compiled.refresh_boxes(model.fields.rows, model.n_fields, model.settings.packed[0])
    np.testing.assert_array_equal(kept, model.fields.rows[: model.n_fields, box])
    model.engine = "vectorized"
    model.update_batch(X[300:400], Y[300:400])
    assert model.fields.boxes_stale
    model.engine = "compiled"
    expected = model.predict(X[:50])  # recomputes the boxes first
    assert not model.fields.boxes_stale
    fresh = copy.deepcopy(model)
    compiled.refresh_boxes(fresh.fields.rows, fresh.n_fields, fresh.settings.packed[0])
    np.testing.assert_array_equal(model.fields.rows[: model.n_fields, box], fresh.fields.rows[: fresh.n_fields, box])
    loaded = RFWR.load(model.save(tmp_path / "m.npz"))
    np.testing.assert_array_equal(loaded.predict(X[:50]), expected)
    np.testing.assert_array_equal(loaded.fields.rows[: loaded.n_fields], model.fields.rows[: model.n_fields])


@pytest.mark.parametrize("kw", ENGINE_OPTIONS)
def test_compiled_prediction_agrees_with_the_numpy_evaluation(kw, cross_model):
    model = copy.deepcopy(cross_model[0]) if not kw else RFWR(2, 2, init_D=10.0, **kw)
    if kw:
        X = np.random.default_rng(10).uniform(-1.0, 1.0, (400, 2))
        model.update_batch(X, np.c_[cross(X), X[:, 0] ** 2])
    G = np.vstack([grid(15), [[5.0, 5.0]]])  # and a point no field reaches
    numpy_model = copy.deepcopy(model)
    numpy_model.engine = "vectorized"
    for a, b in ((model.predict(G, return_confidence=True), numpy_model.predict(G, return_confidence=True)),
                 (model.predict_jacobian(G), numpy_model.predict_jacobian(G))):
        np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-14)
    for x in G[::7]:  # the single-point path of an agent's step
        y, J, active = model.predict_with_jacobian(x)
        y2, J2, active2 = numpy_model.predict_with_jacobian(x)
        np.testing.assert_allclose(y, y2, rtol=1e-12, atol=1e-14)
        np.testing.assert_allclose(J, J2, rtol=1e-12, atol=1e-14)
        assert active == active2
        np.testing.assert_allclose(model.predict(x), y2, rtol=1e-12, atol=1e-14)
    assert not model.predict_with_jacobian(G[-1])[2]


def test_same_seed_and_order_give_the_identical_model():
    rng = np.random.default_rng(7)
    X = rng.uniform(-1.0, 1.0, (300, 2))
    Y = cross(X)
    models = [RFWR(2, seed=s) for s in (11, 11, 12)]
    for m in models:
        for _ in range(3):
            m.update_batch(X, Y, shuffle=True)
    np.testing.assert_array_equal(state(models[0]), state(models[1]))
    assert state(models[0]).shape != state(models[2]).shape or not np.array_equal(state(models[0]), state(models[2]))


# ---------------------------------------------------------------------------------- persistence


def test_save_load_round_trips_predictions_and_further_learning_exactly(cross_model, tmp_path):
    model = copy.deepcopy(cross_model[0])
    path = model.save(tmp_path / "rfwr.npz")
    assert path == tmp_path / "rfwr.npz"
    with np.load(path, allow_pickle=False) as npz:  # no pickled objects inside
        assert set(npz.files) == {"format", "params", "state", "n_updates", "rng"}
    loaded = RFWR.load(path)
    G = grid()
    np.testing.assert_array_equal(loaded.predict(G), model.predict(G))
    np.testing.assert_array_equal(
        loaded.predict(G, return_confidence=True)[1], model.predict(G, return_confidence=True)[1]
    )
    np.testing.assert_array_equal(loaded.predict_jacobian(G[:10]), model.predict_jacobian(G[:10]))
    assert loaded.get_params() == {k: (list(v) if isinstance(v, tuple) else v) for k, v in model.get_params().items()}
    assert loaded.n_updates_ == model.n_updates_
    X = np.random.default_rng(8).uniform(-1, 1, (200, 2))
    np.testing.assert_array_equal(
        loaded.update_batch(X, cross(X), shuffle=True), model.update_batch(X, cross(X), shuffle=True)
    )
    np.testing.assert_array_equal(state(loaded), state(model))


def test_load_refuses_missing_foreign_and_corrupt_files(tmp_path):
    with pytest.raises(ValueError, match="no such file"):
        RFWR.load(tmp_path / "missing.npz")
    (tmp_path / "junk.npz").write_bytes(b"not a zip file")
    with pytest.raises(ValueError, match="not a readable"):
        RFWR.load(tmp_path / "junk.npz")
    np.savez(tmp_path / "other.npz", a=np.zeros(3))
    with pytest.raises(ValueError, match="missing entries"):
        RFWR.load(tmp_path / "other.npz")
    model = RFWR(2)
    model.update_batch(np.random.default_rng(9).uniform(-1, 1, (50, 2)), np.zeros(50))
    path = model.save(tmp_path / "ok.npz")
    with np.load(path, allow_pickle=False) as npz:
        contents = {k: npz[k] for k in npz.files}
    contents["state"][0, 0] = np.nan
    np.savez(tmp_path / "nan.npz", **contents)
    with pytest.raises(ValueError, match="not finite"):
        RFWR.load(tmp_path / "nan.npz")


# ---------------------------------------------------------------------------------- refusals


@pytest.mark.parametrize(
    "x, y, message",
    [
        ([0.1], [0.0], r"x must have shape \(2,\), got \(1,\)"),
        ([[0.1, 0.2]], [0.0], r"x must have shape \(2,\), got \(1, 2\)"),
        ([0.1, np.nan], [0.0], r"x\[1\] is not finite \(nan\)"),
        ([np.inf, 0.1], [0.0], r"x\[0\] is not finite \(inf\)"),
        ([0.1, 0.2], [np.nan], r"y\[0\] is not finite"),
        ([0.1, 0.2], [1.0, 2.0], r"y must have shape \(1,\), got \(2,\)"),
        (["a", 0.2], [0.0], r"x must be numeric"),
    ],
)
def test_bad_sample_raises_and_leaves_the_model_unchanged(cross_model, x, y, message):
    model = copy.deepcopy(cross_model[0])
    before, n = state(model), model.n_updates_
    with pytest.raises(ValueError, match=message):
        model.update(x, y)
    np.testing.assert_array_equal(state(model), before)
    assert model.n_updates_ == n


def test_bad_batch_names_the_row_and_learns_nothing(cross_model):
    model = copy.deepcopy(cross_model[0])
    before = state(model)
    rng_state = model.rng_.bit_generator.state
    X = np.zeros((10, 2))
    X[7, 1] = np.inf
    with pytest.raises(ValueError, match=re.escape("X[7, 1] is not finite (inf)")):
        model.update_batch(X, np.zeros(10), shuffle=True)
    Y = np.zeros((10, 1))
    Y[3, 0] = np.nan
    with pytest.raises(ValueError, match=re.escape("Y[3, 0] is not finite (nan)")):
        model.update_batch(np.zeros((10, 2)), Y)
    with pytest.raises(ValueError, match="X has 10 rows but Y has 9"):
        model.update_batch(np.zeros((10, 2)), np.zeros(9))
    with pytest.raises(ValueError, match=re.escape("X must have shape (N, 2), got (10, 3)")):
        model.update_batch(np.zeros((10, 3)), np.zeros(10))
    with pytest.raises(ValueError, match=re.escape("x[0] is not finite (nan)")):
        model.predict(np.array([np.nan, 0.0]))
    np.testing.assert_array_equal(state(model), before)
    assert model.rng_.bit_generator.state == rng_state


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"n_in": 0}, "n_in must be an integer >= 1, got 0"),
        ({"norm_in": [1.0, -1.0]}, "norm_in must be a positive"),
        ({"init_D": [[1.0, 2.0], [2.0, 1.0]]}, "init_D must be positive definite"),
        ({"init_D": [[1.0, 0.5], [0.0, 1.0]]}, "init_D must be symmetric"),
        ({"init_D": np.ones((3, 3))}, "init_D must be a finite scalar"),
        ({"init_D": [[2.0, 0.5], [0.5, 2.0]], "diag_only": True}, "init_D must be diagonal"),
        ({"w_gen": 1.5}, r"w_gen must be a finite number in \(0, 1\), got 1.5"),
        ({"w_gen": 0.5, "w_prune": 0.4}, r"w_prune \(0.4\) must exceed w_gen \(0.5\)"),
        ({"penalty": -1.0}, "penalty must be a finite number >= 0, got -1.0"),
        ({"init_alpha": 0.0}, "init_alpha must be a positive"),
        ({"lambda_final": 1.1}, r"lambda_final must be a finite number in \(0, 1\], got 1.1"),
        ({"tau_lambda": 2.0}, r"tau_lambda must be in \[0, 1\]"),
        ({"kernel": "tricube"}, "kernel must be one of"),
        ({"meta": 1}, "meta must be a bool"),
        ({"seed": 1.5}, "seed must be an int or None"),
    ],
)
def test_bad_hyperparameters_are_refused_by_name(kwargs, message):
    kwargs = {"n_in": 2, **kwargs}
    with pytest.raises(ValueError, match=message):
        RFWR(**kwargs)


def test_an_unknown_engine_is_refused_and_the_engine_is_kept():
    model = RFWR(2)
    with pytest.raises(ValueError, match=r"engine must be one of \('compiled', 'vectorized', 'reference'\), got 'numpy'"):
        model.engine = "numpy"
    assert model.engine == "compiled"

"""GP / GPLVM core: gradients, recovery of known latents, shared spaces, persistence, bad input."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial import procrustes

from lfdkit.errors import DataError, InvalidArgument, LfdError, ModelFileError
from lfdkit.latent import GPLVM, RBF, Bias, GPRegression, Linear, SharedGPLVM
from lfdkit.latent.kernels import Sum
from lfdkit.latent.sparse import SparseGPLVM


def _fd(f, x, eps=1e-6):
    g = np.zeros_like(x)
    for i in range(x.size):
        a, b = x.copy(), x.copy()
        a.flat[i] += eps
        b.flat[i] -= eps
        g.flat[i] = (f(a) - f(b)) / (2 * eps)
    return g


@pytest.mark.parametrize(
    "kernel",
    [
        RBF(2, 1.3, [0.7, 1.9]),
        RBF(2, 0.8, 1.1, ard=False),
        Linear(2, [0.5, 2.0]),
        Bias(0.3),
        Sum([RBF(2), Linear(2), Bias()]),
    ],
)
def test_kernel_gradients(kernel):
    rng = np.random.default_rng(0)
    X, X2 = rng.normal(size=(7, 2)), rng.normal(size=(5, 2))
    W = rng.normal(size=(7, 5))
    S = rng.normal(size=(7, 7))
    S = S + S.T
    p0 = kernel.log_params.copy()

    def f_p(p, X=X, X2=X2, W=W):
        kernel.log_params = p
        return float(np.sum(W * kernel.K(X, X2)))

    gp, gX, gX2 = kernel.grads(X, X2, W)
    kernel.log_params = p0
    np.testing.assert_allclose(gp, _fd(f_p, p0), atol=1e-6)
    kernel.log_params = p0
    np.testing.assert_allclose(gX, _fd(lambda x: float(np.sum(W * kernel.K(x, X2))), X), atol=1e-6)
    np.testing.assert_allclose(gX2, _fd(lambda x: float(np.sum(W * kernel.K(X, x))), X2), atol=1e-6)
    gp, gX, _ = kernel.grads(X, None, S)
    np.testing.assert_allclose(gX, _fd(lambda x: float(np.sum(S * kernel.K(x))), X), atol=1e-6)
    np.testing.assert_allclose(gp, _fd(lambda p: f_p(p, X, None, S), p0), atol=1e-6)
    kernel.log_params = p0


@pytest.mark.parametrize("scaled", [False, True])
def test_gplvm_objective_gradient(scaled):
    rng = np.random.default_rng(1)
    Y1, Y2 = rng.normal(size=(12, 4)), rng.normal(size=(12, 3))
    m = SharedGPLVM(2, scaled=scaled)
    m._init_spaces([Y1, Y2])
    th = m._pack(rng.normal(size=(12, 2)))
    th[24:] += rng.normal(0, 0.3, th.size - 24)
    f, g = m._objective(th.copy(), 12)
    num = _fd(lambda t: m._objective(t, 12)[0], th.copy(), 1e-6)
    np.testing.assert_allclose(g, num, rtol=1e-5, atol=1e-5)


def _gp_data(n=80, d=12, noise=0.02, seed=0):
    """Observations from a known 2-D latent (a spiral) through a random smooth map."""
    rng = np.random.default_rng(seed)
    t = np.linspace(0, 3 * np.pi, n)
    Xt = np.stack([t * np.cos(t), t * np.sin(t)], 1) / 5.0
    k = RBF(2, 1.0, 0.8)
    K = k.K(Xt) + 1e-8 * np.eye(n)
    F = np.linalg.cholesky(K) @ rng.normal(size=(n, d))
    return Xt, F + noise * rng.normal(size=F.shape)


def _known_latent(seed):
    """A 9 x 9 latent grid mapped to 20-D by a draw from a GP with an RBF + linear kernel (injective)."""
    rng = np.random.default_rng(seed)
    g = np.linspace(-1.5, 1.5, 9)
    Xt = np.array([[a, b] for a in g for b in g])
    K = RBF(2, 1.0, 1.0).K(Xt) + Linear(2, 1.0).K(Xt) + 1e-8 * np.eye(81)
    Y = np.linalg.cholesky(K) @ rng.normal(size=(81, 20))
    return Xt, Y + 0.02 * rng.normal(size=Y.shape)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_recovers_known_latent_up_to_similarity(seed):
    Xt, Y = _known_latent(seed)
    m = GPLVM(2).fit(Y)
    disparity = procrustes(Xt, m.X_)[2]
    pca = np.linalg.svd(Y - Y.mean(0), full_matrices=False)[0][:, :2]
    assert disparity < 0.005
    assert disparity < 0.5 * procrustes(Xt, pca)[2]  # clearly better than the linear (PCA) embedding


def test_constant_columns_are_carried_not_modelled(tmp_path):
    """Joint angles have constant channels (a locked finger): the GPLVM models the others, predicts the
    constant ones at their value, projects full rows, and fits the same model as without them (the same
    data, so the same likelihood up to the optimiser's path: a 1e-15 change of the standardised data
    changes the optimum it ends in by a fraction of a percent)."""
    _, Y = _gp_data()
    Yc = np.insert(Y, [1, 3], [[0.7, -2.0]], axis=1)  # two constant columns among the others
    a, b = GPLVM(2, seed=0).fit(Y), GPLVM(2, seed=0).fit(Yc)
    assert b.log_likelihood_ == pytest.approx(a.log_likelihood_, rel=0.02)
    mean = b.predict(b.X_, return_var=False)
    assert mean.shape == Yc.shape and np.all(mean[:, 1] == 0.7) and np.all(mean[:, 4] == -2.0)
    varying = np.delete(mean, [1, 4], axis=1)
    assert np.abs(varying - Y).mean() < 2 * np.abs(a.predict(a.X_, return_var=False) - Y).mean() + 1e-9
    assert np.allclose(b.predict(b.project(Yc[:5]), return_var=False)[:, [1, 4]], [0.7, -2.0])
    b.save(tmp_path / "c.npz")
    assert np.allclose(GPLVM.load(tmp_path / "c.npz").predict(b.X_[:3], return_var=False), mean[:3], atol=1e-9)
    with pytest.raises(DataError, match="has 14 dimensions, got 12"):
        b.project(Y[:2])


def test_predict_reconstructs_training_points_and_variance_grows():
    _, Y = _gp_data()
    m = GPLVM(2).fit(Y)
    mean, var = m.predict(m.X_)
    rel = np.sqrt(np.mean((mean - Y) ** 2)) / Y.std()
    assert rel < 0.1
    far = m.X_.mean(0) + 10 * m.X_.std(0)
    _, vfar = m.predict(far[None])
    assert vfar[0] > 5 * var.mean()
    assert m.certainty(m.X_).min() > m.certainty(far[None])[0]
    assert np.isfinite(m.log_likelihood_) and m.n_fev_ > 0


def test_log_likelihood_definition_matches_exact_formula():
    _, Y = _gp_data(n=30, d=4)
    m = GPLVM(2, max_iter=50).fit(Y)
    s = m.spaces_[0]
    K = s.kernel.K(m.X_) + np.exp(s.log_noise) * np.eye(30)
    Yn = s.Yn
    sign, logdet = np.linalg.slogdet(K)
    ll = -0.5 * Yn.size * np.log(2 * np.pi) - 0.5 * Yn.shape[1] * logdet - 0.5 * np.trace(Yn.T @ np.linalg.solve(K, Yn))
    assert m.log_likelihood_ == pytest.approx(ll, rel=1e-9)


def test_same_seed_same_fit_and_multiscale_levels():
    _, Y = _gp_data(n=150)
    a, b = GPLVM(2, max_iter=100).fit(Y), GPLVM(2, max_iter=100).fit(Y)
    np.testing.assert_array_equal(a.X_, b.X_)
    assert a.levels_ == [75, 150]
    d = GPLVM(2, max_iter=100, schedule="direct").fit(Y)
    assert not hasattr(d, "levels_") and np.isfinite(d.log_likelihood_)


def test_shared_gplvm_reconstructs_and_transfers():
    rng = np.random.default_rng(3)
    t = np.linspace(0, 2 * np.pi, 100, endpoint=False)
    X = np.stack([np.cos(t), np.sin(2 * t)], 1)
    A, B = rng.normal(size=(2, 9)), rng.normal(size=(2, 5))
    Y = np.tanh(X @ A) * 3.0 + 0.01 * rng.normal(size=(100, 9))
    Z = np.sin(X @ B) * 0.2 + 0.002 * rng.normal(size=(100, 5))  # very different variance
    train, test = np.arange(100) % 5 != 0, np.arange(100) % 5 == 0
    m = SharedGPLVM(2).fit([Y[train], Z[train]])
    for s, D in ((0, Y), (1, Z)):
        rec = m.predict(m.X_, s, return_var=False)
        assert np.sqrt(np.mean((rec - D[train]) ** 2)) < 0.1 * D.std()
    m.fit_inverse(0)
    Xp = m.project(Y[test], 0)
    Zp = m.predict(Xp, 1, return_var=False)
    err = np.sqrt(np.mean((Zp - Z[test]) ** 2))
    baseline = np.sqrt(np.mean((Z[test] - Z[train].mean(0)) ** 2))
    assert err < 0.25 * baseline
    assert m.spaces_[0].log_w is not None and m.spaces_[0].log_w.shape == (9,)


def test_save_load_identical_and_tamper_refused(tmp_path):
    _, Y = _gp_data(n=40, d=5)
    m = SharedGPLVM(2, max_iter=60).fit([Y, Y[:, :3] ** 2])
    m.fit_inverse(0)
    m.save(tmp_path / "m.npz")
    m2 = SharedGPLVM.load(tmp_path / "m.npz")
    Xs = np.random.default_rng(0).normal(size=(6, 2))
    for s in (0, 1):
        np.testing.assert_array_equal(m.predict(Xs, s)[0], m2.predict(Xs, s)[0])
    np.testing.assert_array_equal(m.project(Y[:4]), m2.project(Y[:4]))
    # tamper: change one array, keep the header
    z = dict(np.load(tmp_path / "m.npz", allow_pickle=False))
    z["X"] = z["X"] + 1e-9
    np.savez(tmp_path / "t.npz", **z)
    with pytest.raises(ModelFileError, match="checksum mismatch"):
        SharedGPLVM.load(tmp_path / "t.npz")
    raw = (tmp_path / "m.npz").read_bytes()
    (tmp_path / "cut.npz").write_bytes(raw[: len(raw) // 2])
    with pytest.raises(ModelFileError):
        SharedGPLVM.load(tmp_path / "cut.npz")
    with pytest.raises(ModelFileError, match="expected GPRegression"):
        GPRegression.load(tmp_path / "m.npz")


def test_other_format_version_refused(tmp_path):
    import json

    _, Y = _gp_data(n=30, d=4)
    GPLVM(2, max_iter=20).fit(Y).save(tmp_path / "g.npz")
    z = dict(np.load(tmp_path / "g.npz", allow_pickle=False))
    h = json.loads(str(z["__header__"]))
    h["version"] = 99
    z["__header__"] = np.array(json.dumps(h))
    np.savez(tmp_path / "v.npz", **z)
    with pytest.raises(ModelFileError, match="version 99"):
        GPLVM.load(tmp_path / "v.npz")


@pytest.mark.parametrize(
    "bad, msg",
    [
        (np.array([[1.0, np.nan], [2, 3], [4, 5], [1, 1]]), "non-finite value at row 0, column 1"),
        (np.array([[1.0, 2.0], [2.0, 1.0]]), "need at least 3"),
        (np.array([[1.0, 2], [1, 2], [1, 2], [1, 2]]), "zero-variance column"),
    ],
)
def test_bad_observations(bad, msg):
    with pytest.raises(DataError, match=msg):
        GPLVM(2).fit(bad)


def test_shared_spaces_need_same_rows():
    with pytest.raises(LfdError, match="space 0 has 10, space 1 has 9"):
        rng = np.random.default_rng(0)
        SharedGPLVM(2).fit([rng.normal(size=(10, 3)), rng.normal(size=(9, 3))])


def test_gp_regression_fits_a_function():
    x = np.linspace(0, 6, 40)[:, None]
    y = np.sin(x) + 0.01 * np.random.default_rng(0).normal(size=x.shape)
    g = GPRegression().fit(x, y)
    xs = np.linspace(0.2, 5.8, 17)[:, None]
    mean, var = g.predict(xs, return_var=True)
    assert np.abs(mean - np.sin(xs)).max() < 0.05
    assert g.predict(np.array([[30.0]]), return_var=True)[1][0] > 10 * var.max()


def test_sparse_gradient_and_fit(tmp_path):
    rng = np.random.default_rng(0)
    from lfdkit.latent.kernels import make_kernel

    m = SparseGPLVM(2, n_inducing=8)
    m.Yn_ = rng.normal(size=(30, 4))
    m.kernel_ = make_kernel("rbf", 2)
    th = np.concatenate([rng.normal(size=60), rng.normal(size=16), [0.1, -0.2, 0.3, -1.0], [np.log(0.3)]])
    f, g = m._objective(th, 30, 8)
    num = _fd(lambda t: m._objective(t, 30, 8)[0], th, 1e-6)
    np.testing.assert_allclose(g, num, rtol=1e-4, atol=1e-4)
    Xt, Y = _known_latent(0)
    sp = SparseGPLVM(2, n_inducing=30, max_iter=300).fit(Y)
    rec = sp.predict(sp.X_, return_var=False)
    assert np.sqrt(np.mean((rec - Y) ** 2)) < 0.1 * Y.std()
    assert procrustes(Xt, sp.X_)[2] < 0.005
    sp.save(tmp_path / "s.npz")
    np.testing.assert_array_equal(SparseGPLVM.load(tmp_path / "s.npz").predict(Xt)[0], sp.predict(Xt)[0])
    # projecting the training observations finds latent points that decode them as well as the fitted ones
    Xp = sp.project(Y[::5])
    assert np.sqrt(np.mean((sp.predict(Xp, return_var=False) - Y[::5]) ** 2)) <= 1.05 * np.sqrt(
        np.mean((rec[::5] - Y[::5]) ** 2)
    )
    assert np.median(np.linalg.norm(Xp - sp.X_[::5], axis=1)) < 0.1 * np.ptp(sp.X_, axis=0).max()
    with pytest.raises(InvalidArgument, match="dimensions"):
        sp.project(Y[:, :2])


def test_final_level_rounds_only_continue_while_they_gain():
    """final_iter lets the finest multiscale level continue; the likelihood cannot get worse, and a huge
    final_gain stops after the first round (same as no rounds)."""
    _, Y = _known_latent(0)
    base = GPLVM(2, min_points=40, refine_iter=10).fit(Y)
    more = GPLVM(2, min_points=40, refine_iter=10, final_iter=60).fit(Y)
    once = GPLVM(2, min_points=40, refine_iter=10, final_iter=60, final_gain=1e9).fit(Y)
    assert more.log_likelihood_ >= base.log_likelihood_ - 1e-6
    assert len(more.trace_) > len(base.trace_)
    assert len(once.trace_) < len(more.trace_)
    np.testing.assert_allclose(GPLVM(2, min_points=40, refine_iter=10).fit(Y).X_, base.X_)


def test_back_constrained_gradient_and_constraint(tmp_path):
    rng = np.random.default_rng(3)
    Y = rng.normal(size=(15, 4))
    m = GPLVM(2, back_constraint=1.5)
    m._init_spaces([Y])
    m._init_back_constraint()
    th = m._pack(rng.normal(size=(15, 2)))
    th[-3:] += rng.normal(0, 0.3, 3)
    _, g = m._objective(th.copy(), 15)
    np.testing.assert_allclose(g, _fd(lambda t: m._objective(t, 15)[0], th.copy()), rtol=1e-5, atol=1e-5)
    # the fitted latent points are the back-mapping of the observations, and projection starts there
    _, Y = _gp_data(n=60)
    m = GPLVM(2, back_constraint=1.0, max_iter=200).fit(Y)
    np.testing.assert_allclose(m.project(Y, refine=False), m.X_, atol=1e-8)
    rel = np.sqrt(np.mean((m.predict(m.X_, return_var=False) - Y) ** 2)) / Y.std()
    assert rel < 0.2
    m.save(tmp_path / "bc.npz")
    m2 = GPLVM.load(tmp_path / "bc.npz")
    assert m2.back_constraint == 1.0
    np.testing.assert_array_equal(m2.project(Y[:5] + 0.01, refine=False), m.project(Y[:5] + 0.01, refine=False))
    with pytest.raises(LfdError, match="back_constraint"):
        GPLVM(2, back_constraint=0.0)


def _level_lls(monkeypatch) -> list[tuple[int, float]]:
    """Record (rows, log-likelihood) after every optimisation of every multiscale level."""
    seen: list[tuple[int, float]] = []
    orig = SharedGPLVM._optimize

    def spy(self, X0, max_iter, trace_from=None):
        orig(self, X0, max_iter, trace_from)
        seen.append((X0.shape[0], self.log_likelihood_))

    monkeypatch.setattr(SharedGPLVM, "_optimize", spy)
    return seen


@pytest.mark.parametrize("compare_rows", [0, 100, 10**6])
def test_starts_are_carried_and_compared_at_the_level_of_compare_rows(monkeypatch, compare_rows):
    """Every noise-level start is carried through the levels; the fit keeps the start that is best on the
    first level with at least ``compare_rows`` rows (capped at the level before the finest), so it equals
    that start's single-start fit exactly."""
    _, Y = _gp_data(n=200)  # levels 50, 100, 200
    seen = _level_lls(monkeypatch)
    single = {}
    for f in (1.0, 0.3):
        seen.clear()
        m = GPLVM(2, n_restarts=1, noise_init=f, compare_rows=compare_rows).fit(Y)
        single[f] = (m, dict(seen))
    assert m.levels_ == [50, 100, 200]
    at = {0: 50, 100: 100, 10**6: 100}[compare_rows]
    best = max(single, key=lambda f: single[f][1][at])
    both = GPLVM(2, n_restarts=2, noise_init=1.0, compare_rows=compare_rows).fit(Y)
    np.testing.assert_array_equal(both.X_, single[best][0].X_)
    assert both.n_fev_ > single[best][0].n_fev_  # the dropped start's evaluations are counted


def _pair_walks(cmu_dir, subjects: tuple[str, str], n: int) -> np.ndarray:
    """bench/gplvm_vs_gpy.py's data: the subjects' walks stacked, constant channels dropped, n evenly spaced
    frames, standardised."""
    from lfdkit.motion.io import load_motion

    Y = np.concatenate([load_motion(sorted((cmu_dir / "asfamc" / s).glob("*.amc"))[0]).channels for s in subjects])
    Y = Y[:, Y.std(0) > 1e-9]
    Y = Y[np.linspace(0, len(Y) - 1, n).round().astype(int)]
    Y = Y[:, Y.std(0) > 1e-12]
    return (Y - Y.mean(0)) / Y.std(0)


def test_reaches_gpys_optimum_on_the_pair_where_the_coarsest_comparison_missed(cmu_dir):
    """Subjects 38 + 39 at 400 frames: the old rule (starts compared on the coarsest 50 rows, fitted there to
    1e-9) kept the start that ends in a worse basin than GPy's; the default reaches GPy's optimum. GPy's value is the
    benchmark's cached run on the same data (docs/bench/gpy_cache.json)."""
    import json
    from pathlib import Path

    gpy = json.loads((Path(__file__).resolve().parents[1] / "docs/bench/gpy_cache.json").read_text())
    Y = _pair_walks(cmu_dir, ("38", "39"), 400)
    ref = gpy[f"38+39/400/{Y.shape[1]}"]["gpy_ll"]
    m = GPLVM(latent_dim=2, kernel="rbf", ard=True, max_iter=1000, seed=0).fit(Y)
    assert m.log_likelihood_ >= ref
    coarse = GPLVM(latent_dim=2, kernel="rbf", ard=True, max_iter=1000, seed=0, compare_rows=0, coarse_tol=1e-9).fit(Y)
    assert coarse.log_likelihood_ < ref


def test_default_start_rule_is_the_benchmarks_choice():
    """The start rule and the coarsest level's tolerance were chosen by bench/gplvm_starts.py on recordings outside
    the GPy benchmark; the defaults must be what that benchmark chose (docs/latent.md)."""
    import json
    from pathlib import Path

    chosen = json.loads((Path(__file__).resolve().parents[1] / "docs/bench/gplvm_starts.json").read_text())["chosen"]
    for cls in (GPLVM, SharedGPLVM):
        m = cls()
        assert (m.n_restarts, m.compare_rows, m.coarse_tol) == (chosen["n_restarts"], chosen["compare_rows"], chosen["coarse_tol"])


@pytest.mark.parametrize("parts", [[RBF(2, 1.3, [0.7, 1.9]), Bias(0.3)], [Bias(0.3), RBF(2), Linear(2, [0.5, 2.0])]])
def test_sum_parts_add_a_bias_as_its_scalar_to_the_last_bit(parts):
    """K_parts adds a bias part as a scalar (no constant matrix); the covariance must be exactly the sum of
    the parts' matrices in their order, and the gradients the same as without the parts."""
    X = np.random.default_rng(0).normal(size=(7, 2))
    k = Sum(parts)
    K, P = k.K_parts(X)
    ref = parts[0].K(X).copy()
    for p in parts[1:]:
        ref += p.K(X)
    np.testing.assert_array_equal(K, ref)
    dK = np.random.default_rng(1).normal(size=(7, 7))
    dK = dK + dK.T
    for a, b in zip(k.grads(X, None, dK, P), k.grads(X, None, dK), strict=True):
        np.testing.assert_array_equal(a, b)

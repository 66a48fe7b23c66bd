"""The model protocol (lfdkit.base): parameters from __init__, clone, fit forgets every earlier fit,
save/load through to_state/from_state. One refit test per model: fit(A).fit(B) predicts exactly as fit(B)."""

from __future__ import annotations

import numpy as np
import pytest
from sklearn.base import clone

from lfdkit.base import Model
from lfdkit.errors import InvalidArgument, ModelFileError
from lfdkit.interact.posture import PostureSpace
from lfdkit.interact.selection import EuclideanSelector, HMMSelector, PhaseHMMSelector
from lfdkit.latent import GPLVM, GPRegression, SharedGPLVM
from lfdkit.latent.sparse import SparseGPLVM


def _data(seed: int, n: int = 60, d: int = 6) -> np.ndarray:
    rng = np.random.default_rng(seed)
    t = np.linspace(0, 2 * np.pi, n)
    X = np.stack([np.sin(t + seed), np.cos(2 * t)], 1)
    return np.tanh(X @ rng.normal(size=(2, d))) + 0.05 * rng.normal(size=(n, d))


def _flat(x) -> list[np.ndarray]:
    return [a for v in x for a in _flat(v)] if isinstance(x, tuple) else [np.asarray(x)]


def _check_protocol(make, fit, predict, tmp_path, kind: type[Model]):
    """clone gives the same parameters unfitted; a refit equals a fresh fit; save/load predicts the same."""
    m = make()
    c = clone(m)
    assert type(c) is type(m) and c.get_params() == m.get_params() and not c.is_fitted
    refit = fit(fit(make(), "A"), "B")
    fresh = fit(make(), "B")
    a, b = _flat(predict(refit)), _flat(predict(fresh))
    assert len(a) == len(b) and all(np.array_equal(x, y) for x, y in zip(a, b, strict=True))
    path = tmp_path / f"{kind.__name__}.npz"
    fresh.save(path)
    back = kind.load(path)
    assert back.get_params() == fresh.get_params()
    assert all(np.allclose(x, y, atol=1e-9) for x, y in zip(_flat(predict(back)), b, strict=True))


def test_gplvm_refit_forgets_the_inverse_and_the_first_data(tmp_path):
    Ys = {"A": _data(0), "B": _data(1, n=50)}

    def fit(m, k):
        m.fit(Ys[k])
        if k == "A":
            m.fit_inverse(0)  # a lazily added piece of the first fit must not survive the second
        return m

    def predict(m):
        assert not getattr(m, "inverse_", None)
        return m.predict(m.X_[:5]), m.project(Ys["A"][:4])

    _check_protocol(lambda: GPLVM(2, max_iter=60), fit, predict, tmp_path, GPLVM)


def test_shared_gplvm_refit(tmp_path):
    Ys = {"A": [_data(0), _data(2)], "B": [_data(1, n=50), _data(3, n=50)]}
    _check_protocol(
        lambda: SharedGPLVM(2, max_iter=60),
        lambda m, k: m.fit(Ys[k]),
        lambda m: (m.predict(m.X_[:5], 1), m.certainty(m.X_[:5])),
        tmp_path,
        SharedGPLVM,
    )


def test_gp_regression_and_sparse_refit(tmp_path):
    X = {"A": np.linspace(0, 3, 30)[:, None], "B": np.linspace(-1, 5, 40)[:, None]}
    _check_protocol(
        lambda: GPRegression(max_iter=50),
        lambda m, k: m.fit(X[k], np.sin(X[k]) * (2 if k == "A" else 1)),
        lambda m: m.predict(np.array([[0.3], [2.2]]), return_var=True),
        tmp_path,
        GPRegression,
    )
    Ys = {"A": _data(0, n=80), "B": _data(1, n=90)}
    _check_protocol(
        lambda: SparseGPLVM(2, n_inducing=10, max_iter=40),
        lambda m, k: m.fit(Ys[k]),
        lambda m: m.predict(m.X_[:4]),
        tmp_path,
        SparseGPLVM,
    )


def test_posture_space_and_selectors_refit(tmp_path):
    Y = {"A": _data(0, d=9), "B": _data(4, d=9)}
    _check_protocol(
        lambda: PostureSpace(3),
        lambda m, k: m.fit(Y[k]),
        lambda m: m.transform(Y["A"][:5]),
        tmp_path,
        PostureSpace,
    )
    seqs = {"A": [np.array([0, 1, 2, 1]), np.array([2, 2, 0])], "B": [np.array([1, 0, 0, 2, 1])]}
    h = HMMSelector().fit(seqs["A"], 3).fit(seqs["B"], 3)
    assert np.array_equal(h.posterior(np.array([0, 1])), HMMSelector().fit(seqs["B"], 3).posterior(np.array([0, 1])))
    feats = {"A": [_data(0, n=40, d=4), _data(1, n=30, d=4)], "B": [_data(2, n=45, d=4)]}
    p = PhaseHMMSelector(10).fit(feats["A"]).fit(feats["B"])
    assert np.array_equal(p.filter(feats["A"][0]), PhaseHMMSelector(10).fit(feats["B"]).filter(feats["A"][0]))
    e = EuclideanSelector().fit(Y["A"][:, :3], np.zeros(60)).fit(Y["B"][:, :3], np.ones(60))
    assert e.select(Y["A"][0, :3]) == 1


def test_get_params_set_params_and_errors(tmp_path):
    m = GPLVM(3, max_iter=7)
    assert m.get_params()["latent_dim"] == 3 and m.get_params()["max_iter"] == 7
    assert m.set_params(max_iter=9).max_iter == 9
    with pytest.raises(InvalidArgument, match="has no parameter 'nope'; parameters: latent_dim"):
        m.set_params(nope=1)
    with pytest.raises(InvalidArgument, match="not fitted"):
        m.save(tmp_path / "x.npz")
    GPLVM(2, max_iter=20).fit(_data(0)).save(tmp_path / "g.npz")
    with pytest.raises(ModelFileError, match="holds a 'GPLVM' model, expected GPRegression"):
        GPRegression.load(tmp_path / "g.npz")
    assert "GPLVM(latent_dim=3" in repr(GPLVM(3))

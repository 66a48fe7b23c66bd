"""The protocol every fitted lfdkit model follows (as scikit-learn's estimators do).

* **Parameters** are the arguments of ``__init__``, stored under their own names and never changed by
  ``fit``; :meth:`Model.get_params` reads them by introspection, so ``sklearn.base.clone`` works.
* **Learned state** has a trailing underscore and is set by ``fit``. ``fit`` first calls
  :meth:`Model._forget`, which drops every attribute that is not a parameter: no cache built lazily
  after an earlier fit (a KD-tree, a batched predictor) can survive a refit.
* **Files**: :meth:`Model.to_state` returns ``(arrays, meta)`` (numpy arrays and JSON-able metadata),
  :meth:`Model.from_state` rebuilds the fitted model from them; :meth:`Model.save` / :meth:`Model.load`
  write and read them once for every model (``.npz`` + a JSON header with a format version and a
  checksum, :mod:`lfdkit.latent.modelio`; never pickle).

A model nested in another (a system's GPLVMs) is stored with :func:`nest` / :func:`unnest`.

Results are frozen dataclasses whose fields document shape and unit (:class:`Result`); they also read
as ``result["field"]``, the dict access of lfdkit 0.1, and ``to_dict()`` gives the same keys.
"""

from __future__ import annotations

import dataclasses
import inspect
from pathlib import Path
from typing import Any, ClassVar, TypeVar

import numpy as np

from lfdkit.errors import InvalidArgument, ModelFileError

__all__ = ["Model", "Result", "nest", "unnest"]

M = TypeVar("M", bound="Model")


class Model:
    """Base class: parameters from ``__init__``, ``fit`` forgets earlier fits, one ``save``/``load``."""

    #: the ``kind`` written in model files (default: the class name)
    MODEL_KIND: ClassVar[str | None] = None

    # ------------------------------------------------------------------ parameters
    @classmethod
    def _param_names(cls) -> list[str]:
        sig = inspect.signature(cls.__init__)
        return [
            p.name
            for p in sig.parameters.values()
            if p.name != "self" and p.kind not in (p.VAR_POSITIONAL, p.VAR_KEYWORD)
        ]

    def get_params(self, deep: bool = False) -> dict[str, Any]:
        """The ``__init__`` arguments this model was made with (``deep`` is accepted for scikit-learn)."""
        return {k: getattr(self, k) for k in self._param_names()}

    def set_params(self, **params: Any) -> Model:
        names = self._param_names()
        for k, v in params.items():
            if k not in names:
                raise InvalidArgument(f"{type(self).__name__} has no parameter {k!r}; parameters: {', '.join(names)}")
            setattr(self, k, v)
        return self

    def _forget(self) -> None:
        """Drop everything but the parameters: the start of every ``fit``."""
        keep = set(self._param_names())
        for k in list(vars(self)):
            if k not in keep:
                delattr(self, k)

    def __repr__(self) -> str:
        args = ", ".join(f"{k}={v!r}" for k, v in self.get_params().items())
        return f"{type(self).__name__}({args})"

    # ------------------------------------------------------------------ state
    @property
    def is_fitted(self) -> bool:
        return any(k.endswith("_") and not k.startswith("_") for k in vars(self))

    def _check_is_fitted(self) -> None:
        if not self.is_fitted:
            raise InvalidArgument(f"{type(self).__name__} is not fitted: call fit() first")

    def to_state(self) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        """The fitted model as (arrays, JSON-able metadata); the parameters are added by :meth:`save`."""
        raise NotImplementedError

    @classmethod
    def from_state(cls: type[M], arrays: dict[str, np.ndarray], meta: dict[str, Any]) -> M:
        """The fitted model from :meth:`to_state`'s output (``meta["params"]`` holds the parameters)."""
        raise NotImplementedError

    def _params_for_file(self) -> dict[str, Any]:
        return self.get_params()

    @classmethod
    def _from_params(cls: type[M], meta: dict[str, Any]) -> M:
        """A new, unfitted model with the parameters stored in ``meta`` (unknown ones, from a newer
        lfdkit, are refused; missing ones, from an older one, keep their defaults)."""
        params = dict(meta.get("params", {}))
        unknown = set(params) - set(cls._param_names())
        if unknown:
            raise ModelFileError(f"unknown parameters {sorted(unknown)} for {cls.__name__} (written by a newer lfdkit?)")
        return cls(**params)

    @classmethod
    def model_kind(cls) -> str:
        return cls.MODEL_KIND or cls.__name__

    def save(self, path: str | Path) -> None:
        """Write the fitted model: ``.npz`` arrays + JSON metadata with a format version and checksum."""
        from lfdkit.latent.modelio import save_model

        self._check_is_fitted()
        arrays, meta = self.to_state()
        save_model(path, self.model_kind(), arrays, {"params": self._params_for_file(), **meta})

    @classmethod
    def load(cls: type[M], path: str | Path) -> M:
        """Read a file written by :meth:`save`; another kind, version, a modified or inconsistent file
        raises :class:`~lfdkit.errors.ModelFileError`."""
        from lfdkit.latent.modelio import load_model

        arrays, meta = load_model(path, cls.model_kind())
        try:
            return cls.from_state(arrays, meta)
        except ModelFileError as e:
            raise ModelFileError(f"{path}: {e}") from None
        except (KeyError, ValueError, TypeError, IndexError) as e:
            raise ModelFileError(f"{path}: inconsistent {cls.__name__} file ({type(e).__name__}: {e})") from None


class Result:
    """Mixin for frozen dataclass results: ``r["field"]`` reads a field, ``"field" in r`` tells whether it
    is set (not None), ``to_dict()`` gives every field by name."""

    def __getitem__(self, key: str) -> Any:
        if key not in self._names():
            raise KeyError(f"{type(self).__name__} has no field {key!r}; fields: {', '.join(self._names())}")
        return getattr(self, key)

    def __contains__(self, key: object) -> bool:
        return key in self._names() and getattr(self, str(key)) is not None

    def keys(self) -> list[str]:
        return [k for k in self._names() if getattr(self, k) is not None]

    def to_dict(self) -> dict[str, Any]:
        return {k: getattr(self, k) for k in self.keys()}

    @classmethod
    def _names(cls) -> list[str]:
        return [f.name for f in dataclasses.fields(cls)]  # type: ignore[arg-type]


def nest(prefix: str, model: Model, arrays: dict[str, np.ndarray]) -> dict[str, Any]:
    """Store a sub-model's state under ``prefix/`` in ``arrays``; returns its metadata (with params)."""
    a, m = model.to_state()
    arrays.update({f"{prefix}/{k}": v for k, v in a.items()})
    return {"params": model._params_for_file(), **m}


def unnest(cls: type[M], prefix: str, arrays: dict[str, np.ndarray], meta: dict[str, Any]) -> M:
    """The sub-model stored by :func:`nest`."""
    n = len(prefix) + 1
    return cls.from_state({k[n:]: v for k, v in arrays.items() if k.startswith(prefix + "/")}, meta)

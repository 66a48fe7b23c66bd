"""Splits that keep people apart: every benchmark judges a model on people it was not fitted on.

``groups`` label each sample (a clip, a demonstration) with its person or pair; a fold never has one group on
both sides (scikit-learn's group splitters underneath).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from lfdkit.errors import DataError, InvalidArgument

__all__ = ["leave_one_group_out", "group_folds"]


def leave_one_group_out(groups: Sequence[object]) -> list[tuple[object, np.ndarray, np.ndarray]]:
    """(held-out group, train indices, test indices) per distinct group, in order of first appearance
    (scikit-learn's ``LeaveOneGroupOut`` split): no group is ever on both sides."""
    from sklearn.model_selection import LeaveOneGroupOut

    g = np.asarray([str(x) for x in groups])
    names = list(dict.fromkeys(groups))
    if len(names) < 2:
        raise DataError(f"leave-one-group-out needs at least 2 groups, got {len(names)}")
    folds = {str(g[te[0]]): (tr, te) for tr, te in LeaveOneGroupOut().split(g, groups=g)}
    return [(n, *folds[str(n)]) for n in names]


def group_folds(groups: Sequence[object], n_folds: int | None = None) -> list[tuple[list[object], np.ndarray, np.ndarray]]:
    """(held-out groups, train indices, test indices) for ``n_folds`` folds of whole groups (scikit-learn's
    ``GroupKFold``; folds of about equal size), or one fold per group when ``n_folds`` is None (leave one
    group out). Every group is held out exactly once."""
    names = list(dict.fromkeys(groups))
    if n_folds is None or n_folds >= len(names):
        return [([n], tr, te) for n, tr, te in leave_one_group_out(groups)]
    if n_folds < 2:
        raise InvalidArgument(f"need at least 2 folds, got {n_folds}")
    from sklearn.model_selection import GroupKFold

    g = np.asarray([str(x) for x in groups])
    by_name = {str(n): n for n in names}
    out = []
    for tr, te in GroupKFold(n_splits=n_folds).split(g, groups=g):
        held = [by_name[x] for x in dict.fromkeys(g[te])]
        out.append((held, tr, te))
    return out

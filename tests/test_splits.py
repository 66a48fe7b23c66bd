"""Person-wise splits: no person on both sides of a fold, every person held out once."""

from __future__ import annotations

import numpy as np
import pytest

from lfdkit.errors import LfdError
from lfdkit.splits import group_folds, leave_one_group_out


def _check(folds, groups):
    g = np.asarray(groups)
    held = []
    for names, tr, te in folds:
        assert set(g[tr]).isdisjoint(g[te])  # no person in training and test at once
        assert set(g[te]) == set(names)
        assert sorted(np.r_[tr, te]) == list(range(len(g)))
        held += list(names)
    assert sorted(held) == sorted(set(groups))  # each person held out exactly once


def test_leave_one_person_out_and_group_folds():
    groups = ["cmu_141", "pair1_user1", "pair1_user1", "cmu_35", "cmu_35", "cmu_35", "pair2_user2", "cmu_16"]
    lopo = group_folds(groups)
    assert [n for n, *_ in lopo] == [["cmu_141"], ["pair1_user1"], ["cmu_35"], ["pair2_user2"], ["cmu_16"]]
    assert list(lopo[2][2]) == [3, 4, 5]
    _check(lopo, groups)
    three = group_folds(groups, 3)
    assert len(three) == 3
    _check(three, groups)
    assert len(group_folds(groups, 9)) == 5  # more folds than people: one per person
    assert [n for n, *_ in leave_one_group_out(groups)] == ["cmu_141", "pair1_user1", "cmu_35", "pair2_user2", "cmu_16"]
    with pytest.raises(LfdError, match="folds"):
        group_folds(groups, 1)
    with pytest.raises(LfdError, match="2 groups"):
        group_folds(["a", "a"])

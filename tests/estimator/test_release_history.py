"""The release history: window, cap, thinning into weighted buckets, re-basing."""

from __future__ import annotations

import numpy as np
import pytest

from companion.estimator.release_history import ReleaseHistory


def _history(**kw: float) -> ReleaseHistory:
    args = {"thin_after_s": 5.0, "thin_factor": 4, "thin_span_s": 10.0, "thin_spread_m": 1.0}
    args.update(kw)
    return ReleaseHistory(int(args.pop("capacity", 100)), **args)  # type: ignore[arg-type]


def _feed(h: ReleaseHistory, n: int, dt: float = 0.5, u: float = 0.1, window: float = 1e9) -> None:
    for k in range(n):
        t = k * dt
        h.advance(t, window)
        h.append(t, u * t, 0.0)


def test_without_thinning_every_release_is_kept_with_weight_one() -> None:
    h = _history(thin_factor=1)
    _feed(h, 30)
    t, wx, _, w = h.view()
    np.testing.assert_allclose(t, 0.5 * np.arange(30))
    np.testing.assert_allclose(wx, 0.05 * np.arange(30))
    assert np.all(w == 1.0)


def test_old_releases_merge_into_buckets_at_their_mean() -> None:
    h = _history()
    _feed(h, 41)  # t = 0 … 20 s; releases older than 5 s (t < 15) are thinned
    t, wx, _, w = h.view()
    assert h.releases == 41
    old = t < 15.0
    # 30 old releases (t < 15 s): 7 full buckets and one of 2 still filling
    assert w[old].tolist() == [4.0] * 7 + [2.0]
    np.testing.assert_allclose(t[old][0], np.mean([0.0, 0.5, 1.0, 1.5]))
    np.testing.assert_allclose(wx[old][0], 0.1 * t[old][0])  # W is linear in t here
    assert np.all(w[~old] == 1.0)
    assert np.all(np.diff(t) > 0)


def test_buckets_close_when_the_wind_spreads_their_members() -> None:
    h = _history(thin_spread_m=0.12)
    _feed(h, 41, u=0.1)  # members 0.05 m apart in W: at most 3 per bucket (0.10 m)
    _, _, _, w = h.view()
    assert w.max() == 3.0
    assert h.releases == 41


def test_window_drops_old_entries_and_cap_bounds_entries() -> None:
    h = _history(thin_factor=1, capacity=10)
    _feed(h, 100)
    assert len(h) == 10
    t, _, _, _ = h.view()
    np.testing.assert_allclose(t, 0.5 * np.arange(90, 100))
    w = _history(thin_factor=1)
    _feed(w, 100, window=3.0)
    t, _, _, _ = w.view()
    assert t.min() >= 49.5 - 3.0 - 1e-12 and len(w) == 7


def test_storage_is_fixed_at_construction() -> None:
    h = _history(capacity=16)
    before = h.nbytes
    _feed(h, 5000, window=20.0)
    assert h.nbytes == before
    assert len(h) <= 16


def test_shift_rebases_every_stored_displacement() -> None:
    h = _history()
    _feed(h, 41)
    _, before, _, _ = h.view()
    h.shift(2.0, -1.0)
    _, after, wy, _ = h.view()
    np.testing.assert_allclose(after, before - 2.0)
    np.testing.assert_allclose(wy, 1.0)


def test_bad_sizes_are_rejected() -> None:
    with pytest.raises(ValueError):
        _history(capacity=0)
    with pytest.raises(ValueError):
        _history(thin_factor=0)

"""The past release times of the LMLS (eq. 23–26) in memory bounded by the window.

Each past sample time ``t_l`` is a release; the map needs ``t_l`` and the running wind
displacement ``W(t_l) = Σ_{i<l} U(t_i) (t_{i+1} − t_i)`` there, so that
``V(t_l, t_q) = W(t_q) − W(t_l)`` (eq. 26) is one subtraction.

Two tiers keep the cost flat over a long window:

* **recent** releases (age ≤ ``thin_after_s``) are kept one by one (weight 1);
* older ones are **thinned**: up to ``thin_factor`` consecutive releases merge into one
  bucket at their mean time and mean ``W``, carrying their count as a weight, as long as
  they span at most ``thin_span_s`` and their ``W`` differ by at most ``thin_spread_m``
  (a fraction of the width ``σ √τ`` of a puff that old, so the merged puffs overlap
  almost exactly). In the sums of eqs. 23–24 a bucket of weight ``w`` stands for its
  ``w`` members: ``Σ_l w_l S_l`` and ``Σ_l w_l log(1 − μ S_l)``.

Releases older than the window drop, and at most ``capacity`` entries (buckets and
recent releases together) are kept, the oldest going first. Storage is fixed at
construction: ``2 tiers × 2·capacity × 4`` floats.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]

_T, _WX, _WY, _N = range(4)  # columns: time (s), W_x (m), W_y (m), weight (releases)


class _Buffer:
    """A FIFO of rows (t, W_x, W_y, weight) in a fixed array of twice the capacity.

    Rows are appended at ``hi`` and dropped at ``lo``; when ``hi`` reaches the end, the
    live rows are copied to the front (amortised O(1)), so the live rows are always one
    contiguous, time-ordered view.
    """

    def __init__(self, capacity: int) -> None:
        self.data = np.zeros((4, 2 * capacity))
        self.lo = 0
        self.hi = 0

    def __len__(self) -> int:
        return self.hi - self.lo

    def live(self) -> FloatArray:
        return self.data[:, self.lo : self.hi]

    def push(self, t_s: float, wx_m: float, wy_m: float, weight: float) -> None:
        if self.hi == self.data.shape[1]:
            n = self.hi - self.lo
            self.data[:, :n] = self.data[:, self.lo : self.hi]
            self.lo, self.hi = 0, n
        self.data[:, self.hi] = (t_s, wx_m, wy_m, weight)
        self.hi += 1

    def pop(self) -> tuple[float, float, float, float]:
        row = self.data[:, self.lo]
        self.lo += 1
        return float(row[_T]), float(row[_WX]), float(row[_WY]), float(row[_N])

    def drop(self, n: int) -> None:
        self.lo += min(n, self.hi - self.lo)

    def count_before(self, t_s: float) -> int:
        return int(np.searchsorted(self.data[_T, self.lo : self.hi], t_s, side="left"))


class ReleaseHistory:
    """Release times and their running wind displacement; see the module docstring."""

    def __init__(
        self,
        capacity: int,
        *,
        thin_after_s: float,
        thin_factor: int,
        thin_span_s: float,
        thin_spread_m: float,
    ) -> None:
        if capacity < 1 or thin_factor < 1:
            raise ValueError("capacity and thin_factor must be at least 1")
        self.capacity = capacity
        self.thin_after_s = thin_after_s
        self.thin_factor = thin_factor
        self.thin_span_s = thin_span_s
        self.thin_spread_m = thin_spread_m
        self._recent = _Buffer(capacity)
        self._old = _Buffer(capacity)
        self._first: tuple[float, float, float] | None = None  # newest bucket's first member

    def __len__(self) -> int:
        """Entries kept (buckets and single releases)."""
        return len(self._recent) + len(self._old)

    @property
    def releases(self) -> int:
        """Release times represented (the sum of the weights)."""
        return int(self._recent.live()[_N].sum() + self._old.live()[_N].sum())

    @property
    def nbytes(self) -> int:
        return int(self._recent.data.nbytes + self._old.data.nbytes)

    def append(self, t_s: float, wx_m: float, wy_m: float) -> None:
        """Record the release at ``t_s`` (times must not decrease)."""
        self._recent.push(t_s, wx_m, wy_m, 1.0)
        excess = len(self) - self.capacity
        if excess > 0:
            from_old = min(excess, len(self._old))
            self._old.drop(from_old)
            self._recent.drop(excess - from_old)
            if len(self._old) == 0:
                self._first = None

    def advance(self, t_now_s: float, window_s: float) -> None:
        """Age the history to ``t_now_s``: thin releases older than ``thin_after_s``, drop
        those older than ``window_s``."""
        cutoff = t_now_s - self.thin_after_s
        for _ in range(self._recent.count_before(cutoff)):
            self._age_one(*self._recent.pop()[:3])
        t_min = t_now_s - window_s
        self._old.drop(self._old.count_before(t_min))
        if len(self._old) == 0:
            self._first = None
        self._recent.drop(self._recent.count_before(t_min))

    def _age_one(self, t_s: float, wx_m: float, wy_m: float) -> None:
        old = self._old
        if self._first is not None and len(old) > 0:
            t0, wx0, wy0 = self._first
            tail = old.data[:, old.hi - 1]
            n = float(tail[_N])
            if (
                n < self.thin_factor
                and t_s - t0 <= self.thin_span_s
                and math.hypot(wx_m - wx0, wy_m - wy0) <= self.thin_spread_m
            ):
                # the bucket's mean time and mean W over its members
                tail[_T] = (n * tail[_T] + t_s) / (n + 1.0)
                tail[_WX] = (n * tail[_WX] + wx_m) / (n + 1.0)
                tail[_WY] = (n * tail[_WY] + wy_m) / (n + 1.0)
                tail[_N] = n + 1.0
                return
        old.push(t_s, wx_m, wy_m, 1.0)
        self._first = (t_s, wx_m, wy_m)

    def shift(self, dwx_m: float, dwy_m: float) -> None:
        """Subtract a constant from every stored W (the caller re-bases its own W too)."""
        for buf in (self._recent, self._old):
            live = buf.live()
            live[_WX] -= dwx_m
            live[_WY] -= dwy_m
        if self._first is not None:
            t0, wx0, wy0 = self._first
            self._first = (t0, wx0 - dwx_m, wy0 - dwy_m)

    def view(self) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        """(t_l, W_x(t_l), W_y(t_l), weight_l) of every entry, oldest first."""
        rows = np.concatenate([self._old.live(), self._recent.live()], axis=1)
        return rows[_T], rows[_WX], rows[_WY], rows[_N]

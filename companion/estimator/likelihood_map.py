"""The likelihood map of the source location (LMLS), paper eqs. 21–26 (Pang & Farrell 2006).

The arena is split into ``n_y × n_x`` cells; ``α_i`` is the probability that the single
source sits in cell ``i``. Every sample (time ``t_q``, UAV position ``(x_j, y_j)``, binary
detection, wind) updates the map by Bayes' rule (DESIGN.md's correction of eqs. 21–22):

    detection:      α_i ← α_i β_ij / Σ_k α_k β_kj                                  (21)
    non-detection:  α_i ← α_i γ_ij / Σ_k α_k γ_kj                                  (22)
    β_ij = (1/q) Σ_l S_ij(t_l, t_q)                                                 (23)
    γ_ij = Π_l [1 − μ S_ij(t_l, t_q)]                                               (24)
    S_ij = min(1, exp(−(x_j − x_i − v_x)² / 2τσ_x²) exp(−(y_j − y_i − v_y)² / 2τσ_y²)
                  · L_x L_y / (2π τ σ_x σ_y)),     τ = t_q − t_l > 0                (25)
    V(t_l, t_q) = Σ_{i=l}^{q−1} U(t_i) (t_{i+1} − t_i) = W(t_q) − W(t_l)           (26)

``S_ij(t_l, t_q)`` is the chance that a puff released from cell ``i`` at the past sample
time ``t_l`` lies in the UAV's cell at ``t_q``: a Gaussian centred at the release point
carried by the wind displacement ``V`` and spread by ``σ² τ``. ``W`` is one running sum of
the measured wind times the sample interval, so every ``V`` is a single subtraction.

Choices where the paper is silent (also in docs/benchmarks/lmls.md):

* ``(x_j, y_j)`` in eq. 25 is the UAV's actual position, not its cell centre: snapping
  would move the observation by up to half a cell, more than the puff's spread for
  young puffs.
* Release times are the past sample times inside ``history_window_s`` and at most the
  newest ``history_max_entries`` of them; ``t_l = t_q`` is skipped (τ = 0).
* ``q`` in eq. 23 cancels in the normalisation of eq. 21, so it is not computed.
* The map is held as ``log α`` (the product in eq. 24 underflows); a likelihood that is
  zero everywhere (nothing can explain the sample) leaves the map unchanged.
* The grid tiles the bounds exactly: ``n = round(extent / cell_m)`` cells per axis and
  ``L = extent / n`` (equal to ``cell_m`` whenever the extent is a whole number of cells).

Speed: β is separable, so eq. 23 is one matrix product ``(g_y^T c) g_x`` (plus a dense
sum over the few young puffs whose S must be clipped). γ is not separable; each release
contributes only inside the bounding box where ``μ S ≥ puff_cutoff``, consecutive
releases are grouped into chunks, and each chunk is evaluated densely on the union of
its boxes. Dropped factors change ``log γ`` by less than ``puff_cutoff`` each.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from companion.config import EstimatorConfig
from companion.estimator.credible_region import CredibleRegion, smallest_credible_region

FloatArray = NDArray[np.float64]

_CHUNK = 32  # releases evaluated together in one dense block; (1 − μ)^32 cannot underflow


def grid_axis(lo_m: float, hi_m: float, cell_m: float) -> tuple[int, float]:
    """Number of cells and their exact length so that ``n`` cells tile ``[lo, hi]``."""
    extent = hi_m - lo_m
    n = max(1, round(extent / cell_m))
    return n, extent / n


def axis_log_gaussians(
    image_m: FloatArray, centers_m: FloatArray, var_m2: FloatArray
) -> FloatArray:
    """``−(image_l − c_i)² / (2 var_l)`` for every release ``l`` (rows) and cell ``i`` (columns).

    ``image_l = x_j − v_x(t_l, t_q)`` is where a source would have to sit for release
    ``l`` to be centred on the UAV now; one factor of eq. 25 in log form.
    """
    d = image_m[:, None] - centers_m[None, :]
    return -(d * d) / (2.0 * var_m2[:, None])


def detection_likelihood(gx: FloatArray, gy: FloatArray, c: FloatArray) -> FloatArray:
    """``Σ_l min(1, c_l g_y[l, y] g_x[l, x])`` on the grid: q·β of eq. 23, shape (n_y, n_x).

    ``gx`` (L, n_x) and ``gy`` (L, n_y) are the two Gaussian factors of eq. 25, ``c`` (L,)
    its normalisation ``L_x L_y / (2π τ σ_x σ_y)``. Only releases with ``c_l > 1`` can reach
    the clip at 1, so the rest is one matrix product.
    """
    young = c > 1.0
    old = ~young
    beta = (gy[old].T * c[old]) @ gx[old]
    if np.any(young):
        s = c[young, None, None] * gy[young, :, None] * gx[young, None, :]
        np.minimum(s, 1.0, out=s)  # eq. 25: S is a probability
        beta += s.sum(axis=0)
    return np.asarray(beta, dtype=np.float64)


def nondetection_log_likelihood(
    gx: FloatArray,
    gy: FloatArray,
    c: FloatArray,
    boxes: NDArray[np.intp],
    mu: float,
    shape: tuple[int, int],
) -> FloatArray:
    """``log γ = Σ_l log(1 − μ min(1, c_l g_y g_x))`` (eq. 24) on the grid, shape (n_y, n_x).

    ``boxes[l] = (ix0, ix1, iy0, iy1)``: the cells outside release ``l``'s box have
    ``μ S`` below the cut-off and contribute ``log 1 = 0``. Releases are taken in chunks of
    consecutive ones; each chunk is dense on the union of its boxes.
    """
    log_gamma = np.zeros(shape)
    n = c.shape[0]
    for start in range(0, n, _CHUNK):
        sl = slice(start, min(start + _CHUNK, n))
        b = boxes[sl]
        ix0, ix1 = int(b[:, 0].min()), int(b[:, 1].max())
        iy0, iy1 = int(b[:, 2].min()), int(b[:, 3].max())
        mus = mu * c[sl]
        s = mus[:, None, None] * gy[sl, iy0:iy1, None] * gx[sl, None, ix0:ix1]
        np.minimum(s, mu, out=s)  # μ·min(1, S) = min(μ, μS)
        np.subtract(1.0, s, out=s)
        block = s.prod(axis=0)
        with np.errstate(divide="ignore"):  # μ = 1 and S = 1: γ = 0 exactly, log γ = −inf
            log_gamma[iy0:iy1, ix0:ix1] += np.log(block)
    return log_gamma


class _ReleaseHistory:
    """Past sample times ``t_l`` and the running wind displacement ``W(t_l)`` (eq. 26).

    Stored in flat arrays of twice the capacity; when the end is reached the live part
    is copied to the front (amortised O(1)), and ``W`` is re-based so it never grows
    with the flight. Memory: ``6 · capacity`` floats whatever the flight's length.
    """

    def __init__(self, capacity: int) -> None:
        self.capacity = capacity
        self._t = np.empty(2 * capacity)
        self._w = np.empty((2, 2 * capacity))
        self._lo = 0
        self._hi = 0

    def __len__(self) -> int:
        return self._hi - self._lo

    @property
    def nbytes(self) -> int:
        return int(self._t.nbytes + self._w.nbytes)

    def append(self, t_s: float, wx_m: float, wy_m: float) -> None:
        if self._hi == self._t.shape[0]:
            n = self._hi - self._lo
            self._t[:n] = self._t[self._lo : self._hi]
            self._w[:, :n] = self._w[:, self._lo : self._hi]
            self._lo, self._hi = 0, n
        self._t[self._hi] = t_s
        self._w[0, self._hi] = wx_m
        self._w[1, self._hi] = wy_m
        self._hi += 1
        if self._hi - self._lo > self.capacity:
            self._lo = self._hi - self.capacity

    def drop_before(self, t_min_s: float) -> None:
        """Forget release times earlier than ``t_min_s`` (they are sorted)."""
        live = self._t[self._lo : self._hi]
        self._lo += int(np.searchsorted(live, t_min_s, side="left"))

    def shift(self, dwx_m: float, dwy_m: float) -> None:
        """Subtract a constant from every stored W (the caller re-bases its own W too)."""
        self._w[0, self._lo : self._hi] -= dwx_m
        self._w[1, self._lo : self._hi] -= dwy_m

    def view(self) -> tuple[FloatArray, FloatArray, FloatArray]:
        """(t_l, W_x(t_l), W_y(t_l)) of the live releases, oldest first (views)."""
        sl = slice(self._lo, self._hi)
        return self._t[sl], self._w[0, sl], self._w[1, sl]


def _finite(**values: float) -> None:
    for name, value in values.items():
        if not math.isfinite(value):
            raise ValueError(f"{name} must be finite, got {value!r}")


class LikelihoodMap:
    """The LMLS over a rectangular arena: uniform prior, Bayes update per sample.

    ``bounds = (x_min, x_max, y_min, y_max)`` in the arena frame (m). ``p`` is indexed
    ``[row y, column x]`` and always sums to 1.
    """

    def __init__(self, cfg: EstimatorConfig, bounds: tuple[float, float, float, float]) -> None:
        x_min, x_max, y_min, y_max = (float(b) for b in bounds)
        _finite(x_min=x_min, x_max=x_max, y_min=y_min, y_max=y_max)
        if not (x_max > x_min and y_max > y_min):
            raise ValueError(f"bounds must have x_max > x_min and y_max > y_min, got {bounds}")
        n_x, l_x = grid_axis(x_min, x_max, cfg.cell_m)
        n_y, l_y = grid_axis(y_min, y_max, cfg.cell_m)
        self.cfg = cfg
        self.bounds = (x_min, x_max, y_min, y_max)
        self.shape: tuple[int, int] = (n_y, n_x)
        self.cell_m: tuple[float, float] = (l_x, l_y)
        self.origin_m: tuple[float, float] = (x_min, y_min)
        self.centers_x: FloatArray = x_min + (np.arange(n_x, dtype=np.float64) + 0.5) * l_x
        self.centers_y: FloatArray = y_min + (np.arange(n_y, dtype=np.float64) + 0.5) * l_y
        self._sigma2 = cfg.sigma2_m2ps  # σ_x² = σ_y² (m²/s)
        self._history = _ReleaseHistory(cfg.history_max_entries)
        self._w_now = np.zeros(2)  # W(t_q): running Σ U dt (eq. 26), m
        self._last: tuple[float, float, float] | None = None  # (t, u, v) of the last sample
        self._log_p = np.full(self.shape, -math.log(n_x * n_y))
        self._p = np.full(self.shape, 1.0 / (n_x * n_y))
        self._p.flags.writeable = False
        self.updates = 0  # samples taken
        self.skipped = 0  # samples whose likelihood was zero everywhere (map kept)

    # ------------------------------------------------------------------ state
    @property
    def p(self) -> FloatArray:
        """α as an (n_y, n_x) read-only array that sums to 1."""
        return self._p

    @property
    def log_p(self) -> FloatArray:
        """log α (a copy)."""
        return self._log_p.copy()

    @property
    def history_len(self) -> int:
        """Release times currently kept."""
        return len(self._history)

    @property
    def history_bytes(self) -> int:
        """Bytes held by the release history (fixed by ``history_max_entries``)."""
        return self._history.nbytes

    # ----------------------------------------------------------------- update
    def update(
        self,
        t_s: float,
        x_m: float,
        y_m: float,
        wind_u_mps: float,
        wind_v_mps: float,
        detection: bool,
    ) -> None:
        """Take one sample: Bayes-update α (eq. 21 or 22), then record ``t_s`` as a release."""
        _finite(t_s=t_s, x_m=x_m, y_m=y_m, wind_u_mps=wind_u_mps, wind_v_mps=wind_v_mps)
        if self._last is not None:
            t_prev, u_prev, v_prev = self._last
            if t_s < t_prev:
                raise ValueError(f"time went backwards: {t_s} < {t_prev}")
            # eq. 26: W(t_q) = W(t_{q-1}) + U(t_{q-1}) (t_q − t_{q-1})
            self._w_now += (u_prev * (t_s - t_prev), v_prev * (t_s - t_prev))
        self._history.drop_before(t_s - self.cfg.history_window_s)
        log_like = self._log_likelihood(t_s, x_m, y_m, bool(detection))
        if log_like is not None:
            self._apply(log_like)
        self._history.append(t_s, float(self._w_now[0]), float(self._w_now[1]))
        self._last = (t_s, wind_u_mps, wind_v_mps)
        self.updates += 1
        if abs(self._w_now[0]) + abs(self._w_now[1]) > 1e3:  # keep W small: re-base
            wx, wy = float(self._w_now[0]), float(self._w_now[1])
            self._history.shift(wx, wy)
            self._w_now[:] = 0.0

    def _log_likelihood(
        self, t_s: float, x_m: float, y_m: float, detection: bool
    ) -> FloatArray | None:
        """log β (up to a constant) or log γ on the grid; None when no release counts."""
        t_l, wx_l, wy_l = self._history.view()
        tau = t_s - t_l
        keep = tau > 0.0  # skip t_l = t_q
        if not np.all(keep):
            tau, wx_l, wy_l = tau[keep], wx_l[keep], wy_l[keep]
        if tau.shape[0] == 0:
            return None if detection else np.zeros(self.shape)
        var = self._sigma2 * tau  # σ² τ (m²)
        l_x, l_y = self.cell_m
        c = (l_x * l_y) / (2.0 * math.pi * var)  # eq. 25's L_x L_z / (2π τ σ_x σ_z)
        image_x = x_m - (self._w_now[0] - wx_l)  # x_j − v_x(t_l, t_q)
        image_y = y_m - (self._w_now[1] - wy_l)
        if detection:
            gx = np.exp(axis_log_gaussians(image_x, self.centers_x, var))
            gy = np.exp(axis_log_gaussians(image_y, self.centers_y, var))
            beta = detection_likelihood(gx, gy, c)
            with np.errstate(divide="ignore"):
                return np.log(beta)
        return self._nondetection(image_x, image_y, var, c)

    def _nondetection(
        self, image_x: FloatArray, image_y: FloatArray, var: FloatArray, c: FloatArray
    ) -> FloatArray:
        mu = self.cfg.mu
        # μ c g ≥ cut-off  ⇔  |d| ≤ σ√τ · √(2 ln(μ c / cut-off)): the puff's bounding box
        reach = mu * c / self.cfg.puff_cutoff
        live = reach > 1.0
        half = np.sqrt(2.0 * var[live] * np.log(reach[live]))
        ix = image_x[live]
        iy = image_y[live]
        boxes = np.stack(
            [
                np.searchsorted(self.centers_x, ix - half, side="left"),
                np.searchsorted(self.centers_x, ix + half, side="right"),
                np.searchsorted(self.centers_y, iy - half, side="left"),
                np.searchsorted(self.centers_y, iy + half, side="right"),
            ],
            axis=1,
        )
        inside = (boxes[:, 1] > boxes[:, 0]) & (boxes[:, 3] > boxes[:, 2])
        if not np.any(inside):
            return np.zeros(self.shape)
        boxes = boxes[inside]
        ix, iy, v, cc = ix[inside], iy[inside], var[live][inside], c[live][inside]
        gx = np.exp(axis_log_gaussians(ix, self.centers_x, v))
        gy = np.exp(axis_log_gaussians(iy, self.centers_y, v))
        return nondetection_log_likelihood(gx, gy, cc, boxes, mu, self.shape)

    def _apply(self, log_like: FloatArray) -> None:
        """α ← α L / Σ α L in log space; an everywhere-zero L keeps the prior."""
        post = self._log_p + log_like
        top = float(post.max())
        if not math.isfinite(top):
            self.skipped += 1
            return
        p = np.exp(post - top)
        total = float(p.sum())  # whole-grid sum (not per column)
        p /= total
        self._log_p = post - (top + math.log(total))
        p.flags.writeable = False
        self._p = p

    # ---------------------------------------------------------------- answers
    def most_probable(self) -> tuple[float, float]:
        """Centre (x, y) of the most probable cell (the first one on ties, row-major)."""
        iy, ix = np.unravel_index(int(np.argmax(self._p)), self.shape)
        return float(self.centers_x[ix]), float(self.centers_y[iy])

    def credible_region(self, mass: float) -> CredibleRegion:
        """The smallest set of cells holding at least ``mass`` of the map."""
        return smallest_credible_region(self._p, mass, self.origin_m, self.cell_m)

    def to_record(self) -> dict[str, object]:
        """DESIGN.md's ``map`` log record fields: shape, cell_m, origin_m, p (rows y)."""
        return {
            "shape": list(self.shape),
            "cell_m": list(self.cell_m),
            "origin_m": list(self.origin_m),
            "p": self._p.tolist(),
        }

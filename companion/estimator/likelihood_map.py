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
* Release times are the past sample times inside ``history_window_s`` (at most
  ``history_max_entries`` entries kept); ``t_l = t_q`` is skipped (τ = 0). Releases older
  than ``thin_after_s`` are thinned: up to ``thin_factor`` consecutive ones merge into one
  entry at their mean time and mean ``W`` that counts ``w`` times in eqs. 23–24
  (``release_history.py``). Merged puffs are old and wide, so they overlap almost
  exactly; ``thin_factor = 1`` keeps every release and gives the exact map.
* A false-alarm probability ``p_fa = false_alarm`` (a sensor property; default 0, the
  paper's model exactly) makes the sensor model a proper binary one: a reading is a
  detection either by a false alarm or, failing that, by the puffs of eqs. 23–24:

      P(D | i)    = p_fa + (1 − p_fa) β_i,      P(no D | i) = (1 − p_fa) γ_ij      (23′, 24′)

  so one detection no release of the (short) history can explain scales the cells off its
  back-trajectory by at least ``p_fa``, never by zero. The factor ``1 − p_fa`` of eq. 24′
  is the same in every cell and cancels in eq. 22, so non-detections are unchanged. With
  ``detection_model = "complement"`` the detection likelihood is instead the exact
  complement ``P(D | i) = 1 − (1 − p_fa) γ_ij`` (the chance that some puff is detected),
  which with p_fa = 0 is not eq. 23.
* ``q`` in eq. 23 cancels in eq. 21 when p_fa = 0, so it is not computed then. With
  p_fa > 0 it is the paper's q: the number of past sample times of the whole flight (a
  count, not the window's entries), so the window and the thinning, which drop or merge
  only puffs whose S is negligible or nearly equal, leave β as it is.
* ``prehistory_s`` > 0 (default 0, the paper's model) adds releases before the first
  sample (the source emitted before the flight began), carried by the first sample's
  wind: without them a detection early in the flight, of plume released before t = 0,
  is one the history cannot explain.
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

import itertools
import math

import numpy as np
from numpy.typing import NDArray

from companion.config import EstimatorConfig
from companion.estimator.credible_region import CredibleRegion, smallest_credible_region, tempered
from companion.estimator.release_history import ReleaseHistory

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


def detection_likelihood(
    gx: FloatArray, gy: FloatArray, c: FloatArray, w: FloatArray
) -> FloatArray:
    """``Σ_l w_l min(1, c_l g_y[l, y] g_x[l, x])`` on the grid: q·β of eq. 23, (n_y, n_x).

    ``gx`` (L, n_x) and ``gy`` (L, n_y) are the two Gaussian factors of eq. 25, ``c`` (L,)
    its normalisation ``L_x L_y / (2π τ σ_x σ_y)``, ``w`` (L,) how many releases each entry
    stands for (1 unless thinned). Only releases with ``c_l > 1`` can reach the clip at 1,
    so the rest is one matrix product.
    """
    young = c > 1.0
    old = ~young
    beta = (gy[old].T * (w[old] * c[old])) @ gx[old]
    if np.any(young):
        s = c[young, None, None] * gy[young, :, None] * gx[young, None, :]
        np.minimum(s, 1.0, out=s)  # eq. 25: S is a probability
        beta += np.tensordot(w[young], s, axes=1)
    return np.asarray(beta, dtype=np.float64)


def equal_weight_chunks(w: FloatArray, size: int) -> list[slice]:
    """Consecutive runs of equal weight, each cut to at most ``size`` entries."""
    edges = [0, *(np.flatnonzero(np.diff(w)) + 1).tolist(), int(w.shape[0])]
    return [
        slice(lo, min(lo + size, hi))
        for a, hi in itertools.pairwise(edges)
        for lo in range(a, hi, size)
    ]


def nondetection_log_likelihood(
    gx: FloatArray,
    gy: FloatArray,
    c: FloatArray,
    w: FloatArray,
    boxes: NDArray[np.intp],
    mu: float,
    shape: tuple[int, int],
) -> FloatArray:
    """``log γ = Σ_l w_l log(1 − μ min(1, c_l g_y g_x))`` (eq. 24) on the grid, (n_y, n_x).

    ``boxes[l] = (ix0, ix1, iy0, iy1)``: the cells outside release ``l``'s box have
    ``μ S`` below the cut-off and contribute ``log 1 = 0``. Consecutive releases of equal
    weight form chunks; each chunk is dense on the union of its boxes, multiplied out and
    logged once: ``Σ_l w log(1 − μS_l) = w log Π_l (1 − μS_l)``.
    """
    log_gamma = np.zeros(shape)
    for sl in equal_weight_chunks(w, _CHUNK):
        b = boxes[sl]
        ix0, ix1 = int(b[:, 0].min()), int(b[:, 1].max())
        iy0, iy1 = int(b[:, 2].min()), int(b[:, 3].max())
        mus = mu * c[sl]
        s = mus[:, None, None] * gy[sl, iy0:iy1, None] * gx[sl, None, ix0:ix1]
        np.minimum(s, mu, out=s)  # μ·min(1, S) = min(μ, μS)
        np.subtract(1.0, s, out=s)
        block = s.prod(axis=0)
        with np.errstate(divide="ignore"):  # μ = 1 and S = 1: γ = 0 exactly, log γ = −inf
            logged = np.log(block)
        weight = float(w[sl.start])
        if weight != 1.0:
            logged *= weight
        log_gamma[iy0:iy1, ix0:ix1] += logged
    return log_gamma


def _finite(**values: float) -> None:
    for name, value in values.items():
        if not math.isfinite(value):
            raise ValueError(f"{name} must be finite, got {value!r}")


class LikelihoodMap:
    """The LMLS over a rectangular arena: uniform prior, Bayes update per sample.

    ``bounds = (x_min, x_max, y_min, y_max)`` in the arena frame (m). ``p`` is indexed
    ``[row y, column x]`` and always sums to 1.
    """

    def __init__(
        self,
        cfg: EstimatorConfig,
        bounds: tuple[float, float, float, float],
        *,
        thin_span: float = 0.1,
        thin_spread: float = 0.5,
    ) -> None:
        """``thin_span`` and ``thin_spread``: a thinned bucket spans at most ``thin_span ·
        thin_after_s`` seconds and its members' wind displacements differ by at most
        ``thin_spread`` times the width ``σ √thin_after_s`` of the youngest thinned puff."""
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
        self._history = ReleaseHistory(
            cfg.history_max_entries,
            thin_after_s=cfg.thin_after_s,
            thin_factor=cfg.thin_factor,
            thin_span_s=thin_span * cfg.thin_after_s,
            thin_spread_m=thin_spread * math.sqrt(cfg.sigma2_m2ps * cfg.thin_after_s),
        )
        self._w_now = np.zeros(2)  # W(t_q): running Σ U dt (eq. 26), m
        self._last: tuple[float, float, float] | None = None  # (t, u, v) of the last sample
        self._log_p = np.full(self.shape, -math.log(n_x * n_y))
        self._p = np.full(self.shape, 1.0 / (n_x * n_y))
        self._p.flags.writeable = False
        self._released = 0  # release times ever recorded (eq. 23's q with false alarms)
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
        """Entries currently kept (a thinned bucket is one entry)."""
        return len(self._history)

    @property
    def history_releases(self) -> int:
        """Release times the kept entries stand for (thinned buckets count their members)."""
        return self._history.releases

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
        else:
            self._prehistory(t_s, wind_u_mps, wind_v_mps)
        self._history.advance(t_s, self.cfg.history_window_s)
        log_like = self._log_likelihood(t_s, x_m, y_m, bool(detection))
        if log_like is not None:
            self._apply(log_like)
        self._history.append(t_s, float(self._w_now[0]), float(self._w_now[1]))
        self._released += 1
        self._last = (t_s, wind_u_mps, wind_v_mps)
        self.updates += 1
        if abs(self._w_now[0]) + abs(self._w_now[1]) > 1e3:  # keep W small: re-base
            wx, wy = float(self._w_now[0]), float(self._w_now[1])
            self._history.shift(wx, wy)
            self._w_now[:] = 0.0

    def _prehistory(self, t_s: float, wind_u_mps: float, wind_v_mps: float) -> None:
        """Releases every ``prehistory_step_s`` over ``prehistory_s`` before the first sample,
        carried by that sample's wind: the source was emitting before the flight began, so
        plume older than the flight can explain its first detections. W(t_l) = −U (t_s − t_l)
        (eq. 26 with the wind held constant before the flight)."""
        n = math.floor(self.cfg.prehistory_s / self.cfg.prehistory_step_s + 1e-9)
        n = min(n, self._history.capacity)
        for k in range(n, 0, -1):
            age = k * self.cfg.prehistory_step_s
            self._history.append(t_s - age, -wind_u_mps * age, -wind_v_mps * age)
        self._released += n

    def _log_likelihood(
        self, t_s: float, x_m: float, y_m: float, detection: bool
    ) -> FloatArray | None:
        """log β (up to a constant) or log γ on the grid; None when no release counts."""
        t_l, wx_l, wy_l, w_l = self._history.view()
        tau = t_s - t_l
        keep = tau > 0.0  # skip t_l = t_q
        if not np.all(keep):
            tau, wx_l, wy_l, w_l = tau[keep], wx_l[keep], wy_l[keep], w_l[keep]
        if tau.shape[0] == 0:
            return None if detection else np.zeros(self.shape)
        var = self._sigma2 * tau  # σ² τ (m²)
        l_x, l_y = self.cell_m
        c = (l_x * l_y) / (2.0 * math.pi * var)  # eq. 25's L_x L_z / (2π τ σ_x σ_z)
        image_x = x_m - (self._w_now[0] - wx_l)  # x_j − v_x(t_l, t_q)
        image_y = y_m - (self._w_now[1] - wy_l)
        if detection:
            p_fa = self.cfg.false_alarm
            if self.cfg.detection_model == "complement":
                # 1 − (1 − p_fa) γ = p_fa − (1 − p_fa) expm1(log γ), exact for γ near 1
                log_gamma = self._nondetection(image_x, image_y, var, c, w_l)
                like = p_fa - (1.0 - p_fa) * np.expm1(log_gamma)
                with np.errstate(divide="ignore"):
                    return np.log(like)
            gx = np.exp(axis_log_gaussians(image_x, self.centers_x, var))
            gy = np.exp(axis_log_gaussians(image_y, self.centers_y, var))
            beta = detection_likelihood(gx, gy, c, w_l)
            if p_fa > 0.0:
                # eq. 23′: p_fa + (1 − p_fa) (1/q) Σ_l S, q = past sample times of the flight
                q = float(self._released - np.count_nonzero(~keep))
                beta = p_fa + (1.0 - p_fa) * (beta / q)
            with np.errstate(divide="ignore"):
                return np.log(beta)
        return self._nondetection(image_x, image_y, var, c, w_l)

    def _nondetection(
        self,
        image_x: FloatArray,
        image_y: FloatArray,
        var: FloatArray,
        c: FloatArray,
        w: FloatArray,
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
        ix, iy = ix[inside], iy[inside]
        v, cc, ww = var[live][inside], c[live][inside], w[live][inside]
        gx = np.exp(axis_log_gaussians(ix, self.centers_x, v))
        gy = np.exp(axis_log_gaussians(iy, self.centers_y, v))
        return nondetection_log_likelihood(gx, gy, cc, ww, boxes, mu, self.shape)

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
    def nondetection_at(self, x_m: float, y_m: float) -> FloatArray:
        """log γ (eq. 24) on the grid for a sample at (x, y) at the map's time (its last
        sample's, with that sample's W), without taking it: the chance that a sample
        there now detects nothing, per source cell (a planner's prediction; zeros before
        any sample)."""
        _finite(x_m=x_m, y_m=y_m)
        if self._last is None:
            return np.zeros(self.shape)
        log_gamma = self._log_likelihood(self._last[0], x_m, y_m, detection=False)
        return np.zeros(self.shape) if log_gamma is None else log_gamma

    def most_probable(self) -> tuple[float, float]:
        """Centre (x, y) of the most probable cell (the first one on ties, row-major)."""
        iy, ix = np.unravel_index(int(np.argmax(self._p)), self.shape)
        return float(self.centers_x[ix]), float(self.centers_y[iy])

    def tempered_p(self, kappa: float = 1.0) -> FloatArray:
        """``p^κ`` renormalised (credible_region.py's calibration); κ = 1: p itself."""
        return self._p if kappa == 1.0 else tempered(self._log_p, kappa)

    def credible_region(self, mass: float, kappa: float = 1.0) -> CredibleRegion:
        """The smallest set of cells holding at least ``mass`` of the map (``p^κ``)."""
        return smallest_credible_region(self.tempered_p(kappa), mass, self.origin_m, self.cell_m)

    def to_record(self) -> dict[str, object]:
        """DESIGN.md's ``map`` log record fields: shape, cell_m, origin_m, p (rows y)."""
        return {
            "shape": [int(n) for n in self.shape],
            "cell_m": [float(c) for c in self.cell_m],
            "origin_m": [float(o) for o in self.origin_m],
            "p": self._p.tolist(),
        }

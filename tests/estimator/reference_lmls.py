"""A slow, obviously right LMLS: plain loops straight from eqs. 21–26 (tests only).

Every sample is kept; for each update and each release ``l`` the wind displacement
``V(t_l, t_q)`` is summed term by term (eq. 26), and every cell's ``S`` (eq. 25),
``β`` (eq. 23) and ``γ`` (eq. 24) is computed in its own loop iteration. The map is
held in log form, normalised by the proper Bayes rule of DESIGN.md.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from companion.config import EstimatorConfig


@dataclass(frozen=True)
class _Sample:
    t_s: float
    x_m: float
    y_m: float
    u_mps: float
    v_mps: float


class ReferenceLMLS:
    """The LMLS with no tricks; ``window_s=None`` uses the whole history."""

    def __init__(
        self,
        cfg: EstimatorConfig,
        bounds: tuple[float, float, float, float],
        window_s: float | None = None,
    ) -> None:
        x_min, x_max, y_min, y_max = bounds
        self.n_x = max(1, round((x_max - x_min) / cfg.cell_m))
        self.n_y = max(1, round((y_max - y_min) / cfg.cell_m))
        self.l_x = (x_max - x_min) / self.n_x
        self.l_y = (y_max - y_min) / self.n_y
        self.x_min, self.y_min = x_min, y_min
        self.cfg = cfg
        self.window_s = window_s
        self.samples: list[_Sample] = []
        m = self.n_x * self.n_y
        self.log_alpha = [[-math.log(m)] * self.n_x for _ in range(self.n_y)]

    def center(self, iy: int, ix: int) -> tuple[float, float]:
        return (self.x_min + (ix + 0.5) * self.l_x, self.y_min + (iy + 0.5) * self.l_y)

    def v(self, rel: int, tq: float) -> tuple[float, float]:
        """Eq. 26: V(t_l, t_q) = Σ_{i=l}^{q-1} U(t_i) dt with dt = t_{i+1} − t_i."""
        vx = 0.0
        vy = 0.0
        for i in range(rel, len(self.samples)):
            t_next = self.samples[i + 1].t_s if i + 1 < len(self.samples) else tq
            vx += self.samples[i].u_mps * (t_next - self.samples[i].t_s)
            vy += self.samples[i].v_mps * (t_next - self.samples[i].t_s)
        return vx, vy

    def s(
        self, q_sample: _Sample, rel: int, v: tuple[float, float], cell: tuple[float, float]
    ) -> float:
        """Eq. 25, clipped to [0, 1]."""
        tau = q_sample.t_s - self.samples[rel].t_s
        vx, vy = v
        xi, yi = cell
        s2 = self.cfg.sigma2_m2ps
        sigma = math.sqrt(s2)
        ex = math.exp(-((q_sample.x_m - xi - vx) ** 2) / (2.0 * tau * s2))
        ey = math.exp(-((q_sample.y_m - yi - vy) ** 2) / (2.0 * tau * s2))
        value = ex * ey / (2.0 * math.pi * tau * sigma * sigma) * self.l_x * self.l_y
        return min(1.0, max(0.0, value))

    def releases(self, tq: float) -> list[int]:
        out = []
        for rel, smp in enumerate(self.samples):
            if smp.t_s == tq:
                continue  # skip t_l = t_q
            if self.window_s is not None and tq - smp.t_s > self.window_s:
                continue
            out.append(rel)
        return out

    def log_gamma(
        self,
        q: _Sample,
        ls: list[int],
        vs: dict[int, tuple[float, float]],
        cell: tuple[float, float],
    ) -> float:
        """Eq. 24 in logs: Σ_l log(1 − μ S_ij(t_l, t_q))."""
        log_gamma = 0.0
        for rel in ls:
            f = 1.0 - self.cfg.mu * self.s(q, rel, vs[rel], cell)
            log_gamma += math.log(f) if f > 0.0 else -math.inf
        return log_gamma

    def update(
        self, t_s: float, x_m: float, y_m: float, u_mps: float, v_mps: float, detection: bool
    ) -> None:
        q = _Sample(t_s, x_m, y_m, u_mps, v_mps)
        if not self.samples and self.cfg.prehistory_s > 0.0:
            # releases before the flight in the first sample's wind (positions unused)
            n = math.floor(self.cfg.prehistory_s / self.cfg.prehistory_step_s + 1e-9)
            for k in range(n, 0, -1):
                t_l = t_s - k * self.cfg.prehistory_step_s
                self.samples.append(_Sample(t_l, math.nan, math.nan, u_mps, v_mps))
        ls = self.releases(t_s)
        vs = {rel: self.v(rel, t_s) for rel in ls}
        log_like = [[0.0] * self.n_x for _ in range(self.n_y)]
        usable = True
        for iy in range(self.n_y):
            for ix in range(self.n_x):
                cell = self.center(iy, ix)
                p_fa = self.cfg.false_alarm
                if detection:
                    if not ls:
                        usable = False
                        continue
                    if self.cfg.detection_model == "complement":
                        # P(D | i) = 1 − (1 − p_fa) γ_ij
                        like = 1.0 - (1.0 - p_fa) * math.exp(self.log_gamma(q, ls, vs, cell))
                    else:
                        beta = sum(self.s(q, rel, vs[rel], cell) for rel in ls)
                        if p_fa > 0.0:  # eq. 23′ with q = every past sample time
                            n_past = sum(1 for smp in self.samples if smp.t_s != t_s)
                            like = p_fa + (1.0 - p_fa) * beta / n_past
                        else:
                            like = beta / len(ls)  # eq. 23
                    log_like[iy][ix] = math.log(like) if like > 0.0 else -math.inf
                else:
                    log_like[iy][ix] = self.log_gamma(q, ls, vs, cell)
        if usable:
            post = [
                [self.log_alpha[iy][ix] + log_like[iy][ix] for ix in range(self.n_x)]
                for iy in range(self.n_y)
            ]
            top = max(max(row) for row in post)
            if math.isfinite(top):
                total = sum(math.exp(v - top) for row in post for v in row)
                self.log_alpha = [[v - top - math.log(total) for v in row] for row in post]
        self.samples.append(q)

    @property
    def p(self) -> NDArray[np.float64]:
        return np.array([[math.exp(v) for v in row] for row in self.log_alpha])

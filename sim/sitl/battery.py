"""The stand-in's flight battery: the paper's drain (eqs. 13-16) plus a LiPo voltage curve.

    b(t) = b(t - dt) - k (e_m (1 + eta_w) [motors on] + e_p) dt     (eqs. 13-15, per sim. s)

with e_m = ``battery.e_motor_per_s`` while armed, e_p = ``battery.e_platform_per_s`` always,
eta_w the headwind share of eq. 16 (``sim.uav.headwind_share``, the same as the batch
runs; 0 while hovering) and k the ``drain`` fault factor. Cell voltage is linear in the
charge between 3.5 V (empty) and 4.2 V (full); the current is what the drain implies for
the pack's capacity.
"""

from __future__ import annotations

from dataclasses import dataclass

_CELL_EMPTY_V = 3.5
_CELL_FULL_V = 4.2


@dataclass
class Battery:
    e_motor_per_s: float
    e_platform_per_s: float
    cells: int
    capacity_mah: float
    charge: float = 1.0  # b, fraction of 1
    drain_factor: float = 1.0
    _rate_per_s: float = 0.0

    def step(self, dt_s: float, motors_on: bool, eta_w: float = 0.0) -> None:
        motors = self.e_motor_per_s * (1.0 + eta_w) if motors_on else 0.0  # eq. 13
        rate = self.e_platform_per_s + motors  # eqs. 14-15
        self._rate_per_s = rate * self.drain_factor
        self.charge = max(0.0, self.charge - self._rate_per_s * dt_s)

    @property
    def voltage_v(self) -> float:
        return self.cells * (_CELL_EMPTY_V + (_CELL_FULL_V - _CELL_EMPTY_V) * self.charge)

    @property
    def cell_voltage_v(self) -> float:
        return self.voltage_v / self.cells

    @property
    def current_a(self) -> float:
        """Current implied by the drain: capacity (Ah) x fraction per hour."""
        return self.capacity_mah / 1000.0 * self._rate_per_s * 3600.0

    @property
    def consumed_mah(self) -> float:
        return (1.0 - self.charge) * self.capacity_mah

    @property
    def time_remaining_s(self) -> float:
        return self.charge / self._rate_per_s if self._rate_per_s > 0.0 else 0.0

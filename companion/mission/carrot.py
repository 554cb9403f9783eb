"""The setpoint 'carrot': a point that walks towards the waypoint at the speed limit.

Sending the waypoint itself as the position setpoint would let the autopilot fly there at
its own maximum speed (MPC_XY_VEL_MAX on PX4). The runner instead moves the setpoint from
where it is towards the waypoint by at most ``v_max · Δt`` per axis each tick

    x_sp ← x_sp + clip(x_wp − x_sp, −v_max Δt, +v_max Δt)     (and the same for y)

with Δt in mission time, so the paper's per-axis limit (0.15 m/s on X and on Z for the
Qball) holds on any autopilot and at any speed factor of the stand-in.
"""

from __future__ import annotations


def step_towards(
    from_xy: tuple[float, float], to_xy: tuple[float, float], max_step_m: float
) -> tuple[float, float]:
    """Move at most ``max_step_m`` per axis from ``from_xy`` towards ``to_xy``."""
    (x0, y0), (x1, y1) = from_xy, to_xy
    dx = min(max(x1 - x0, -max_step_m), max_step_m)
    dy = min(max(y1 - y0, -max_step_m), max_step_m)
    return x0 + dx, y0 + dy

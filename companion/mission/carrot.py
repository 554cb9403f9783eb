"""The setpoint 'carrot': a point that walks towards the waypoint at the mission's speed.

Sending the waypoint itself as the position setpoint would let the autopilot fly there at
its own maximum speed (MPC_XY_VEL_MAX on PX4). The runner instead moves the setpoint from
where it is straight towards the waypoint by at most ``v · Δt`` each tick

    p_sp ← p_sp + min(1, v Δt / ‖p_wp − p_sp‖) · (p_wp − p_sp)

with Δt in mission time and v = ``vehicle.max_speed_mps``. The speed along the leg is v,
so neither axis exceeds the paper's per-axis limit (0.15 m/s on X and on Z for the
Qball), and the vehicle flies the batch simulator's UAV model: constant speed v on
straight legs. It holds on any autopilot and at any speed factor of the stand-in.

The carrot's own velocity, v towards the waypoint until it is there and zero after,

    v_sp = v · (p_wp − p_sp) / ‖p_wp − p_sp‖   (0 once p_sp = p_wp)

goes with it as the setpoint's feed-forward when ``vehicle.velocity_feed_forward`` is on:
on positions alone an autopilot flies only once it has fallen behind. Off by default: on
real SITL it helped PX4 SIH little and made ArduCopter overshoot (docs/benchmarks/real-sitl.md).
"""

from __future__ import annotations

import math


def step_towards(
    from_xy: tuple[float, float], to_xy: tuple[float, float], max_step_m: float
) -> tuple[float, float]:
    """Move at most ``max_step_m`` (Euclidean) from ``from_xy`` straight towards ``to_xy``."""
    (x0, y0), (x1, y1) = from_xy, to_xy
    dx, dy = x1 - x0, y1 - y0
    dist = math.hypot(dx, dy)
    if dist <= max_step_m:
        return x1, y1
    f = max_step_m / dist
    return x0 + f * dx, y0 + f * dy


def carrot_velocity(
    carrot_xy: tuple[float, float], waypoint_xy: tuple[float, float], speed_mps: float
) -> tuple[float, float]:
    """The carrot's velocity: ``speed_mps`` towards the waypoint, (0, 0) once on it."""
    dx, dy = waypoint_xy[0] - carrot_xy[0], waypoint_xy[1] - carrot_xy[1]
    dist = math.hypot(dx, dy)
    if dist == 0.0:
        return 0.0, 0.0
    return speed_mps * dx / dist, speed_mps * dy / dist

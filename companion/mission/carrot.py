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

With an acceleration limit a = ``vehicle.max_accel_mps2`` > 0 the carrot carries a velocity
v_c of its own and changes it by at most a Δt per tick, towards the velocity that reaches
the waypoint at rest (a trapezoidal profile, and a bounded turn where a leg is abandoned
mid-way):

    v_des = d̂ · min(v, a Δt (√(1/4 + 2 d / (a Δt²)) − 1/2))   (d = ‖p_wp − p_sp‖, d̂ its direction)
    v_c  ← v_c + min(1, a Δt / ‖v_des − v_c‖) · (v_des − v_c)
    p_sp ← p_sp + v_c Δt                   (on p_wp, with v_c = 0, once v_c Δt ≥ d)

The braking pace is the discrete form of √(2 a d): from n a Δt, slowing by a Δt a tick,
the carrot covers a Δt² n (n + 1) / 2, so it lands on the waypoint at under 2 a Δt.

so the reference the autopilot follows never jumps from rest to v: a position loop
lagging behind a carrot that set off at full speed catches up faster than v
(docs/benchmarks/real-sitl.md, "The carrot's acceleration").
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


def carrot_step(
    carrot_xy: tuple[float, float],
    velocity_xy: tuple[float, float],
    waypoint_xy: tuple[float, float],
    speed_mps: float,
    accel_mps2: float,
    dt_s: float,
) -> tuple[tuple[float, float], tuple[float, float]]:
    """One tick of the carrot: its new position and velocity (arena frame).

    ``accel_mps2 == 0`` is the unlimited carrot (``step_towards`` at ``speed_mps``, its
    velocity ``carrot_velocity``); above 0 the trapezoidal profile of the module docstring.
    """
    if accel_mps2 < 0.0 or speed_mps <= 0.0 or dt_s < 0.0:
        raise ValueError(
            f"need accel >= 0, speed > 0, dt >= 0; got {accel_mps2}, {speed_mps}, {dt_s}"
        )
    if accel_mps2 == 0.0:
        xy = step_towards(carrot_xy, waypoint_xy, speed_mps * dt_s)
        return xy, carrot_velocity(xy, waypoint_xy, speed_mps)
    (x, y), (vx, vy) = carrot_xy, velocity_xy
    dx, dy = waypoint_xy[0] - x, waypoint_xy[1] - y
    dist = math.hypot(dx, dy)
    if dist == 0.0:
        return waypoint_xy, (0.0, 0.0)
    if dt_s == 0.0:
        return carrot_xy, velocity_xy
    a_dt = accel_mps2 * dt_s
    pace = min(speed_mps, a_dt * (math.sqrt(0.25 + 2.0 * dist / (a_dt * dt_s)) - 0.5))
    ex, ey = pace * dx / dist - vx, pace * dy / dist - vy
    change = math.hypot(ex, ey)
    if change > a_dt:
        f = a_dt / change
        ex, ey = f * ex, f * ey
    vx, vy = vx + ex, vy + ey
    if math.hypot(vx, vy) * dt_s >= dist - 1e-12:
        return waypoint_xy, (0.0, 0.0)
    return (x + vx * dt_s, y + vy * dt_s), (vx, vy)


def governed_pace(max_speed_mps: float, vehicle_speed_mps: float, gain: float) -> float:
    """The carrot's pace when the vehicle runs faster than ``max_speed_mps``.

    An autopilot whose velocity loop overshoots (PX4 SIH ran at 0.20-0.27 m/s behind a
    0.15 m/s carrot, docs/benchmarks/real-sitl.md) is slowed by a slower carrot:

        v_c = max(0, v − g · (‖v_vehicle‖ − v))   when ‖v_vehicle‖ > v,  else v

    ``gain`` g = 0 turns it off; an unknown vehicle speed (NaN) leaves the pace at v.
    """
    if gain < 0.0:
        raise ValueError(f"gain must be >= 0, got {gain}")
    excess = vehicle_speed_mps - max_speed_mps
    if not math.isfinite(excess) or excess <= 0.0:
        return max_speed_mps
    return max(0.0, max_speed_mps - gain * excess)

"""``SitlAutopilot``: the stand-in autopilot (PX4-like, or ArduCopter-like with
``autopilot="ardupilot"``), tying link, protocol, commander, dynamics, battery, telemetry,
world feed and faults together on one asyncio loop.

Which clock runs what:

* **simulated time** (``speed_factor`` K x wall): the dynamics and battery, PX4's timers
  (COM_OF_LOSS_T, COM_DISARM_LAND, COM_DISARM_PRFLT), the world (gas, wind) and its feed
  rates, the fault schedule, and every timestamp on the wire;
* **wall time**: the telemetry stream rates (HEARTBEAT stays 1 Hz, inside MAVSDK's 3 s
  heartbeat timeout at any K), link latency, and the floor under the offboard-loss timer.

State changes go out at once, so a client sees them without waiting for the 1 Hz streams:
a HEARTBEAT on arm, disarm, mode change or failsafe; an EXTENDED_SYS_STATE when the landed
state changes; a SYS_STATUS when the failsafe starts or ends.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import math
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from typing import Any

import numpy as np
from pymavlink.dialects.v20 import development as mavlink

from companion.config import Config
from companion.frames import arena_to_ned, ned_to_arena
from sim.scenarios import Scenario
from sim.sitl.arducopter import ArduCommander
from sim.sitl.battery import Battery
from sim.sitl.clock import SimClock
from sim.sitl.commander import Commander
from sim.sitl.dynamics import DynamicsParams, QballDynamics
from sim.sitl.faults import WINDOW_FAULTS, FaultState, Glitch, Window
from sim.sitl.geo import GeoOrigin
from sim.sitl.link import Address, UdpLink
from sim.sitl.options import SitlOptions
from sim.sitl.params import ParamTable, ardupilot_params, px4_params
from sim.sitl.protocol import MessageHandler
from sim.sitl.streams import ArduStreams
from sim.sitl.telemetry import (
    DEFAULT_RATES_HZ,
    MSG_NAMES,
    ArduTelemetryBuilder,
    SensorSetup,
    TelemetryBuilder,
)
from sim.sitl.world_feed import WorldFeed, WorldModel
from sim.uav import headwind_share

log = logging.getLogger(__name__)

_PHYSICS_STEP_S = 0.02  # simulated
_MAX_LOOP_SLEEP_S = 0.02  # wall
_MOVING_MPS = 0.02  # below this ground speed the heading (and eq. 16) is undefined


@dataclass(frozen=True)
class VehicleState:
    """A snapshot of the stand-in (true position; ``est_*`` is what it reports)."""

    sim_time_s: float
    mode: str
    intended_mode: str
    armed: bool
    landed_state: str
    failsafe: bool
    north_m: float
    east_m: float
    down_m: float
    est_north_m: float
    est_east_m: float
    est_down_m: float
    x_m: float
    y_m: float
    yaw_deg: float
    battery_remaining: float
    battery_v: float
    gas_reading: float
    autopilot: str = "px4"
    nan_setpoints: int = 0  # position setpoints with NaN (real ArduPilot SITL crashes on one)


class SitlAutopilot:
    """The stand-in autopilot; ``await start()`` ... ``await stop()`` in the caller's loop."""

    def __init__(
        self,
        cfg: Config,
        scenario: Scenario | None = None,
        opts: SitlOptions | None = None,
        world: WorldModel | None = None,
    ) -> None:
        self.cfg = cfg
        self.opts = opts if opts is not None else SitlOptions.from_config(cfg)
        self._param_table()  # a bad ``params`` option fails here, before anything starts
        self._scenario = scenario
        self._world = world
        self._task: asyncio.Task[None] | None = None
        self._links: list[UdpLink] = []
        self._streams: dict[int, dict[str, list[float]]] = {}
        self._pool: ThreadPoolExecutor | None = None
        self._started = False
        self._ever_started = False
        self._last_key: tuple[Any, ...] = ()
        self._sim_last_s = 0.0
        self._peers_seen: set[tuple[int, int, int]] = set()
        self._stream_errors = 0
        self.statustexts: list[tuple[float, int, str]] = []
        self._ardu_streams: dict[int, ArduStreams] = {}
        self._params_version = 0
        # Built by _setup() in start():
        self.clock: SimClock
        self.faults: FaultState
        self.params: ParamTable
        self.dyn: QballDynamics
        self.battery: Battery
        self.origin: GeoOrigin
        self.commander: Commander | ArduCommander
        self.telemetry: TelemetryBuilder
        self.feed: WorldFeed
        self.airframe_xy_speed_mps: float
        self._link_rng: np.random.Generator

    # ---------------------------------------------------------------- public
    @property
    def client_url(self) -> str:
        """What a MAVSDK client passes to add_any_connection."""
        return f"udpin://{self.opts.host}:{self.opts.client_port}"

    @property
    def local_port(self) -> int:
        """The port the stand-in bound (serves udpout:// clients)."""
        if self._links and self._links[0].local_address is not None:
            return self._links[0].local_address[1]
        return self.opts.port

    @property
    def sim_time_s(self) -> float:
        return self.clock.sim_s() if self._started else 0.0

    @property
    def ardupilot(self) -> bool:
        return self.opts.autopilot == "ardupilot"

    @property
    def scenario(self) -> Scenario | None:
        return self._scenario

    async def start(self) -> None:
        """Build the world (off the loop), open the links, start flying (once per object)."""
        if self._started:
            return
        if self._ever_started:
            raise RuntimeError("a SitlAutopilot starts once; make a new one")
        self._ever_started = True
        try:
            await self._start()
        except BaseException:
            await self.stop()
            raise

    async def _start(self) -> None:
        loop = asyncio.get_running_loop()
        if self._scenario is None:
            from sim.scenarios import make_scenario

            self._scenario = make_scenario(self.cfg, self.cfg.scenario.name, self.cfg.scenario.seed)
        self._pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="sitl-world")
        if self._world is None:
            self._world = await loop.run_in_executor(self._pool, self._build_world)
        self._setup()
        handler = MessageHandler(self)
        client = UdpLink(
            "client",
            self._on_message_factory(handler),
            self.faults,
            self.clock,
            self._link_rng,
            (self.opts.host, self.opts.client_port),
        )
        await client.open(self.opts.host, self.opts.port)
        self._links = [client]
        if self.opts.gcs_port:
            gcs = UdpLink(
                "gcs",
                self._on_message_factory(handler),
                self.faults,
                self.clock,
                self._link_rng,
                (self.opts.host, self.opts.gcs_port),
            )
            try:
                await gcs.open(self.opts.host, 0)
                self._links.append(gcs)
            except OSError as exc:
                log.warning("sitl: ground-station link not opened: %s", exc)
        for channel, link in enumerate(self._links):
            if self.ardupilot:
                self._ardu_streams[id(link)] = ArduStreams(channel)
            self._streams[id(link)] = self._default_streams(link)
        self._params_version = self.params.version
        self._started = True
        self._sim_last_s = self.clock.sim_s()
        self._last_key = self._state_key()
        self._send_state()
        self._task = asyncio.create_task(self._run(), name="sitl-autopilot")
        log.info(
            "sitl: up on %s:%d, sending to %s:%d%s, speed x%g",
            self.opts.host,
            self.local_port,
            self.opts.host,
            self.opts.client_port,
            f" and :{self.opts.gcs_port}" if self.opts.gcs_port else "",
            self.opts.speed_factor,
        )

    async def stop(self) -> None:
        if self._task is not None:
            self._task.cancel()
            with contextlib.suppress(asyncio.CancelledError):
                await self._task
            self._task = None
        for link in self._links:
            link.close()
        self._links = []
        if self._pool is not None:
            self._pool.shutdown(wait=False, cancel_futures=True)
            self._pool = None
        self._started = False

    async def __aenter__(self) -> SitlAutopilot:
        await self.start()
        return self

    async def __aexit__(self, *exc: object) -> None:
        await self.stop()

    def vehicle_state(self) -> VehicleState:
        if not self._ever_started:
            raise RuntimeError("the SITL stand-in has not been started")
        c, d = self.commander, self.dyn
        x, y = ned_to_arena(self.cfg.arena, float(d.position[0]), float(d.position[1]))
        return VehicleState(
            sim_time_s=self.sim_time_s,
            mode=c.mode.name,
            intended_mode=c.intended_mode.name,
            armed=c.armed,
            landed_state=c.landed_state.name,
            failsafe=c.failsafe,
            north_m=float(d.position[0]),
            east_m=float(d.position[1]),
            down_m=float(d.position[2]),
            est_north_m=float(d.estimate[0]),
            est_east_m=float(d.estimate[1]),
            est_down_m=float(d.estimate[2]),
            x_m=x,
            y_m=y,
            yaw_deg=math.degrees(d.yaw_rad),
            battery_remaining=self.battery.charge,
            battery_v=self.battery.voltage_v,
            gas_reading=self.feed.last_true_reading,
            autopilot=self.opts.autopilot,
            nan_setpoints=c.nan_setpoints,
        )

    def inject(self, fault: str, **kw: Any) -> None:
        """Apply a fault now (call on the stand-in's loop; SitlThread.inject does that).

        ``cut`` / ``drop_setpoints`` (duration_s), ``loss`` (percent), ``latency`` (ms),
        ``battery_low``, ``drain`` (factor), ``reject_offboard`` / ``reject_arm`` / ``reject_land``
        / ``reject_rtl`` (n, default 1),
        ``gas_nan`` / ``gas_stuck`` / ``gas_dropout`` / ``wind_missing`` / ``battery_unknown``
        (duration_s, default
        for ever), ``glitch`` (north_m, east_m), ``pilot_takeover`` (mode: a Px4Mode name,
        default "POSCTL"; ArduPilot: a CopterMode name, default "LOITER"), ``battery_swap`` (a
        full battery; disarmed only: a soak flies one stand-in many times), ``clear`` (end
        every live fault).
        """
        try:
            self._inject(fault, kw)
        except (KeyError, TypeError) as exc:
            raise ValueError(f"inject({fault!r}): missing or bad argument {exc}") from exc
        log.info("sitl: injected %s %s at t=%.2f s", fault, kw or "", self.clock.sim_s())
        self.publish_state_change()

    def _inject(self, fault: str, kw: dict[str, Any]) -> None:
        now = self.clock.sim_s()
        f = self.faults
        duration = float(kw.get("duration_s", math.inf))
        if fault in WINDOW_FAULTS:  # cut, drop_setpoints, the sensor faults
            getattr(f, fault).append(Window(now, duration))
        elif fault == "loss":
            f.loss_percent = float(kw["percent"])
        elif fault == "latency":
            f.latency_ms = float(kw["ms"])
        elif fault == "battery_low":
            self.commander.force_low_battery()
        elif fault == "drain":
            f.drain = self.battery.drain_factor = float(kw["factor"])
        elif fault in ("reject_offboard", "reject_arm", "reject_land", "reject_rtl"):
            setattr(f, fault, getattr(f, fault) + int(kw.get("n", 1)))
        elif fault == "glitch":
            self.dyn.glitch(float(kw.get("north_m", 0.0)), float(kw.get("east_m", 0.0)))
        elif fault == "pilot_takeover":
            default = "LOITER" if self.ardupilot else "POSCTL"
            c = self.commander
            if isinstance(c, ArduCommander):
                c.pilot_takeover(c.mode_by_name(str(kw.get("mode", default))))
            else:
                c.pilot_takeover(c.mode_by_name(str(kw.get("mode", default))))
        elif fault == "battery_swap":
            if self.commander.armed:
                raise ValueError("battery_swap: the vehicle is armed (swap on the ground)")
            self.battery.charge = 1.0
            self.commander.battery_swapped()
        elif fault == "clear":
            self.faults.clear()
            self.battery.drain_factor = 1.0
        else:
            raise ValueError(f"unknown fault {fault!r}")

    # ---------------------------------------------------------------- Host (protocol.py)
    def now(self) -> tuple[float, float]:
        return self.clock.sim_s(), self.clock.wall_s()

    def announce(self, severity: int, text: str) -> None:
        self._announce(severity, text)

    def reply(self, link: UdpLink, msg: Any) -> None:
        link.send(msg)

    def broadcast(self, msg: Any) -> None:
        for link in self._links:
            link.send(msg)

    def send_message_now(self, link: UdpLink, name: str) -> bool | None:
        """Send a message now: True sent, False unknown here, None not available yet."""
        if not self.telemetry.can_build(name):
            return False
        msg = self.telemetry.build(name)
        if msg is None:
            return None
        link.send(msg)
        return True

    def request_data_stream(self, link: UdpLink, stream_id: int, rate_hz: int, start: bool) -> None:
        """REQUEST_DATA_STREAM (ArduPilot only; PX4 ignores it)."""
        plan = self._ardu_streams.get(id(link))
        if plan is not None and plan.request_data_stream(self.params, stream_id, rate_hz, start):
            self._refresh_streams()

    def set_message_interval(self, link: UdpLink, msg_id: int, interval_us: float) -> bool:
        name = MSG_NAMES.get(msg_id)
        if name is None or not self.telemetry.can_build(name):
            return False
        streams = self._streams.get(id(link))
        if streams is None:
            return False
        plan = self._ardu_streams.get(id(link))
        if plan is not None:
            plan.set_interval(name, interval_us)
            self._streams[id(link)] = self._default_streams(link)
            return True
        if interval_us < 0:
            streams.pop(name, None)
        else:
            if interval_us == 0:
                hz = DEFAULT_RATES_HZ.get(name)
                if hz is None:
                    streams.pop(name, None)
                    return True
                interval_s = 1.0 / (hz * self._rate_scale(name))
            else:
                interval_s = max(interval_us / 1e6, 0.005)
            due = streams[name][1] if name in streams else self.clock.wall_s()
            streams[name] = [interval_s, min(due, self.clock.wall_s() + interval_s)]
        return True

    def command_ack(self, command: int, result: int, sysid: int, compid: int) -> Any:
        return self.telemetry.command_ack(command, result, sysid, compid)

    def param_value(self, name: str) -> Any:
        param = self.params.by_name(name)
        assert param is not None
        return mavlink.MAVLink_param_value_message(
            name.encode(),
            self.params.wire_value(param),
            param.param_type,
            len(self.params),
            self.params.index_of(name),
        )

    def ping_reply(self, msg: Any) -> Any:
        return mavlink.MAVLink_ping_message(
            msg.time_usec, msg.seq, msg.get_srcSystem(), msg.get_srcComponent()
        )

    def mission_count(self, request: Any) -> Any:
        return mavlink.MAVLink_mission_count_message(
            request.get_srcSystem(),
            request.get_srcComponent(),
            0,
            getattr(request, "mission_type", 0),
        )

    def timesync_reply(self, ts1: int) -> Any:
        return mavlink.MAVLink_timesync_message(int(self.clock.sim_s() * 1e9), ts1)

    # ---------------------------------------------------------------- setup
    def _build_world(self) -> WorldModel:
        from sim.world import build_world

        assert self._scenario is not None  # start() made one
        world: WorldModel = build_world(self.cfg, self._scenario)
        x, y = self._start_xy()
        world.concentration(x, y, 0.0)  # spin the plume up before the clock starts
        return world

    def _start_xy(self) -> tuple[float, float]:
        """The scenario's start (the arena's start when there is no scenario)."""
        if self._scenario is None:
            return self.cfg.arena.start_x_m, self.cfg.arena.start_y_m
        return self._scenario.start_x_m, self._scenario.start_y_m

    def _setup(self) -> None:
        o, cfg = self.opts, self.cfg
        seed = o.seed if o.seed is not None else (self._scenario.seed if self._scenario else 0)
        root = np.random.default_rng(seed)
        dyn_rng, self._link_rng, tel_rng = root.spawn(3)
        self.clock = SimClock(o.speed_factor)
        self.faults = FaultState.from_spec(o.faults)
        self.airframe_xy_speed_mps = max(self._xy_speed_mps(), cfg.vehicle.max_speed_mps)
        self.params = self._param_table()
        north, east = arena_to_ned(cfg.arena, *self._start_xy())
        home = (north, east, o.height_bias_m)  # the local z the estimator reports on the ground
        self.dyn = QballDynamics(
            DynamicsParams(
                o.response_time_s,
                o.position_gain_per_s,
                o.position_noise_m,
                o.tracking_jitter_mps,
                o.jitter_tau_s,
                o.gps_error_m,
                o.gps_error_tau_s,
            ),
            dyn_rng,
            (north, east, 0.0),
            yaw_rad=math.radians(cfg.arena.x_axis_yaw_deg),
        )
        self.dyn.estimate_offset[2] = o.height_bias_m  # boot-to-boot height bias
        self.dyn.estimate = self.dyn.position + self.dyn.slow_error
        self.battery = Battery(
            cfg.battery.e_motor_per_s,
            cfg.battery.e_platform_per_s,
            o.battery_cells,
            o.battery_capacity_mah,
            drain_factor=self.faults.drain,
        )
        self.origin = GeoOrigin(o.home_lat_deg, o.home_lon_deg, o.home_alt_m)
        assert self._world is not None
        self.feed = WorldFeed(self._world, cfg.arena, cfg.sensors.mavlink, self.faults)
        sensors = SensorSetup(o.positioning, o.global_origin, o.gps_error_m, o.receiver_eph_m)
        if self.ardupilot:
            self.commander = ArduCommander(
                self.params,
                self.dyn,
                self.battery,
                self.faults,
                home,
                self._announce,
                battery_low=o.battery_low_fraction,
                battery_critical=o.battery_critical_fraction,
            )
            self.telemetry = ArduTelemetryBuilder(
                self.commander,
                self.dyn,
                self.battery,
                self.clock,
                self.origin,
                sensors,
                tel_rng,
                wind=self._wind_now,
            )
        else:
            self.commander = Commander(
                self.params,
                self.dyn,
                self.battery,
                self.faults,
                home,
                self._announce,
                failsafe_sink_mps=o.failsafe_sink_mps,
                offboard_loss_min_wall_s=o.offboard_loss_min_wall_s,
                sticky_offboard=o.sticky_offboard,
                stale_takeoff_alt_m=o.stale_takeoff_alt_m,
            )
            self.telemetry = TelemetryBuilder(
                self.commander, self.dyn, self.battery, self.clock, self.origin, sensors, tel_rng
            )
        self.commander.ready_at_s = o.cold_start_s

    def _wind_now(self) -> tuple[float, float] | None:
        """The world's wind at the vehicle (last sample), None while the wind is missing."""
        if self.faults.active(self.faults.wind_missing, self.clock.sim_s()):
            return None
        return self.feed.last_wind_ned

    def _xy_speed_mps(self) -> float:
        return self.opts.xy_speed_max_mps or self.cfg.vehicle.max_speed_mps

    def _param_table(self) -> ParamTable:
        """The flavour's parameter table with ``opts.params`` applied (ValueError names a
        bad one)."""
        o, cfg = self.opts, self.cfg
        xy_speed = self._xy_speed_mps()
        z_speed = o.vertical_speed_mps or cfg.vehicle.max_speed_mps
        if o.autopilot == "ardupilot":
            params = ardupilot_params(
                xy_speed_mps=xy_speed,
                z_speed_mps=z_speed,
                yaw_rate_degps=cfg.vehicle.max_yaw_rate_degps,
                disarm_delay_s=o.disarm_delay_s,
                stream_rates_hz=o.stream_rates_hz,
            )
        else:
            params = px4_params(
                takeoff_alt_m=cfg.arena.altitude_m,
                xy_speed_mps=xy_speed,
                z_speed_mps=z_speed,
                yaw_rate_degps=cfg.vehicle.max_yaw_rate_degps,
                offboard_loss_s=1.0,
                disarm_land_s=o.disarm_land_s,
                disarm_preflight_s=o.disarm_preflight_s,
                battery_low=o.battery_low_fraction,
                battery_critical=o.battery_critical_fraction,
            )
        for name, value in o.params:  # ``companion sitl --param``
            params.set_checked(name, value)
        return params

    def _rate_scale(self, name: str) -> float:
        return 1.0 if name == "HEARTBEAT" else self.opts.telemetry_rate_scale

    def _default_streams(self, link: UdpLink) -> dict[str, list[float]]:
        """PX4: its Onboard-link rates. ArduPilot: what SRn_* and the overrides ask for
        (keeping the due times of messages that were already streaming)."""
        now = self.clock.wall_s()
        plan = self._ardu_streams.get(id(link))
        if plan is None:
            return {
                name: [1.0 / (hz * self._rate_scale(name)), now]
                for name, hz in DEFAULT_RATES_HZ.items()
            }
        old = self._streams.get(id(link), {})
        out = {}
        for name, interval in plan.intervals(self.params).items():
            if not self.telemetry.can_build(name):
                continue
            due = old[name][1] if name in old else now
            out[name] = [interval, min(due, now + interval)]
        return out

    def _refresh_streams(self) -> None:
        """Re-plan the ArduPilot streams after an SRn_* change."""
        self._params_version = self.params.version
        for link in self._links:
            if id(link) in self._ardu_streams:
                self._streams[id(link)] = self._default_streams(link)

    def _on_message_factory(self, handler: MessageHandler) -> Any:
        def on_message(msg: Any, link: UdpLink, addr: Address) -> None:
            peer = (id(link), msg.get_srcSystem(), msg.get_srcComponent())
            if peer not in self._peers_seen and msg.get_type() == "HEARTBEAT":
                # A new client: PX4 publishes the EKF origin once it is known ("on change").
                self._peers_seen.add(peer)
                link.send(self.telemetry.build("GPS_GLOBAL_ORIGIN"))
            handler.handle(msg, link, addr)
            self.publish_state_change()

        return on_message

    def _announce(self, severity: int, text: str) -> None:
        t = self.clock.sim_s()
        self.statustexts.append((t, severity, text))
        del self.statustexts[:-200]
        log.info("sitl: [%d] %s", severity, text)
        if self._started:
            self.broadcast(self.telemetry.statustext(severity, text))

    # ---------------------------------------------------------------- state changes
    def _state_key(self) -> tuple[Any, ...]:
        c = self.commander
        return (c.armed, c.mode, c.landed_state, c.failsafe)

    def publish_state_change(self) -> None:
        if not self._started:
            return
        key = self._state_key()
        if key != self._last_key:
            old, self._last_key = self._last_key, key
            self._send_state(
                heartbeat=key[:2] != old[:2] or key[3] != old[3],
                landed=key[2] != old[2],
                status=key[3] != old[3],
            )

    def _send_state(
        self, heartbeat: bool = True, landed: bool = True, status: bool = False
    ) -> None:
        """What changed, now: HEARTBEAT (arming, mode, failsafe), EXTENDED_SYS_STATE (landed
        state), SYS_STATUS (failsafe: the PREARM health bit). ArduPilot sends the last two
        only on links that stream them."""
        if heartbeat:
            self.broadcast(self.telemetry.build("HEARTBEAT"))
        for name, wanted in (("EXTENDED_SYS_STATE", landed), ("SYS_STATUS", status)):
            if not wanted:
                continue
            msg = self.telemetry.build(name)
            for link in self._links:
                if id(link) not in self._ardu_streams or name in self._streams.get(id(link), {}):
                    link.send(msg)

    # ---------------------------------------------------------------- loops
    async def _run(self) -> None:
        async with asyncio.TaskGroup() as tg:
            tg.create_task(self._vehicle_loop(), name="sitl-vehicle")
            tg.create_task(self._world_loop(), name="sitl-world")

    async def _vehicle_loop(self) -> None:
        while True:
            try:
                self._advance()
                self.publish_state_change()
                if self.params.version != self._params_version:
                    self._refresh_streams()
                next_wall = self._send_due_streams()
            except Exception:  # never let one bad tick stop the autopilot
                log.exception("sitl: vehicle tick failed")
                next_wall = self.clock.wall_s() + _MAX_LOOP_SLEEP_S
            delay = min(max(next_wall - self.clock.wall_s(), 0.001), _MAX_LOOP_SLEEP_S)
            await asyncio.sleep(delay)

    def _advance(self) -> None:
        now_s = self.clock.sim_s()
        wall_s = self.clock.wall_s()
        dt = now_s - self._sim_last_s
        if dt <= 0.0:
            return
        steps = max(1, math.ceil(dt / _PHYSICS_STEP_S))
        h = dt / steps
        c = self.commander
        for i in range(steps):
            t = self._sim_last_s + (i + 1) * h
            for glitch in self.faults.due_glitches(t):
                self._apply_glitch(glitch)
            if self.faults.due_low_battery(t):
                c.force_low_battery()
            self.dyn.step(h, c.control_target(), c.limits, motors_on=c.armed)
            self.battery.step(h, motors_on=c.armed, eta_w=self._headwind_share())
            c.update(t, wall_s)
        self._sim_last_s = now_s

    def _headwind_share(self) -> float:
        """Eq. 16 for the current ground velocity and the last wind sample (0 hovering)."""
        vn, ve = float(self.dyn.velocity[0]), float(self.dyn.velocity[1])
        if math.hypot(vn, ve) < _MOVING_MPS:
            return 0.0
        return headwind_share(
            (vn, ve),
            self.feed.last_wind_ned,
            self.airframe_xy_speed_mps,
            scaled=self.cfg.battery.wind_scaled,
        )

    def _apply_glitch(self, glitch: Glitch) -> None:
        self.dyn.glitch(glitch.north_m, glitch.east_m)
        log.info("sitl: position glitch %+.2f N %+.2f E m", glitch.north_m, glitch.east_m)

    def _send_due_streams(self) -> float:
        now = self.clock.wall_s()
        next_due = now + _MAX_LOOP_SLEEP_S
        built: dict[str, Any] = {}
        for link in self._links:
            for name, entry in self._streams[id(link)].items():
                interval, due = entry
                if due <= now:
                    try:
                        if name not in built:
                            built[name] = self.telemetry.build(name)
                        msg = built[name]
                        if msg is not None:  # None: nothing to send yet (cold start)
                            link.send(msg)
                    except Exception:  # one bad message must not stop the others
                        self._stream_errors += 1
                        if self._stream_errors in (1, 10, 100) or self._stream_errors % 1000 == 0:
                            log.exception(
                                "sitl: %s not sent (%d errors)", name, self._stream_errors
                            )
                    due += interval
                    if due < now - 3 * interval:  # far behind (a stall): skip, do not burst
                        due = now + interval
                    entry[1] = due
                next_due = min(next_due, entry[1])
        return next_due

    async def _world_loop(self) -> None:
        loop = asyncio.get_running_loop()
        gas_period = 1.0 / self.opts.gas_rate_hz
        wind_period = 1.0 / self.opts.wind_rate_hz
        next_gas = next_wind = self.clock.sim_s()
        failures = 0
        while True:
            t = self.clock.sim_s()
            n, e = float(self.dyn.position[0]), float(self.dyn.position[1])
            try:
                if t >= next_gas:
                    reading = await loop.run_in_executor(self._pool, self.feed.sample_gas, n, e, t)
                    msg = self.feed.gas_message(reading, t)
                    if msg is not None:
                        self.broadcast(msg)
                    next_gas = max(next_gas + gas_period, t)
                if t >= next_wind:
                    wind = await loop.run_in_executor(
                        self._pool, self.feed.sample_wind_ned, n, e, t
                    )
                    alt = self.origin.alt_m - float(self.dyn.position[2])
                    msg = self.feed.wind_message(wind, alt, t)
                    if msg is not None and not self.ardupilot:  # ArduPilot: WIND in EXTRA3
                        self.broadcast(msg)
                    next_wind = max(next_wind + wind_period, t)
            except Exception:  # a world bug: keep flying, say it (rarely)
                failures += 1
                if failures in (1, 10, 100) or failures % 1000 == 0:
                    log.exception("sitl: world sample failed (%d times)", failures)
                next_gas = max(next_gas, t + gas_period)
                next_wind = max(next_wind, t + wind_period)
            wait_sim = min(next_gas, next_wind) - self.clock.sim_s()
            await asyncio.sleep(max(self.clock.wall_delay_for(wait_sim), 0.001))

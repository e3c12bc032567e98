"""Scenario files: what a run is made of, read from TOML and validated.

A scenario composes the config dataclasses of every component (world, planner,
consensus, hunting, faults) into one frozen tree. Every constant the paper
leaves open is a named key with a default and a help text; `swarm config
keys` lists them all. Loading is the only I/O here: the TOML file and the map
file it names (relative to the scenario file).
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from agents.consensus import ConsensusConfig
from agents.hunting.formation import HuntingConfig
from agents.methods import METHODS
from agents.planner.config import PlannerConfig
from swarm.mission.comms import CommsSection
from swarm.mission.config import ConfigError, build
from swarm.mission.files import UnreadableFile, read_regular
from swarm.mission.presets import PRESETS, PROJECT
from swarm.net.codec import MAX_INT
from swarm.net.faults import FaultSchedule, LinkFaults, parse_fault_events
from world.gridmap import GridMap, MapFormatError
from world.metrics import EncirclementCriteria
from world.obstacles import DynamicObstacleSpec
from world.params import param
from world.sonar import SonarConfig
from world.target import TargetConfig

# A run's seed travels in the world's result message, whose ints the wire bounds to
# 2**53 (swarm.net.codec.MAX_INT); numpy's SeedSequence takes any int >= 0.
MAX_SEED = MAX_INT

KNOT = 0.514444  # m/s


@dataclass(frozen=True)
class WorldSection:
    map: str = param("", help="map file (text grid), relative to the scenario file")
    map_scale: int = param(
        1,
        min=1,
        max=4,
        help="draw the map file this many times larger (each cell becomes map_scale x"
        " map_scale cells of the same size); positions are in the larger area (scaled"
        " scenarios: the same picture with room for more AUVs)",
    )
    dt_s: float = param(0.1, min=0.01, max=1.0, unit="s", help="world integration step")
    duration_s: float = param(
        900.0, min=1.0, unit="s", help="give up (failure) after this much simulated time"
    )
    collision_disables: bool = param(
        True,
        help="an AUV that touches rock, a dynamic obstacle or another AUV (inside R_d,"
        " planner.r_d_m) is failed from then on, as by a scheduled failure, and stops where it"
        " hit (paper 6.4: a collided AUV drops out of the hunt); false: collisions are only"
        " counted",
    )


@dataclass(frozen=True)
class VehicleSection:
    v_max: float = param(2.0, min=0.1, max=20.0, unit="m/s", help="AUV max speed (paper 2.1)")
    w_max: float = param(
        1.0471975511965976,
        min=0.01,
        max=6.3,
        unit="rad/s",
        help="AUV max turn rate (paper 2.1: pi/3)",
    )
    a_max: float = param(
        0.5,
        min=0.01,
        max=10.0,
        unit="m/s^2",
        help="AUV max acceleration (not in the paper; our choice)",
    )
    alpha_max: float = param(
        0.5235987755982988,
        min=0.01,
        max=20.0,
        unit="rad/s^2",
        help="AUV max angular acceleration (not in the paper; our choice: pi/6)",
    )
    body_radius_m: float = param(
        1.0, min=0.1, max=20.0, unit="m", help="AUV hull radius used for collisions with the map"
    )
    command_timeout_s: float = param(
        2.0,
        min=0.0,
        max=600.0,
        unit="s",
        help="the autopilot holds a command this long; with no newer one it stops (zero speed"
        " and turn rate) until its computer commands again, as vehicles do when their mission"
        " computer goes silent; 0: hold the last command forever (our choice; the paper's"
        " vehicles are never cut off)",
    )


@dataclass(frozen=True)
class AuvSpec:
    id: int = param(1, min=1, max=999, help="AUV id (1-based, unique)")
    x: float = param(0.0, unit="m", help="initial x (east)")
    y: float = param(0.0, unit="m", help="initial y (north)")
    heading: float = param(0.0, min=-7.0, max=7.0, unit="rad", help="initial bow angle")
    speed: float = param(0.0, min=0.0, unit="m/s", help="initial speed")


@dataclass(frozen=True)
class TargetSpec:
    x: float = param(0.0, unit="m", help="initial x")
    y: float = param(0.0, unit="m", help="initial y")
    heading: float = param(0.0, min=-7.0, max=7.0, unit="rad", help="initial bow angle")
    speed: float = param(0.0, min=0.0, unit="m/s", help="initial speed")
    max_speed: float = param(
        1.029,
        min=0.05,
        max=20.0,
        unit="m/s",
        help="target max (and cruise) speed; 2 kn = 1.029 m/s",
    )
    goal: tuple[float, float] = param(
        (0.0, 0.0),
        unit="m",
        help="the target's own goal (not given by the paper; chosen"
        " along its initial bow near the far side)",
    )
    goal_distance_m: float = param(
        0.0,
        min=0.0,
        unit="m",
        help="if > 0, the goal is this far along the initial bow from the initial position"
        " (x, y, heading before `perturb`) and `goal` is ignored; 0 = use `goal`",
    )
    behaviour: TargetConfig = field(default_factory=TargetConfig)


@dataclass(frozen=True)
class SensingSection:
    sonar: SonarConfig = field(default_factory=SonarConfig)
    target_fix_period_s: float = param(
        1.0,
        min=0.0,
        unit="s",
        help="period of the external target fix (mothership/USBL tracker) sent to every AUV;"
        " 0 = none, then the target is known only from sonar contacts shared between AUVs",
    )
    target_fix_noise_m: float = param(2.0, min=0.0, unit="m", help="std of the target fix position")
    nav_noise_m: float = param(0.0, min=0.0, unit="m", help="std of each AUV's own position fix")
    static_map: str = param(
        "chart",
        choices=("chart", "sonar"),
        help="what an AUV's planner knows of the static obstacles. 'chart' (our choice, "
        "Assumption 2 read as a nautical chart): the whole map a priori, behind walls "
        "included. 'sonar' (the paper's 2.2/3.3: obstacles are what the sonar detects): "
        "each AUV plans on its own grid, unknown water free, to which every sonar return "
        "off the map (sonar.static_beams beams, range and opening of the sonar, line of "
        "sight) adds its cell for good; not shared between AUVs. The hunting leader still "
        "places potential points on the chart",
    )
    sonar_sees_auvs: str = param(
        "auto",
        choices=("auto", "on", "off"),
        help="whether an AUV's sonar reports the other live AUVs in its view as contacts,"
        " which its planner then avoids with their sonar position instead of their last"
        " reported one (failed AUVs' hulls are always seen). 'auto': on with an acoustic"
        " modem, where a neighbour's report is seconds to a minute old; off on the ideal"
        " links, where the paper's Assumption 4 (each hunter knows the others' states)"
        " holds as it is",
    )
    static_scan_period_s: float = param(
        0.5,
        min=0.0,
        max=60.0,
        unit="s",
        help="with static_map = 'sonar', how often the world scans each AUV's sonar returns"
        " off the map; an AUV adds them to its grid before each plan (agent.plan_period_s,"
        " 0.5 s), so scanning every 0.1 s tick only repeats them (our choice; 0 = every tick)",
    )


@dataclass(frozen=True)
class AgentSection:
    plan_period_s: float = param(
        0.5,
        min=0.05,
        max=5.0,
        unit="s",
        help="how often an AUV replans its motion (DWA control cycle)",
    )
    state_period_s: float = param(
        0.5, min=0.05, max=5.0, unit="s", help="how often an AUV broadcasts its state"
    )
    hunt_period_s: float = param(
        1.0, min=0.1, max=30.0, unit="s", help="how often the leader reconsiders the hunting plan"
    )
    standoff_m: float = param(
        30.0,
        min=0.0,
        unit="m",
        help="tracking methods: the range to the target an AUV holds once it is there",
    )
    await_plan_s: float = param(
        15.0,
        min=0.0,
        unit="s",
        help="CPPPEA methods: an AUV with no plan from a leader yet holds still this long"
        " after the start, then tracks the target until a plan arrives",
    )
    standoff_band_m: float = param(
        10.0,
        min=0.0,
        unit="m",
        help="tracking methods: steer straight at the target until within standoff_m plus"
        " this, then hold the standoff range on the current bearing",
    )
    hull_memory_s: float = param(
        10.0,
        min=0.0,
        unit="s",
        help="an AUV keeps avoiding a failed AUV's hull this long after its sonar last saw"
        " it, dead-reckoned at the velocity seen: a hull drifting out of the 120-degree"
        " window is still there (0 = only what the sonar sees now)",
    )
    obstacle_memory_s: float = param(
        5.0,
        min=0.0,
        max=60.0,
        unit="s",
        help="an AUV keeps avoiding a moving obstacle this long after its sonar last saw it,"
        " dead-reckoned at the velocity seen: one beside an AUV that turns on the spot"
        " leaves the 120-degree window and is still there (0 = only what the sonar sees"
        " now; our choice)",
    )
    obstacle_memory_growth_m_s: float = param(
        0.5,
        min=0.0,
        max=10.0,
        unit="m/s",
        help="a remembered obstacle's keep-out grows by this per second since the sonar saw"
        " it: its velocity wanders (our choice)",
    )
    plan_lease_elections: float = param(
        3.0,
        min=0.0,
        max=100.0,
        help="an AUV acts on the leader's plan at most this many election timeouts"
        " (consensus.election_timeout_max_s; in cycles over the acoustic protocol) after it"
        " last stood in a quorum (followed a leader it heard, or led one a majority"
        " acknowledged), then holds where it is until it does again: an AUV cut off from"
        " the majority does not hunt on a stale plan, while a failover (well within one"
        " timeout and a vote) keeps it going. Not with method no-consensus, whose followers"
        " keep their assignment (Table 6). 0: act on the last plan forever (our choice)",
    )
    neighbour_stale_s: float = param(
        3.0,
        min=0.0,
        unit="s",
        help="an AUV ignores a neighbour's state heard longer ago than this, both when"
        " avoiding it and, as the leader, when counting it live for the hunt plan: six"
        " missed 0.5 s state broadcasts mean the neighbour is gone or out of touch, and"
        " dead-reckoning it further would steer round or plan with a ghost (our choice;"
        " the paper assumes perfect communication)",
    )
    target_stale_s: float = param(
        30.0,
        min=0.0,
        unit="s",
        help="an AUV chases and avoids the target estimate only while its newest"
        " measurement is at most this old: dead-reckoned further at constant velocity it"
        " is a guess, and the AUV holds still (or keeps its plan's point) instead (our"
        " choice; the paper's AUVs always know the target)",
    )


@dataclass(frozen=True)
class PerturbSection:
    initial_position_m: float = param(
        0.0,
        min=0.0,
        max=50.0,
        unit="m",
        help="std of a random offset (per axis, from the seed) added to every AUV's and the"
        " target's initial position; 0 = the table's positions exactly",
    )
    initial_heading_rad: float = param(
        0.0,
        min=0.0,
        max=1.0,
        unit="rad",
        help="std of a random offset (from the seed) added to every initial bow angle",
    )


@dataclass(frozen=True)
class FailureSpec:
    at_s: float = param(0.0, min=0.0, unit="s", help="when the AUV fails")
    who: str = param(
        "leader",
        help="'leader' (whoever leads then), 'random' (a random other"
        " live AUV, from the seed) or an AUV id such as '3'",
    )
    turn_rate: float = param(
        0.15,
        min=-1.0,
        max=1.0,
        unit="rad/s",
        help="a failed AUV no longer holds its course: it drifts on this turn"
        " rate while its speed decays",
    )
    speed_decay_per_s: float = param(
        0.02,
        min=0.0,
        max=10.0,
        unit="1/s",
        help="a failed AUV's speed decays by this fraction per second (v' = v (1 - k dt)"
        " each step): a dead vehicle coasts on and slows, and its hull stays an obstacle"
        " the others must miss (our choice; the paper says only that failed AUVs can no"
        " longer hold course)",
    )

    def validate(self) -> None:
        if self.who not in ("leader", "random") and not self.who.isdigit():
            raise ValueError(f"who: expected 'leader', 'random' or an AUV id, got {self.who!r}")


@dataclass(frozen=True)
class Scenario:
    name: str = param("", help="scenario name (defaults to the file name)")
    description: str = param("", help="one line on what the scenario tests")
    seed: int = param(1, min=0, max=MAX_SEED, help="default random seed (0 to 2**53)")
    method: str = param("proposed", choices=tuple(METHODS), help="default hunting method")
    preset: str = param(
        "project",
        choices=tuple(PRESETS),
        help="a named set of key values applied under the file's own keys: 'paper' runs each"
        " rule as the paper prints it (`swarm config --preset paper` lists them), 'project'"
        " the project's method (swarm.mission.presets)",
    )
    world: WorldSection = field(default_factory=WorldSection)
    vehicle: VehicleSection = field(default_factory=VehicleSection)
    target: TargetSpec = field(default_factory=TargetSpec)
    auvs: tuple[AuvSpec, ...] = param((), help="the hunting AUVs ([[auvs]] tables)")
    obstacles: tuple[DynamicObstacleSpec, ...] = param((), help="dynamic obstacles")
    sensing: SensingSection = field(default_factory=SensingSection)
    success: EncirclementCriteria = field(default_factory=EncirclementCriteria)
    agent: AgentSection = field(default_factory=AgentSection)
    planner: PlannerConfig = field(default_factory=PlannerConfig)
    consensus: ConsensusConfig = field(default_factory=ConsensusConfig)
    hunting: HuntingConfig = field(default_factory=HuntingConfig)
    network: LinkFaults = field(default_factory=LinkFaults)
    comms: CommsSection = field(default_factory=CommsSection)
    failures: tuple[FailureSpec, ...] = param((), help="scheduled AUV failures")
    perturb: PerturbSection = field(default_factory=PerturbSection)


@dataclass(frozen=True, eq=False)
class LoadedScenario:
    """A validated scenario with its map and fault schedule, ready to run."""

    path: str
    config: Scenario
    chart: GridMap
    faults: FaultSchedule

    @property
    def name(self) -> str:
        return self.config.name or Path(self.path).stem


# Scenario files are a few KB; maps are text grids of at most world.gridmap.MAX_CELLS
# cells (one byte each plus a newline per row), with room for comments.
MAX_SCENARIO_BYTES = 1 << 20
MAX_MAP_BYTES = 16 << 20


def load_scenario(path: str | Path, overrides: dict[str, Any] | None = None) -> LoadedScenario:
    """Read, validate and assemble a scenario; raises ConfigError on any problem."""
    p = Path(path)
    file = str(path)
    try:
        raw = tomllib.loads(read_regular(p, MAX_SCENARIO_BYTES).decode("utf-8"))
    except FileNotFoundError:
        raise ConfigError(file, "", "file not found") from None
    except UnreadableFile as e:
        raise ConfigError(file, "", str(e)) from None
    except (OSError, UnicodeDecodeError) as e:
        raise ConfigError(file, "", f"cannot read: {e}") from None
    except tomllib.TOMLDecodeError as e:
        raise ConfigError(file, "", f"not valid TOML: {e}") from None
    if overrides:
        raw = _merge(raw, overrides)
    name = raw.get("preset", PROJECT.name)
    if not isinstance(name, str) or name not in PRESETS:
        raise ConfigError(
            file, "preset", f"unknown preset {name!r}; expected one of {list(PRESETS)}"
        )
    raw = _merge(PRESETS[name].nested(), raw)  # the file's own keys and --set win
    fault_tables = raw.pop("faults", [])
    config = _resolve_goal(build(Scenario, raw, file))
    _check_scenario(config, file)
    try:
        events = parse_fault_events(fault_tables)
    except ValueError as e:
        raise ConfigError(file, "faults", str(e)) from None
    if not config.world.map:
        raise ConfigError(file, "world.map", "missing; expected the path of a map file")
    map_path = (p.parent / config.world.map).resolve()
    try:
        text = read_regular(map_path, MAX_MAP_BYTES).decode("utf-8")
        chart = GridMap.from_text(text, source=str(map_path)).scaled(config.world.map_scale)
    except FileNotFoundError:
        raise ConfigError(file, "world.map", f"map file not found: {map_path}") from None
    except UnreadableFile as e:
        raise ConfigError(file, "world.map", f"bad map: {e}") from None
    except (OSError, UnicodeDecodeError) as e:
        raise ConfigError(file, "world.map", f"cannot read the map: {e}") from None
    except MapFormatError as e:
        raise ConfigError(file, "world.map", f"bad map: {e}") from None
    if chart.resolution > 1.0:
        raise ConfigError(file, "world.map", f"expected <= 1 m per cell, got {chart.resolution:g}")
    _check_positions(config, chart, file)
    config = _resolve_guard(config, chart)
    return LoadedScenario(str(path), config, chart, FaultSchedule(events))


def _merge(base: dict[str, Any], over: dict[str, Any]) -> dict[str, Any]:
    out = dict(base)
    for k, v in over.items():
        if isinstance(v, dict) and isinstance(out.get(k), dict):
            out[k] = _merge(out[k], v)
        else:
            out[k] = v
    return out


def _resolve_goal(s: Scenario) -> Scenario:
    """`target.goal` from `target.goal_distance_m` when that is set (> 0)."""
    t = s.target
    if t.goal_distance_m <= 0:
        return s
    d = t.goal_distance_m
    goal = (t.x + d * math.cos(t.heading), t.y + d * math.sin(t.heading))
    return replace(s, target=replace(t, goal=goal))


def _resolve_guard(s: Scenario, chart: GridMap) -> Scenario:
    """`comms.guard_range_m` 0 becomes the lesser of the modem's range and the chart's
    diagonal: TDMA's guard waits for the farthest two nodes of the mission, no longer."""
    c = s.comms
    if not c.acoustic or c.guard_range_m > 0:
        return s
    # the area: the chart, and a surface node moored off it
    width = max(chart.width, c.surface_x or 0.0)
    height = max(chart.height, c.surface_y or 0.0)
    reach = min(c.profile().max_range_m, math.hypot(width, height))
    return replace(s, comms=replace(c, guard_range_m=math.ceil(reach * 10) / 10))


def _check_scenario(s: Scenario, file: str) -> None:
    if not s.auvs:
        raise ConfigError(file, "auvs", "expected at least one [[auvs]] table")
    ids = [a.id for a in s.auvs]
    if len(set(ids)) != len(ids):
        raise ConfigError(file, "auvs", f"AUV ids must be unique, got {ids}")
    for i, f in enumerate(s.failures):
        if f.who.isdigit() and int(f.who) not in ids:
            raise ConfigError(file, f"failures[{i}].who", f"no AUV with id {f.who}; ids are {ids}")
    if s.target.max_speed > 0 and s.target.speed > s.target.max_speed:
        raise ConfigError(file, "target.speed", "expected <= target.max_speed")
    problem = s.comms.check()
    if problem is not None:
        raise ConfigError(file, *problem)


def _check_positions(s: Scenario, chart: GridMap, file: str) -> None:
    def check(key: str, x: float, y: float) -> None:
        if not bool(chart.inside(x, y)):
            raise ConfigError(
                file, key, f"({x:g}, {y:g}) is outside the {chart.width:g} x {chart.height:g} m map"
            )
        if bool(chart.is_occupied(x, y)):
            raise ConfigError(file, key, f"({x:g}, {y:g}) is inside an obstacle of the map")

    for i, a in enumerate(s.auvs):
        check(f"auvs[{i}]", a.x, a.y)
    check("target", s.target.x, s.target.y)
    check("target.goal", *s.target.goal)
    if s.target.behaviour.kind == "waypoints":
        for i, (x, y) in enumerate(s.target.behaviour.waypoints.points):
            check(f"target.behaviour.waypoints.points[{i}]", x, y)
    for i, o in enumerate(s.obstacles):
        check(f"obstacles[{i}]", o.x, o.y)

"""Named sets of scenario keys: `paper` runs each rule as the paper prints it.

The project's default method departs from the paper in several places (see
docs/guide.md, "Where the hunting goes beyond the paper"). Each departure is a
scenario key whose help gives the paper's value; a preset is the set of those
values under one name, so a researcher reproduces the paper with one setting
(`swarm sim --preset paper`, `preset = "paper"` in a scenario file) and
switches a single departure back with `--set KEY=VALUE`.

Precedence, lowest first: the keys' defaults, the preset, the scenario file's
own keys, `--set`. A preset names keys of every section but never the
scenario's geometry, seed or method.

`not_as_printed` lists, in NOTES form, the rules a preset still cannot run as
printed and why; `stricter` the assumptions of this project that are stricter
than the paper's, off in both presets and each a key away, with their measured
effect; `swarm config --preset NAME` prints all three.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any


@dataclass(frozen=True)
class Departure:
    """One place where the project's default departs from the printed rule, as keys."""

    name: str  # short id, e.g. "base-point"
    paper_rule: str  # what the paper prints
    project_rule: str  # what the project does by default, and why
    paper_values: dict[str, Any]  # the keys (dotted) and values that run the printed rule
    # The keys and values of the project's rule, where the keys' defaults are not it
    # (the default is another rule's); `Preset.without` switches back to these.
    project_values: dict[str, Any] | None = None


@dataclass(frozen=True)
class Stricter:
    """An assumption of this project stricter than the paper's: off by default, a key away.

    The paper's reading is the default of both presets (`paper_values`, which the paper
    preset also sets, so it holds whatever the defaults become); `values` switch the
    stricter assumption on; `effect` says what it was measured to cost, and how.
    """

    name: str  # short id, e.g. "sonar-only-target"
    paper_reading: str  # what the paper assumes
    stricter_rule: str  # what the stricter assumption is
    paper_values: dict[str, Any]  # the keys (dotted) and values of the paper's reading
    values: dict[str, Any]  # the keys (dotted) and values that make the stricter assumption
    effect: str  # its measured effect, with the command


@dataclass(frozen=True)
class Preset:
    """One named set of key values, with the rules it still cannot run as printed."""

    name: str
    summary: str
    departures: tuple[Departure, ...] = ()  # each switched to the paper's values
    not_as_printed: tuple[str, ...] = ()  # NOTES form: what no key can make as printed
    stricter: tuple[Stricter, ...] = ()  # stricter than the paper, off: at paper_values

    @property
    def values(self) -> dict[str, Any]:
        """Every key the preset sets (dotted) and its value."""
        out: dict[str, Any] = {}
        for d in self.departures:
            out.update(d.paper_values)
        for a in self.stricter:
            out.update(a.paper_values)
        return out

    def with_stricter(self, name: str) -> dict[str, Any]:
        """The preset's values with one stricter assumption of the project switched on."""
        names = [a.name for a in self.stricter]
        if name not in names:
            raise KeyError(
                f"no stricter assumption {name!r} in preset {self.name}; expected {names}"
            )
        return {**self.values, **next(a for a in self.stricter if a.name == name).values}

    def without(self, departure: str) -> dict[str, Any]:
        """The preset's values with one departure switched back to the project's default."""
        names = [d.name for d in self.departures]
        if departure not in names:
            raise KeyError(f"no departure {departure!r} in preset {self.name}; expected {names}")
        out: dict[str, Any] = {}
        for d in self.departures:
            if d.name != departure:
                out.update(d.paper_values)
            elif d.project_values:
                out.update(d.project_values)
        for a in self.stricter:
            out.update(a.paper_values)
        return out

    def nested(self) -> dict[str, Any]:
        """The values as the nested tables a scenario file has."""
        return nest(self.values)


def nest(values: dict[str, Any]) -> dict[str, Any]:
    """Dotted keys -> the nested tables of a scenario file."""
    out: dict[str, Any] = {}
    for key, value in values.items():
        node = out
        *parents, last = key.split(".")
        for part in parents:
            node = node.setdefault(part, {})
        node[last] = value
    return out


PROJECT = Preset(
    "project",
    "the project's method: every key at its default (the paper's rules plus the"
    " refinements docs/guide.md lists)",
)

DEPARTURES = (
    Departure(
        "base-point",
        "P_h is the slowest AUV's earliest encounter point on the predicted track, no"
        " margin, the potential points where the polygon puts them (5.2.2); the slowest is"
        " taken over the set of encounter points {p_Kj}, so an AUV that can reach no point"
        " in time (no solution of the encounter constraint) places none",
        "the earliest track point where every AUV reaches its own potential point 10 s"
        " before the target (slots), points moved to open water",
        {
            "hunting.base_point": "paper",
            "hunting.arrival_margin_s": 0.0,
            "hunting.slot_clearance_m": 0.0,
            "hunting.late_base_point": "interceptors",
        },
    ),
    Departure(
        "base-point-replacement",
        "P_h is placed once and the AUVs then move to their points and hold the formation;"
        " it is placed anew after a failure (6.3) or a change of leader; no rule for"
        " re-placing it periodically is printed",
        "periodic re-placement, the project's rule: every periodic (hunting.period_s) and"
        " deviation replan takes the new P_h (keep_base_point = false; the project's 'slots'"
        " ring, the default, is kept within keep_tolerance_m instead)",
        {"hunting.keep_base_point": True},
        {"hunting.keep_base_point": False},
    ),
    Departure(
        "ring-membership",
        "every live AUV takes a potential point",
        "AUVs that cannot reach the ring in time are left out (while three can close it)"
        " and track the target",
        {"hunting.drop_late_auvs": False},
    ),
    Departure(
        "matching",
        "AUVs and potential points matched by polar angle about the base point, the first"
        " AUV to T_1",
        "the best phase of the polar matching, and a bottleneck assignment when an AUV"
        " would be late",
        {"hunting.polar_best_shift": False, "hunting.bottleneck_if_late": False},
    ),
    Departure(
        "prediction",
        "the polynomial degree is raised while the fit error falls, and the polynomial is"
        " followed over the whole prediction",
        "degree capped at 2, a higher one only for a 50 % lower held-out error over three"
        " windows, the polynomial trusted some 15 s ahead, then constant velocity",
        {
            "hunting.prediction.max_degree": 10,
            "hunting.prediction.degree_search": "raise_while_falling",
            "hunting.prediction.degree_tolerance": 0.0,
            "hunting.prediction.window_fractions": [1.0],
            "hunting.prediction.guard_extrapolation": False,
        },
    ),
    Departure(
        "sagrrt-trigger",
        "SAGRRT searches for a guidance point whenever the obstacle sampling window flags a"
        " trap (F_a = 1)",
        "SAGRRT on a trap or a stall, and only while the straight line to the goal is"
        " blocked; guidance dropped once the goal is in sight",
        {"planner.sagrrt_trigger": "trap"},
    ),
    Departure(
        "give-way",
        "an AUV that has reached its potential point holds it: the DWA plans its motion"
        " towards a goal, and nothing is printed for an AUV at rest whose point a moving"
        " obstacle or the target is about to cross",
        "an AUV holding (or within give_way_range_m of) its final point steps aside from a"
        " mover whose constant-velocity track crosses the point within give_way_watch_s"
        " (agents.planner.give_way; the scenario fuzzer found AUVs run down at their"
        " points)",
        {"planner.give_way": False},
    ),
    Departure(
        "mover-stop",
        "a sample is admissible when it keeps clear of the dynamic obstacles over the"
        " prediction period (3.1, 3.3)",
        "also over the straight stop that follows the period, as the static check asks of"
        " rock, against the dynamic obstacles, hulls, the target and the other AUVs"
        " (planner.mover_stop_check):"
        " the fuzzer found AUVs at full speed that no sample could take out of a slow"
        " mover's path",
        {"planner.mover_stop_check": "none"},
    ),
    Departure(
        "clearance",
        "the DWA's obstacle term is the distance to collision along the trajectory, less"
        " the braking distance (Algorithm 1)",
        "the closest approach to a static obstacle along the rollout, capped at clearance_cap_m",
        {"planner.clearance_term": "distance_to_collision"},
    ),
)

STRICTER = (
    Stricter(
        "sonar-only-target",
        "the target's track is known to the swarm from the start, as from a tracker's fix"
        " (period 1 s): no sentence limits the hunters' knowledge of the target to their"
        " 100 m sonar and none describes a search phase; the prediction works on the"
        " target's existing trajectory and the tracking baseline steers at it from hundreds"
        " of metres away (Assumptions 2 and 4 are about obstacles and the hunters' own"
        " states; NOTES.md, what the hunters know)",
        "the target known only from the AUVs' own sonar contacts (100 m, 120 degrees),"
        " shared between them: no fix at all",
        {"sensing.target_fix_period_s": 1.0},
        {"sensing.target_fix_period_s": 0.0},
        "with the rest of the paper preset as it was before issue 28 (P_h re-placed every"
        " 10 s) it failed Tables 4 and 8 in each of 20 seeds (issue 28); with the corrected"
        " preset Table 4 (configs/table3) encircled in 14 of seeds 1-20 against the preset's"
        " 18 and Table 8 (configs/table7) in 0 against 19 (swarm experiments --experiments"
        " ablation --runs 20, variant `paper + sonar-only-target`)",
    ),
)

PAPER = Preset(
    "paper",
    "each rule as the paper prints it, where it can be run as printed",
    departures=DEPARTURES,
    stricter=STRICTER,
    not_as_printed=(
        "the degree is chosen on held-out error, not on the training error the text"
        " implies (which always falls with the degree; NOTES.md asks for the held-out"
        " check); the degree is bounded by 10 (DEGREE_GUARD) and by the samples",
        "the leader replans every hunting.period_s and when the target deviates"
        " (hunting.deviation_m, hysteresis); the paper gives no replanning rule; under this"
        " preset those replans keep P_h (hunting.keep_base_point) and change only the"
        " assignment unless the new predicted track misses P_h by more than deviation_m"
        " or the target is past it: then P_h is placed anew. The strictest reading, P_h"
        " held whatever the track until the target reaches it (hunting.hold_base_point ="
        " true), failed Table 4 in every seed tried: a first plan from 12 s of track"
        " misses a 4 kn target's path by up to 30 m (the ablation measures it)",
        "an AUV that can reach no predicted point in time has no encounter point (the"
        " constraint has no solution): P_h is the slowest of the encounter points that exist"
        " (hunting.late_base_point = 'interceptors'), and that AUV still gets a potential"
        " point; what it does then, and P_h when no AUV can intercept at all (the least-late"
        " point of each, agents/hunting/intercept.py), the paper does not say. The"
        " alternative, 'least-late' (the key's default; the project's 'slots' rule ignores it),"
        " lets the late AUV's least-late point place P_h: Table 4 encircled in 17 of 20"
        " seeds with it against 18 of 20, the other tables alike (swarm experiments"
        " --experiments ablation --runs 20, variant `paper, P_h least-late`)",
        "the polar matching re-orders the points clockwise (T_1, T_m, ..., T_2) to match"
        " the AUVs' clockwise order (agents/hunting/assignment.py): the printed T_i run"
        " counter-clockwise, and matched to a clockwise order literally they would send"
        " neighbouring AUVs to opposite sides of the ring",
        "the predicted points P_i are hunting.track_dt = 1 s apart; the paper spaces them"
        " by the AUV's motion cycle tau, and the project's motion (DWA) cycle is"
        " agent.plan_period_s = 0.5 s",
        "once the target reaches the ring's centre the ring moves with it"
        " (hunting.close_in_m, goal_lead_s); the paper does not say what the ring does then",
        "before the first plan an AUV tracks the target (agent.await_plan_s); the paper"
        " starts from a plan",
        "static obstacles are known from the chart, also behind walls:"
        " sensing.static_map = 'sonar' plans on each AUV's own sonar returns instead, as"
        " the paper's AUVs would, but is not in this preset (a run costs about 3.5 times the"
        " chart's wall time); Table 8 is reported both ways",
        "admissibility keeps the project's straight-stop check, not Algorithm 1's"
        " dist > breakDist alone",
        "the target's goal is the project's choice (the paper gives none; see the Table 6 study)",
        "timings the paper does not give (agent.neighbour_stale_s, agent.target_stale_s,"
        " failures[].speed_decay_per_s, the 2 s freshness of shared sonar contacts) keep"
        " the project's values",
        "a neighbour whose states stop stays a hull to avoid, drifting from its last state"
        " as the scenario's failures drift (agents/auv.py, _silent_neighbours), and a hull"
        " the sonar saw is remembered (agent.hull_memory_s): the paper's AUVs learn of a"
        " failure only by losing the leader and say nothing of the hull left behind",
    ),
)

PRESETS: dict[str, Preset] = {p.name: p for p in (PROJECT, PAPER)}


def preset_named(name: str) -> Preset:
    """The preset called `name`; KeyError naming the known ones otherwise."""
    try:
        return PRESETS[name]
    except KeyError:
        raise KeyError(f"unknown preset {name!r}; expected one of {', '.join(PRESETS)}") from None

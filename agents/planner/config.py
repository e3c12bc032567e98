"""Planner configuration: every tunable constant of paper sections 3 and 4.

One frozen dataclass, every field declared with `world.params.param`, so the
scenario loader can validate TOML overrides and list them with their help. Where
the paper gives no value the help string says the value is our choice.

The traditional DWA is not a second planner: it is this config with the five
improvements switched off (`traditional_dwa_config`).

The DWA's scoring terms are critics (`agents.planner.critics`): `critics` lists
which ones are summed, in which order, and each critic NAME takes its weight
from the key `w_NAME`.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

from agents.planner.critics import CRITIC_NAMES
from world.params import param

# PlannerConfig.sagrrt_trigger: today's default first, then the paper's reading.
SAGRRT_TRIGGERS = ("trap_or_stall_goal_hidden", "trap")
# PlannerConfig.clearance_term: the same order.
CLEARANCE_TERMS = ("closest_capped", "distance_to_collision")


@dataclass(frozen=True)
class PlannerConfig:
    """Switches, sampling, weights, radii and search bounds of the DWA planner."""

    # --- the improvements (each can be switched off for the baseline) -----------------
    improved_window: bool = param(
        True,
        help="3.2: velocity window spans what is reachable over the whole prediction "
        "period T (False: one control cycle, the traditional DWA)",
    )
    sampling_window: bool = param(
        True, help="3.3: obstacle sampling window (rays ahead) raising the trap flag F_a"
    )
    sagrrt: bool = param(True, help="3.4: SAGRRT guidance points out of static traps")
    dagrrt: bool = param(True, help="3.5: DAGRRT guidance points round dynamic obstacles")
    avoid_rule: bool = param(True, help="4.2: avoid-to-the-right rule term for other AUVs")

    # --- sampling and rollout ------------------------------------------------------------
    v_samples: int = param(20, min=2, max=200, help="speed samples across the window")
    w_samples: int = param(21, min=2, max=200, help="turn-rate samples across the window")
    horizon_s: float = param(
        3.0, min=0.2, max=30.0, unit="s", help="prediction period T of each rollout"
    )
    dt: float = param(0.1, min=0.01, max=1.0, unit="s", help="rollout step (world step)")
    control_period_s: float = param(
        0.5,
        min=0.01,
        max=10.0,
        unit="s",
        help="how often plan() is called; the one-cycle (traditional) window spans this",
    )

    # --- critics and their weights (scores are normalised across the admissible set) ---
    critics: tuple[str, ...] = param(
        CRITIC_NAMES,
        choices=CRITIC_NAMES,
        help="the DWA's trajectory critics, summed as weight x normalised score in this order; "
        f"any of {', '.join(CRITIC_NAMES)}; critic NAME's weight is the key w_NAME, and a "
        "critic left out scores nothing (its weight is then unused)",
    )
    w_heading: float = param(1.0, min=0.0, help="weight of the heading-to-goal critic 'heading'")
    w_clearance: float = param(
        0.6, min=0.0, help="weight of the static clearance critic 'clearance'"
    )
    w_dynamic: float = param(
        0.8, min=0.0, help="weight of the dynamic-obstacle clearance critic 'dynamic'"
    )
    w_neighbours: float = param(
        0.6, min=0.0, help="weight of the other-AUV clearance critic 'neighbours'"
    )
    w_speed: float = param(0.6, min=0.0, help="weight of the speed critic 'speed'")
    w_rule: float = param(
        1.0, min=0.0, help="weight of the avoid-to-the-right rule critic 'rule' (4.2)"
    )

    # --- body, margins and score caps (our choices; the paper gives none) -------------
    body_radius_m: float = param(
        1.0, min=0.0, unit="m", help="radius of the AUV's hull circle (our choice)"
    )
    static_margin_m: float = param(
        0.5,
        min=0.0,
        unit="m",
        help="extra static clearance beyond the body radius; covers the half cell of the "
        "grid's centre-to-centre distance field (our choice)",
    )
    dynamic_margin_m: float = param(
        0.5, min=0.0, unit="m", help="extra clearance to a dynamic obstacle's circle (our choice)"
    )
    neighbour_margin_m: float = param(
        2.0,
        min=0.0,
        unit="m",
        help="extra distance beyond R_d kept from other AUVs' predicted paths (and from"
        " failed hulls); absorbs prediction error: they turn, and their state is a message"
        " old (our choice: at 1.0 two AUVs turning towards each other, each predicting the"
        " other straight on, came inside R_d in 31 of the first 513 fuzzed scenarios)",
    )
    target_margin_m: float = param(
        3.0,
        min=0.0,
        unit="m",
        help="extra distance beyond dynamic_margin_m kept from the target's predicted path;"
        " absorbs the error of its constant-velocity estimate, which lags its turns and"
        " carries the fix's noise (our choice: with 0.0 the target ran into AUVs that could"
        " have moved away in 31 of the first 513 fuzzed scenarios, with 3.0 in 2 of those 31)",
    )
    neighbour_drift_m_s: float = param(
        2.0,
        min=0.0,
        unit="m/s",
        help="R_d grows by this per second of a neighbour report's age beyond"
        " neighbour_drift_grace_s: over an acoustic channel a report is seconds old and the"
        " neighbour has turned since (our choice: about v_max, how far a neighbour that"
        " turned can be off its dead-reckoned track; at 0.5 m/s side-by-side AUVs of a"
        " 10-AUV swarm on unet-1024 collided in 8 of 20 runs, at 2.0 in 2)",
    )
    neighbour_drift_grace_s: float = param(
        1.0,
        min=0.0,
        unit="s",
        help="a neighbour report younger than this keeps R_d as it is (the LAN's reports are"
        " never older)",
    )
    neighbour_drift_cap_m: float = param(
        16.0,
        min=0.0,
        unit="m",
        help="the most R_d grows by for a neighbour report's age (our choice)",
    )
    clearance_term: str = param(
        "closest_capped",
        choices=CLEARANCE_TERMS,
        help="the static clearance critic's term. 'closest_capped' (our choice): the closest "
        "approach to a static obstacle along the rollout beyond body radius + static margin, "
        "saturating at clearance_cap_m. 'distance_to_collision' (paper Algorithm 1, lines "
        "8-12): (dist - breakDist) / (d_max - breakDist), dist the distance driven along the "
        "trajectory (the rollout, then the arc of its end speed and turn rate) before it "
        "comes closer than body radius + static margin, breakDist = v_end^2 / (2 a_max), "
        "d_max = clearance_cap_m; admissibility is unchanged",
    )
    clearance_cap_m: float = param(
        15.0,
        min=0.1,
        unit="m",
        help="static clearance above this scores the same (our choice: at 8 m an AUV heading "
        "for a point behind a rock came too close to round it and could be pinned at its edge, "
        "turning on the spot; 15 m starts the detour earlier); with clearance_term "
        "'distance_to_collision' it is d_max, the free distance above which all score the same "
        "(the paper gives no value)",
    )
    dynamic_cap_m: float = param(
        15.0, min=0.1, unit="m", help="dynamic clearance above this scores the same (our choice)"
    )
    neighbour_cap_m: float = param(
        15.0, min=0.1, unit="m", help="clearance beyond R_d above this scores the same (our choice)"
    )
    goal_tolerance_m: float = param(
        2.0, min=0.1, unit="m", help="distance at which a final goal counts as reached"
    )
    mover_stop_check: str = param(
        "all",
        choices=("none", "obstacles", "all"),
        help="a sample is admissible only if the straight stop after its horizon also"
        " keeps clear of these movers on their constant-velocity tracks, as the static"
        " check asks of rock (at v_max an AUV needs longer than the horizon to stop);"
        " movers faster than v_max are left to the horizon and DAGRRT:"
        " 'obstacles' the dynamic obstacles, hulls and the target, 'all' other AUVs too"
        " (in the fuzzer's cases it ended more AUV-AUV contacts than 'obstacles' did),"
        " 'none' the horizon alone, as the paper's admissibility",
    )
    give_way: bool = param(
        True,
        help="an AUV holding (or closing on) its final point steps out of the way of a"
        " mover (dynamic obstacle, target, hull) whose track crosses the point"
        " (agents.planner.give_way; not in the paper, whose AUVs wait at their points)",
    )
    give_way_watch_s: float = param(
        10.0,
        min=0.0,
        unit="s",
        help="how far ahead a mover's constant-velocity track is watched for give_way",
    )
    give_way_range_m: float = param(
        20.0,
        min=0.0,
        unit="m",
        help="give_way applies while the AUV is within this of its final point",
    )
    give_way_margin_m: float = param(
        3.0,
        min=0.0,
        unit="m",
        help="how far beyond its keep-out from the mover's track an AUV steps aside",
    )

    # --- inter-AUV space division and rule (4.1, 4.2) ------------------------------------
    r_d_m: float = param(
        4.0, min=0.0, unit="m", help="R_d: collision radius between AUVs (our choice)"
    )
    r_a_m: float = param(
        20.0, min=0.0, unit="m", help="R_a: inside it the avoid-right rule applies (our choice)"
    )
    r_s_m: float = param(
        40.0, min=0.0, unit="m", help="R_s: beyond it another AUV is ignored (our choice)"
    )
    delta_theta_av: float = param(
        math.pi / 4,
        min=0.0,
        max=math.pi / 4,
        unit="rad",
        help="avoidance magnitude: bearing rotated clockwise by this",
    )
    rule_only_closing: bool = param(
        True,
        help="apply the rule only to AUVs whose distance is shrinking (our reading of "
        "'when there is a risk of collision')",
    )

    # --- obstacle sampling window (3.3) -------------------------------------------------
    theta_r: float = param(
        math.pi / 3,
        min=0.0,
        max=math.pi,
        unit="rad",
        help="half opening of the sampling window (our choice: sonar half-angle)",
    )
    rho_m: float = param(30.0, min=1.0, unit="m", help="length of the sampling rays (our choice)")
    n_rays: int = param(13, min=2, max=361, help="sampling rays across +-theta_r")

    # --- stall detection (our addition; the baseline's stagnation shows here) ------------
    stall_window_s: float = param(
        12.0, min=0.5, unit="s", help="window over which progress towards the goal is measured"
    )
    stall_progress_m: float = param(
        1.5, min=0.0, unit="m", help="less progress than this over the window = stalled"
    )
    stall_goal_jump_m: float = param(
        10.0, min=0.0, unit="m", help="a goal that jumps further restarts the stall window"
    )
    sagrrt_retry_s: float = param(
        5.0,
        min=0.0,
        unit="s",
        help="after a SAGRRT search found nothing, wait this long before searching again",
    )
    sagrrt_on_stall: bool = param(
        True,
        help="also ask SAGRRT for guidance when stalled, not only on F_a = 1 (our choice; "
        "used by sagrrt_trigger 'trap_or_stall_goal_hidden' only)",
    )
    sagrrt_trigger: str = param(
        "trap_or_stall_goal_hidden",
        choices=SAGRRT_TRIGGERS,
        help="when SAGRRT searches. 'trap_or_stall_goal_hidden' (our choice): on F_a = 1, or "
        "on a stall if sagrrt_on_stall, and only while the goal is out of sight (a straight "
        "line to it keeping rrt_margin_m of clearance is blocked; a gate the paper does not "
        "have); guidance is dropped as soon as the goal comes into sight. 'trap' (paper "
        "3.4): on F_a = 1 alone, whether the goal is in sight or not; guidance is followed "
        "until reached, lost from sight or the goal moves (sagrrt_on_stall is unused)",
    )

    # --- RRT searches (3.4, 3.5); bounds are iteration counts, never clocks ------------
    rrt_max_iterations: int = param(4000, min=1, help="sampled points per search at most")
    rrt_batch: int = param(
        16, min=1, max=256, help="points sampled and checked together per search step (vectorised)"
    )
    rrt_step_m: float = param(5.0, min=0.1, unit="m", help="RRT extension step (our choice)")
    rrt_goal_bias: float = param(
        0.1, min=0.0, max=1.0, help="probability of sampling the goal instead of a random point"
    )
    rrt_seed_offset: int = param(0, min=0, help="added to the planner seed for RRT streams")
    rrt_margin_m: float = param(
        2.5, min=0.0, unit="m", help="clearance kept by RRT edges and line-of-sight checks"
    )
    rrt_sample_margin_m: float = param(
        60.0,
        min=0.0,
        unit="m",
        help="SAGRRT samples in the box round AUV and goal grown by this (our choice)",
    )
    guide_reach_m: float = param(
        4.0, min=0.1, unit="m", help="a guidance point closer than this counts as reached"
    )
    guidance_goal_shift_m: float = param(
        25.0, min=0.0, unit="m", help="drop static guidance when the goal moved this far"
    )

    # --- DAGRRT (3.5) -------------------------------------------------------------------
    d_p_m: float = param(2.0, unit="m", help="d_p: distance threshold adjustment in d_s")
    maneuver_angles: tuple[float, ...] = param(
        (math.pi, math.pi / 2),
        unit="rad",
        help="turns summed in t_omega; the printed formula is a pi turn plus a pi/2 turn",
    )
    d_s_max_m: float = param(60.0, min=0.0, unit="m", help="cap on d_s (our choice)")
    dagrrt_ahead_s: float = param(
        15.0,
        min=0.0,
        unit="s",
        help="the forward (danger) space reaches this long along the obstacle's velocity",
    )
    dagrrt_risk_band_m: float = param(
        15.0, min=0.0, unit="m", help="risk region = danger region grown by this (our choice)"
    )
    dagrrt_trigger_band_m: float = param(
        3.0, min=0.0, unit="m", help="DAGRRT starts within this of the danger boundary"
    )
    dagrrt_min_speed: float = param(
        0.1, min=0.0, unit="m/s", help="slower obstacles count as static for DAGRRT"
    )
    dagrrt_speed_factor: float = param(
        0.9, min=0.05, max=1.0, help="nodes are timed at this fraction of v_max (our choice)"
    )
    dagrrt_check_m: float = param(
        40.0,
        min=0.0,
        unit="m",
        help="an acceptable node's onward line to the goal is checked this far (our choice)",
    )
    dagrrt_max_iterations: int = param(
        1500, min=1, help="sampled points per DAGRRT search at most (its region is local)"
    )
    dagrrt_replan_s: float = param(
        3.0, min=0.0, unit="s", help="at most one DAGRRT search per obstacle this often"
    )

    def __post_init__(self) -> None:
        if self.clearance_term not in CLEARANCE_TERMS:
            raise ValueError(
                f"clearance_term: expected one of {', '.join(CLEARANCE_TERMS)}, "
                f"got {self.clearance_term!r}"
            )
        if self.sagrrt_trigger not in SAGRRT_TRIGGERS:
            raise ValueError(
                f"sagrrt_trigger: expected one of {', '.join(SAGRRT_TRIGGERS)}, "
                f"got {self.sagrrt_trigger!r}"
            )
        if not isinstance(self.critics, tuple):
            raise ValueError(f"critics: expected a tuple of critic names, got {self.critics!r}")
        if not self.critics:
            raise ValueError(f"critics: name at least one of {', '.join(CRITIC_NAMES)}")
        for name in self.critics:
            if name not in CRITIC_NAMES:
                raise ValueError(
                    f"critics: unknown critic {name!r}; choose from {', '.join(CRITIC_NAMES)}"
                )
            if self.critics.count(name) > 1:
                raise ValueError(f"critics: {name!r} is listed more than once")


def traditional_dwa_config(base: PlannerConfig) -> PlannerConfig:
    """The baseline DWA: same planner, one-cycle window, no window/RRT/rule improvements,
    and none of the project's checks against movers (the stop after the horizon, giving
    way at a held point): the traditional DWA the paper compares with."""
    return dataclasses.replace(
        base,
        improved_window=False,
        sampling_window=False,
        sagrrt=False,
        dagrrt=False,
        avoid_rule=False,
        mover_stop_check="none",
        give_way=False,
    )

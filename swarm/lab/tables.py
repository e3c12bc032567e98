"""What the experiments compare: the paper's tables, its reported results, the sweeps beyond it.

Paper table -> scenario and compared methods follow NOTES.md "Reported results";
every run perturbs the initial states by `PERTURB` so seeds differ in more
than noise.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

PERTURB: dict[str, Any] = {"perturb": {"initial_position_m": 3.0, "initial_heading_rad": 0.05}}

# Paper table -> (scenario, compared methods, baseline first); NOTES.md "Reported results".
PAPER_TABLES: dict[str, tuple[str, tuple[str, ...]]] = {
    "Table 2": ("table1", ("tracking", "tracking-pursuit", "proposed")),
    "Table 4": ("table3", ("tracking", "tracking-pursuit", "proposed")),
    "Table 6": ("table5", ("no-consensus", "proposed")),
    # Not in the paper: Table 5 with a 2 kn target (configs/table5_2kn.toml says why).
    "Table 6, 2 kn target": ("table5_2kn", ("no-consensus", "proposed")),
    "Table 8": ("table7", ("dwa-tracking", "proposed")),
    # Table 7's obstacle speed cells read "11 11": 11 kn (table7) or, with a dropped
    # decimal point, 1.1 kn (configs/table7_1.1kn.toml); NOTES.md asks for both.
    "Table 8, obstacle at 1.1 kn": ("table7_1.1kn", ("dwa-tracking", "proposed")),
}
# What a reader of the report should know about a table that the numbers do not say.
_TRACKING_NOTE = (
    "Two tracking baselines: `tracking` closes to a standoff and holds station there, "
    "stronger than the paper's; `tracking-pursuit` pursues the target's current position "
    "and keeps pursuing, as the paper's Figures 12a/13a show its tracking hunting. The "
    "paper's tracking numbers are given beside both."
)
TABLE_NOTES: dict[str, str] = {
    "Table 8": (
        "The dynamic obstacle moves at 11 kn (5.659 m/s), the literal reading of Table 7's"
        " speed cells '11 11' (../shared/paper/NOTES.md); 'Table 8, obstacle at 1.1 kn' runs"
        " the other reading (configs/table7_1.1kn.toml)."
    ),
    "Table 2": _TRACKING_NOTE,
    "Table 4": _TRACKING_NOTE,
    "Table 6": (
        "In our reading of Table 5 (target as fast as the AUVs, its goal 235 m along its bow) "
        "only AUVs 2, 3 and 4 can reach any ring before the target reaches its goal: AUV5 "
        "starts behind it at equal speed and AUV1 too far away. Failing the leader and one "
        "more AUV leaves a reachable ring in about 1 draw of 10, so neither method can show "
        "what the paper's Table 6 is about. The goal is not what decides it: the table6-goal "
        "experiment (`--experiments table6-goal`) moves it from 200 m to the map edge (280 m) "
        "and neither method encircles in any of 20 seeds at any distance. 'Table 6, 2 kn "
        "target' runs the same scenario with a 2 kn target, where every AUV can reach a ring "
        "(configs/table5_2kn.toml). The table6-draw experiment (`--experiments table6-draw`) "
        "reports Table 6 by which AUV fails with the leader."
    ),
}
# The paper's single runs: (success, travel distance of all AUVs in m, turning cost in rad).
PAPER_RESULTS: dict[tuple[str, str], tuple[bool, float, float]] = {
    ("table1", "tracking"): (True, 1692.3, 126.7),
    ("table1", "tracking-pursuit"): (True, 1692.3, 126.7),
    ("table1", "proposed"): (True, 1123.8, 36.1),
    ("table3", "tracking"): (False, 2088.5, 63.9),
    ("table3", "tracking-pursuit"): (False, 2088.5, 63.9),
    ("table3", "proposed"): (True, 976.6, 44.7),
    ("table5", "no-consensus"): (False, 707.6, 20.5),
    ("table5", "proposed"): (True, 796.6, 22.8),
    ("table7", "dwa-tracking"): (False, 1835.9, 178.9),
    ("table7", "proposed"): (True, 1346.2, 44.3),
    # the same single runs, beside the other reading of the obstacle's speed
    ("table7_1.1kn", "dwa-tracking"): (False, 1835.9, 178.9),
    ("table7_1.1kn", "proposed"): (True, 1346.2, 44.3),
}

EXPERIMENTS = (
    "paper",
    "loss",
    "latency",
    "scale",
    "assignment",
    "ablation",
    "sensed-map",
    "table6-goal",
    "table6-draw",
    "targets",
    "acoustic",
    "acoustic-scale",
)
# What `swarm experiments` runs when --experiments is not given: the acoustic sweeps
# (21 channels x 4 scenarios per seed; swarms of up to 50 AUVs) only when asked for.
DEFAULT_EXPERIMENTS = tuple(e for e in EXPERIMENTS if not e.startswith("acoustic"))


@dataclass(frozen=True)
class Grid:
    """The swept values of the experiments beyond the paper."""

    loss: tuple[float, ...] = (0.0, 0.1, 0.2, 0.3, 0.5)
    latency_s: tuple[float, ...] = (0.0, 0.25, 0.5, 1.0)
    auvs: tuple[int, ...] = (3, 4, 5, 6, 8, 10, 12)
    assignment_scenarios: tuple[str, ...] = ("table1", "table3")
    # table6-goal (swarm.lab.goal_study): the target's goal this far along its bow;
    # 235 m is configs/table5.toml's choice, the map edge is 284.5 m away.
    goal_distances_m: tuple[float, ...] = (200.0, 220.0, 235.0, 250.0, 265.0, 280.0)
    # acoustic (swarm.lab.acoustic_study): the channels, as (modem, MAC, protocol);
    # None = every modem profile under every MAC with today's messages (the baseline)
    # and with the frame protocol under TDMA and ALOHA, beside the ideal links.
    acoustic_channels: tuple[tuple[str, str, str], ...] | None = None
    # acoustic-scale (swarm.lab.acoustic_scale): (AUVs, most seeds; None = --runs)
    acoustic_scale: tuple[tuple[int, int | None], ...] = ((10, None), (50, 3))


FULL_GRID = Grid()
QUICK_GRID = Grid(
    loss=(0.0, 0.3),
    latency_s=(0.0, 1.0),
    auvs=(3, 8),
    goal_distances_m=(200.0, 280.0),
    acoustic_channels=(
        ("ideal", "none", "messages"),
        ("unet-1024", "tdma", "messages"),
        ("unet-1024", "tdma", "frames"),
        ("nano-640", "tdma", "frames"),
        ("fsk-80", "tdma", "frames"),
    ),
    acoustic_scale=((10, None), (50, 2)),
)

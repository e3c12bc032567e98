"""Golden results: what each paper scenario and a chaos run give today, checked in.

A refactoring must leave every result exactly as it was; `tests/test_golden.py`
compares each case field by field against `tests/golden/NAME.json` (wall time
aside). A change that is meant to alter results says so in its commit and
rewrites the files:

    python -m tests.golden            # rewrite every golden file
    python -m tests.golden table1     # only the cases whose name contains 'table1'
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any

REPO = Path(__file__).resolve().parents[1]
GOLDEN_DIR = Path(__file__).resolve().parent / "golden"
SIM_UNTIL_S = 90.0  # simulated seconds per scenario run: table 5's failures are at 20 and 25 s
SIM_SEED = 3
CHAOS_SCHEDULES = 300
CHAOS_SEED = 11
# Scenario -> the methods the paper compares on it (swarm.lab.tables.PAPER_TABLES).
SIM_CASES: dict[str, tuple[str, ...]] = {
    "table1": ("tracking", "tracking-pursuit", "proposed"),
    "table3": ("tracking", "tracking-pursuit", "proposed"),
    "table5": ("no-consensus", "proposed"),
    "table5_2kn": ("no-consensus", "proposed"),
    "table7": ("dwa-tracking", "proposed"),
}
# Fields that measure the machine, or how many processes shared the run, not the run.
UNTIMED = ("wall_time_s", "schedules_per_s", "workers")


def sim_cases() -> dict[str, tuple[str, str]]:
    """Case name -> (scenario, method)."""
    return {f"sim_{s}_{m}": (s, m) for s, methods in SIM_CASES.items() for m in methods}


def case_names() -> list[str]:
    return [*sim_cases(), "chaos"]


def compute(name: str) -> dict[str, Any]:
    """The result of one case as plain JSON data, without the machine-dependent fields."""
    if name == "chaos":
        from swarm.lab.chaos import run_chaos

        out = run_chaos(CHAOS_SCHEDULES, seed=CHAOS_SEED)
    else:
        from swarm.mission.scenario import load_scenario
        from swarm.sim.runner import InProcessRun

        scenario, method = sim_cases()[name]
        loaded = load_scenario(REPO / "configs" / f"{scenario}.toml")
        run = InProcessRun(loaded, method, SIM_SEED, SIM_UNTIL_S)
        out = run.run().to_json()
        out["final_state"] = final_state(run.world)
    out = json.loads(json.dumps(out))  # tuples -> lists, as read back from a file
    for key in UNTIMED:
        out.pop(key, None)
    return out


def final_state(world: Any) -> dict[str, Any]:
    """Every vehicle's pose and speed at the end, unrounded: the result's scores are
    rounded, these floats are not, so any change to the dynamics shows."""
    auvs = {
        str(aid): [float(world.x[i]), float(world.y[i]), float(world.phi[i]), float(world.v[i])]
        for aid, i in world.index.items()
    }
    target = [float(world.tx), float(world.ty), float(world.tphi), float(world.tv)]
    return {"tick": int(world.tick), "auvs": auvs, "target": target}


def path_of(name: str) -> Path:
    return GOLDEN_DIR / f"{name}.json"


def differences(expected: Any, got: Any, where: str = "") -> list[str]:
    """Every leaf that differs, as 'path: expected -> got' (exact, floats included)."""
    if isinstance(expected, dict) and isinstance(got, dict):
        out = []
        for k in sorted(set(expected) | set(got)):
            here = f"{where}.{k}" if where else str(k)
            if k not in got:
                out.append(f"{here}: missing")
            elif k not in expected:
                out.append(f"{here}: new field {got[k]!r}")
            else:
                out.extend(differences(expected[k], got[k], here))
        return out
    if isinstance(expected, list) and isinstance(got, list) and len(expected) == len(got):
        out = []
        for i, (e, g) in enumerate(zip(expected, got, strict=True)):
            out.extend(differences(e, g, f"{where}[{i}]"))
        return out
    return [] if expected == got else [f"{where}: {expected!r} -> {got!r}"]


def main(argv: list[str]) -> int:
    GOLDEN_DIR.mkdir(exist_ok=True)
    names = [n for n in case_names() if not argv or any(a in n for a in argv)]
    for name in names:
        data = compute(name)
        path_of(name).write_text(json.dumps(data, indent=1, sort_keys=True) + "\n")
        print(f"wrote {path_of(name).relative_to(REPO)}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))

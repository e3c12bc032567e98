"""campaign.json: what a campaign was asked to run, written before its first run.

`swarm experiments --resume DIR` reads it to plan the same jobs again and run
only those missing from DIR/runs.jsonl. The file holds the arguments that
decide the plan and the planned job list itself: a resume whose arguments
differ, or whose code plans other jobs from the same arguments, is refused
rather than mixed into runs of another campaign.
"""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from swarm.lab.atomic import atomic_write
from swarm.lab.jobs import Job

CAMPAIGN_FILE = "campaign.json"
FORMAT = 1


class CampaignFileError(ValueError):
    """DIR has no usable campaign, or not the one asked for; the message is one line."""


@dataclass(frozen=True)
class CampaignSpec:
    """The arguments that decide a campaign's jobs (not how many workers run them)."""

    runs: int
    scenarios: tuple[str, ...] | None  # None: every scenario
    experiments: tuple[str, ...]
    quick: bool
    until_s: float | None
    preset: str = "project"  # the scenario preset of every run but the ablation's

    @classmethod
    def of(
        cls,
        runs: int,
        scenarios: list[str] | tuple[str, ...] | None,
        experiments: list[str] | tuple[str, ...],
        quick: bool,
        until_s: float | None,
        preset: str = "project",
    ) -> CampaignSpec:
        """Normalised, so that the same campaign asked in another order compares equal."""
        scen = tuple(sorted(set(scenarios))) if scenarios else None
        until = None if until_s is None else float(until_s)
        exps = tuple(sorted(set(experiments)))
        return cls(int(runs), scen, exps, bool(quick), until, str(preset))


# The spec's fields as `swarm experiments` spells them, for one-line refusals.
OPTION_OF = {
    "runs": "--runs",
    "scenarios": "--scenarios",
    "experiments": "--experiments",
    "quick": "--quick",
    "until_s": "--until",
    "preset": "--preset",
}


def write_campaign(out_dir: Path, spec: CampaignSpec, jobs: list[Job]) -> Path:
    doc = {
        "format": FORMAT,
        "spec": dataclasses.asdict(spec),
        "jobs": [dataclasses.asdict(j) for j in jobs],
    }
    return atomic_write(out_dir / CAMPAIGN_FILE, json.dumps(doc, indent=1) + "\n")


def read_campaign(out_dir: Path) -> tuple[CampaignSpec, list[Job]]:
    path = out_dir / CAMPAIGN_FILE
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise CampaignFileError(f"{out_dir} has no campaign ({CAMPAIGN_FILE} not found)") from None
    except ValueError as e:
        raise CampaignFileError(f"{path} is not JSON: {e}") from None
    try:
        if doc["format"] != FORMAT:
            raise CampaignFileError(f"{path}: format {doc['format']}, this swarm reads {FORMAT}")
        s: dict[str, Any] = doc["spec"]
        spec = CampaignSpec.of(
            s["runs"],
            s["scenarios"],
            s["experiments"],
            s["quick"],
            s["until_s"],
            s.get("preset", "project"),  # campaigns written before presets
        )
        jobs = [Job(**j) for j in doc["jobs"]]
    except (KeyError, TypeError) as e:
        raise CampaignFileError(f"{path} is not a campaign description ({e!r})") from None
    return spec, jobs


def check_matches(out_dir: Path, stored: CampaignSpec, asked: CampaignSpec) -> None:
    """Refuse a resume asked with other arguments than the campaign in `out_dir` was."""
    for f in dataclasses.fields(CampaignSpec):
        want, got = getattr(stored, f.name), getattr(asked, f.name)
        if got != want:
            raise CampaignFileError(
                f"--resume {out_dir}: its campaign has {OPTION_OF[f.name]} {_shown(want)}, "
                f"not {_shown(got)}"
            )


def _shown(value: Any) -> str:
    if value is None:
        return "(default)"
    if isinstance(value, bool):
        return "on" if value else "off"
    if isinstance(value, tuple):
        return " ".join(value)
    return str(value)

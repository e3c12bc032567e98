"""A campaign on a Dask LocalCluster gives exactly the process pool's runs.jsonl."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

pytest.importorskip(
    "dask.distributed", reason="Dask is optional: pip install -e '.[cluster]' (CI installs it)"
)

from swarm.lab.campaign import run_campaign  # noqa: E402
from swarm.lab.campaign_file import CampaignSpec  # noqa: E402

SPEC = CampaignSpec.of(2, ["table1"], ["paper"], True, 20.0)


def lines(out: Path) -> list[dict]:
    """runs.jsonl's lines in a fixed order, without the one field that is a timing."""
    got = []
    for text in (out / "runs.jsonl").read_text().splitlines():
        rec = json.loads(text)
        rec.pop("wall_time_s", None)
        got.append(rec)
    return sorted(got, key=lambda r: json.dumps(r, sort_keys=True))


@pytest.mark.slow  # starts a LocalCluster of two worker processes
def test_local_cluster_gives_the_process_pools_runs(tmp_path: Path) -> None:
    pool = run_campaign(tmp_path / "pool", SPEC, workers=2, progress=False)
    dask = run_campaign(tmp_path / "dask", SPEC, workers=2, progress=False, scheduler="local")
    assert len(lines(tmp_path / "pool")) == len(pool.entries) == len(dask.entries) > 0
    assert lines(tmp_path / "dask") == lines(tmp_path / "pool")
    assert (tmp_path / "dask" / "report.md").is_file()

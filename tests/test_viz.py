"""Rerun recordings from `swarm sim --rrd` and the live recorder, read back with rerun's reader."""

from __future__ import annotations

import json
import sys
from collections import defaultdict
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from rerun.chunk import RrdReader

from swarm.cli import main
from swarm.mission.scenario import load_scenario
from swarm.sim.runner import InProcessRun
from swarm.viz.rerun_view import ROCK, LiveRecorder, SimRecorder, ViewerUnavailable
from swarm.viz.scene import Trails

CONFIGS = Path(__file__).resolve().parents[1] / "configs"


def read_rrd(path: Path) -> tuple[set[str], dict[str, list[tuple[float, Any]]], int]:
    """Entity paths, time-stamped rows of scalar/text columns, and blueprint count.

    `RrdReader.store()` needs the file's footer, so it also proves the file was
    finished properly.
    """
    reader = RrdReader(path)
    assert len(reader.recordings()) == 1
    paths: set[str] = set()
    rows: dict[str, list[tuple[float, Any]]] = defaultdict(list)
    for chunk in reader.store().stream():
        paths.add(chunk.entity_path)
        if chunk.is_static:
            continue
        batch = chunk.to_record_batch()
        names = batch.schema.names
        if "sim_time" not in names:
            continue
        t_ns = batch.column("sim_time").cast("int64").to_pylist()
        for col in ("Scalars:scalars", "TextLog:text", "Points2D:labels"):
            if col in names:
                for t, v in zip(t_ns, batch.column(col).to_pylist(), strict=True):
                    rows[f"{chunk.entity_path}:{col}"].append((t * 1e-9, v))
    for v in rows.values():
        v.sort(key=lambda tv: tv[0])
    return paths, rows, len(reader.blueprints())


EXPECTED = {
    "/world",
    "/world/map",
    "/world/goal",
    "/world/auvs",
    "/world/auvs/heading",
    "/world/target",
    "/world/target/ring",
    "/world/trails/0000",
    "/world/task/track",
    "/world/task/base_point",
    "/world/task/points",
    "/world/task/assignment",
    "/world/encirclement",
    "/world/plans/chosen",
    "/consensus/leader",
    "/consensus/term",
    "/metrics/encirclement_error_m",
    "/metrics/live_auvs",
    "/log",
}


def test_sim_rrd_loads_back_with_expected_entities(tmp_path: Path, capsys) -> None:
    rrd = tmp_path / "run.rrd"
    argv = ["sim", str(CONFIGS / "table1.toml"), "--rrd", str(rrd), "--until", "20", "--json"]
    assert main(argv) == 0
    result = json.loads(capsys.readouterr().out)
    paths, rows, n_blueprints = read_rrd(rrd)
    assert paths >= EXPECTED, EXPECTED - paths
    assert n_blueprints == 1
    # Decimated: every 0.5 s of sim time from t = 0 to the end (20 s), not every 0.1-s tick.
    labels = rows["/world/auvs:Points2D:labels"]
    times = [t for t, _ in labels]
    assert times[0] == pytest.approx(0.0) and times[-1] == pytest.approx(20.0)
    assert 35 <= len(times) <= 45
    assert all(lab[0].startswith("AUV1") for _, lab in labels)
    # The recorded leader is the run's leader, and the log has its election.
    leader = result["leaders"][-1]
    assert rows["/consensus/leader:Scalars:scalars"][-1][1] == [float(leader["leader"])]
    assert rows["/consensus/term:Scalars:scalars"][-1][1] == [float(leader["term"])]
    texts = [txt[0] for _, txt in rows["/log:TextLog:text"]]
    assert f"AUV{leader['leader']} leads (term {leader['term']})" in texts
    assert any(txt.startswith("mission ended") for txt in texts)
    assert rows["/metrics/live_auvs:Scalars:scalars"][-1][1] == [5.0]


def test_map_image_rows_follow_the_chart_under_a_y_flip(tmp_path: Path) -> None:
    """North up: the image keeps row 0 = south (as the chart) and world/ flips y for the view."""
    run = InProcessRun(load_scenario(CONFIGS / "table7.toml"), until_s=0.5)
    rrd = tmp_path / "map.rrd"
    rec = SimRecorder.to_file(rrd, run)
    rec.close()
    statics = {}
    for chunk in RrdReader(rrd).store().stream():
        if chunk.is_static:
            batch = chunk.to_record_batch()
            for name in batch.schema.names:
                statics[f"{chunk.entity_path}:{name}"] = batch.column(name).to_pylist()[0]
    assert statics["/world:Transform3D:scale"] == [[1.0, -1.0, 1.0]]
    fmt = statics["/world/map:Image:format"][0]
    occ = run.world.chart.occupied
    assert (fmt["height"], fmt["width"]) == occ.shape
    img = np.array(statics["/world/map:Image:buffer"][0], np.uint8).reshape(*occ.shape, 3)
    rock = np.all(img == np.array(ROCK, np.uint8), axis=2)
    np.testing.assert_array_equal(rock, occ)
    assert not np.array_equal(occ, occ[::-1])  # the check would miss a flip on a symmetric map


def test_live_recorder_save_derives_leader_and_failures(tmp_path: Path) -> None:
    """No InProcessRun truth: leader, failure and re-election come from what the world heard."""
    loaded = load_scenario(CONFIGS / "table5.toml")  # the leader fails at 20 s
    run = InProcessRun(loaded, until_s=24.0, publish_plans=True)
    rrd = tmp_path / "live.rrd"
    rec = LiveRecorder.start(f"save:{rrd}", run.world, run.world_host, loaded.name)
    while run.step():
        rec.log_tick()
    rec.log_tick()
    rec.close()
    failed = [e.data["auv"] for e in run.events if e.kind == "failure" and "auv" in e.data]
    assert failed, "table5 should fail its leader at 20 s"
    final = run.leader()
    assert final is not None and final[0] != failed[0]

    paths, rows, _ = read_rrd(rrd)
    assert paths >= EXPECTED
    texts = [txt[0] for _, txt in rows["/log:TextLog:text"]]
    assert f"AUV{failed[0]} failed" in texts
    assert f"AUV{final[0]} leads (term {final[1]})" in texts
    lead_t = [t for t, txt in rows["/log:TextLog:text"] if txt[0].startswith(f"AUV{final[0]} le")]
    assert lead_t[0] > 20.0
    assert rows["/consensus/leader:Scalars:scalars"][-1][1] == [float(final[0])]
    labels = rows["/world/auvs:Points2D:labels"][-1][1]
    assert f"AUV{failed[0]} (failed)" in labels


def test_trails_are_windowed_and_continuous() -> None:
    """Each logged trail covers one window (bounded size) and starts where the last one ended."""
    tr = Trails(step_s=1.0, window_s=10.0)
    ends: dict[int, np.ndarray] = {}
    starts: dict[int, np.ndarray] = {}
    for i in range(0, 400):
        t = i * 0.1
        xy = np.array([[t, 2.0 * t], [-t, 0.0]])
        tr.add(t, xy)
        k, strips = tr.window(t, xy)
        assert len(strips) == 2
        assert len(strips[0]) <= 10 / 1.0 + 3
        np.testing.assert_allclose(strips[0][-1], xy[0])
        starts.setdefault(k, strips[0][0])
        ends[k] = strips[0][-1]
    for k in range(1, 4):
        # the new window's first point is a sample from before its start, never after
        # the previous window's last point: no gap between windows
        assert starts[k][0] <= ends[k - 1][0] + 1e-9
        assert starts[k][0] < 10.0 * k


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="display check is Linux-only")
def test_spawn_without_display_is_one_clear_line(monkeypatch) -> None:
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    run = InProcessRun(load_scenario(CONFIGS / "table1.toml"), until_s=1.0)
    with pytest.raises(ViewerUnavailable) as err:
        LiveRecorder.start("spawn", run.world, run.world_host, "table1")
    assert "\n" not in str(err.value) and "display" in str(err.value)
    with pytest.raises(ValueError):
        LiveRecorder.start("bogus", run.world, run.world_host, "table1")


def test_acoustic_rrd_shows_wavefronts_links_and_queues(tmp_path: Path, capsys) -> None:
    rrd = tmp_path / "acoustic.rrd"
    argv = ["sim", str(CONFIGS / "table1.toml"), "--rrd", str(rrd), "--until", "30"]
    argv += ["--set", "comms.modem=unet-1024", "--set", "comms.mac=tdma"]
    assert main(argv) == 0
    capsys.readouterr()
    paths, rows, _ = read_rrd(rrd)
    waves = {p for p in paths if p.startswith("/world/acoustic/waves/")}
    # Every AUV sent, and the surface node (id 254) with the target fix in its own slot.
    assert waves == {f"/world/acoustic/waves/{i}" for i in (*range(1, 6), 254)}
    assert any(p.startswith("/world/acoustic/links/") for p in paths)
    queues = {p for p in rows if p.startswith("/comms/queue/")}
    assert len(queues) == 6 and "/comms/utilisation:Scalars:scalars" in rows
    share = [v[0] for _, v in rows["/comms/utilisation:Scalars:scalars"]]
    assert all(0.0 <= s <= 1.0 for s in share) and max(share) > 0.0


def test_acoustic_wavefront_grows_at_the_speed_of_sound(tmp_path: Path) -> None:
    """The rings of one transmission (AUV2's, the first to send under TDMA here): their
    radius grows with the time since the frame left at the speed of sound."""
    rrd = tmp_path / "wave.rrd"
    over = {"comms": {"modem": "unet-1024", "mac": "tdma"}}
    run = InProcessRun(load_scenario(CONFIGS / "table1.toml", over), until_s=3.0)
    rec = SimRecorder.to_file(rrd, run)
    while run.step():
        rec.log_tick()
    rec.close()
    sizes: list[tuple[float, float]] = []
    for chunk in RrdReader(rrd).store().stream():
        if chunk.entity_path != "/world/acoustic/waves/2" or chunk.is_static:
            continue
        batch = chunk.to_record_batch()
        if "Ellipses2D:half_sizes" not in batch.schema.names:
            continue
        t_ns = batch.column("sim_time").cast("int64").to_pylist()
        for t, hs in zip(t_ns, batch.column("Ellipses2D:half_sizes").to_pylist(), strict=True):
            if hs:
                sizes.append((t * 1e-9, hs[0][0]))
    sizes.sort()
    assert len(sizes) >= 8
    (t1, r1), (t2, r2) = sizes[0], sizes[1]
    assert (r2 - r1) / (t2 - t1) == pytest.approx(1500.0, rel=1e-6)

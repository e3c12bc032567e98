"""Scenario files: the shipped ones load; every kind of bad file gives one clear line and exit 2."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from swarm.cli import main
from swarm.mission.config import ConfigError
from swarm.mission.scenario import load_scenario

CONFIGS = Path(__file__).resolve().parent.parent / "configs"
SCENARIOS = ["table1", "table3", "table5", "table5_2kn", "table7"]


@pytest.mark.parametrize("name", SCENARIOS)
def test_shipped_scenarios_load(name):
    loaded = load_scenario(CONFIGS / f"{name}.toml")
    assert loaded.name == name
    assert len(loaded.config.auvs) == 5
    assert loaded.chart.resolution <= 1.0
    assert loaded.chart.width == 500 and loaded.chart.height == 500


def test_table5_schedules_two_failures_and_table7_has_a_dynamic_obstacle():
    t5 = load_scenario(CONFIGS / "table5.toml").config
    assert [f.who for f in t5.failures] == ["leader", "random"]
    t7 = load_scenario(CONFIGS / "table7.toml").config
    assert len(t7.obstacles) == 1


def write_variant(tmp_path: Path, old: str, new: str, base: str = "table1") -> Path:
    shutil.copytree(CONFIGS / "maps", tmp_path / "maps")
    text = (CONFIGS / f"{base}.toml").read_text()
    assert old in text, old
    p = tmp_path / "bad.toml"
    p.write_text(text.replace(old, new, 1))
    return p


BAD = [
    # (replace this, with this, key named in the message, words of the expectation)
    ("dt_s = 0.1", "dt_s = 0.1\nspeedup = 3", "world.speedup", "unknown key"),
    ("dt_s = 0.1", 'dt_s = "fast"', "world.dt_s", "expected a number"),
    ("dt_s = 0.1", "dt_s = 5.0", "world.dt_s", "between 0.01 and 1"),
    ("v_max = 2.0", "v_max = true", "vehicle.v_max", "expected a number"),
    ('map = "maps/scattered.txt"', 'map = "maps/nope.txt"', "world.map", "map file not found"),
    ('method = "proposed"', 'method = "magic"', "method", "expected one of"),
    ("goal = [150.0, 166.0]", "goal = [150.0]", "target.goal", "list of 2"),
    ("x = 50.0\ny = 250.0", "x = 50.0\ny = 2500.0", "auvs[0]", "outside"),
    ("id = 2", "id = 1", "auvs", "unique"),
    ("heading = -0.1", "heading = -0.1\ncolour = 3", "auvs[0].colour", "unknown key"),
]


@pytest.mark.parametrize("old, new, key, words", BAD)
def test_bad_file_names_file_key_and_expectation(tmp_path, old, new, key, words):
    p = write_variant(tmp_path, old, new)
    with pytest.raises(ConfigError) as e:
        load_scenario(p)
    msg = str(e.value)
    assert str(p) in msg and f"'{key}'" in msg and words in msg, msg
    assert "\n" not in msg


def test_bad_failure_spec_and_fault_table(tmp_path):
    p = write_variant(
        tmp_path, 'at_s = 25.0\nwho = "random"', 'at_s = 25.0\nwho = "somebody"', base="table5"
    )
    with pytest.raises(ConfigError, match="failures"):
        load_scenario(p)
    p2 = write_variant(
        tmp_path / "b", "[[auvs]]", '[[faults]]\nat_s = 1.0\naction = "explode"\n\n[[auvs]]'
    )
    with pytest.raises(ConfigError, match="faults"):
        load_scenario(p2)


def test_not_toml_and_missing_file(tmp_path):
    p = tmp_path / "x.toml"
    p.write_text("this is = = not toml")
    with pytest.raises(ConfigError, match="not valid TOML"):
        load_scenario(p)
    with pytest.raises(ConfigError, match="file not found"):
        load_scenario(tmp_path / "missing.toml")


def test_cli_prints_one_line_and_exits_2(tmp_path, capsys):
    p = write_variant(tmp_path, "dt_s = 0.1", 'dt_s = "fast"')
    assert main(["sim", str(p)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "world.dt_s" in err and "Traceback" not in err


def test_a_config_error_survives_the_trip_back_from_a_worker_process():
    # A pool's worker returns its exception by pickle: without __reduce__ the
    # unpickling calls ConfigError(message) and the whole pool breaks.
    import pickle

    err = ConfigError("run.toml", "planner.r_d_m", "a number")
    back = pickle.loads(pickle.dumps(err))
    assert isinstance(back, ConfigError)
    assert (back.file, back.key, back.expected) == (err.file, err.key, err.expected)
    assert str(back) == str(err)

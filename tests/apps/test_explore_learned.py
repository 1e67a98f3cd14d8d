"""``activeslam explore --agent NETWORK``: a trained network explores any world, greedily on
the depth camera of its training config, and writes a baseline's outputs."""

import json

import numpy as np
import pytest

from activeslam.cli import main
from activeslam.results import ExplorationResult, read_result
from activeslam.world import OccupancyMap, read_map, write_map

FILES = ("metrics.json", "traj_gt.tum", "traj_slam.tum", "traj_odom.tum", "map.yaml",
         "map.pgm", "d_opt.txt", "explore.png")  # fmt: skip


def _explore(out, world, steps, agent="builtin:det") -> ExplorationResult:
    argv = ["explore", "--agent", agent, "--world", str(world), "--steps", str(steps)]
    assert main([*argv, "--out", str(out)]) == 0
    for name in FILES:
        assert (out / name).is_file(), name
    result = read_result(out / "metrics.json", ExplorationResult)
    assert result.agent == agent and result.world == str(world)
    assert result.steps == steps and not result.exploration_complete
    assert 0.0 < result.coverage <= 1.0 and 0.0 < result.map_accuracy <= 1.0
    assert 0.0 <= result.ate_slam < 0.5 and result.keyframes >= 1
    gt = np.loadtxt(out / "traj_gt.tum")
    assert gt.shape == (steps + 1, 8)
    assert (read_map(out / "map.yaml").data == 0).any()
    return result


def test_builtin_network_explores_a_procedural_world(tmp_path):
    result = _explore(tmp_path / "out", "procedural:3", 60)
    assert result.distance > 0.0
    assert json.loads((tmp_path / "out" / "metrics.json").read_text())["agent"] == "builtin:det"


@pytest.mark.parametrize("agent", ["builtin:det", "builtin:explorer"])
def test_builtin_network_explores_a_ros_map(tmp_path, agent):
    data = np.zeros((50, 70), dtype=np.int8)  # a 3.5 m x 2.5 m walled room at 0.05 m
    data[[0, -1], :] = 100
    data[:, [0, -1]] = 100
    write_map(OccupancyMap(data, 0.05, (-1.0, -1.0, 0.0)), tmp_path / "room.yaml")
    assert (tmp_path / "room.pgm").is_file()
    _explore(tmp_path / "out", tmp_path / "room.yaml", 20, agent)


def _wall(name: str, x: float, y: float, sx: float, sy: float) -> str:
    return (f"<model name='{name}'><static>true</static><pose>{x} {y} 0.25 0 0 0</pose>"
            f"<link name='l'><collision name='c'><geometry><box><size>{sx} {sy} 0.5</size>"
            "</box></geometry></collision></link></model>")  # fmt: skip


def test_the_shipped_explorer_explores_a_gazebo_world(tmp_path):
    """``models/explorer`` on an SDF world it never saw: a 4 m x 3 m room of four walls."""
    walls = [_wall("n", 0, 1.5, 4.1, 0.1), _wall("s", 0, -1.5, 4.1, 0.1),
             _wall("e", 2, 0, 0.1, 3.1), _wall("w", -2, 0, 0.1, 3.1)]  # fmt: skip
    world = tmp_path / "room.world"
    world.write_text(f"<sdf version='1.6'><world name='room'>{''.join(walls)}</world></sdf>")
    result = _explore(tmp_path / "out", world, 30, "builtin:explorer")
    assert result.distance > 0.0


@pytest.mark.parametrize("agent", ["no/such/dir", "builtin:nope", "frontierx"])
def test_a_bad_agent_is_one_line_and_exit_2(tmp_path, capsys, agent):
    out = tmp_path / "out"
    assert main(["explore", "--agent", agent, "--steps", "5", "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1, err
    assert "--agent" in err and agent in err
    assert all(b in err for b in ("frontier", "random", "forward"))
    assert not out.exists()


def test_a_network_agent_cannot_record(tmp_path, capsys):
    argv = ["explore", "--agent", "builtin:det", "--steps", "5", "--out", str(tmp_path / "o")]
    assert main([*argv, "--record", str(tmp_path / "run.mcap")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "--record" in err

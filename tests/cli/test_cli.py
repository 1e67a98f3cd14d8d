"""Smoke runs of the CLI commands with tiny budgets."""

import json
import subprocess
import sys

import pytest

from activeslam.cli import main


def test_help_on_every_command(capsys):
    for argv in (
        ["--help"],
        ["world", "--help"],
        ["world", "render", "--help"],
        ["explore", "--help"],
        ["demo", "--help"],
        ["evaluate", "--help"],
        ["report", "--help"],
    ):
        with pytest.raises(SystemExit) as exc:
            main(argv)
        assert exc.value.code == 0
        assert "usage" in capsys.readouterr().out


def test_world_render(tmp_path):
    out = tmp_path / "w.png"
    assert main(["world", "render", "circuit2", "--out", str(out)]) == 0
    assert out.stat().st_size > 10_000


def test_user_errors_print_one_line_and_exit_2(tmp_path):
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "activeslam.cli",
            "world",
            "render",
            "nowhere",
            "--out",
            str(tmp_path / "x.png"),
        ],
        capture_output=True,
        text=True,
    )
    assert proc.returncode == 2
    assert proc.stderr.count("\n") == 1 and "unknown world 'nowhere'" in proc.stderr
    assert "Traceback" not in proc.stderr
    bad = tmp_path / "bad.yaml"
    bad.write_text("image: missing.pgm\nresolution: 0.05\norigin: [0, 0, 0]\n")
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "activeslam.cli",
            "world",
            "render",
            str(bad),
            "--out",
            str(tmp_path / "y.png"),
        ],
        capture_output=True,
        text=True,
    )
    assert proc.returncode == 2 and "bad.yaml" in proc.stderr and "image" in proc.stderr


def test_demo_quick(tmp_path):
    assert main(["demo", "--quick", "--out", str(tmp_path)]) == 0
    metrics = json.loads((tmp_path / "metrics.json").read_text())
    assert metrics["world"] == "circuit2" and metrics["random_walk"]["steps"] == 60
    assert (tmp_path / "random_walk.gif").exists() and (tmp_path / "world.png").exists()
    assert metrics["report"] == "report/report.html"
    assert (tmp_path / "report" / "report.html").exists() and (
        tmp_path / "report" / "report.md"
    ).exists()


def test_evaluate_noise_choices_are_the_library_noises():
    from activeslam.cli.parser import NOISE_CHOICES
    from activeslam.robustness.perturbations import NOISES

    assert sorted(NOISE_CHOICES) == sorted(NOISES)

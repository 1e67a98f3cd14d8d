"""Property tests of every input parser: malformed and extreme inputs are accepted with
finite outputs or refused with one line (an ActiveSLAMError, exit 2), never a traceback
or a hang. CI runs a bounded number of examples; ``-m slow`` runs many more.

Each test counts what it generated and refused in ``COUNTS`` (printed with ``-s``).
"""

from __future__ import annotations

import json
import math
from collections import Counter

import numpy as np
import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from activeslam.errors import ActiveSLAMError

COUNTS: Counter = Counter()


@pytest.fixture(autouse=True, scope="module")
def _print_counts():
    """Print what the property tests generated and refused, once the module is done (-s)."""
    yield
    print("\nproperty-test counts:", json.dumps(dict(sorted(COUNTS.items()))))


CI = settings(max_examples=25, deadline=20_000, derandomize=True,
              suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])  # fmt: skip
MANY = settings(CI, max_examples=400, derandomize=False)

EXTREME = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([0.0, -0.0, 1e-300, 1e-6, 0.05, 1.0, 1e3, 1e6, 1e30, -1.0, math.nan]),
    st.integers(-(10**9), 10**9),
    st.text(max_size=5),
    st.none(),
    st.booleans(),
)


def _outcome(kind: str, call):
    """Run ``call``; an ActiveSLAMError must be one line. Returns the result or None."""
    COUNTS[f"{kind}:generated"] += 1
    try:
        return call()
    except ActiveSLAMError as exc:
        COUNTS[f"{kind}:refused"] += 1
        assert "\n" not in str(exc) and str(exc), repr(exc)
        return None


# ------------------------------------------------------------------ ROS maps
def _write_pgm(path, rows: int, cols: int, data: bytes) -> None:
    """A free (254) image whose first pixels are ``data`` (any value)."""
    pixels = (data + bytes([254]) * (rows * cols))[: rows * cols]
    path.write_bytes(f"P5\n{cols} {rows}\n255\n".encode() + pixels)


def _mostly(valid, extreme=EXTREME):
    """Valid values two times in three, so accepted inputs are explored too."""
    return st.one_of(valid, valid, extreme)


map_fields = st.fixed_dictionaries(
    {
        "resolution": _mostly(st.sampled_from([0.05, 0.1, 0.2])),
        "origin": _mostly(
            st.lists(st.floats(-50, 50), min_size=3, max_size=3), st.lists(EXTREME, max_size=4)
        ),
    },
    optional={
        "image": st.sampled_from(["m.pgm", "missing.pgm", "", "m.png"]),
        "negate": EXTREME,
        "occupied_thresh": EXTREME,
        "free_thresh": EXTREME,
        "mode": st.sampled_from(["trinary", "scale", "raw", "bogus"]),
    },
)


def _check_map(tmp_path, meta, rows, cols, data):
    from activeslam.world import load_world

    _write_pgm(tmp_path / "m.pgm", rows, cols, data)
    path = tmp_path / "map.yaml"
    path.write_text(yaml.safe_dump({"image": "m.pgm", **meta}))
    world = _outcome("map", lambda: load_world(str(path)))
    if world is not None:
        assert np.isfinite(world.heights).all() and world.resolution > 0
        assert all(math.isfinite(v) for v in world.origin)


@CI
@given(
    meta=map_fields,
    rows=st.integers(1, 30),
    cols=st.integers(1, 30),
    data=st.binary(min_size=1, max_size=64),
)
def test_map_yaml_and_image(tmp_path_factory, meta, rows, cols, data):  # noqa: D103
    _check_map(tmp_path_factory.mktemp("map"), meta, rows, cols, data)


# ----------------------------------------------------------------------- SDF
def _num(x) -> str:
    return str(x) if not isinstance(x, str) else x


sdf_shapes = st.lists(
    st.tuples(st.sampled_from(["box", "cylinder", "sphere"]),
              _mostly(st.lists(st.floats(0.1, 5), min_size=3, max_size=3),
                      st.lists(EXTREME, min_size=0, max_size=4)),
              _mostly(st.lists(st.floats(-5, 5), min_size=6, max_size=6),
                      st.lists(EXTREME, max_size=7))),
    min_size=1, max_size=4,
)  # fmt: skip


def _sdf(shapes) -> str:
    models = []
    for i, (kind, size, pose) in enumerate(shapes):
        geom = {"box": f"<box><size>{' '.join(map(_num, size))}</size></box>",
                "cylinder": f"<cylinder><radius>{_num(size[0]) if size else ''}</radius>"
                            f"<length>{_num(size[1]) if len(size) > 1 else ''}</length></cylinder>",
                "sphere": f"<sphere><radius>{_num(size[0]) if size else 1}</radius></sphere>"}[kind]  # fmt: skip
        models.append(f"<model name='m{i}'><static>true</static><pose>{' '.join(map(_num, pose))}"
                      f"</pose><link name='l'><collision name='c'><geometry>{geom}</geometry>"
                      "</collision></link></model>")  # fmt: skip
    return (
        f"<?xml version='1.0'?><sdf version='1.6'><world name='w'>{''.join(models)}</world></sdf>"
    )


@CI
@given(shapes=sdf_shapes)
def test_sdf_worlds(tmp_path_factory, shapes):
    from activeslam.world import load_world

    path = tmp_path_factory.mktemp("sdf") / "w.world"
    path.write_text(_sdf(shapes))
    world = _outcome("sdf", lambda: load_world(str(path)))
    if world is not None:
        assert np.isfinite(world.heights).all() and world.heights.size <= 2e7


@CI
@given(text=st.text(max_size=200))
def test_sdf_garbage_text(tmp_path_factory, text):
    from activeslam.world import load_world

    path = tmp_path_factory.mktemp("sdf") / "g.sdf"
    path.write_text(text)
    _outcome("sdf-text", lambda: load_world(str(path)))


# --------------------------------------------------------- train config YAML
train_keys = st.sampled_from(["threads", "steps", "epoch_steps", "seed", "checkpoint_every_epochs",
                              "agent", "world", "a2c", "network", "bogus"])  # fmt: skip
a2c_keys = st.sampled_from(["n_envs", "n_steps", "gamma", "actor_lr", "adam_lr", "critic_lr",
                            "optimizer", "objective", "kl_weight", "max_grad_norm"])  # fmt: skip


@CI
@given(top=st.dictionaries(train_keys, EXTREME, max_size=4),
       a2c=st.dictionaries(a2c_keys, EXTREME, max_size=4), as_list=st.booleans())  # fmt: skip
def test_train_config_files(tmp_path_factory, top, a2c, as_list):
    from activeslam.agents import preset
    from activeslam.config import update_from_yaml

    data = {**top, "a2c": a2c} if a2c else top
    path = tmp_path_factory.mktemp("cfg") / "c.yaml"
    path.write_text(yaml.safe_dump(list(data.items()) if as_list else data))
    cfg = _outcome("train-config", lambda: update_from_yaml(preset("thesis"), path))
    if cfg is not None:
        assert cfg.threads >= 1 and cfg.steps >= 1 and 0 < cfg.a2c.gamma <= 1


# ------------------------------------------------------------- evaluate flags
FLAGS = ["--noise", "--levels", "--epochs", "--epoch-steps", "--robots", "--seed", "--mode",
         "--threshold", "--workers", "--pgd-steps", "--protocol"]  # fmt: skip


@CI
@given(pairs=st.lists(st.tuples(st.sampled_from(FLAGS), st.one_of(EXTREME.map(str),
                                st.sampled_from(["0", "-2", ",", "calibrated", "gaussian"]))),
                      max_size=5))  # fmt: skip
def test_evaluate_flags(pairs, capsys):
    from activeslam.cli.commands import parse_levels
    from activeslam.cli.parser import build_parser

    argv = ["evaluate", "--checkpoint", "forward", "--out", "unused"]
    for flag, value in pairs:
        argv += [flag, value]
    COUNTS["eval-flags:generated"] += 1
    try:
        args = build_parser().parse_args(argv)
    except SystemExit as exc:
        COUNTS["eval-flags:refused"] += 1
        assert exc.code == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1, err
        return
    _outcome("eval-levels", lambda: parse_levels(args.levels))


# ---------------------------------------------------------- checkpoint dirs
@CI
@given(meta=st.one_of(st.lists(EXTREME, max_size=3), st.dictionaries(
           st.sampled_from(["kind", "agent", "config", "step"]), EXTREME, max_size=4)),
       tensors=st.binary(max_size=256), real=st.booleans())  # fmt: skip
def test_checkpoint_dirs(tmp_path_factory, meta, tensors, real):
    import shutil

    from activeslam.agents import load_actor

    d = tmp_path_factory.mktemp("ck")
    if real:  # a real checkpoint whose meta.json is replaced
        shutil.copy("src/activeslam/models/det/model.safetensors", d / "model.safetensors")
    else:
        (d / "model.safetensors").write_bytes(tensors)
    (d / "meta.json").write_text(json.dumps(meta))
    _outcome("checkpoint", lambda: load_actor(d))


@pytest.mark.slow
@MANY
@given(
    meta=map_fields,
    rows=st.integers(1, 60),
    cols=st.integers(1, 60),
    data=st.binary(min_size=1, max_size=64),
)
def test_map_yaml_and_image_many(tmp_path_factory, meta, rows, cols, data):
    _check_map(tmp_path_factory.mktemp("map"), meta, rows, cols, data)

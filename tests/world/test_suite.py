"""World suites: parsing, named suites and their disjointness, episodes, errors."""

import itertools

import numpy as np
import pytest

from activeslam.errors import WorldError
from activeslam.world import BUILTIN_WORLDS, OccupancyMap, load_world, write_map
from activeslam.world.suite import SUITES, disjoint, overlap, parse_suite


def test_items_ranges_and_files(tmp_path):
    data = np.zeros((40, 40), dtype=np.int8)
    data[[0, -1], :] = 100
    data[:, [0, -1]] = 100
    write_map(OccupancyMap(data, 0.05, (0.0, 0.0, 0.0)), tmp_path / "room.yaml")
    s = parse_suite(f"maze, procedural:3-5,procedural:9,{tmp_path / 'room.yaml'}")
    assert len(s) == 6
    assert list(s.worlds) == ["maze", "procedural:3", "procedural:4", "procedural:5",
                              "procedural:9", str(tmp_path / "room.yaml")]  # fmt: skip
    assert s[5] == str(tmp_path / "room.yaml") and s[1] == "procedural:3"
    for spec in s.worlds:
        load_world(spec)  # every spec is a WORLD argument


def test_a_big_range_stays_compact_and_lazy():
    s = parse_suite("procedural:0-999999999")
    assert len(s) == 1_000_000_000
    assert s[123_456_789] == "procedural:123456789"
    assert list(itertools.islice(s.worlds, 2)) == ["procedural:0", "procedural:1"]


def test_named_suites_are_disjoint_and_as_documented():
    train, heldout = parse_suite("train"), parse_suite("heldout")
    assert disjoint(train, heldout) and disjoint("train", "heldout")
    assert overlap(train, heldout) == []
    assert len(train) == 1000 + len(BUILTIN_WORLDS) - 1
    assert set(train.worlds) >= {w for w in BUILTIN_WORLDS if w != "house"}
    assert "house" not in set(train.worlds) and "house" in set(heldout.worlds)
    held = {w for w in heldout.worlds if w.startswith("procedural:")}
    assert len(held) == 20 and not held & set(train.worlds)
    assert SUITES["heldout"] == "procedural:100000-100019,house"
    assert len(parse_suite("heldout,maze")) == 22  # a named suite is an item too


def test_overlap_names_the_shared_worlds(tmp_path):
    assert overlap(parse_suite("procedural:0-10,maze"), parse_suite("procedural:5-20,maze")) == [
        "procedural:5-10", "maze"]  # fmt: skip
    assert overlap(parse_suite("procedural:3"), parse_suite("procedural:0-9")) == ["procedural:3"]
    assert disjoint("procedural:0-4", "procedural:5-9")
    path = tmp_path / "w.sdf"
    path.write_text("<sdf/>")
    assert not disjoint(str(path), str(tmp_path / "." / "w.sdf"))


def test_episodes_are_deterministic_cycle_and_extend():
    s = parse_suite("procedural:0,maze,house")
    a, b = s.episodes(7, seed=3), s.episodes(7, seed=3)
    assert a == b
    assert [e.world for e in a] == ["procedural:0", "maze", "house"] * 2 + ["procedural:0"]
    assert [e.index for e in a] == list(range(7))
    assert s.episodes(3, seed=3) == a[:3]  # more episodes extend the list
    assert len({e.seed for e in a}) == 7
    assert [e.seed for e in s.episodes(7, seed=4)] != [e.seed for e in a]


def test_sample_is_seeded_and_inside_the_suite():
    s = parse_suite("train")
    draws = [s.sample(np.random.default_rng(5)) for _ in range(2)]
    assert draws[0] == draws[1] and draws[0] in set(s.worlds)
    many = {s.sample(np.random.default_rng(k)) for k in range(50)}
    assert len(many) > 30


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("", "no world"),
        ("maze,,house", "empty item"),
        ("maze,", "empty item"),
        ("mazz", "unknown item 'mazz'"),
        ("procedural:x", "procedural:SEED or procedural:LO-HI"),
        ("procedural:5-3", "ends before it starts"),
        ("procedural:-3", "procedural:SEED"),
        ("nowhere.yaml", "no such file"),
        ("maze,maze", "maze appears twice"),
        ("procedural:0-9,procedural:5", "procedural:5 appears twice"),
        ("train,circuit2", "circuit2 appears twice"),
    ],
)
def test_bad_items_are_one_line_errors(text, match):
    with pytest.raises(WorldError, match=match) as exc:
        parse_suite(text, "--suite")
    assert "\n" not in str(exc.value) and "--suite" in str(exc.value)


def test_a_negative_number_of_episodes_is_an_error():
    with pytest.raises(WorldError, match=">= 0"):
        parse_suite("maze").episodes(-1)

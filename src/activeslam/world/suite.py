"""World suites: named sets of worlds to train on, benchmark on, or hold out.

A suite is parsed from a string of comma-separated items, each one of

- a built-in world name (``circuit2``, ``circuit``, ``maze``, ``round``, ``house``);
- ``procedural:SEED`` or a seed range ``procedural:LO-HI`` (both ends included);
- a path :func:`~activeslam.world.load_world` accepts (ROS map ``.yaml``/``.yml``,
  Gazebo ``.world``/``.sdf``), which must exist;
- a named suite of :data:`SUITES`, which stands for its items.

The named suites ``train`` (procedural seeds 0-999 and every built-in world but
``house``) and ``heldout`` (procedural seeds 100000-100019 and ``house``) are disjoint:
no world of ``heldout`` is in ``train`` (:func:`overlap`). The worlds of a suite are
distinct, in the order given; ranges stay compact (``len`` and indexing do not expand
them). :meth:`Suite.episodes` gives ``n`` deterministic (world, spawn seed) pairs
cycling over the worlds, and a longer list starts with a shorter one.
"""

from __future__ import annotations

import re
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from activeslam.errors import WorldError
from activeslam.seeding import derive_seed
from activeslam.world.builtin import BUILTIN_WORLDS

__all__ = ["EPISODE_SALT", "SUITES", "Episode", "Suite", "disjoint", "overlap", "parse_suite"]

SUITES = {
    "train": "procedural:0-999," + ",".join(w for w in BUILTIN_WORLDS if w != "house"),
    "heldout": "procedural:100000-100019,house",
}
"""Named suites; ``train`` and ``heldout`` share no world."""
EPISODE_SALT = 0x5017E
"""Separates a suite episode's spawn seed from the other streams of the same seed."""
MAP_SUFFIXES = (".yaml", ".yml", ".world", ".sdf")
_RANGE = re.compile(r"^procedural:([0-9]+)(?:-([0-9]+))?$")


@dataclass(frozen=True)
class Episode:
    """Episode ``index`` of a suite: its world spec and the seed of its spawn and noise."""

    index: int
    world: str
    seed: int


@dataclass(frozen=True)
class _Item:
    """One world (``lo is None``) or the procedural seeds ``lo..hi``."""

    spec: str
    lo: int | None = None
    hi: int | None = None

    def __len__(self) -> int:
        return 1 if self.lo is None else self.hi - self.lo + 1

    def at(self, k: int) -> str:
        return self.spec if self.lo is None else f"procedural:{self.lo + k}"


@dataclass(frozen=True)
class Suite:
    """Distinct worlds in order (see the module docstring); make one with :func:`parse_suite`."""

    text: str
    items: tuple[_Item, ...]

    def __len__(self) -> int:
        return sum(len(it) for it in self.items)

    def __getitem__(self, k: int) -> str:
        """The spec of world ``k`` (0 <= k < len)."""
        if not 0 <= k < len(self):
            raise IndexError(f"suite {self.text!r} has {len(self)} worlds, no world {k}")
        for it in self.items:
            if k < len(it):
                return it.at(k)
            k -= len(it)
        raise AssertionError("unreachable")

    @property
    def worlds(self) -> Iterator[str]:
        """The world specs, one at a time (a range is not expanded up front)."""
        for it in self.items:
            yield from (it.at(k) for k in range(len(it)))

    def sample(self, rng: np.random.Generator) -> str:
        """One world spec drawn uniformly from ``rng``."""
        return self[int(rng.integers(len(self)))]

    def episodes(self, n: int, seed: int = 0) -> list[Episode]:
        """``n`` episodes: episode k on world ``k % len``, spawn seed from (seed, k)."""
        if n < 0:
            raise WorldError(f"suite {self.text!r}: the number of episodes must be >= 0, got {n}")
        return [Episode(k, self[k % len(self)], derive_seed(seed, EPISODE_SALT, k))
                for k in range(n)]  # fmt: skip


def parse_suite(text: str, where: str = "suite") -> Suite:
    """The suite of ``text`` (see the module docstring); ``where`` names it in errors.

    Raises:
        WorldError: an empty suite, an unknown item, a missing file, a bad range, or a
            world given twice, in one line.
    """
    items: list[_Item] = []
    for raw in _expand(str(text), where):
        item = _parse_item(raw, where)
        clash = overlap(Suite("", (item,)), Suite("", tuple(items)))
        if clash:
            raise WorldError(f"{where} {text!r}: {clash[0]} appears twice")
        items.append(item)
    if not items:
        raise WorldError(f"{where} {text!r}: no world given")
    return Suite(str(text), tuple(items))


def _expand(text: str, where: str, depth: int = 0) -> Iterator[str]:
    """The items of ``text`` with named suites replaced by theirs."""
    for raw in text.split(","):
        raw = raw.strip()
        if raw in SUITES and depth == 0:
            yield from _expand(SUITES[raw], where, depth + 1)
        elif raw:
            yield raw
        elif text.strip():
            raise WorldError(f"{where} {text!r}: an empty item (two commas or a trailing comma)")


def _parse_item(raw: str, where: str) -> _Item:
    if raw in BUILTIN_WORLDS:
        return _Item(raw)
    if raw.startswith("procedural:"):
        m = _RANGE.match(raw)
        if m is None:
            raise WorldError(f"{where}: {raw!r}: expected procedural:SEED or procedural:LO-HI "
                             "(ASCII digits)")  # fmt: skip
        lo, hi = int(m.group(1)), int(m.group(2) or m.group(1))
        if hi < lo:
            raise WorldError(f"{where}: {raw!r}: the range ends before it starts")
        return _Item(f"procedural:{lo}" if lo == hi else raw, lo, hi)
    path = Path(raw)
    if path.suffix.lower() in MAP_SUFFIXES:
        if not path.is_file():
            raise WorldError(f"{where}: {raw!r}: no such file")
        return _Item(str(path))
    valid = ", ".join([*BUILTIN_WORLDS, *SUITES])
    raise WorldError(f"{where}: unknown item {raw!r}; expected one of {valid}, "
                     "procedural:SEED, procedural:LO-HI or a map .yaml / .world / .sdf file")  # fmt: skip


def overlap(a: Suite, b: Suite) -> list[str]:
    """The worlds in both suites (a range overlap as ``procedural:LO-HI``); [] if disjoint."""
    shared: list[str] = []
    for x in a.items:
        for y in b.items:
            if x.lo is not None and y.lo is not None:
                lo, hi = max(x.lo, y.lo), min(x.hi, y.hi)
                if lo <= hi:
                    shared.append(f"procedural:{lo}" if lo == hi else f"procedural:{lo}-{hi}")
            elif x.lo is None and y.lo is None and _same(x.spec, y.spec):
                shared.append(x.spec)
    return shared


def _same(a: str, b: str) -> bool:
    """Two single world specs name the same world (files compared by resolved path)."""
    if a in BUILTIN_WORLDS or b in BUILTIN_WORLDS:
        return a == b
    return Path(a).resolve() == Path(b).resolve()


def disjoint(a: Suite | str, b: Suite | str) -> bool:
    """Whether two suites (or suite strings) share no world."""
    a = a if isinstance(a, Suite) else parse_suite(a)
    b = b if isinstance(b, Suite) else parse_suite(b)
    return not overlap(a, b)

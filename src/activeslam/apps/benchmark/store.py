"""The per-episode records of a benchmark: ``DIR/episodes/<policy>/net<j>/ep<k>.json``.

A record holds what identifies its run (policy, network, world, spawn seed, steps),
the episode's start pose, metrics and coverage curve, and the full
:class:`~activeslam.results.ExplorationResult`. It is written atomically when the
episode ends; a rerun skips an episode whose record exists with the same identity and
runs it again otherwise (another network, budget or suite in the same DIR).
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path
from typing import Any

__all__ = ["FORMAT", "episode_key", "load_record", "make_record", "record_path", "save_record"]

FORMAT = 1


def record_path(out: Path, slug: str, unit: int, episode: int) -> Path:
    return Path(out) / "episodes" / slug / f"net{unit}" / f"ep{episode}.json"


def episode_key(policy: str, network: str, world: str, seed: int, steps: int) -> dict[str, Any]:
    """What a record must match to be reused."""
    return {"format": FORMAT, "policy": policy, "network": network, "world": world,
            "seed": int(seed), "steps": int(steps)}  # fmt: skip


def make_record(key: dict, episode: int, unit: int, start, metrics: dict, result) -> dict:
    """The JSON-able record of a finished episode (NaN metrics as null)."""
    from activeslam.results import to_json

    return {
        "key": key, "episode": int(episode), "network_index": int(unit),
        "start": [float(v) for v in start],
        "metrics": {k: v if math.isfinite(v) else None for k, v in metrics.items()},
        "curve": [[int(n), float(c)] for n, c in result.coverage_curve],
        "steps_run": int(result.steps), "complete": bool(result.exploration_complete),
        "wall_s": float(result.wall_time_s), "exploration": to_json(result),
    }  # fmt: skip


def save_record(path: Path, record: dict) -> None:
    """Write ``record`` to ``path`` through a temporary file (never half a record)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(record, indent=1, allow_nan=False))
    os.replace(tmp, path)


def load_record(path: Path, key: dict) -> dict | None:
    """The record at ``path`` if it exists, parses and matches ``key``; else None."""
    try:
        record = json.loads(Path(path).read_text())
    except (OSError, ValueError):
        return None
    if not isinstance(record, dict) or record.get("key") != key:
        return None
    record["metrics"] = {k: math.nan if v is None else float(v)
                         for k, v in record["metrics"].items()}  # fmt: skip
    return record

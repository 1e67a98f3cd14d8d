"""Train and export the network zoo: every method x training seed, 300k steps on circuit2.

Each network is trained with the shipped config (``src/activeslam/models/train_config.yaml``,
one thread) into ``RUNS/<method>/seed<k>`` and, once finished, exported without optimiser
state to ``src/activeslam/models/zoo/<method>/seed<k>/`` with its ``epochs.csv`` (the
learning curve) and provenance. A killed run resumes from its last checkpoint; a finished
one is skipped, so the command can be rerun until everything is done:

    python benchmarks/zoo.py --seeds 0-4 --methods det,bayes            # train what is missing
    python benchmarks/zoo.py --seeds 0-4 --export-only                  # export what finished
"""

from __future__ import annotations

import argparse
import json
import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / "src/activeslam/models/train_config.yaml"
ZOO = ROOT / "src/activeslam/models/zoo"
ZOO_STEPS = 300_000
"""Every zoo network's budget (the thesis's 200 epochs x 1500 steps)."""
ZOO_WORLD = "circuit2"


def _seeds(text: str) -> list[int]:
    lo, _, hi = text.partition("-")
    return list(range(int(lo), int(hi or lo) + 1))


def _command(method: str, seed: int, run: Path, steps: int) -> list[str]:
    return ["activeslam", "train", "--agent", method, "--world", ZOO_WORLD, "--steps",
            str(steps), "--seed", str(seed), "--config", str(CONFIG), "--out", str(run),
            "--no-progress"]  # fmt: skip


def _commit() -> str | None:
    out = subprocess.run(["git", "rev-parse", "HEAD"], cwd=ROOT, capture_output=True, text=True)
    return out.stdout.strip() or None


def export_run(method: str, seed: int, run: Path, steps: int, command: str) -> Path | None:
    """Export a run finished at ``steps`` to ``models/zoo/<method>/seed<seed>`` (once),
    without optimiser state, with its learning curve and ``command`` as provenance. Written
    beside it first and renamed into place, so a kill leaves no half export."""
    from activeslam.agents.checkpoint import export_policy

    metrics = run / "metrics.json"
    dest = ZOO / method / f"seed{seed}"
    if not metrics.exists() or (dest / "meta.json").exists():
        return None
    m = json.loads(metrics.read_text())
    if m.get("steps", 0) < steps:
        return None
    provenance = {"command": command.replace(f"{ROOT}/", ""), "seed": seed, "steps": m["steps"],
                  "commit_at_export": _commit(), "final_epoch": m.get("final_epoch")}  # fmt: skip
    part = dest.with_name(dest.name + ".part")
    shutil.rmtree(part, ignore_errors=True)
    export_policy(run / "checkpoint", part, provenance)
    shutil.copy(run / "epochs.csv", part / "epochs.csv")
    shutil.rmtree(dest, ignore_errors=True)  # a directory without meta.json: no export
    part.rename(dest)
    return dest


def export(method: str, seed: int, run: Path, steps: int) -> Path | None:
    """Export a finished run of this script to the zoo (once)."""
    command = " ".join(_command(method, seed, Path(f"runs/zoo/{method}/seed{seed}"), steps))
    return export_run(method, seed, run, steps, command)


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seeds", default="0-4", help="a seed or a range, e.g. 0-4")
    p.add_argument("--methods", default="det,bayes")
    p.add_argument("--steps", type=int, default=ZOO_STEPS)
    p.add_argument("--runs", default="runs/zoo", help="training run directories")
    p.add_argument("--export-only", action="store_true")
    args = p.parse_args()
    for seed in _seeds(args.seeds):
        for method in args.methods.split(","):
            run = Path(args.runs) / method / f"seed{seed}"
            if (ZOO / method / f"seed{seed}" / "meta.json").exists():
                continue  # exported already (a fresh checkout has no runs/)
            if not args.export_only and not (run / "metrics.json").exists():
                cmd = _command(method, seed, run, args.steps)
                if (run / "checkpoint" / "meta.json").exists():
                    cmd.append("--resume")
                elif run.exists() and any(run.iterdir()):  # killed before its first checkpoint
                    cmd.append("--force")
                print(" ".join(cmd), flush=True)
                if subprocess.run(cmd).returncode != 0:
                    return 1
            dest = export(method, seed, run, args.steps)
            if dest is not None:
                print(f"exported {dest}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())

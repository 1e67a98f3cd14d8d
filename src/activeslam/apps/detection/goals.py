"""The study's goals, and what the adaptive attacks take away, read from the detection rows.

A goal is met when the across-network lower bound (two-stage bootstrap) of the best signal
of a family is within 0.05 of the target, alarming on high. "Best" is the highest mean
AUROC of the family's signals at that shift and level; every signal stays in
``detection.csv``. sigma_hat is shown on the same frames as the family's best.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["GOALS", "FAMILIES_OF_METHODS", "goals_markdown", "adaptive_markdown"]

FAMILIES_OF_METHODS = {
    "VDP (Bayes)": ("bayes-vdp", "bayes-vdp-sigma"),
    "MC dropout": ("mc-dropout-10", "mc-dropout-30"),
    "deep ensemble": ("ensemble",),
    "softmax (DET)": ("det-softmax",),
}
_SLACK = 0.05


@dataclass(frozen=True)
class Goal:
    name: str
    shift: str
    level: str
    target: float | None
    """AUROC to reach; None: match sigma_hat on the same frames."""


GOALS = (
    Goal("FGSM eps 0.05", "fgsm", "0.05", 0.9),
    Goal("the attack that keeps sigma_hat low (smooth PGD, eps 0.1)", "smooth_pgd", "0.1", 0.8),
    Goal("novel places (all unseen worlds)", "novel", "all", 0.9),
    Goal("Gaussian noise sigma 0.1 m", "gaussian", "0.1", None),
)


def _high(rows, shift: str, level: str) -> dict[tuple[str, str], dict]:
    return {(r["method"], r["signal"]): r for r in rows
            if r["shift"] == shift and r["level"] == level and r["direction"] == "high"}  # fmt: skip


def _fmt(r: dict | None) -> str:
    return "-" if r is None else f"{r['auroc']:.2f} [{r['auroc_lo']:.2f}, {r['auroc_hi']:.2f}]"


def _goal_line(goal: Goal, family: str, at: dict) -> str | None:
    cands = [(k, r) for k, r in at.items()
             if k[0] in FAMILIES_OF_METHODS[family] and k[1] != "sigma_hat"]  # fmt: skip
    if not cands:
        return None
    (method, signal), best = max(cands, key=lambda kr: kr[1]["auroc"])
    sig = at.get((method, "sigma_hat"))
    target = sig["auroc"] if goal.target is None and sig else goal.target
    met = target is not None and best["auroc_lo"] >= target - _SLACK
    return (f"| {goal.name} | {family} | {method} {signal} | {_fmt(best)} | {_fmt(sig)} | "
            f"{'yes' if met else 'no'} |")  # fmt: skip


def goals_markdown(rows: list[dict]) -> str:
    """The goals table: each family's best signal against the target and sigma_hat."""
    lines = ["### Goals (alarm on high; met: lower bound within 0.05 of the target)", "",
             "| goal | family | best signal | AUROC | sigma_hat, same frames | met |",
             "|---|---|---|---|---|---|"]  # fmt: skip
    body = []
    for goal in GOALS:
        at = _high(rows, goal.shift, goal.level)
        body += [x for f in FAMILIES_OF_METHODS if (x := _goal_line(goal, f, at))]
    return "\n".join(lines + body) if body else ""


def adaptive_markdown(rows: list[dict]) -> str:
    """AUROC of a signal under PGD and under the stealth PGD that targets it, at equal eps."""
    lines = ["### What the known-detector attack takes away (alarm on high)", "",
             "| method | signal | eps | PGD | stealth PGD against it | change |",
             "|---|---|---|---|---|---|"]  # fmt: skip
    for r in rows:
        if not r["shift"].startswith("stealth_") or r["direction"] != "high":
            continue
        target = r["shift"].removeprefix("stealth_")
        if r["signal"] != target:
            continue
        pgd = _high(rows, "pgd", r["level"]).get((r["method"], r["signal"]))
        change = "-" if pgd is None else f"{r['auroc'] - pgd['auroc']:+.2f}"
        lines.append(f"| {r['method']} | {r['signal']} | {r['level']} | {_fmt(pgd)} | "
                     f"{_fmt(r)} | {change} |")  # fmt: skip
    return "\n".join(lines) if len(lines) > 4 else ""

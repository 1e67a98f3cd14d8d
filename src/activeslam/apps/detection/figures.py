"""The detection figures: ROC curves per level, and detection rate against SNR (Fig 4.7's axis)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from activeslam.apps.detection.tables import world_label

__all__ = ["SHOWN", "roc_figure", "snr_figure"]

SHOWN = (
    ("bayes-vdp", "variance"),
    ("bayes-vdp", "logit_variance"),
    ("bayes-vdp-sigma", "variance"),
    ("mc-dropout-30", "mutual_information"),
    ("ensemble", "mutual_information"),
    ("det-softmax", "sigma_hat"),
)
"""(method, signal) pairs drawn: the thesis's signal, the best learned candidates, sigma_hat."""
ROC_SHIFTS = ("gaussian", "fgsm", "smooth_pgd", "novel")


def _roc(neg: np.ndarray, pos: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(FPR, TPR) of ``score > t`` over every threshold t."""
    t = np.unique(np.concatenate([neg, pos]))[::-1]
    fpr = np.concatenate([[0.0], (neg[None, :] > t[:, None]).mean(1), [1.0]])
    tpr = np.concatenate([[0.0], (pos[None, :] > t[:, None]).mean(1), [1.0]])
    return fpr, tpr


def _pooled(found, method: str, signal: str, shift: str):
    """level -> (clean scores, shifted scores) pooled over the method's networks."""
    out: dict[str, tuple[list, list]] = {}
    for (m, _), data in found.items():
        if m != method or signal not in data["clean"][0]:
            continue
        for case, sig, _, _ in data["cases"].values():
            name = f"stealth_{case['signal']}" if case["kind"] == "stealth" else case["kind"]
            if name != shift:
                continue
            level = world_label(case["world"]) if shift == "novel" else f"{case['level']:g}"
            neg, pos = out.setdefault(level, ([], []))
            neg.append(data["clean"][0][signal])
            pos.append(sig[signal])
    return {lv: (np.concatenate(n), np.concatenate(p)) for lv, (n, p) in out.items()}


def roc_figure(found: dict, path: str | Path) -> Path:
    """ROC curves (alarm on high) per level: one panel per (shift, method-signal)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(len(ROC_SHIFTS), len(SHOWN), figsize=(2.6 * len(SHOWN), 2.6 * len(ROC_SHIFTS)),
                             sharex=True, sharey=True, squeeze=False)  # fmt: skip
    for i, shift in enumerate(ROC_SHIFTS):
        for j, (method, signal) in enumerate(SHOWN):
            ax = axes[i, j]
            for level, (neg, pos) in sorted(_pooled(found, method, signal, shift).items()):
                ax.plot(*_roc(neg, pos), lw=1, label=level)
            ax.plot([0, 1], [0, 1], color="0.7", lw=0.6, ls="--")
            if i == 0:
                ax.set_title(f"{method}\n{signal}", fontsize=8)
            if j == 0:
                ax.set_ylabel(f"{shift}\nTPR", fontsize=8)
            if i == len(ROC_SHIFTS) - 1:
                ax.set_xlabel("FPR", fontsize=8)
            if len(ax.lines) > 1 and not any(a.get_legend() for a in axes[i]):
                ax.legend(fontsize=6, title="level", title_fontsize=6, loc="lower right")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return Path(path)


def snr_figure(rows: list[dict], path: str | Path, shifts=("gaussian", "fgsm", "pgd")) -> Path:
    """Detection rate at 5 % false alarms against the median SNR of each level, with the
    two-stage bootstrap interval; one panel per shift."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(shifts), figsize=(4.2 * len(shifts), 3.4), sharey=True)
    for ax, shift in zip(np.atleast_1d(axes), shifts, strict=True):
        for method, signal in SHOWN:
            sel = sorted((r for r in rows if r["shift"] == shift and r["method"] == method
                          and r["signal"] == signal and r["direction"] == "high"),
                         key=lambda r: r["snr_db"])  # fmt: skip
            if not sel:
                continue
            x = np.array([r["snr_db"] for r in sel])
            y = np.array([r["tpr_at_5"] for r in sel])
            err = np.array(
                [[r["tpr_at_5"] - r["tpr_at_5_lo"], r["tpr_at_5_hi"] - r["tpr_at_5"]] for r in sel]
            ).T
            ax.errorbar(
                x, y, yerr=err, marker="o", ms=3, capsize=2, lw=1, label=f"{method} {signal}"
            )
        ax.axhline(0.05, color="0.6", lw=0.6, ls="--")
        ax.set_title(shift)
        ax.set_xlabel("SNR [dB]")
        ax.invert_xaxis()
    np.atleast_1d(axes)[0].set_ylabel("detection rate at 5 % false alarms")
    labelled = [a for a in np.atleast_1d(axes) if a.get_legend_handles_labels()[0]]
    if labelled:
        labelled[-1].legend(fontsize=6)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return Path(path)

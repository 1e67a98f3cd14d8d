"""``activeslam detect``: does an uncertainty signal warn of noise, attacks and novel places?

The study is open loop on the frames each network sees while it drives protocol-v2 epochs
(:mod:`~activeslam.apps.detection.frames`): every method scores held-out clean frames and
shifted ones (:mod:`~activeslam.apps.detection.shifts`), and each (method, signal, shift,
level, direction) gets AUROC, detection at 1 % and 5 % false alarms and FPR at 95 %
detection, with intervals by epoch within a network and across networks
(:mod:`~activeslam.apps.detection.metrics`). Closed-loop detection, on the frames an agent
sees while it drives perturbed, is what ``activeslam evaluate`` records per level.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from activeslam.apps.detection.spec import DetectionSpec, load_detection_spec

__all__ = ["DetectionOutcome", "DetectionSpec", "load_detection_spec", "run_detection"]


@dataclass(frozen=True)
class DetectionOutcome:
    out: Path
    drivers: int
    rows: int
    files: dict[str, Path]


def run_detection(spec, out, *, threads: int = 1, progress: bool = True,
                  drivers=None) -> DetectionOutcome:  # fmt: skip
    """Run (or resume) the detection spec ``spec`` (a path or built-in name) into ``out``,
    then write ``detection.csv``, ``detection.md`` and the figures from every score there.
    ``drivers``: run only these drivers (names such as ``bayes-3``, ``det-ensemble``)."""
    import yaml

    from activeslam.apps.detection.figures import roc_figure, snr_figure
    from activeslam.apps.detection.run import run_drivers
    from activeslam.apps.detection.tables import detection_rows, load_scores, write_detection
    from activeslam.config import to_dict
    from activeslam.rundir import RunLock

    parsed = load_detection_spec(spec)
    with RunLock(out, "detect") as locked:
        root = Path(locked).resolve()
        (root / "spec.yaml").write_text(yaml.safe_dump(to_dict(parsed), sort_keys=False))
        ds = run_drivers(root, parsed, threads=threads, progress=progress, only=drivers)
        found = load_scores(root)  # read once: the tables and the ROC figure use it
        rows = detection_rows(found, boot=parsed.bootstrap)
        files = write_detection(root, rows)
        (root / "figures").mkdir(exist_ok=True)
        files["roc"] = roc_figure(found, root / "figures" / "detection_roc.png")
        files["snr"] = snr_figure(rows, root / "figures" / "detection_snr.png")
    return DetectionOutcome(root, len(ds), len(rows), files)

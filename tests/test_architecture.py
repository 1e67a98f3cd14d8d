"""The pipeline's import rule (docs/architecture.md): arrows only point right."""

import ast
from pathlib import Path

import activeslam

ROOT = Path(activeslam.__file__).parent
ORDER = {"world": 0, "sim": 1, "slam": 2, "envs": 3, "agents": 4, "robustness": 5, "report": 6}
SHARED = {"errors", "config", "allocator", "__init__"}


def _imports(path: Path):
    tree = ast.parse(path.read_text())
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names = [node.module]
        else:
            continue
        for name in names:
            parts = name.split(".")
            if parts[0] == "activeslam" and len(parts) > 1:
                yield parts[1]


def test_stages_import_only_stages_to_their_left():
    bad = []
    for path in ROOT.rglob("*.py"):
        rel = path.relative_to(ROOT).parts
        stage = rel[0] if len(rel) > 1 else path.stem
        for target in _imports(path):
            if target == stage or target in SHARED:
                continue
            if target == "cli":
                bad.append(f"{path}: imports cli")
            elif stage == "vdp":
                bad.append(f"{path}: vdp imports activeslam.{target}")
            elif target == "vdp":
                if stage not in ("agents", "robustness", "report"):
                    bad.append(f"{path}: {stage} imports vdp")
            elif stage in ORDER and target in ORDER and ORDER[target] > ORDER[stage]:
                bad.append(f"{path}: {stage} imports {target} (to its right)")
            elif stage in ("errors", "config", "allocator") and target in ORDER:
                bad.append(f"{path}: {stage} imports a stage")
    assert not bad, "\n".join(bad)

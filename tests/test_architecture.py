"""The pipeline's import rule (docs/architecture.md): arrows only point right; ``vdp``
imports nothing else of the project and loads on its own."""

import ast
import subprocess
import sys
from pathlib import Path

import pytest

import activeslam

ROOT = Path(activeslam.__file__).parent
STAGES = ("world", "sim", "slam", "policy", "envs", "rollout", "agents", "robustness", "report",
          "ros", "apps")  # fmt: skip
ORDER = {name: i for i, name in enumerate(STAGES)}
SHARED = {"errors", "config", "allocator", "seeding", "results", "rundir", "__init__"}
VDP_THIRD_PARTY = {"torch", "numpy"}  # besides these, vdp imports the standard library only


def _imported_names(path: Path):
    """Absolute module names imported by ``path``; a relative import yields ``"." + name``."""
    tree = ast.parse(path.read_text())
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            yield from (a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            yield ("." * node.level) + (node.module or "")


def _imports(path: Path):
    for name in _imported_names(path):
        parts = name.split(".")
        if parts[0] == "activeslam" and len(parts) > 1:
            yield parts[1]


def test_stages_import_only_stages_to_their_left():
    bad = []
    for path in ROOT.rglob("*.py"):
        rel = path.relative_to(ROOT).parts
        stage = rel[0] if len(rel) > 1 else path.stem
        for target in _imports(path):
            if target == stage:
                continue
            if stage == "vdp":
                bad.append(f"{path}: vdp imports activeslam.{target}")
            elif target in SHARED:
                continue
            elif target == "cli":
                bad.append(f"{path}: imports cli")
            elif target == "vdp":
                if stage not in ("agents", "robustness", "report", "apps"):
                    bad.append(f"{path}: {stage} imports vdp")
            elif stage in ORDER and target in ORDER and ORDER[target] > ORDER[stage]:
                bad.append(f"{path}: {stage} imports {target} (to its right)")
            elif stage in SHARED and target in ORDER:
                bad.append(f"{path}: {stage} imports a stage")
    assert not bad, "\n".join(bad)


def test_vdp_imports_only_itself_torch_numpy_and_the_standard_library():
    """No relative imports, no other part of activeslam (not even the shared modules),
    no third-party package but torch and numpy."""
    bad = []
    for path in (ROOT / "vdp").rglob("*.py"):
        for name in _imported_names(path):
            top = name.split(".")[0]
            if name.startswith("."):
                bad.append(f"{path.name}: relative import {name}")
            elif top == "activeslam":
                if not (name == "activeslam.vdp" or name.startswith("activeslam.vdp.")):
                    bad.append(f"{path.name}: {name}")
            elif top not in VDP_THIRD_PARTY and top not in sys.stdlib_module_names:
                bad.append(f"{path.name}: {name}")
    assert not bad, "\n".join(bad)


def _python(code: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)


def test_importing_vdp_loads_no_other_stage_and_not_gymnasium():
    """A fresh interpreter: ``import activeslam.vdp`` leaves Gymnasium and every stage
    unimported (activeslam/__init__ registers the env only if Gymnasium is loaded)."""
    code = (
        "import activeslam.vdp, sys\n"
        "assert 'gymnasium' not in sys.modules and 'activeslam.envs' not in sys.modules\n"
        "others = sorted(m for m in sys.modules if m.startswith('activeslam.') and not "
        "(m.startswith('activeslam.vdp') or m == 'activeslam.errors'))\n"
        "assert not others, others\n"
    )
    out = _python(code)
    assert out.returncode == 0, out.stderr[-2000:]


def test_gymnasium_make_with_the_package_prefix_in_a_fresh_interpreter():
    """``gymnasium.make("activeslam:ActiveSLAM-v0")`` with nothing imported before: make
    imports Gymnasium's registry, then activeslam, whose __init__ registers the id."""
    code = (
        "import gymnasium\n"
        "env = gymnasium.make('activeslam:ActiveSLAM-v0', max_episode_steps=5)\n"
        "env.reset(seed=0); env.step(0)\n"
        "assert type(env.unwrapped).__name__ == 'ActiveSLAMEnv'\n"
    )
    out = _python(code)
    assert out.returncode == 0, out.stderr[-2000:]


def test_package_registration_uses_strings_and_imports_no_envs():
    """Gymnasium first, then activeslam: ``ActiveSLAM-v0`` is registered with both string
    entry points and activeslam.envs stays unimported until an env is made."""
    code = (
        "import sys, gymnasium, activeslam\n"
        "assert 'activeslam.envs' not in sys.modules, 'the registration imported envs'\n"
        "spec = gymnasium.spec('ActiveSLAM-v0')\n"
        "assert spec.entry_point == 'activeslam.envs.env:ActiveSLAMEnv'\n"
        "assert spec.vector_entry_point == 'activeslam.envs.vector_env:ActiveSLAMVectorEnv'\n"
    )
    out = _python(code)
    assert out.returncode == 0, out.stderr[-2000:]


def test_activeslam_imported_before_gymnasium_use_the_envs_prefix():
    """The documented order that the package prefix cannot cover (activeslam/__init__):
    ``import activeslam`` first; then ``activeslam.envs:ActiveSLAM-v0`` still registers,
    and importing activeslam.envs after the package registration adds nothing twice."""
    code = (
        "import activeslam, sys\n"
        "assert 'gymnasium' not in sys.modules\n"
        "import gymnasium\n"
        "env = gymnasium.make('activeslam.envs:ActiveSLAM-v0', max_episode_steps=5)\n"
        "assert type(env.unwrapped).__name__ == 'ActiveSLAMEnv'\n"
        "assert activeslam._register_with_loaded_gymnasium()\n"
        "assert sum(k == 'ActiveSLAM-v0' for k in gymnasium.registry) == 1\n"
    )
    out = _python(code)
    assert out.returncode == 0, out.stderr[-2000:]


def test_every_stage_is_ordered():
    packages = {p.name for p in ROOT.iterdir() if (p / "__init__.py").exists()}
    assert packages - {"vdp", "results", "cli", "runtime"} == set(STAGES)


def test_functions_fit_on_a_screen():
    """No function over 100 lines; at most 5 over 60 (numba kernels count)."""
    lengths = []
    for path in ROOT.rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
                n = node.end_lineno - node.lineno + 1
                lengths.append((n, f"{path.relative_to(ROOT)}:{node.lineno} {node.name}"))
    lengths.sort(reverse=True)
    assert not [x for x in lengths if x[0] > 100], lengths[:5]
    assert len([x for x in lengths if x[0] > 60]) <= 5, lengths[:8]


def test_no_file_cites_a_document_outside_the_repository():
    repo = ROOT.parents[1]
    if not (repo / "pyproject.toml").exists():
        pytest.skip("an installed package: no repository to check")
    bad = []
    for path in [*repo.glob("*.md"), *(repo / "docs").rglob("*.md"), *ROOT.rglob("*.py"),
                 *(repo / "benchmarks").rglob("*.py"), *(repo / "tests").rglob("*.py")]:  # fmt: skip
        text = path.read_text()
        if path.name != "test_architecture.py" and ("DESIGN.md" in text or "../shared" in text):
            bad.append(str(path.relative_to(repo)))
    assert not bad, bad

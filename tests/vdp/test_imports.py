"""activeslam.vdp imports nothing else of the project (DESIGN.md: arrows point right)."""

import ast
from pathlib import Path

import activeslam.vdp as vdp

ALLOWED_TOP = {
    "torch", "numpy", "math", "collections", "typing", "__future__", "contextlib", "contextvars",
    "copy", "warnings",
    "activeslam",
}  # fmt: skip


def test_vdp_imports_only_itself_torch_numpy_math():
    root = Path(vdp.__file__).parent
    for path in root.glob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            names = []
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                names = [node.module or ""]
            for name in names:
                assert name.split(".")[0] in ALLOWED_TOP, f"{path.name}: {name}"
                if name.startswith("activeslam"):
                    assert name.startswith("activeslam.vdp"), f"{path.name}: {name}"


def test_public_api():
    for name in [
        "Gaussian",
        "VDPSequential",
        "VDPLinear",
        "VDPConv2d",
        "VDPMaxPool2d",
        "VDPFlatten",
        "VDPBatchNorm2d",
        "VDPDropout",
        "VDPSoftmax",
        "VDPReLU",
        "VDPELU",
        "VDPTanh",
        "VDPSigmoid",
        "VDPActivation",
        "VDPExactReLU",
        "kl_divergence",
        "gaussian_nll",
        "elbo",
        "thesis_code_actor",
        "thesis_text_actor",
    ]:
        assert name in vdp.__all__ and hasattr(vdp, name)

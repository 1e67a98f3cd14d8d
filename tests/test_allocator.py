"""activeslam.allocator: large blocks come from the heap once tuned (glibc's own count)."""

from __future__ import annotations

import os
import platform
import subprocess
import sys

import pytest


def _glibc_version() -> tuple[int, ...]:
    name, version = platform.libc_ver()
    if not sys.platform.startswith("linux") or name != "glibc" or not version:
        return ()
    return tuple(int(x) for x in version.split(".")[:2])


pytestmark = pytest.mark.skipif(
    _glibc_version() < (2, 33), reason="needs glibc >= 2.33 (mallinfo2)"
)

# mallinfo2().hblks is glibc's number of blocks it currently holds as separate mmaps
_PROBE = """
import ctypes, sys
from activeslam.allocator import allocator_tuned, tune_allocator
class Info(ctypes.Structure):
    _fields_ = [(n, ctypes.c_size_t) for n in ("arena", "ordblks", "smblks", "hblks",
        "hblkhd", "usmblks", "fsmblks", "uordblks", "fordblks", "keepcost")]
libc = ctypes.CDLL("libc.so.6")
libc.mallinfo2.restype = Info
libc.malloc.restype = ctypes.c_void_p
libc.free.argtypes = [ctypes.c_void_p]
applied = tune_allocator() if sys.argv[1] == "tune" else False
before = libc.mallinfo2().hblks
block = libc.malloc(64 << 20)  # above glibc's largest mmap threshold (32 MiB)
held = libc.mallinfo2().hblks - before
libc.free(block)
print(applied, allocator_tuned(), held)
"""


def _probe(mode: str, **env: str) -> list[str]:
    clean = {
        k: v for k, v in os.environ.items()
        if k != "ACTIVESLAM_MALLOC" and not k.startswith("MALLOC_")
        and k not in ("GLIBC_TUNABLES", "LD_PRELOAD")
    }  # fmt: skip
    out = subprocess.run(
        [sys.executable, "-c", _PROBE, mode],
        capture_output=True, text=True, check=True, env={**clean, **env},
    )  # fmt: skip
    return out.stdout.split()


def test_glibc_maps_a_large_block_by_default():
    assert _probe("plain") == ["False", "False", "1"]


def test_tuned_allocator_serves_it_from_the_heap():
    assert _probe("tune") == ["True", "True", "0"]


def test_environment_variable_turns_it_off():
    assert _probe("tune", ACTIVESLAM_MALLOC="default") == ["False", "False", "1"]


def test_benchmark_option_reports_the_setting_in_effect():
    """apply_allocator_option: "tuned" tunes, "default" does not, and the environment switch
    overrides "tuned"; what it reports agrees with allocator_tuned() each time."""
    code = (
        "import sys; from activeslam.allocator import apply_allocator_option, allocator_tuned;"
        "print(apply_allocator_option(sys.argv[1]), allocator_tuned())"
    )
    clean = {k: v for k, v in os.environ.items() if k not in ("ACTIVESLAM_MALLOC", "LD_PRELOAD")}
    for choice, expect in (("tuned", "tuned True"), ("default", "default False")):
        out = subprocess.run(
            [sys.executable, "-c", code, choice],
            capture_output=True, text=True, check=True, env=clean,
        )  # fmt: skip
        assert out.stdout.split() == expect.split()
    off = subprocess.run(
        [sys.executable, "-c", code, "tuned"],
        capture_output=True, text=True, check=True, env={**clean, "ACTIVESLAM_MALLOC": "default"},
    )  # fmt: skip
    assert off.stdout.split() == ["default", "False"]  # asked for, but switched off

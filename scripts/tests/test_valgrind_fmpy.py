"""1000 FMPy FMU2Slave cycles under valgrind memcheck: no error and no definitely lost block
whose allocation stack passes through the FMU's shared library.

Python itself reports "possibly lost" and a few definitely lost blocks of its own, so the
valgrind output is parsed and only records with a frame in VehicleBridge.so (or a ``vbi::``
symbol, or unknown code right below the allocator: the unloaded library) count. This found
a 4 KiB leak per load of the library (the cached variable table), fixed in
src/fmi2/variables.rs (``guid``). ``PYTHONMALLOC=malloc`` makes Python's allocations visible to valgrind.
``VBI_VALGRIND_CYCLES`` changes the number of cycles. Skipped without valgrind unless ``CI``
is set (CI must install valgrind).
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

SCRIPT = Path(__file__).resolve().parent.parent / "valgrind" / "fmpy_cycles.py"
OURS = re.compile(r"VehicleBridge|vbi::")


# The library is unloaded before valgrind's leak check (FMPy dlcloses it in freeInstance),
# so frames of ours then appear as "???": a record whose first frame after the allocator is
# unknown code counts as ours too (Python's and numpy's frames are symbolized).
ALLOC = re.compile(r"^\s*at 0x[0-9A-F]+: (malloc|calloc|realloc|memalign|posix_memalign|aligned_alloc)")
UNKNOWN = re.compile(r"^\s*by 0x[0-9A-F]+: \?\?\?\s*$")


def ours(block: str) -> bool:
    if OURS.search(block):
        return True
    lines = block.splitlines()
    for i, line in enumerate(lines[:-1]):
        if ALLOC.match(line):
            return bool(UNKNOWN.match(lines[i + 1]))
    return False


def records(log: str) -> list[str]:
    """Valgrind's messages, one string per block (blocks are separated by a bare '==pid==')."""
    blocks, cur = [], []
    for line in log.splitlines():
        body = re.sub(r"^==\d+==\s?", "", line)
        if not body.strip():
            if cur:
                blocks.append("\n".join(cur))
            cur = []
        else:
            cur.append(body)
    if cur:
        blocks.append("\n".join(cur))
    return blocks


def test_fmpy_cycles_under_valgrind(fmu_path, tmp_path):
    if not shutil.which("valgrind"):
        if os.environ.get("CI"):
            pytest.fail("valgrind is not installed (apt-get install valgrind)")
        pytest.skip("valgrind not installed")
    cycles = int(os.environ.get("VBI_VALGRIND_CYCLES", "1000"))
    log = tmp_path / "valgrind.log"
    env = dict(os.environ, PYTHONMALLOC="malloc")
    out = subprocess.run(
        ["valgrind", "--tool=memcheck", "--leak-check=full", "--show-leak-kinds=definite",
         "--errors-for-leak-kinds=definite", "--num-callers=40", f"--log-file={log}",
         sys.executable, str(SCRIPT), str(fmu_path), str(cycles)],
        capture_output=True, text=True, env=env, timeout=3000)
    text = log.read_text()
    assert out.returncode == 0 and f"{cycles} cycles done" in out.stdout, out.stdout + out.stderr
    blocks = records(text)
    lost = [b for b in blocks if "definitely lost" in b and "loss record" in b and ours(b)]
    errors = [b for b in blocks if re.match(r"(Invalid|Conditional|Use of uninit|Mismatched|Syscall param|Source and destination)", b) and ours(b)]
    summary = [l for l in text.splitlines() if "ERROR SUMMARY" in l or "definitely lost:" in l]
    print(f"{cycles} FMPy cycles; valgrind totals (Python included): {summary}")
    print(f"errors in our library: {len(errors)}, definitely lost records from our library: {len(lost)}")
    assert not errors, "\n\n".join(errors[:5])
    assert not lost, "\n\n".join(lost[:5])

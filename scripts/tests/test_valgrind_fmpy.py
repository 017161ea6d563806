"""FMPy FMU2Slave cycles (and, every other cycle of VehicleBridge and TrainBridge, FMU2Model
Model Exchange runs) under valgrind memcheck, taking VehicleBridge.fmu, Bridge.fmu,
Vehicle2DOF.fmu and TrainBridge.fmu in turn (cycle i runs model i % 4, in one valgrind process),
and ``VBI_VALGRIND_CYCLES3`` FMI 3.0 cycles spread among them, the FMI 3.0 FMUs
(target/fmu/fmi3/, FMU3Slave, and FMU3Model every other cycle of the closed models) in turn: no error and no definitely lost block whose allocation stack passes through the FMUs' shared
library.

Python itself reports "possibly lost" and a few definitely lost blocks of its own, so the
valgrind output is parsed and only records with a frame in VehicleBridge.so, Bridge.so,
Vehicle2DOF.so or TrainBridge.so (the same library under the FMUs' names), or a ``vbi::`` symbol,
or unknown
code right below the allocator (the unloaded library) count. This found
a 4 KiB leak per load of the library (the cached variable table), fixed in
src/fmi2/variables.rs (``guid``). ``PYTHONMALLOC=malloc`` makes Python's allocations visible to valgrind.
``VBI_VALGRIND_CYCLES`` is the total number of cycles: default 120 (30 per model), ``make test``
120, ``make soak`` 500 (125 per model); ``VBI_VALGRIND_CYCLES3`` the FMI 3.0 cycles: default a
quarter of those, ``make test`` 40, ``make soak`` 125 (they call the same instance code through
the FMI 3.0 layer, and each costs about three FMI 2.0 cycles under valgrind); ``CI`` does not
change them. Skipped without valgrind
unless ``CI`` is set (CI must install valgrind).
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest

from conftest import _cargo

SCRIPT = Path(__file__).resolve().parent.parent / "valgrind" / "fmpy_cycles.py"
OURS = re.compile(r"\b(?:VehicleBridge|Bridge|Vehicle2DOF|TrainBridge)\.so\b|vbi::")
MODELS = ("VehicleBridge", "Bridge", "Vehicle2DOF", "TrainBridge")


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


def test_ours_matches_the_frames_of_every_fmu():
    """The filter counts a record with a frame in any of the FMUs' libraries."""
    for name in MODELS:
        frame = f"   by 0x4A1B2C3: fmi2DoStep (in /tmp/tmpx/binaries/linux64/{name}.so)"
        assert ours(f"16 bytes in 1 blocks are definitely lost in loss record 1 of 9\n{frame}")
    assert ours("   by 0x4A1B2C3: vbi::fmi2::part::Part::build (part.rs:812)")
    python = ("16 bytes in 1 blocks are definitely lost in loss record 2 of 9\n"
              "   at 0x483B7F3: malloc (vg_replace_malloc.c:309)\n"
              "   by 0x5A0E1D2: PyObject_Malloc (obmalloc.c:1)\n"
              "   by 0x5A0E1D9: _ctypes_callproc (in /usr/lib/python3/_ctypes.so)")
    assert not ours(python)
    unloaded = ("8 bytes in 1 blocks are definitely lost in loss record 3 of 9\n"
                "   at 0x483B7F3: malloc (vg_replace_malloc.c:309)\n"
                "   by 0x6F1A2B3: ???")
    assert ours(unloaded)


@pytest.fixture(scope="session")
def all_fmus(fmu_path):
    """VehicleBridge.fmu and, next to it (fmu-build writes them all), the other FMUs."""
    paths = [fmu_path.parent / f"{name}.fmu" for name in MODELS]
    if not all(p.exists() for p in paths):
        _cargo("run", "--release", "-p", "fmu-build")
    assert all(p.exists() for p in paths), paths
    return paths


@pytest.fixture(scope="session")
def all_fmi3_fmus(all_fmus):
    """The FMI 3.0 FMUs fmu-build writes into target/fmu/fmi3/."""
    paths = [all_fmus[0].parent / "fmi3" / f"{name}.fmu" for name in MODELS]
    if not all(p.exists() for p in paths):
        _cargo("run", "--release", "-p", "fmu-build")
    assert all(p.exists() for p in paths), paths
    return paths


def test_fmpy_cycles_under_valgrind(all_fmus, all_fmi3_fmus, tmp_path):
    if not shutil.which("valgrind"):
        if os.environ.get("CI"):
            pytest.fail("valgrind is not installed (apt-get install valgrind)")
        pytest.skip("valgrind not installed")
    cycles = int(os.environ.get("VBI_VALGRIND_CYCLES", "120"))
    cycles3 = int(os.environ.get("VBI_VALGRIND_CYCLES3", str(-(-cycles // 4))))
    log = tmp_path / "valgrind.log"
    env = dict(os.environ, PYTHONMALLOC="malloc")
    t0 = time.monotonic()
    out = subprocess.run(
        ["valgrind", "--tool=memcheck", "--leak-check=full", "--show-leak-kinds=definite",
         "--errors-for-leak-kinds=definite", "--num-callers=40", f"--log-file={log}",
         sys.executable, str(SCRIPT), *map(str, all_fmus), *map(str, all_fmi3_fmus), str(cycles),
         f"--fmi3-cycles={cycles3}"],
        capture_output=True, text=True, env=env, timeout=3000)
    seconds = time.monotonic() - t0
    text = log.read_text()
    assert out.returncode == 0 and f"{cycles} cycles done" in out.stdout, out.stdout + out.stderr
    # Each FMU ran its share of the cycles.
    for k, name in enumerate(MODELS):
        share = len(range(k, cycles, len(MODELS)))
        assert f"fmpy_cycles: {name}: {share} cycles" in out.stdout, out.stdout
        # Every other cycle of the closed models also runs Model Exchange (FMU2Model).
        me_runs = len(range(0, share, 2)) if name in ("VehicleBridge", "TrainBridge") else 0
        runs = f"{share} cycles ({me_runs} with Model Exchange)"
        assert f"fmpy_cycles: {name}: {runs}" in out.stdout, out.stdout
        # The FMI 3.0 FMUs took their turns of the FMI 3.0 cycles, FMU3Model in every other.
        share3 = len(range(k, cycles3, len(MODELS)))
        me3 = len(range(0, share3, 2)) if name in ("VehicleBridge", "TrainBridge") else 0
        runs3 = f"{share3} cycles ({me3} with Model Exchange)"
        assert f"fmpy_cycles: {name} (FMI 3.0): {runs3}" in out.stdout, out.stdout
    blocks = records(text)
    lost = [b for b in blocks if "definitely lost" in b and "loss record" in b and ours(b)]
    errors = [b for b in blocks if re.match(r"(Invalid|Conditional|Use of uninit|Mismatched|Syscall param|Source and destination)", b) and ours(b)]
    summary = [l for l in text.splitlines() if "ERROR SUMMARY" in l or "definitely lost:" in l]
    per_model = [l for l in out.stdout.splitlines() if l.startswith("fmpy_cycles: ")]
    print(f"{cycles} FMPy cycles and {cycles3} FMI 3.0 cycles in {seconds:.0f} s ({'; '.join(per_model)}); "
          f"valgrind totals (Python included): {summary}")
    print(f"errors in our library: {len(errors)}, definitely lost records from our library: {len(lost)}")
    assert not errors, "\n\n".join(errors[:5])
    assert not lost, "\n\n".join(lost[:5])

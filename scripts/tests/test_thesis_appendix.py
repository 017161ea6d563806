"""The thesis' Appendix A code (scripts/thesis_appendix.py) on the thesis-appendix case.

Measured (dt = 0.01/omega_1 = 1.319e-3 s, 8343 steps): as printed 6.793e-2 m, both defects
fixed 2.5683e-3 m, ``vbi simulate --set contact.totalDerivative=false`` 2.5683e-3 m
(relative difference 1.4e-5), static M g L^3/(48 EI) 2.525e-3 m.  So "as printed" is
26.4x too large.  The bands below keep a margin around those numbers.

The both-fixed tolerance (0.5 %) is generous.  The lagged explicit scheme is first order in
dt for the contact forces (Q at step t+1 from the state at step t, backward-difference rates),
but this vehicle is soft (2k = 1e4 N/m against a beam stiffness 48EI/L^3 = 5.4e5 N/m): the
contact forces stay within 0.08 % of M g/2, so the lag error is multiplied by a tiny dQ.  The
measured peak differs from vbi by 1.4e-5, 6.9e-5, 3.0e-4 (relative) at dt, 2 dt, 4 dt.
Runtime: two runs of ~10-15 s each, in parallel.
"""

from __future__ import annotations

import csv
import subprocess
import sys
from pathlib import Path

import pytest

SCRIPT = Path(__file__).resolve().parent.parent / "thesis_appendix.py"


def _read(path: Path) -> dict[str, dict[str, str]]:
    with open(path, newline="") as f:
        return {r["variant"]: r for r in csv.DictReader(f)}


@pytest.fixture(scope="module")
def peaks(tmp_path_factory) -> dict[str, dict[str, str]]:
    d = tmp_path_factory.mktemp("thesis_appendix")
    runs = {
        "printed": [sys.executable, str(SCRIPT), "--out", str(d / "printed.csv")],
        "fixed": [sys.executable, str(SCRIPT), "--fix-mode-sum", "--fix-duhamel", "--vbi",
                  "--out", str(d / "fixed.csv")],
    }
    procs = {k: subprocess.Popen(c, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
             for k, c in runs.items()}
    for k, p in procs.items():
        out, err = p.communicate(timeout=600)
        assert p.returncode == 0, f"{runs[k]} failed:\n{out}\n{err}"
    rows = _read(d / "printed.csv")
    rows.update(_read(d / "fixed.csv"))
    return rows


def test_as_printed_overstates_deflection(peaks):
    printed = float(peaks["as_printed"]["peak_w_mid"])
    fixed = float(peaks["both_fixed"]["peak_w_mid"])
    static = float(peaks["static_MgL3_48EI"]["peak_w_mid"])
    assert peaks["as_printed"]["stable"] == "True" and peaks["both_fixed"]["stable"] == "True"
    assert static == pytest.approx(2.52e-3, rel=5e-3)
    # measured 26.45; the mode-sum doubling alone gives ~16x (mode 1 counted 16 times)
    assert 22.0 < printed / fixed < 31.0
    # the repaired scheme is a plausible moving-load answer: a few % above static
    assert 1.0 < fixed / static < 1.05


def test_both_fixed_matches_vbi(peaks):
    if "vbi_totalDerivative_false" not in peaks:
        pytest.skip("target/release/vbi missing and `cargo build --release --bin vbi` failed")
    fixed = float(peaks["both_fixed"]["peak_w_mid"])
    ours = float(peaks["vbi_totalDerivative_false"]["peak_w_mid"])
    assert fixed == pytest.approx(ours, rel=5e-3)  # measured 1.4e-5
    assert float(peaks["both_fixed"]["t_peak"]) == pytest.approx(
        float(peaks["vbi_totalDerivative_false"]["t_peak"]), abs=0.05)

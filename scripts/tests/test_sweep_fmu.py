"""``scripts/sweep_fmu.py`` (FMPy + Dask LocalCluster) agrees with ``vbi sweep``.

Both sample each run at t_i = i*h and t_end on the same internal grid, so they agree to the
13 printed digits; the contract asks for 1e-6 relative.
"""

from __future__ import annotations

import subprocess
from pathlib import Path

import numpy as np
import pytest

import sweep_fmu
from conftest import read_csv

CONTRACT = sweep_fmu.SWEEP_COLUMNS[:10]
REL = 1e-6


def vbi_sweep(vbi_bin: Path, out: Path, speeds: str, free_vibration: float,
              sets: tuple[str, ...] = ()) -> dict[str, np.ndarray]:
    cmd = [str(vbi_bin), "sweep", "--preset", "train-bridge", "--speeds", speeds,
           "--free-vibration", repr(free_vibration), "--out", str(out)]
    for s in sets:
        cmd += ["--set", s]
    subprocess.run(cmd, check=True, capture_output=True)
    header = out.read_text().splitlines()[0]
    assert header.startswith(",".join(CONTRACT))
    return read_csv(out)


def assert_agree(fmu: dict[str, np.ndarray], vbi: dict[str, np.ndarray]) -> None:
    for col in CONTRACT:
        a, b = fmu[col], vbi[col]
        assert a.shape == b.shape == (3,), col
        scale = np.maximum(np.abs(a), np.abs(b))
        rel = np.max(np.abs(a - b) / scale)
        assert rel <= REL, f"{col}: relative difference {rel:.3g}\nFMU {a}\nvbi {b}"
    # The same grid: the same step and end time.
    np.testing.assert_array_equal(fmu["t_end"], vbi["t_end"])
    np.testing.assert_allclose(fmu["step"], vbi["step"], rtol=1e-15)


def test_sweep_fmu_matches_vbi_sweep(vbi_bin, fmu_path, tmp_path):
    """The command line on a 3-speed sweep with its default in-process LocalCluster and the
    automatic step (the Python mirror of the Rust rule is checked by the step column)."""
    vbi = vbi_sweep(vbi_bin, tmp_path / "vbi.csv", "40:120:40", 0.5)
    out = tmp_path / "fmu.csv"
    rc = sweep_fmu.main(["--fmu", str(fmu_path), "--preset", "train-bridge",
                         "--speeds", "40:120:40", "--free-vibration", "0.5",
                         "--out", str(out), "--workers", "2"])
    assert rc == 0
    assert out.read_text().splitlines()[0] == ",".join(sweep_fmu.SWEEP_COLUMNS)
    assert_agree(read_csv(out), vbi)


@pytest.mark.parametrize("mode", ["explicit-step", "steps-from"])
def test_sweep_fmu_explicit_grids(vbi_bin, fmu_path, tmp_path, mode):
    """``--set solver.step=H`` on both sides, or the per-speed step taken from vbi's CSV."""
    sets = ("solver.step=4e-4",) if mode == "explicit-step" else ("beam.modes=8",)
    vbi_csv = tmp_path / "vbi.csv"
    vbi = vbi_sweep(vbi_bin, vbi_csv, "25:75:25", 1.0, sets)
    md = __import__("fmpy").read_model_description(str(fmu_path))
    values = sweep_fmu.model_values("train-bridge", sets, md)
    steps = sweep_fmu.read_steps(vbi_csv) if mode == "steps-from" else None
    rows = sweep_fmu.run_sweep(fmu_path, sweep_fmu.parse_speeds("25:75:25"), values, 1.0,
                               steps=steps, workers=2)
    out = sweep_fmu.write_csv(rows, tmp_path / "fmu.csv")
    assert_agree(read_csv(out), vbi)
    assert all(r["seconds"] > 0 for r in rows)


def test_speed_list_matches_vbi():
    assert sweep_fmu.parse_speeds("10:300:2")[-1] == 300.0
    assert len(sweep_fmu.parse_speeds("10:300:2")) == 146
    assert sweep_fmu.parse_speeds("0.1:0.3:0.1") == [0.1, 0.1 + 0.1, 0.1 + 2 * 0.1]
    with pytest.raises(ValueError):
        sweep_fmu.parse_speeds("1:2")



@pytest.mark.parametrize("speed,sets", [
    (50.0, ()),                                                       # beam mode 4
    (50.0, ("vehicle.stiffness=1e10",)),                              # pitch
    (50.0, ("vehicle.stiffness=1e10", "vehicle.wheelbase=0.01")),     # bounce
    (900.0, ("beam.modes=1", "vehicle.wheelbase=0.01")),              # the load's travel
    (900.0, ("beam.modes=1000",)),                                    # a quarter wave of mode N
])
def test_automatic_step_mirror_matches_vbi(vbi_bin, fmu_path, tmp_path, speed, sets):
    """The Python mirror of the automatic step equals vbi's ``step`` column wherever the
    step comes from: a beam mode, the vehicle's pitch or bounce over rigid rails, the load's
    travel."""
    csv = tmp_path / "vbi.csv"
    vbi_sweep(vbi_bin, csv, f"{speed}:{speed}:1", 0.0, sets)
    md = __import__("fmpy").read_model_description(str(fmu_path))
    values = sweep_fmu.model_values("train-bridge", sets, md)
    values["vehicle.speed"] = speed
    assert sweep_fmu.automatic_step(values) == read_csv(csv)["step"][0]

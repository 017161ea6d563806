"""plot_results.py writes non-trivial PNGs for a vbi CSV and for an FMU CSV."""

import subprocess
import sys

from conftest import SCRIPTS
import simulate_fmu

MIN_BYTES = 10_000


def test_plot_vbi_csv_hyperloop(run_vbi, vbi_bin, tmp_path):
    csv = tmp_path / "hyperloop-tube.csv"
    subprocess.run([str(vbi_bin), "simulate", "--preset", "hyperloop-tube", "--out", str(csv)],
                   check=True, capture_output=True)
    outdir = tmp_path / "png"
    subprocess.run([sys.executable, str(SCRIPTS / "plot_results.py"), str(csv),
                    "--preset", "hyperloop-tube", "--outdir", str(outdir)], check=True)
    names = {p.name: p.stat().st_size for p in outdir.glob("*.png")}
    expected = {f"hyperloop-tube_{s}.png" for s in ("w_mid", "forces", "w_mid_forced",
                                                      "forces_forced")}
    assert set(names) == expected
    small = {n: s for n, s in names.items() if s <= MIN_BYTES}
    assert not small, f"PNGs too small: {small}"


def test_plot_fmu_csv(fmu_path, tmp_path):
    result = simulate_fmu.simulate(fmu_path, preset="train-bridge", step=1e-2)
    csv = simulate_fmu.write_csv(result, tmp_path / "train.csv")
    outdir = tmp_path / "png"
    import plot_results
    paths = plot_results.plot(csv, outdir, preset="train-bridge")
    assert [p.name for p in paths] == ["train_w_mid.png", "train_forces.png"]
    assert all(p.stat().st_size > MIN_BYTES for p in paths)

"""FMPy simulations of the FMU equal `vbi simulate` and do not depend on the communication step.

Tolerances, relative to each column's maximum absolute value:

* FMU vs vbi: 1e-9. Both run the same Rust code on the same internal grid and interpolate to
  the same output times, so the doubles agree; the only difference is vbi's CSV printing
  (13 significant digits for the outputs, 10 for time, x_rear and x_front, i.e. a rounding
  error of at most 5e-10 of the value). 1e-9 covers that with margin and nothing else.
* Step 1e-2 vs 1e-3 vs 1e-4 s: 1e-6, the FMU's documented contract (the physics runs on its
  own internal grid, independent of the communication points, and interpolates). In fact
  they agree to round-off; the observed deviation is printed.
"""

import numpy as np
import pytest

from conftest import PRESETS
import simulate_fmu

COMM_STEP = 1e-3


def _max_rel_dev(a: np.ndarray, b: np.ndarray) -> float:
    scale = max(float(np.max(np.abs(b))), float(np.max(np.abs(a))), 1e-300)
    return float(np.max(np.abs(a - b))) / scale


@pytest.mark.parametrize("preset", PRESETS)
def test_fmu_equals_vbi(preset, fmu_path, run_vbi):
    t_end = simulate_fmu.default_end_time(simulate_fmu.preset_values(preset))
    fmu = simulate_fmu.simulate(fmu_path, preset=preset, step=COMM_STEP, stop_time=t_end)
    ref = run_vbi(preset, t_end=t_end, interval=COMM_STEP)
    assert len(fmu) == len(ref["time"]), "different output times"
    common = [c for c in fmu.dtype.names if c in ref]
    assert set(common) == set(simulate_fmu.CSV_COLUMNS)
    devs = {c: _max_rel_dev(np.asarray(fmu[c], float), ref[c]) for c in common}
    print(f"{preset}: max relative deviation FMU vs vbi per column: "
          + ", ".join(f"{c}={d:.1e}" for c, d in devs.items()))
    bad = {c: d for c, d in devs.items() if d > 1e-9}
    assert not bad, f"columns differ beyond 1e-9 of their max abs: {bad}"


@pytest.mark.parametrize("preset", PRESETS)
def test_communication_step_independence(preset, fmu_path):
    t_end = simulate_fmu.default_end_time(simulate_fmu.preset_values(preset))
    steps = (1e-2, 1e-3, 1e-4)
    runs = {h: simulate_fmu.simulate(fmu_path, preset=preset, step=h, stop_time=t_end)
            for h in steps}
    coarse = runs[1e-2]
    # The coarse grid's regular points k*1e-2 are points of the finer grids too (index k*10,
    # k*100); the last row of each run is the clipped stop time.
    k = np.arange(len(coarse) - 1)
    worst = 0.0
    for h, factor in ((1e-3, 10), (1e-4, 100)):
        fine = runs[h]
        idx = np.append(k * factor, len(fine) - 1)
        np.testing.assert_allclose(fine["time"][idx], coarse["time"], rtol=0, atol=1e-12)
        for col in coarse.dtype.names:
            if col == "time":
                continue
            d = _max_rel_dev(np.asarray(fine[col][idx], float), np.asarray(coarse[col], float))
            worst = max(worst, d)
            assert d <= 1e-6, f"{col} at step {h} vs 1e-2: {d:.2e} of max abs"
    print(f"{preset}: worst relative deviation between steps 1e-2/1e-3/1e-4: {worst:.1e}")

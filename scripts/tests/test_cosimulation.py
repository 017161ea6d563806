"""Bridge.fmu + Vehicle2DOF.fmu co-simulated (scripts/cosimulate.py, FMPy FMU2Slave) reproduce
VehicleBridge.fmu, converge as the communication step shrinks, and the SSP runs in FMPy."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from conftest import REPO_ROOT, SCRIPTS, _cargo, read_csv
import cosimulate as cs
import make_ssp


@pytest.fixture(scope="session")
def split_fmus(fmu_path):
    """Bridge.fmu and Vehicle2DOF.fmu (fmu-build writes them next to VehicleBridge.fmu)."""
    if not (cs.BRIDGE_FMU.exists() and cs.VEHICLE_FMU.exists()):
        _cargo("run", "--release", "-p", "fmu-build")
    assert cs.BRIDGE_FMU.exists() and cs.VEHICLE_FMU.exists()
    return cs.BRIDGE_FMU, cs.VEHICLE_FMU


def run(preset, step, scheme, extrapolate, sets=()):
    values = cs.parameter_values(preset, sets)
    stop = round(cs.default_stop_time(values) / step) * step
    return cs.errors(cs.cosimulate(values, step, stop, scheme, extrapolate),
                     cs.reference(values, step, stop))


# Tolerances of the brief: peak w_mid and peak Q within 1 % at H = 1e-3 s and 0.1 % at
# 1e-4 s (measured: at most 2e-5 and 5e-6, see the README table).
@pytest.mark.parametrize("extrapolate", [False, True], ids=["hold", "extrapolate"])
@pytest.mark.parametrize("scheme", cs.SCHEMES)
@pytest.mark.parametrize("step,tol", [(1e-3, 1e-2), (1e-4, 1e-3)])
@pytest.mark.parametrize("preset", ["train-bridge", "hyperloop-tube"])
def test_cosimulation_matches_vehicle_bridge(split_fmus, preset, step, tol, scheme, extrapolate):
    e = run(preset, step, scheme, extrapolate)
    assert e["peak_w_mid_rel_err"] < tol, e
    assert e["peak_Q_rel_err"] < tol, e
    # The whole w_mid history, not only its peak (measured: <= 6e-5 of the peak).
    assert e["max_abs_err_w_mid_rel"] < 10 * tol, e


@pytest.mark.parametrize("scheme", cs.SCHEMES)
def test_cosimulation_converges_as_the_step_shrinks(split_fmus, scheme):
    """Same internal step for all three FMUs (2.5e-5 s divides every H), so what is left is
    the coupling error: first order when inputs are held, far smaller with extrapolation."""
    sets = ("solver.step=2.5e-5",)
    steps = [8e-4, 4e-4, 2e-4, 1e-4]
    held = [run("hyperloop-tube", h, scheme, False, sets) for h in steps]
    ex = [run("hyperloop-tube", h, scheme, True, sets) for h in steps]
    q_held = [e["max_abs_err_Q_rel_dynamic"] for e in held]
    q_ex = [e["max_abs_err_Q_rel_dynamic"] for e in ex]
    assert all(b < a for a, b in zip(q_held, q_held[1:])), q_held
    orders = cs.observed_orders(steps, q_held)
    assert 0.8 < orders[0] < 1.3, orders
    assert all(b <= a * 1.001 for a, b in zip(q_ex, q_ex[1:])), q_ex
    assert q_ex[0] < 0.1 * q_held[0], (q_ex, q_held)
    w_held = [e["max_abs_err_w_mid"] for e in held]
    assert all(b < a for a, b in zip(w_held, w_held[1:])), w_held


def test_cli_csv_and_order_study(split_fmus, tmp_path):
    out = tmp_path / "co.csv"
    text = subprocess.run(
        [sys.executable, str(SCRIPTS / "cosimulate.py"), "--preset", "hyperloop-tube",
         "--scheme", "jacobi", "--extrapolate", "--step", "1e-3", "--stop-time", "0.2",
         "--out", str(out)], check=True, capture_output=True, text=True).stdout
    assert "peak_w_mid_rel_err" in text and "peak_Q_rel_err" in text
    header = out.read_text().splitlines()[0].split(",")
    assert header[:6] == ["time", "Q1", "Q2", "w_mid", "u", "theta"]
    data = read_csv(out)
    assert len(data["time"]) == 201 and abs(data["time"][-1] - 0.2) < 1e-12
    prefix = tmp_path / "study"
    subprocess.run(
        [sys.executable, str(SCRIPTS / "cosimulate.py"), "--preset", "hyperloop-tube",
         "--order-study", "2e-3,1e-3", "--stop-time", "0.2", "--study-out", str(prefix)],
        check=True, capture_output=True, text=True)
    assert prefix.with_suffix(".png").stat().st_size > 1000
    lines = prefix.with_suffix(".csv").read_text().splitlines()
    assert lines[0].startswith("scheme,extrapolate,step") and len(lines) == 1 + 2 * 2 * 2


def test_partial_derivative_wiring(split_fmus):
    """contact.totalDerivative=false: the master wires load[i].velocityPartial."""
    e = run("hyperloop-tube", 1e-4, "gauss-seidel", True, ("contact.totalDerivative=false",))
    assert e["peak_w_mid_rel_err"] < 1e-3 and e["peak_Q_rel_err"] < 1e-3, e


def test_ssp_runs_with_fmpy(split_fmus, tmp_path):
    """The SSP validates against FMPy's SSP 1.0 schema and runs in fmpy.ssp.simulation;
    FMPy's master passes no input derivatives, so it reproduces VehicleBridge with
    contact.totalDerivative=false (first order in the step)."""
    from fmpy.ssp.simulation import simulate_ssp
    from fmpy.ssp.ssd import read_ssd

    ssp = make_ssp.make_ssp(tmp_path / "VehicleBridgeCoupled.ssp", "hyperloop-tube")
    ssd = read_ssd(str(ssp), validate=True)
    assert {c.name for c in ssd.system.elements} == {"Bridge", "Vehicle2DOF"}
    assert len(ssd.system.connections) == 8
    params = ssd.system.parameterBindings[0].parameterValues[0]
    res = simulate_ssp(str(ssp), stop_time=0.5, step_size=1e-4, parameter_set=params)
    values = cs.parameter_values("hyperloop-tube", ["contact.totalDerivative=false"])
    ref = cs.reference(values, 1e-4, 0.5)
    for a, b in (("Bridge.w_mid", "w_mid"), ("Vehicle2DOF.Q1", "Q1"), ("Vehicle2DOF.Q2", "Q2")):
        peak, peak_ref = np.abs(res[a]).max(), np.abs(ref[b]).max()
        assert abs(peak - peak_ref) < 1e-3 * peak_ref, (a, peak, peak_ref)


def test_make_ssp_cli_writes_target(split_fmus):
    out = subprocess.run([sys.executable, str(SCRIPTS / "make_ssp.py")], check=True,
                         capture_output=True, text=True).stdout.strip()
    assert out == str(REPO_ROOT / "target" / "fmu" / "VehicleBridgeCoupled.ssp")

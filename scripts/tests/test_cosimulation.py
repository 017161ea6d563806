"""Bridge.fmu + Vehicle2DOF.fmu co-simulated (scripts/cosimulate.py, FMPy FMU2Slave) reproduce
VehicleBridge.fmu, with or without input derivatives, converge as the communication step
shrinks, and the SSP runs in FMPy and reproduces VehicleBridge's default."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from conftest import PRESETS, REPO_ROOT, SCRIPTS, _cargo, read_csv
import cosimulate as cs
import make_ssp


@pytest.fixture(scope="session")
def split_fmus(fmu_path):
    """Bridge.fmu and Vehicle2DOF.fmu (fmu-build writes them next to VehicleBridge.fmu)."""
    if not (cs.BRIDGE_FMU.exists() and cs.VEHICLE_FMU.exists()):
        _cargo("run", "--release", "-p", "fmu-build")
    assert cs.BRIDGE_FMU.exists() and cs.VEHICLE_FMU.exists()
    return cs.BRIDGE_FMU, cs.VEHICLE_FMU


def run(preset, step, scheme, extrapolate, sets=(), input_derivatives=True, reference_sets=(),
        stop=None):
    values = cs.parameter_values(preset, sets)
    if stop is None:
        stop = round(cs.default_stop_time(values) / step) * step
    return cs.errors(cs.cosimulate(values, step, stop, scheme, extrapolate,
                                   input_derivatives=input_derivatives),
                     cs.reference(cs.parameter_values(preset, tuple(sets) + tuple(reference_sets)),
                                  step, stop))


# Tolerances of the brief: peak w_mid and peak Q within 1 % at H = 1e-3 s and 0.1 % at
# 1e-4 s (measured: at most 2e-5 and 5e-6, see docs/coupling.md).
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
    the coupling error: first order when inputs are held, far smaller with extrapolation.
    Up to the rear axle's exit (on the grid of the largest H): after it VehicleBridge.fmu
    evaluates the free vibration in closed form while Bridge.fmu steps it, which would add
    Bridge's own integration error (about 5e-10 m here) to the coupling's."""
    sets = ("solver.step=2.5e-5",)
    steps = [8e-4, 4e-4, 2e-4, 1e-4]
    stop = cs.crossing_stop_time(cs.parameter_values("hyperloop-tube", sets), steps[0])
    held = [run("hyperloop-tube", h, scheme, False, sets, stop=stop) for h in steps]
    ex = [run("hyperloop-tube", h, scheme, True, sets, stop=stop) for h in steps]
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


def test_fine_reference_error_does_not_grow_as_the_step_shrinks(split_fmus, vbi_bin):
    """hyperloop-tube, Gauss-Seidel + extrapolation, automatic internal steps: against vbi at
    a fixed step h_ref = 1e-4/12 the error shrinks as H shrinks (see docs/coupling.md for the
    figures, and for VehicleBridge.fmu as the reference)."""
    values = cs.parameter_values("hyperloop-tube", [])
    steps = [1e-3, 1e-4]
    stop = round(cs.default_stop_time(values) / steps[0]) * steps[0]
    fine = cs.reference_step(values, steps)
    assert fine == pytest.approx(1e-4 / 10) and fine <= cs.internal_step(values) / 10
    fmu, ref = [], []
    for h in steps:
        co = cs.cosimulate(values, h, stop, "gauss-seidel", True)
        fmu.append(cs.errors(co, cs.reference(values, h, stop)))
        ref.append(cs.errors(co, cs.fine_reference(values, h, stop, fine)))
    w = [e["max_abs_err_w_mid_rel"] for e in ref]
    assert w[1] < w[0], w
    assert ref[1]["peak_w_mid_rel_err"] < ref[0]["peak_w_mid_rel_err"], ref
    assert ref[1]["max_abs_err_Q_rel_dynamic"] <= ref[0]["max_abs_err_Q_rel_dynamic"], ref
    # The two references agree to VehicleBridge's own discretization error at its automatic
    # step (1.72e-4 s: their errors differ by 5.7e-7 and 4.1e-7 of peak w_mid, measured
    # 2026-12-22; at 8.6e-5 s, ρ∞ = 0.5, up to 7.8e-5).
    for a, b in zip(fmu, ref):
        assert abs(a["max_abs_err_w_mid_rel"] - b["max_abs_err_w_mid_rel"]) < 1e-4, (fmu, ref)


def test_internal_step_and_reference_step():
    values = cs.parameter_values("hyperloop-tube", [])
    # 100 steps per period of the load's travel at the default rho_inf = 0.8 (200 below).
    assert cs.internal_step(values) == pytest.approx(1.7218421874795334e-04, rel=1e-12)
    assert cs.internal_step(cs.parameter_values("hyperloop-tube", ["solver.rhoInfinity=0.5"])) \
        == pytest.approx(8.609210937397667e-05, rel=1e-12)
    assert cs.internal_step(cs.parameter_values("hyperloop-tube", ["solver.step=2.5e-5"])) \
        == 2.5e-5
    # Below the internal step: H/10; above: the largest divisor of H below h/10.
    assert cs.reference_step(values, [1e-5]) == pytest.approx(1e-6)
    assert cs.reference_step(values, [1e-3]) == pytest.approx(1e-3 / 59)
    assert cs.reference_step(values, [1e-3], 2e-6) == 2e-6
    assert cs.step_warning(values, 2e-4, "fmu") is None
    assert "below the FMUs' internal step" in cs.step_warning(values, 1e-4, "fmu")


def test_cli_reference_fine_and_warning(split_fmus, vbi_bin, tmp_path):
    """--reference fine prints its label and the usual keys; H below the internal step
    warns on stderr (with either reference), H above does not."""
    base = [sys.executable, str(SCRIPTS / "cosimulate.py"), "--preset", "hyperloop-tube",
            "--extrapolate", "--stop-time", "0.02"]
    below = subprocess.run(base + ["--step", "5e-5", "--reference", "fine"],
                           check=True, capture_output=True, text=True)
    assert "error against vbi simulate at the fixed step 5e-06 s" in below.stdout
    assert "peak_w_mid_rel_err" in below.stdout and "max_abs_err_w_mid" in below.stdout
    assert "warning" in below.stderr and "internal step h = 0.000172184 s" in below.stderr
    fmu = subprocess.run(base + ["--step", "5e-5"], check=True, capture_output=True, text=True)
    assert "difference from VehicleBridge.fmu" in fmu.stdout
    assert "warning" in fmu.stderr and "--reference fine" in fmu.stderr
    above = subprocess.run(base + ["--step", "2e-4", "--reference", "fine"],
                           check=True, capture_output=True, text=True)
    assert "warning" not in above.stderr
    prefix = tmp_path / "study"
    study = subprocess.run(
        [sys.executable, str(SCRIPTS / "cosimulate.py"), "--preset", "hyperloop-tube",
         "--order-study", "4e-4,2e-4", "--stop-time", "0.02", "--reference", "fine",
         "--reference-step", "1e-5", "--study-out", str(prefix)],
        check=True, capture_output=True, text=True)
    assert "warning" not in study.stderr
    lines = prefix.with_suffix(".csv").read_text().splitlines()
    header = lines[0].split(",")
    assert header[:5] == ["scheme", "extrapolate", "step", "reference", "reference_step"]
    assert all(line.split(",")[3:5] == ["fine", "1e-05"] for line in lines[1:])


@pytest.mark.parametrize("scheme", cs.SCHEMES)
def test_a_master_without_input_derivatives_gets_the_default(split_fmus, scheme):
    """No fmi2SetRealInputDerivatives at all: Bridge.fmu infers the loads' speed from their
    positions, so the co-simulation matches VehicleBridge's default (total derivative) as
    closely as with dx/dt passed (measured, train-bridge, H = 1e-3 s, Gauss-Seidel: history
    of Q 7.2e-3 of its dynamic range, peak Q 1.2e-6, peak w_mid 1.1e-5), and not
    contact.totalDerivative=false (Q history 12 % of its range off)."""
    total = run("train-bridge", 1e-3, scheme, False, input_derivatives=False)
    given = run("train-bridge", 1e-3, scheme, False)
    partial = run("train-bridge", 1e-3, scheme, False, input_derivatives=False,
                  reference_sets=("contact.totalDerivative=false",))
    assert total["peak_w_mid_rel_err"] < 1e-4 and total["peak_Q_rel_err"] < 1e-5, total
    assert total["max_abs_err_Q_rel_dynamic"] < 1.05 * given["max_abs_err_Q_rel_dynamic"]
    assert total["max_abs_err_Q_rel_dynamic"] < 0.1 * partial["max_abs_err_Q_rel_dynamic"]
    assert partial["max_abs_err_Q_rel_dynamic"] > 0.1, partial


def test_no_input_derivatives_and_extrapolation_exclude_each_other(split_fmus):
    values = cs.parameter_values("hyperloop-tube", [])
    with pytest.raises(ValueError, match="cannot be combined"):
        cs.cosimulate(values, 1e-3, 0.01, "jacobi", True, input_derivatives=False)


def test_partial_derivative_wiring(split_fmus):
    """contact.totalDerivative=false: the master wires load[i].velocityPartial."""
    e = run("hyperloop-tube", 1e-4, "gauss-seidel", True, ("contact.totalDerivative=false",))
    assert e["peak_w_mid_rel_err"] < 1e-3 and e["peak_Q_rel_err"] < 1e-3, e


@pytest.fixture(scope="module")
def ssp(split_fmus, tmp_path_factory):
    return make_ssp.make_ssp(tmp_path_factory.mktemp("ssp") / "VehicleBridgeCoupled.ssp")


def test_ssp_structure(ssp):
    """The SSP validates against FMPy's SSP 1.0 schemas; it binds train-bridge, ships every
    preset as an .ssv, states its formulation (VehicleBridge's default, with or without input
    derivatives) and runs the whole crossing by default."""
    import zipfile
    from xml.etree import ElementTree

    from fmpy.ssp.ssd import read_ssd, read_ssv

    ssd = read_ssd(str(ssp), validate=True)
    assert {c.name for c in ssd.system.elements} == {"Bridge", "Vehicle2DOF"}
    assert len(ssd.system.connections) == 8
    assert "default contact.totalDerivative=true" in ssd.system.description
    assert ssd.system.parameterBindings[0].parameterValues[0].name == "train-bridge"
    sets = make_ssp.parameter_sets(ssp)
    assert set(sets) == set(PRESETS) == set(make_ssp.preset_names())
    assert [n for n, d in sets.items() if d["bound"]] == ["train-bridge"]
    for name, d in sets.items():
        assert read_ssv(str(ssp), resource=d["source"], validate=True).name == name
        values = cs.parameter_values(name, [])
        crossing = (values["beam.length"] + values["vehicle.wheelbase"]) / values["vehicle.speed"]
        assert d["stop_time"] == pytest.approx(cs.default_stop_time(values), abs=1e-6)
        assert d["stop_time"] > crossing and crossing / d["step_size"] >= 1000
    root = ElementTree.fromstring(zipfile.ZipFile(ssp).read("SystemStructure.ssd"))
    ns = {"ssd": make_ssp.SSD_NS, "ssc": make_ssp.SSC_NS, "vbi": make_ssp.VBI_NS}
    f = root.find("ssd:System/ssd:Annotations/ssc:Annotation[@type='org.vbi.formulation']"
                  "/vbi:Formulation", ns)
    for key in ("yields", "withoutInputDerivatives", "withPositionDerivatives"):
        assert f.get(key) == "contact.totalDerivative=true", key
    assert f.get("railVelocity") == "Bridge.load[i].velocity"
    assert f.get("orderInStep") == "1"
    assert {(c.startConnector, c.endConnector) for c in ssd.system.connections} >= {
        ("load[1].velocity", "rail[1].velocity"), ("load[2].velocity", "rail[2].velocity")}
    stop = float(root.find("ssd:DefaultExperiment", ns).get("stopTime"))
    assert stop == sets["train-bridge"]["stop_time"]
    # train-bridge is VehicleBridge.fmu's default: the same DefaultExperiment stop time.
    from fmpy import read_model_description
    assert stop == pytest.approx(
        float(read_model_description(str(cs.REFERENCE_FMU)).defaultExperiment.stopTime), abs=1e-5)


def ssp_peaks(ssp, preset, step=None):
    """FMPy's SSP runner over the set's whole run (at its step size or ``step``); peaks of
    w_mid, Q1, Q2 and those of VehicleBridge.fmu with contact.totalDerivative=true (its
    default) and false at the same communication points."""
    from fmpy.ssp.simulation import simulate_ssp
    from fmpy.ssp.ssd import read_ssv

    d = make_ssp.parameter_sets(ssp)[preset]
    params = read_ssv(str(ssp), resource=d["source"])
    stop, h = d["stop_time"], step or d["step_size"]
    res = simulate_ssp(str(ssp), stop_time=stop, step_size=h, parameter_set=params)
    assert res["time"][-1] + h >= stop - 1e-9
    grid_stop = round(stop / h) * h
    refs = {total: cs.reference(cs.parameter_values(
        preset, [f"contact.totalDerivative={str(total).lower()}"]), h, grid_stop)
        for total in (True, False)}
    names = (("Bridge.w_mid", "w_mid"), ("Vehicle2DOF.Q1", "Q1"), ("Vehicle2DOF.Q2", "Q2"))
    return {b: (np.abs(res[a]).max(), np.abs(refs[True][b]).max(), np.abs(refs[False][b]).max())
            for a, b in names}


@pytest.mark.parametrize("preset", PRESETS)
def test_ssp_runs_with_fmpy(ssp, preset):
    """Every shipped parameter set runs in fmpy.ssp.simulation over the whole run (crossing
    plus free vibration, the set's stop time and step size). FMPy's master passes no input
    derivatives; Bridge.fmu infers the loads' speed, so the SSP reproduces VehicleBridge's
    default (contact.totalDerivative=true) within the splitting error of held inputs, first
    order in the step: peaks within 1e-4 (measured at most 3.4e-5 for w_mid, 5.3e-5 for Q1;
    train-bridge Q1 142229.48 N against 142229.59 N, where the partial derivative gives
    142216.92 N), and w_mid (and, where the formulations differ by more than the splitting
    error, Q) closer to the total than to the partial formulation (hyperloop-tube's peak
    w_mid: 9.7e-6 against 1.5e-5; thesis-appendix's Q: its two formulations differ by less
    than the splitting error at 1e-3 s)."""
    peaks = ssp_peaks(ssp, preset)
    for name, (peak, total, partial) in peaks.items():
        assert abs(peak - total) < 1e-4 * total, (name, peak, total)
    for name in (("w_mid", "Q1", "Q2") if preset != "thesis-appendix" else ("w_mid",)):
        peak, total, partial = peaks[name]
        assert abs(peak - total) < abs(peak - partial), (preset, name, peaks[name])
    if preset == "train-bridge":
        # Here the formulations differ by 10 to 100 times the splitting error.
        for name, (peak, total, partial) in peaks.items():
            assert abs(peak - total) < 0.1 * abs(peak - partial), (name, peaks[name])


def test_ssp_converges_to_the_default_as_the_step_shrinks(ssp):
    """train-bridge at H = 1e-3 and 5e-4 s: the peak differences from VehicleBridge's default
    halve (first order; measured w_mid 3.4e-5 -> 1.6e-5, Q1 8.3e-7 -> 3.3e-7), those from
    contact.totalDerivative=false do not (3.8e-4, 4.0e-4: the formulations' difference)."""
    rel = lambda a, b: abs(a - b) / b  # noqa: E731
    coarse, fine = ssp_peaks(ssp, "train-bridge", 1e-3), ssp_peaks(ssp, "train-bridge", 5e-4)
    for name in ("w_mid", "Q1", "Q2"):
        c, f = coarse[name], fine[name]
        assert rel(f[0], f[1]) < 0.6 * rel(c[0], c[1]), (name, c, f)
        assert rel(f[0], f[2]) > 0.8 * rel(c[0], c[2]), (name, c, f)
    assert rel(coarse["Q1"][0], coarse["Q1"][1]) < 2e-6, coarse


def test_make_ssp_cli_writes_target(split_fmus):
    out = subprocess.run([sys.executable, str(SCRIPTS / "make_ssp.py")], check=True,
                         capture_output=True, text=True).stdout.strip()
    assert out == str(REPO_ROOT / "target" / "fmu" / "VehicleBridgeCoupled.ssp")

#!/usr/bin/env python3
"""Co-simulate Bridge.fmu and Vehicle2DOF.fmu with FMPy's FMU2Slave and compare with VehicleBridge.fmu.

Wiring (rear axle = load 1 = rail 1, front axle = load 2 = rail 2)::

    Vehicle2DOF x_rear, x_front        -> Bridge load[1].position, load[2].position
    Vehicle2DOF Q1, Q2                 -> Bridge load[1].force,    load[2].force
    Bridge load[1].deflection, .velocity -> Vehicle2DOF rail[1].deflection, rail[1].velocity
    Bridge load[2].deflection, .velocity -> Vehicle2DOF rail[2].deflection, rail[2].velocity

``load[i].velocity`` is the total derivative d/dt w(x_i(t), t) (VehicleBridge's default
``contact.totalDerivative=true``); with ``--set contact.totalDerivative=false`` the master wires
``load[i].velocityPartial`` instead. The total derivative needs the loads' speed: by default
the master passes the positions' derivatives dx/dt (the vehicle's output derivatives, = v) with
``fmi2SetRealInputDerivatives``; with ``--no-input-derivatives`` it passes no input derivative
at all, as FMPy's SSP runner, libcosim and most masters do, and Bridge.fmu infers each load's
speed from its positions at the last two communication points (0 over the first step, exact at
constant speed after it), which gives the same formulation.

Schemes (communication step H, points t_k = k H):

At every communication point t_k the master first exchanges all values at t_k, in the order
of the direct feed-through (declared in the model descriptions): vehicle x -> bridge positions,
bridge deflection/velocity -> vehicle rails, vehicle Q -> bridge forces. Then:

- ``jacobi``: both FMUs step from t_k with these inputs.
- ``gauss-seidel``: the vehicle steps first; the bridge then steps with the vehicle's contact
  forces at t_{k+1} (held over the step), or, with ``--extrapolate``, interpolated linearly
  between t_k and t_{k+1} (value at t_k plus derivative).
- ``--extrapolate``: the rail inputs (and in Jacobi the forces) also get the producer's
  ``fmi2GetRealOutputDerivatives`` through ``fmi2SetRealInputDerivatives``, so the FMUs
  extrapolate them linearly within the step instead of holding them.

Rows are recorded after the exchange, so outputs with direct feed-through (Q) are consistent
with their partner's state at the same instant.

Examples::

    python scripts/cosimulate.py --preset train-bridge --step 1e-3 --out out/cosim.csv
    python scripts/cosimulate.py --preset hyperloop-tube --scheme jacobi --extrapolate --step 1e-4
    python scripts/cosimulate.py --preset hyperloop-tube --order-study 4e-4,2e-4,1e-4,5e-5 \\
        --study-out out/cosim_order

The CSV has ``vbi simulate``'s columns where the two FMUs provide them
(time,Q1,Q2,w_mid,u,theta,u_rate,theta_rate,a_mid,M_mid,x_rear,x_front), then the bridge's
load deflections and velocities.

Reference (``--reference``). Printed, at the same communication points: the relative
differences of peak w_mid and peak Q (max over both axles) and the maximum absolute
differences of the w_mid, Q1, Q2, u, theta histories (keys ``peak_w_mid_rel_err``,
``max_abs_err_w_mid``, ...: the names are kept, what they measure depends on the reference):

- ``fmu`` (default): the *difference from VehicleBridge.fmu* (same parameters). VehicleBridge
  integrates on its own internal step h (``solver.step`` if > 0, else the automatic rule) and
  interpolates between its grid points whatever H is, while Bridge.fmu and Vehicle2DOF.fmu
  take sub-steps of at most their internal steps but never longer than H. So this is mostly
  the coupling error while H >= h (all three integrate with steps of about h); for H < h the
  halves integrate more finely than VehicleBridge and the difference grows towards
  VehicleBridge's own time-discretization error. Hyperloop-tube, Gauss-Seidel +
  extrapolation, h = 8.6e-5 s, max |w_mid difference| / peak w_mid: 5.4e-6, 5.2e-5, 7.7e-5
  at H = 1e-3, 1e-4, 1e-5, while VehicleBridge.fmu itself is 7.8e-5 from vbi at a 1e-6 s
  step. A warning on stderr says when H < h.
- ``fine``: the *error against a fine fixed-step solution*: ``target/release/vbi simulate``
  with the same parameters, ``--set solver.step=H_REF`` and ``--output-interval H``. H_REF
  is ``--reference-step``, by default the largest step <= min(H_min, h)/10 that divides
  H_min (H_min the smallest communication step run; h as above), so one reference step
  serves a whole order study. This error contains the halves' own time discretization too
  (their sub-steps of about h for H >= h) and shrinks as H does: same case, 7.2e-5, 2.6e-5,
  1.0e-6 at H = 1e-3, 1e-4, 1e-5 (H_REF = 1e-6 s).

Examples of the two references::

    python scripts/cosimulate.py --preset hyperloop-tube --extrapolate --step 1e-4 \\
        --reference fine
    python scripts/cosimulate.py --preset hyperloop-tube --order-study 1e-3,1e-4,1e-5 \\
        --reference fine --study-out out/cosim_order_fine
"""

from __future__ import annotations

import argparse
import math
import shutil
import subprocess
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterable, Mapping

import numpy as np

SCRIPTS = Path(__file__).resolve().parent
sys.path.insert(0, str(SCRIPTS))

import simulate_fmu  # noqa: E402
import sweep_fmu  # noqa: E402

REPO_ROOT = simulate_fmu.REPO_ROOT
FMU_DIR = REPO_ROOT / "target" / "fmu"
BRIDGE_FMU = FMU_DIR / "Bridge.fmu"
VEHICLE_FMU = FMU_DIR / "Vehicle2DOF.fmu"
REFERENCE_FMU = FMU_DIR / "VehicleBridge.fmu"
VBI = REPO_ROOT / "target" / "release" / "vbi"

VEHICLE_COLUMNS = ("Q1", "Q2", "u", "theta", "u_rate", "theta_rate", "x_rear", "x_front")
BRIDGE_COLUMNS = ("w_mid", "a_mid", "M_mid")
LOAD_COLUMNS = ("load[1].deflection", "load[1].velocity", "load[2].deflection", "load[2].velocity")
SCHEMES = ("jacobi", "gauss-seidel")
#: ``fmu``: VehicleBridge.fmu at its own internal step; ``fine``: vbi at a fine fixed step.
REFERENCES = ("fmu", "fine")
#: The default reference step is min(H_min, internal step) / FINE_FACTOR (or just below).
FINE_FACTOR = 10


class Slave:
    """One FMU2Slave with its variables by name."""

    def __init__(self, path: Path, name: str):
        from fmpy import extract, read_model_description
        from fmpy.fmi2 import FMU2Slave

        self.md = read_model_description(str(path))
        self.unzipdir = extract(str(path))
        self.vars = {v.name: v for v in self.md.modelVariables}
        self.fmu = FMU2Slave(guid=self.md.guid, unzipDirectory=self.unzipdir,
                             modelIdentifier=self.md.coSimulation.modelIdentifier,
                             instanceName=name)
        self.fmu.instantiate()

    def vr(self, names: Iterable[str]) -> list[int]:
        return [self.vars[n].valueReference for n in names]

    def set_start(self, values: Mapping[str, Any]) -> None:
        for name, value in values.items():
            v = self.vars[name]
            if v.type == "Boolean":
                self.fmu.setBoolean([v.valueReference], [bool(value)])
            elif v.type == "Integer":
                self.fmu.setInteger([v.valueReference], [int(value)])
            else:
                self.fmu.setReal([v.valueReference], [float(value)])

    def close(self) -> None:
        try:
            self.fmu.terminate()
        except Exception:  # noqa: BLE001 - e.g. not initialized after a failed call
            pass
        finally:
            self.fmu.freeInstance()
            shutil.rmtree(self.unzipdir, ignore_errors=True)


def split_values(values: Mapping[str, Any], bridge: Slave, vehicle: Slave) -> tuple[dict, dict]:
    """Parameter values for each FMU (by name; contact.* is the master's business)."""
    b = {k: v for k, v in values.items() if k in bridge.vars}
    w = {k: v for k, v in values.items() if k in vehicle.vars}
    unknown = set(values) - set(b) - set(w) - {"contact.totalDerivative"}
    if unknown:
        raise ValueError(f"unknown parameters {sorted(unknown)}")
    return b, w


def parameter_values(preset: str | Path | None, sets: Iterable[str]) -> dict[str, Any]:
    """The preset's values then the ``--set NAME=VALUE`` overrides (typed by VehicleBridge's
    model description, which holds every parameter)."""
    from fmpy import read_model_description

    values: dict[str, Any] = {}
    if preset is not None:
        values.update(simulate_fmu.preset_values(preset))
    md = read_model_description(str(REFERENCE_FMU)) if REFERENCE_FMU.exists() else None
    for s in sets:
        if md is not None:
            name, value = simulate_fmu.parse_assignment(s, md)
        else:
            name, raw = s.split("=", 1)
            value = float(raw)
        values[name] = value
    return values


def full_values(values: Mapping[str, Any]) -> dict[str, Any]:
    """Every parameter of VehicleBridge.fmu: its start values (typed), then ``values``."""
    from fmpy import read_model_description

    md = read_model_description(str(REFERENCE_FMU))
    out: dict[str, Any] = {}
    for v in md.modelVariables:
        if v.causality != "parameter" or v.start is None:
            continue
        if v.type == "Boolean":
            out[v.name] = str(v.start).lower() in ("true", "1")
        elif v.type == "Integer":
            out[v.name] = int(v.start)
        else:
            out[v.name] = float(v.start)
    out.update(values)
    return out


def default_stop_time(values: Mapping[str, Any]) -> float:
    return simulate_fmu.default_end_time(full_values(values))


def crossing_stop_time(values: Mapping[str, Any], step: float) -> float:
    """The rear axle's exit (L + W)/v [s], rounded up to a multiple of ``step``: the end of
    the order study, since after the exit VehicleBridge.fmu evaluates the free vibration in
    closed form while Bridge.fmu steps it, and the difference would no longer be the
    coupling's alone."""
    full = full_values(values)
    exit_time = (full["beam.length"] + full["vehicle.wheelbase"]) / full["vehicle.speed"]
    return math.ceil(exit_time / step - 1e-9) * step


def internal_step(values: Mapping[str, Any]) -> float:
    """VehicleBridge's internal step h [s]: ``solver.step`` if > 0, else the automatic rule
    (``sweep_fmu.automatic_step``, the Python mirror of src/physics/train.rs). Bridge.fmu and
    Vehicle2DOF.fmu take their own automatic steps (200 per period, without the travel and
    quarter-wave limits) or H, whichever is shorter."""
    full = full_values(values)
    if float(full.get("solver.step", 0.0)) > 0.0:
        return float(full["solver.step"])
    return sweep_fmu.automatic_step(full)


def reference_step(values: Mapping[str, Any], steps: Iterable[float],
                   step: float | None = None) -> float:
    """The fine reference's fixed step: ``step`` if given, else the largest step
    <= min(H_min, h)/FINE_FACTOR that divides H_min (so the reference's grid holds every
    communication point of H_min, and of any multiple of it)."""
    if step is not None:
        if not step > 0:
            raise ValueError(f"reference step must be > 0, got {step}")
        return float(step)
    h_min = min(steps)
    target = min(h_min, internal_step(values)) / FINE_FACTOR
    return h_min / math.ceil(h_min / target * (1.0 - 1e-9))


def step_warning(values: Mapping[str, Any], step: float, reference: str) -> str | None:
    """The warning for a communication step below the internal step, or None."""
    h = internal_step(values)
    if not step < h * (1.0 - 1e-9):
        return None
    text = (f"warning: communication step H = {step:g} s is below the FMUs' internal step "
            f"h = {h:.6g} s; Bridge.fmu and Vehicle2DOF.fmu then integrate with steps of H, "
            f"but VehicleBridge.fmu stays on its grid of h and interpolates")
    if reference == "fmu":
        text += (", so the difference from VehicleBridge.fmu measures VehicleBridge's own "
                 "time-discretization error, not the co-simulation's error "
                 "(use --reference fine, or --set solver.step=S with S <= H for all FMUs)")
    else:
        text += ("; the fine reference (vbi at a fixed step) is not affected")
    return text


@dataclass
class Result:
    columns: dict[str, np.ndarray]

    def __getitem__(self, k: str) -> np.ndarray:
        return self.columns[k]


def cosimulate(values: Mapping[str, Any], step: float, stop_time: float,
               scheme: str = "gauss-seidel", extrapolate: bool = False,
               bridge_fmu: Path = BRIDGE_FMU, vehicle_fmu: Path = VEHICLE_FMU,
               input_derivatives: bool = True) -> Result:
    """Run the coupled system; every communication point is a row. With
    ``input_derivatives=False`` the master calls ``fmi2SetRealInputDerivatives`` never (not
    with ``extrapolate``, which passes output derivatives as input derivatives)."""
    if scheme not in SCHEMES:
        raise ValueError(f"unknown scheme {scheme!r} (known: {', '.join(SCHEMES)})")
    if extrapolate and not input_derivatives:
        raise ValueError("extrapolation passes input derivatives: it cannot be combined with "
                         "no input derivatives")
    n = int(round(stop_time / step))
    if n < 1 or abs(n * step - stop_time) > 1e-9 * max(1.0, stop_time):
        raise ValueError(f"stop time {stop_time} is not a multiple of the step {step}")
    total = bool(values.get("contact.totalDerivative", True))
    rate = "velocity" if total else "velocityPartial"

    bridge = Slave(bridge_fmu, "bridge")
    vehicle = Slave(vehicle_fmu, "vehicle")
    try:
        b_vals, v_vals = split_values(values, bridge, vehicle)
        b_vals.setdefault("loads.count", 2)
        bridge.set_start(b_vals)
        vehicle.set_start(v_vals)
        for s in (bridge, vehicle):
            s.fmu.setupExperiment(startTime=0.0, stopTime=n * step)
            s.fmu.enterInitializationMode()

        # Value references.
        v_pos = vehicle.vr(("x_rear", "x_front"))
        v_q = vehicle.vr(("Q1", "Q2"))
        v_rec = vehicle.vr(VEHICLE_COLUMNS)
        b_pos = bridge.vr(("load[1].position", "load[2].position"))
        b_force = bridge.vr(("load[1].force", "load[2].force"))
        b_out = bridge.vr(("load[1].deflection", f"load[1].{rate}",
                           "load[2].deflection", f"load[2].{rate}"))
        b_rec = bridge.vr(BRIDGE_COLUMNS + LOAD_COLUMNS)
        w_in = vehicle.vr(("rail[1].deflection", "rail[1].velocity",
                           "rail[2].deflection", "rail[2].velocity"))

        def exchange(initial: bool = False) -> list[float]:
            """Both FMUs at the same time t_k: positions -> bridge, bridge -> rails,
            Q -> bridge forces. The order follows the direct feed-through (load deflection
            depends on the position input, Q on the rail inputs; x on nothing), so every
            input is the partner's output at t_k. Returns Q(t_k) and, with extrapolation,
            dQ/dt(t_k) appended."""
            x = vehicle.fmu.getReal(v_pos)
            bridge.fmu.setReal(b_pos, x)
            if input_derivatives and not initial:
                # The loads' speed (without it Bridge infers it from the positions).
                bridge.fmu.setRealInputDerivatives(
                    b_pos, [1, 1], vehicle.fmu.getRealOutputDerivatives(v_pos, [1, 1]))
            r = bridge.fmu.getReal(b_out)
            vehicle.fmu.setReal(w_in, r)
            if extrapolate and not initial:
                dr = bridge.fmu.getRealOutputDerivatives(b_out, [1, 1, 1, 1])
                vehicle.fmu.setRealInputDerivatives(w_in, [1, 1, 1, 1], dr)
            q = vehicle.fmu.getReal(v_q)
            bridge.fmu.setReal(b_force, q)
            if extrapolate and not initial:
                dq = vehicle.fmu.getRealOutputDerivatives(v_q, [1, 1])
                if scheme == "jacobi":
                    bridge.fmu.setRealInputDerivatives(b_force, [1, 1], dq)
                return q + dq
            return q

        # Initialization: values in initialization mode, then again with derivatives in
        # stepComplete (output derivatives are not available before).
        exchange(initial=True)
        for s in (bridge, vehicle):
            s.fmu.exitInitializationMode()

        rows = np.empty((n + 1, 1 + len(v_rec) + len(b_rec)))

        def record(k: int, t: float) -> None:
            rows[k, 0] = t
            rows[k, 1:1 + len(v_rec)] = vehicle.fmu.getReal(v_rec)
            rows[k, 1 + len(v_rec):] = bridge.fmu.getReal(b_rec)

        for k in range(n):
            t = k * step
            q0 = exchange()
            record(k, t)
            if scheme == "jacobi":
                vehicle.fmu.doStep(t, step)
                bridge.fmu.doStep(t, step)
            else:
                # Gauss-Seidel: the vehicle first; the bridge then gets its forces at t_{k+1}
                # (held), or interpolated linearly between t_k and t_{k+1}.
                vehicle.fmu.doStep(t, step)
                q1 = vehicle.fmu.getReal(v_q)
                if extrapolate:
                    bridge.fmu.setRealInputDerivatives(
                        b_force, [1, 1], [(b - a) / step for a, b in zip(q0[:2], q1)])
                else:
                    bridge.fmu.setReal(b_force, q1)
                bridge.fmu.doStep(t, step)
        exchange()
        record(n, n * step)
    finally:
        bridge.close()
        vehicle.close()
    names = ("time",) + VEHICLE_COLUMNS + BRIDGE_COLUMNS + LOAD_COLUMNS
    return Result({c: rows[:, i] for i, c in enumerate(names)})


def reference(values: Mapping[str, Any], step: float, stop_time: float) -> Result:
    """VehicleBridge.fmu at the same communication points (its own internal step)."""
    res = simulate_fmu.simulate(REFERENCE_FMU, start_values=dict(values), step=step,
                                stop_time=stop_time)
    return Result({c: np.asarray(res[c], dtype=float) for c in res.dtype.names})


def _set_text(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    return repr(float(value))


def fine_reference(values: Mapping[str, Any], step: float, stop_time: float,
                   fine_step: float, vbi: Path = VBI) -> Result:
    """``vbi simulate`` with the same parameters at the fixed internal step ``fine_step``
    (``--set solver.step``), sampled at the communication points k*step
    (``--output-interval step``; between its grid points vbi interpolates)."""
    vbi = Path(vbi)
    if not vbi.exists():
        raise ValueError(f"{vbi} missing; run: cargo build --release --bin vbi")
    n = int(round(stop_time / step))
    full = full_values(values)
    full["solver.step"] = float(fine_step)
    with tempfile.TemporaryDirectory(prefix="vbi-cosim-ref-") as tmp:
        out = Path(tmp) / "reference.csv"
        cmd = [str(vbi), "simulate", "--t-end", repr(float(stop_time)),
               "--output-interval", repr(float(step)), "--out", str(out)]
        for name, value in full.items():
            cmd += ["--set", f"{name}={_set_text(value)}"]
        run = subprocess.run(cmd, capture_output=True, text=True)
        if run.returncode != 0:
            raise ValueError(f"vbi simulate failed: {run.stderr.strip()}")
        with open(out) as f:
            names = f.readline().strip().split(",")
        data = np.atleast_2d(np.loadtxt(out, delimiter=",", skiprows=1))
    cols = {c: data[:, i] for i, c in enumerate(names)}
    # vbi writes the time with 10 significant digits: check, then use the exact k*step.
    t = np.arange(n + 1) * step
    if len(cols["time"]) != n + 1 or not np.allclose(cols["time"], t, rtol=1e-8, atol=1e-12):
        raise ValueError(f"vbi's output times are not the {n + 1} points k*{step}")
    cols["time"] = t
    return Result(cols)


def make_reference(kind: str, values: Mapping[str, Any], step: float, stop_time: float,
                   fine_step: float | None = None) -> Result:
    """``fmu``: VehicleBridge.fmu; ``fine``: vbi at ``fine_step``."""
    if kind == "fmu":
        return reference(values, step, stop_time)
    if kind == "fine":
        if fine_step is None:
            fine_step = reference_step(values, [step])
        return fine_reference(values, step, stop_time, fine_step)
    raise ValueError(f"unknown reference {kind!r} (known: {', '.join(REFERENCES)})")


def reference_label(kind: str, values: Mapping[str, Any], fine_step: float | None) -> str:
    if kind == "fmu":
        return (f"difference from VehicleBridge.fmu (at its internal step "
                f"{internal_step(values):.6g} s)")
    return f"error against vbi simulate at the fixed step {fine_step:.6g} s"


def errors(co: Result, ref: Result) -> dict[str, float]:
    """Relative errors of the peaks, and max abs errors of the histories."""
    m = min(len(co["time"]), len(ref["time"]))
    assert np.allclose(co["time"][:m], ref["time"][:m], rtol=0, atol=1e-9)
    peak = lambda a: float(np.max(np.abs(a[:m])))  # noqa: E731
    q_co = max(peak(co["Q1"]), peak(co["Q2"]))
    q_ref = max(peak(ref["Q1"]), peak(ref["Q2"]))
    out = {
        "peak_w_mid": peak(ref["w_mid"]),
        "peak_w_mid_rel_err": abs(peak(co["w_mid"]) - peak(ref["w_mid"])) / peak(ref["w_mid"]),
        "peak_Q": q_ref,
        "peak_Q_rel_err": abs(q_co - q_ref) / q_ref,
    }
    for c in ("w_mid", "Q1", "Q2", "u", "theta"):
        out[f"max_abs_err_{c}"] = float(np.max(np.abs(co[c][:m] - ref[c][:m])))
    # The dynamic part of the contact force, relative to its own range.
    dyn = max(peak(ref["Q1"] - ref["Q1"][0]), peak(ref["Q2"] - ref["Q2"][0]))
    out["max_abs_err_Q_rel_dynamic"] = max(out["max_abs_err_Q1"], out["max_abs_err_Q2"]) / dyn
    out["max_abs_err_w_mid_rel"] = out["max_abs_err_w_mid"] / out["peak_w_mid"]
    return out


def write_csv(res: Result, path: Path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    cols = [c for c in simulate_fmu.CSV_COLUMNS if c in res.columns]
    cols += [c for c in res.columns if c not in cols]
    data = np.column_stack([res[c] for c in cols])
    np.savetxt(path, data, delimiter=",", header=",".join(cols), comments="", fmt="%.17g")
    return path


def observed_orders(steps: list[float], errs: list[float]) -> list[float]:
    return [math.log(errs[i - 1] / errs[i]) / math.log(steps[i - 1] / steps[i])
            if errs[i] > 0 and errs[i - 1] > 0 else float("nan") for i in range(1, len(errs))]


def order_study(values: Mapping[str, Any], steps: list[float], stop_time: float,
                schemes: Iterable[str], extrapolate_options: Iterable[bool],
                out_prefix: Path | None, reference_kind: str = "fmu",
                fine_step: float | None = None,
                input_derivatives: bool = True) -> list[dict[str, Any]]:
    """Difference from the reference (``fmu``: VehicleBridge.fmu; ``fine``: vbi at one fixed
    step for all H, ``reference_step``) for each step, scheme and extrapolation; CSV + PNG.
    The keys keep the ``*_err`` names whatever the reference; the ``reference`` and
    ``reference_step`` columns (0 for ``fmu``: its internal step) say which it was."""
    rows = []
    if reference_kind == "fine":
        fine_step = reference_step(values, steps, fine_step)
    refs = {h: make_reference(reference_kind, values, h, stop_time, fine_step) for h in steps}
    ref_step = fine_step if reference_kind == "fine" else 0.0
    for scheme in schemes:
        for extrapolate in extrapolate_options:
            for h in steps:
                e = errors(cosimulate(values, h, stop_time, scheme, extrapolate,
                                      input_derivatives=input_derivatives), refs[h])
                rows.append({"scheme": scheme, "extrapolate": extrapolate, "step": h,
                             "reference": reference_kind, "reference_step": ref_step, **e})
    # Observed orders of the w_mid history error.
    for scheme in schemes:
        for extrapolate in extrapolate_options:
            sel = [r for r in rows if r["scheme"] == scheme and r["extrapolate"] == extrapolate]
            for key in ("max_abs_err_w_mid", "max_abs_err_Q1"):
                orders = observed_orders([r["step"] for r in sel], [r[key] for r in sel])
                sel[0][f"order_{key}"] = float("nan")
                for r, p in zip(sel[1:], orders):
                    r[f"order_{key}"] = p
    if out_prefix is not None:
        out_prefix = Path(out_prefix)
        out_prefix.parent.mkdir(parents=True, exist_ok=True)
        keys = list(rows[0].keys())
        with open(out_prefix.with_suffix(".csv"), "w") as f:
            f.write(",".join(keys) + "\n")
            for r in rows:
                f.write(",".join(str(r.get(k, "")) for k in keys) + "\n")
        plot_study(rows, out_prefix.with_suffix(".png"),
                   reference_label(reference_kind, values, fine_step))
    return rows


def plot_study(rows: list[dict[str, Any]], path: Path,
               title: str = "difference from VehicleBridge.fmu") -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2))
    for ax, key, label in ((axes[0], "max_abs_err_w_mid_rel", "max |\u0394w_mid| / peak w_mid"),
                           (axes[1], "max_abs_err_Q_rel_dynamic",
                            "max |\u0394Q| / max |Q - Mg/2|")):
        combos = sorted({(r["scheme"], r["extrapolate"]) for r in rows})
        for scheme, ex in combos:
            sel = [r for r in rows if r["scheme"] == scheme and r["extrapolate"] == ex]
            ax.loglog([r["step"] for r in sel], [r[key] for r in sel], "o-",
                      label=f"{scheme}{' + extrapolation' if ex else ''}")
        hs = np.array(sorted({r["step"] for r in rows}))
        top = max(r[key] for r in rows)
        ax.loglog(hs, top * hs / hs[-1], "k:", lw=0.8, label="order 1")
        ax.loglog(hs, top * (hs / hs[-1]) ** 2, "k--", lw=0.8, label="order 2")
        ax.set_xlabel("communication step H [s]")
        ax.set_ylabel(label)
        ax.grid(True, which="both", alpha=0.3)
    axes[0].legend(fontsize=8)
    fig.suptitle(f"Bridge.fmu + Vehicle2DOF.fmu co-simulation: {title}", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--preset", help="preset name (presets/NAME.toml) or TOML file path")
    ap.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                    help="override a parameter, e.g. --set vehicle.speed=80 (repeatable)")
    ap.add_argument("--scheme", choices=SCHEMES, default="gauss-seidel")
    ap.add_argument("--extrapolate", action="store_true",
                    help="pass output derivatives as input derivatives")
    ap.add_argument("--no-input-derivatives", action="store_true",
                    help="pass no input derivatives at all, not even the positions' dx/dt "
                         "(Bridge.fmu then infers the loads' speed from their positions)")
    ap.add_argument("--step", type=float, default=1e-3, help="communication step [s]")
    ap.add_argument("--stop-time", type=float,
                    help="stop time [s] (default: vbi's default end time; with --order-study the "
                         "rear axle's exit)")
    ap.add_argument("--out", help="CSV file of the co-simulation")
    ap.add_argument("--no-reference", action="store_true",
                    help="do not run a reference for the difference report")
    ap.add_argument("--reference", choices=REFERENCES, default="fmu",
                    help="fmu: difference from VehicleBridge.fmu at its own internal step; "
                         "fine: error against `vbi simulate` at a fine fixed step "
                         "(default: %(default)s)")
    ap.add_argument("--reference-step", type=float, metavar="S",
                    help="fixed step of the fine reference [s] (default: the largest step "
                         "<= min(H_min, internal step)/10 that divides the smallest "
                         "communication step H_min)")
    ap.add_argument("--order-study", metavar="H1,H2,...",
                    help="comma-separated communication steps: difference from the reference "
                         "vs step for both schemes, with and without extrapolation")
    ap.add_argument("--study-out", default="out/cosim_order",
                    help="prefix of the order study's CSV and PNG (default: %(default)s)")
    args = ap.parse_args(argv)
    try:
        values = parameter_values(args.preset, args.set)
        stop = args.stop_time if args.stop_time is not None else default_stop_time(values)
        if args.order_study:
            steps = sorted((float(s) for s in args.order_study.split(",")), reverse=True)
            # A stop time on every grid; by default the end of the crossing.
            if args.stop_time is None:
                stop = crossing_stop_time(values, steps[0])
            else:
                stop = round(stop / steps[0]) * steps[0]
            for h in steps:
                w = step_warning(values, h, args.reference)
                if w:
                    print(w, file=sys.stderr)
            # Without input derivatives there is no extrapolation.
            extrapolate = (False,) if args.no_input_derivatives else (False, True)
            rows = order_study(values, steps, stop, SCHEMES, extrapolate, Path(args.study_out),
                               args.reference, args.reference_step,
                               input_derivatives=not args.no_input_derivatives)
            fine = rows[0]["reference_step"] or None
            print(f"# {reference_label(args.reference, values, fine)}")
            print("scheme,extrapolate,step,peak_w_mid_rel_err,peak_Q_rel_err,"
                  "max_abs_err_w_mid,order,max_abs_err_Q1,order")
            for r in rows:
                print(f"{r['scheme']},{r['extrapolate']},{r['step']:g},"
                      f"{r['peak_w_mid_rel_err']:.3e},{r['peak_Q_rel_err']:.3e},"
                      f"{r['max_abs_err_w_mid']:.3e},{r['order_max_abs_err_w_mid']:.2f},"
                      f"{r['max_abs_err_Q1']:.3e},{r['order_max_abs_err_Q1']:.2f}")
            print(f"wrote {Path(args.study_out).with_suffix('.csv')} and "
                  f"{Path(args.study_out).with_suffix('.png')}", file=sys.stderr)
            return 0
        stop = round(stop / args.step) * args.step
        w = step_warning(values, args.step, args.reference)
        if w:
            print(w, file=sys.stderr)
        res = cosimulate(values, args.step, stop, args.scheme, args.extrapolate,
                         input_derivatives=not args.no_input_derivatives)
        if args.out:
            print(f"wrote {write_csv(res, args.out)}", file=sys.stderr)
        if not args.no_reference:
            fine = (reference_step(values, [args.step], args.reference_step)
                    if args.reference == "fine" else None)
            ref = make_reference(args.reference, values, args.step, stop, fine)
            print(f"# {reference_label(args.reference, values, fine)}")
            e = errors(res, ref)
            for k, v in e.items():
                print(f"{k} = {v:.6e}")
    except ValueError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())

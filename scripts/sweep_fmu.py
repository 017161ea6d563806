#!/usr/bin/env python3
"""Speed sweep (VehicleBridge.fmu) or EN 1991-2 check (TrainBridge.fmu) with FMPy on Dask.

The same sweep as ``vbi sweep``: for every speed v = FROM + i*STEP (up to TO inclusive) the
FMU runs from t = 0 to t_end = (L + W)/v + FREE_VIBRATION and the extremes of w_mid, Q1, Q2,
|a_mid| and M_mid over its communication points are written as one CSV row with the columns
of ``vbi sweep``::

    speed,max_w_mid,min_w_mid,max_Q1,min_Q1,max_Q2,min_Q2,max_abs_a_mid,max_M_mid,daf,step,t_end

How it agrees with ``vbi sweep`` (to ~1e-12, far inside the 1e-6 asked for): vbi samples every
run at t_i = i*h (and at t_end), h being the run's internal integration step, and its outputs
between integration grid points are Hermite interpolants of that grid. The FMU integrates on
the same internal grid (the same Rust stepper, automatic step from the same parameters), so
sampling it at the same t_i gives the same numbers. This script therefore drives the FMU with
``fmi2DoStep`` from t_{i-1} to t_i = min(i*h, t_end) itself (not ``fmpy.simulate_fmu``, whose
output grid it does not control), with h:

- ``--set solver.step=H``: H, for both the FMU and the grid (run vbi with the same --set);
- ``--steps-from VBI_SWEEP.csv``: per speed, the ``step`` column vbi wrote (round-trip
  exact); solver.step is set to it explicitly, which gives the FMU the very grid vbi used;
- otherwise the automatic step, mirrored from ``automatic_step`` in
  src/physics/simulation.rs (checked against vbi's ``step`` column by
  scripts/tests/test_sweep_fmu.py).

Cases run on a Dask cluster: by default an in-process ``LocalCluster`` (one single-threaded
worker process per core), or an existing scheduler with ``--scheduler ADDRESS``. The FMU file
is broadcast to the workers, so they need FMPy and NumPy but not the file itself.

**Check mode** (``--check``): the rows of ``vbi check`` (src/analysis/check.rs) through
TrainBridge.fmu, one per train and speed, with its header and number format::

    train,speed,max_w_mid,min_w_mid,max_w,argmax_w_x,max_abs_a_band,argmax_a_x,max_M,max_V,max_body_acc,daf

Each (train, speed) runs on Dask from t = 0 to t_end = (L + train.length)/v + FREE_VIBRATION,
with communication points on the grid ``vbi check`` samples (``sample_crossing``): t_i = i*h
while i*h < t_end, then t_end, h = the FMU's ``check.samplingStep`` (vbi check's
``sampling_step``: the internal step for trains with suspensions, which depends on the
suspension; for moving-force trains, which vbi check computes in closed form, 72 samples per
period of the fastest motion that matters; the FMU reports it rather than this script
mirroring it). At every point it reads ``section[k].w``, ``.a_band``,
``.M``, ``.V`` (k = 1...21, the FMU evaluates ``check::Sections`` on its modal state) and
``vehicle[j].acceleration``; the row is the maxima over the sections and the points as
``check_crossing`` takes them: max/min w_mid = section 11 (mid-span), max w and its x, max
|a_band| and its x (the last section on a tie, as Rust's ``max_by``), max M, max |V|, max |body
acceleration| (0 for force trains), daf = max w_mid / ``quasiStatic.w_mid``; train = the FMU's
``train.label`` (the train's own name, as vbi check keys its rows). ``--trains`` is vbi's list
(``HSLM-A`` for all ten, built-in names, train files; also a train file in the FMU's
resources), ``--speeds FROM:TO:STEP`` in ``--speed-unit`` m/s or km/h gives vbi's speed list,
and ``--preset``/``--set`` the beam as for vbi (TrainBridge's parameters only). Only the check's
defaults are mirrored: ``beam.dampingRatio`` as given, one deck mass, 21 sections (no
``--damping``, ``--additional-damping``, ``--mass-bounds``, ``--points``); trains of at most
64 axles and 32 vehicles (the FMU's slots).

Examples::

    python scripts/sweep_fmu.py --preset train-bridge --speeds 10:300:2 --out out/sweep_fmu.csv
    python scripts/sweep_fmu.py --speeds 40:120:40 --free-vibration 0.5 --out s.csv \\
        --scheduler tcp://127.0.0.1:8786
    python scripts/sweep_fmu.py --check --trains HSLM-A1,HSLM-A2 --speeds 150:300:10 \\
        --speed-unit km/h --set beam.length=15 --set beam.modes=3 --free-vibration 1 \\
        --out check_fmu.csv
"""

from __future__ import annotations

import argparse
import ctypes
import hashlib
import math
import os
import sys
import tempfile
import time
from decimal import Decimal
from pathlib import Path
from typing import Any, Mapping, Sequence

sys.path.insert(0, str(Path(__file__).resolve().parent))
import simulate_fmu  # noqa: E402

DEFAULT_FMU = simulate_fmu.DEFAULT_FMU
DEFAULT_TRAIN_FMU = DEFAULT_FMU.parent / "TrainBridge.fmu"

#: ``vbi sweep``'s header (src/analysis/sweep.rs, SWEEP_CSV_HEADER); the first ten are the contract.
SWEEP_COLUMNS = (
    "speed", "max_w_mid", "min_w_mid", "max_Q1", "min_Q1", "max_Q2", "min_Q2",
    "max_abs_a_mid", "max_M_mid", "daf", "step", "t_end",
)
DEFAULT_FREE_VIBRATION = 2.0
SPEED_RANGE_TOLERANCE = 1e-9

#: ``vbi check``'s header (src/analysis/check.rs, CHECK_CSV_HEADER).
CHECK_COLUMNS = (
    "train", "speed", "max_w_mid", "min_w_mid", "max_w", "argmax_w_x", "max_abs_a_band",
    "argmax_a_x", "max_M", "max_V", "max_body_acc", "daf",
)
#: ``check::DEFAULT_POINTS``: TrainBridge's section[k] slots; section MID is mid-span.
SECTIONS = 21
MID = SECTIONS // 2
#: The HSLM-A trains `--trains HSLM-A` stands for (``check::parse_trains``).
HSLM_COUNT = 10

# Mirrors of src/physics/simulation.rs and src/physics/train.rs (automatic step): 100 steps per
# period at rho_inf >= 0.8 (the tuned coupled stepper), 200 below.
STEPS_PER_PERIOD = 200.0
TUNED_STEPS_PER_PERIOD = 100.0
TUNED_RHO_INFINITY = 0.8
RESOLVED_MODES = 3
RESOLVED_FREQUENCY = 30.0


def parse_speeds(text: str) -> list[float]:
    """``FROM:TO:STEP`` -> [FROM + i*STEP ...] up to TO inclusive (as ``vbi sweep``)."""
    parts = text.split(":")
    if len(parts) != 3:
        raise ValueError(f"expected FROM:TO:STEP (m/s), got '{text}'")
    start, stop, step = (float(p) for p in parts)
    if not (start > 0 and stop >= start and step > 0):
        raise ValueError(f"'{text}': need 0 < FROM <= TO and STEP > 0")
    return speed_list(start, stop, step)


def speed_list(start: float, stop: float, step: float) -> list[float]:
    """``SpeedRange::speeds``: FROM + i*STEP for i = 0..n, n = floor((TO - FROM)/STEP + 1e-9)."""
    n = math.floor((stop - start) / step + SPEED_RANGE_TOLERANCE)
    return [start + i * step for i in range(n + 1)]


def model_values(preset: str | None, sets: Sequence[str], md) -> dict[str, Any]:
    """Start values: the model description's, then the preset's (train-bridge if none), then --set."""
    values: dict[str, Any] = {}
    for v in md.modelVariables:
        if v.causality == "parameter" and v.start is not None:
            if v.type == "Boolean":
                values[v.name] = str(v.start).lower() in ("true", "1")
            elif v.type == "Integer":
                values[v.name] = int(v.start)
            elif v.type == "String":
                values[v.name] = v.start
            else:
                values[v.name] = float(v.start)
    values.update(simulate_fmu.preset_values(preset or "train-bridge"))
    for s in sets:
        name, value = simulate_fmu.parse_assignment(s, md)
        values[name] = value
    return values


def automatic_step(values: Mapping[str, Any]) -> float:
    """Mirror of ``automatic_step`` in src/physics/train.rs for the two-dof car [s]."""
    length = float(values["beam.length"])
    ei = float(values["beam.EI"])
    rho_a = float(values["beam.density"]) * float(values["beam.area"])
    n_modes = max(int(values["beam.modes"]), 1)
    root = math.sqrt(ei / rho_a)
    omega = [(n * math.pi / length) ** 2 * root for n in range(1, n_modes + 1)]
    k = float(values["vehicle.stiffness"])
    mass = float(values["vehicle.mass"])
    # suspension_frequencies in src/physics/vehicle.rs: over rigid rails.
    bounce = math.sqrt(2.0 * k / mass)
    half = 0.5 * float(values["vehicle.wheelbase"])
    pitch = math.sqrt(2.0 * k * half * half / float(values["vehicle.inertia"]))
    first = min(RESOLVED_MODES, len(omega))
    band = max(2.0 * math.pi * RESOLVED_FREQUENCY, omega[first - 1])
    count = 0
    while count < len(omega) and omega[count] <= band:  # take_while(w <= band).count()
        count += 1
    resolved = max(count, first)
    beam = omega[resolved - 1]
    travel = resolved * math.pi * float(values["vehicle.speed"]) / length
    fastest = max(bounce, pitch, beam, travel)
    quarter_wave = length / (2.0 * len(omega) * float(values["vehicle.speed"]))
    tuned = float(values["solver.rhoInfinity"]) >= TUNED_RHO_INFINITY
    per_period = TUNED_STEPS_PER_PERIOD if tuned else STEPS_PER_PERIOD
    return min(2.0 * math.pi / (per_period * fastest), quarter_wave)


def case_grid(values: Mapping[str, Any], free_vibration: float,
              step: float | None = None) -> tuple[float, float]:
    """(h, t_end) of one case: h = solver.step if > 0, else ``step``, else the automatic step."""
    t_end = (float(values["beam.length"]) + float(values["vehicle.wheelbase"])) / float(
        values["vehicle.speed"]) + free_vibration
    if float(values.get("solver.step", 0.0)) > 0.0:
        return float(values["solver.step"]), t_end
    if step is not None:
        return float(step), t_end
    return automatic_step(values), t_end


_UNZIPPED: dict[str, str] = {}


def _unzipped(fmu: bytes | str) -> str:
    """Directory of the extracted FMU (bytes are written once per worker process)."""
    from fmpy import extract

    if isinstance(fmu, (bytes, bytearray)):
        key = hashlib.sha256(fmu).hexdigest()
        if key not in _UNZIPPED:
            tmp = Path(tempfile.mkdtemp(prefix="vbi-sweep-fmu-"))
            path = tmp / "VehicleBridge.fmu"
            path.write_bytes(fmu)
            _UNZIPPED[key] = extract(str(path), unzipdir=str(tmp / "unzipped"))
        return _UNZIPPED[key]
    if fmu not in _UNZIPPED:
        _UNZIPPED[fmu] = extract(fmu)
    return _UNZIPPED[fmu]


def evaluate_case(fmu: bytes | str, values: Mapping[str, Any], speed: float,
                  free_vibration: float, step: float | None = None) -> dict[str, float]:
    """One crossing at ``speed`` through the FMU: extremes at t_i = min(i*h, t_end) and t_end.

    ``step`` (if given and solver.step is 0) is both set as solver.step and used as h.
    Returns the row (``SWEEP_COLUMNS``) and ``seconds``, the wall time of this case.
    """
    from fmpy import read_model_description
    from fmpy.fmi2 import FMU2Slave

    wall = time.perf_counter()
    unzipdir = _unzipped(fmu)
    md = read_model_description(unzipdir)
    values = dict(values)
    values["vehicle.speed"] = float(speed)
    h, t_end = case_grid(values, free_vibration, step)
    if step is not None and float(values.get("solver.step", 0.0)) == 0.0:
        values["solver.step"] = h
    var = {v.name: v for v in md.modelVariables}
    slave = FMU2Slave(guid=md.guid, unzipDirectory=unzipdir,
                      modelIdentifier=md.coSimulation.modelIdentifier,
                      instanceName=f"sweep_{speed}")
    slave.instantiate()
    try:
        slave.setupExperiment(startTime=0.0, stopTime=t_end)
        for name, value in values.items():
            v = var[name]
            if v.type == "Boolean":
                slave.setBoolean([v.valueReference], [bool(value)])
            elif v.type == "Integer":
                slave.setInteger([v.valueReference], [int(value)])
            else:
                slave.setReal([v.valueReference], [float(value)])
        slave.enterInitializationMode()
        slave.exitInitializationMode()
        vrs = [var[n].valueReference for n in ("w_mid", "Q1", "Q2", "a_mid", "M_mid")]
        inf = math.inf
        ext = {"max_w": -inf, "min_w": inf, "max_q1": -inf, "min_q1": inf,
               "max_q2": -inf, "min_q2": inf, "max_a": 0.0, "max_m": -inf}

        def sample() -> None:
            w, q1, q2, a, m = slave.getReal(vrs)
            ext["max_w"] = max(ext["max_w"], w)
            ext["min_w"] = min(ext["min_w"], w)
            ext["max_q1"] = max(ext["max_q1"], q1)
            ext["min_q1"] = min(ext["min_q1"], q1)
            ext["max_q2"] = max(ext["max_q2"], q2)
            ext["min_q2"] = min(ext["min_q2"], q2)
            ext["max_a"] = max(ext["max_a"], abs(a))
            ext["max_m"] = max(ext["max_m"], m)

        # The grid of `simulate` in src/physics/simulation.rs: i*h for i = 1..count, then t_end.
        sample()
        t = 0.0
        count = math.floor(t_end / h * (1.0 + 1e-12))
        for i in range(1, count + 1):
            target = min(i * h, t_end)
            slave.doStep(currentCommunicationPoint=t, communicationStepSize=target - t)
            t = t + (target - t)  # the FMU's own time, computed as it does (t + h)
            sample()
        if t < t_end:
            slave.doStep(currentCommunicationPoint=t, communicationStepSize=t_end - t)
            sample()
        slave.terminate()
    finally:
        slave.freeInstance()
    mass, g = float(values["vehicle.mass"]), float(values["gravity"])
    length, ei = float(values["beam.length"]), float(values["beam.EI"])
    w_static = mass * g * length ** 3 / (48.0 * ei)
    return {
        "speed": float(speed),
        "max_w_mid": ext["max_w"], "min_w_mid": ext["min_w"],
        "max_Q1": ext["max_q1"], "min_Q1": ext["min_q1"],
        "max_Q2": ext["max_q2"], "min_Q2": ext["min_q2"],
        "max_abs_a_mid": ext["max_a"], "max_M_mid": ext["max_m"],
        "daf": ext["max_w"] / w_static if w_static > 0 else math.nan,
        "step": h, "t_end": t_end,
        "seconds": time.perf_counter() - wall,
    }


def read_steps(path: str | Path) -> dict[float, float]:
    """speed -> step from a ``vbi sweep`` CSV."""
    lines = Path(path).read_text().splitlines()
    header = lines[0].split(",")
    i_speed, i_step = header.index("speed"), header.index("step")
    steps = {}
    for line in lines[1:]:
        if line.strip():
            cells = line.split(",")
            steps[float(cells[i_speed])] = float(cells[i_step])
    return steps


def run_sweep(fmu: str | Path, speeds: Sequence[float], values: Mapping[str, Any],
              free_vibration: float, steps: Mapping[float, float] | None = None,
              scheduler: str | None = None, workers: int | None = None) -> list[dict[str, float]]:
    """All cases on a Dask cluster (a LocalCluster unless ``scheduler`` is given), in order."""
    client, cluster = _client(scheduler, workers)
    try:
        blob = client.scatter(Path(fmu).read_bytes(), broadcast=True)
        futures = [
            client.submit(evaluate_case, blob, dict(values), v, free_vibration,
                          None if steps is None else steps.get(v), pure=False)
            for v in speeds
        ]
        return client.gather(futures)
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def write_csv(rows: Sequence[Mapping[str, float]], path: str | Path) -> Path:
    """Same columns and number format as ``vbi sweep`` (speed, step, t_end round-trip exactly)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w") as f:
        f.write(",".join(SWEEP_COLUMNS) + "\n")
        for r in rows:
            cells = [repr(float(r["speed"]))]
            cells += [f"{float(r[c]):.12e}" for c in SWEEP_COLUMNS[1:10]]
            cells += [repr(float(r["step"])), repr(float(r["t_end"]))]
            f.write(",".join(cells) + "\n")
    return path


# ----- check mode: vbi check through TrainBridge.fmu -----

def parse_check_speeds(text: str, unit: str = "m/s", bounds: tuple[float, float] | None = None
                       ) -> list[float]:
    """``check::parse_speeds``: ``FROM:TO:STEP`` in ``unit`` (m/s or km/h) -> speeds [m/s].

    km/h are multiplied by 1/3.6 before the list is made, as vbi does, so the speeds are the
    same doubles. ``bounds`` is train.speed's valid range (vbi refuses FROM or TO outside it).
    """
    factors = {"m/s": 1.0, "km/h": 1.0 / 3.6}
    if unit not in factors:
        raise ValueError(f"--speed-unit {unit}: expected m/s or km/h")
    parts = text.split(":")
    if len(parts) != 3:
        raise ValueError(f"--speeds: expected FROM:TO:STEP ({unit}), got '{text}'")
    try:
        start, stop, step = (float(p) * factors[unit] for p in parts)
    except ValueError:
        raise ValueError(f"--speeds: '{text}' is not FROM:TO:STEP of numbers") from None
    lo, hi = bounds if bounds is not None else (0.0, math.inf)
    where = "" if unit == "m/s" else f" ({text} km/h = {start!r}:{stop!r}:{step!r} m/s)"
    if not (math.isfinite(start) and lo <= start <= hi and start > 0):
        raise ValueError(f"--speeds{where}: FROM = {start!r} m/s must be positive and lie in "
                         f"[{lo}, {hi}]")
    if not (math.isfinite(stop) and start <= stop <= hi):
        raise ValueError(f"--speeds{where}: TO = {stop!r} m/s must lie in [FROM, {hi}]")
    if not (math.isfinite(step) and step > 0):
        raise ValueError(f"--speeds{where}: STEP = {step!r} m/s must be positive")
    if (stop - start) / step > 1e6:
        raise ValueError(f"--speeds '{text}' gives more than a million speeds")
    return speed_list(start, stop, step)


def parse_trains(text: str) -> list[str]:
    """``--trains``: ``HSLM-A`` (the ten HSLM-A trains) or names and train files, comma-separated.

    Names go to the FMU's ``train.name`` as given (a built-in name, a file in its resources or
    a path); an existing ``.toml`` or ``.csv`` file here is passed by its absolute path, so that
    workers started elsewhere find it (built-in names have no such suffix)."""
    names: list[str] = []
    for item in (s.strip() for s in text.split(",")):
        if not item:
            raise ValueError(f"--trains '{text}': an empty name; give HSLM-A or names and "
                             "files separated by commas")
        if item.upper() == "HSLM-A":
            names += [f"HSLM-A{i}" for i in range(1, HSLM_COUNT + 1)]
        elif Path(item).suffix.lower() in (".toml", ".csv") and Path(item).is_file():
            names.append(str(Path(item).resolve()))
        else:
            names.append(item)
    return names


def check_values(preset: str | None, sets: Sequence[str], md) -> dict[str, Any]:
    """The FMU's parameters for a check: its start values, the preset's beam, gravity, contact
    and solver values (TrainBridge has no vehicle.*), then --set; the train and speed come from
    --trains and --speeds."""
    names = {v.name for v in md.modelVariables if v.causality == "parameter"}
    for s in sets:
        name = s.split("=", 1)[0].strip()
        if name in ("train.name", "train.speed", "vehicle.speed"):
            raise ValueError(f"--set {s}: in check mode the trains come from --trains and the "
                             "speeds from --speeds")
        if name not in names:
            raise ValueError(f"--set {s}: '{name}' is not a parameter of "
                             f"{md.modelName} (its parameters: {', '.join(sorted(names))})")
    values = model_values(preset, sets, md)
    return {n: v for n, v in values.items()
            if n in names and n not in ("train.name", "train.speed")}


class _Instance:
    """A TrainBridge instance whose log is kept, so that a failure says what the FMU said."""

    def __init__(self, unzipdir: str, md, name: str):
        from ctypes import byref
        from fmpy.fmi2 import FMU2Slave, defaultCallbacks, fmi2CallbackFunctions, \
            fmi2CallbackLoggerTYPE

        self.messages: list[str] = []

        def log(_env, _instance, _status, _category, message):
            self.messages.append(message.decode("utf-8", "replace") if message else "")

        cb = fmi2CallbackFunctions()
        cb.logger = fmi2CallbackLoggerTYPE(log)
        cb.allocateMemory = defaultCallbacks.allocateMemory
        cb.freeMemory = defaultCallbacks.freeMemory
        try:  # formats the FMU's ("%s", message) calls, as FMPy's own logger
            from fmpy.logging import addLoggerProxy
            addLoggerProxy(byref(cb))
        except Exception:  # pragma: no cover - FMPy without its native proxy
            pass
        self._log, self._callbacks = log, cb
        self.var = {v.name: v for v in md.modelVariables}
        self.slave = FMU2Slave(guid=md.guid, unzipDirectory=unzipdir,
                               modelIdentifier=md.coSimulation.modelIdentifier,
                               instanceName=name)
        self.slave.instantiate(callbacks=cb)

    def vr(self, name: str) -> int:
        return self.var[name].valueReference

    def failure(self, what: str, e: Exception) -> RuntimeError:
        said = self.messages[-1] if self.messages else str(e)
        return RuntimeError(f"{what}: {said}")

    def set_values(self, values: Mapping[str, Any]) -> None:
        for name, value in values.items():
            v = self.var[name]
            if v.type == "Boolean":
                self.slave.setBoolean([v.valueReference], [bool(value)])
            elif v.type == "Integer":
                self.slave.setInteger([v.valueReference], [int(value)])
            elif v.type == "String":
                self.slave.setString([v.valueReference], [str(value)])
            else:
                self.slave.setReal([v.valueReference], [float(value)])

    def free(self) -> None:
        self.slave.freeInstance()


def train_labels(fmu: str | Path, values: Mapping[str, Any], trains: Sequence[str],
                 speed: float) -> list[str]:
    """Each train's ``train.label``, after initializing it at ``speed`` (nothing simulated);
    refuses, with the FMU's message, a train it cannot find or take and parameters it refuses,
    and two trains of one name (rows are keyed by it, as ``check::parse_trains`` refuses)."""
    from fmpy import read_model_description

    unzipdir = _unzipped(str(fmu))
    md = read_model_description(unzipdir)
    labels = []
    for name in trains:
        fmu_i = _Instance(unzipdir, md, "check_train")
        try:
            fmu_i.slave.setupExperiment(startTime=0.0)
            fmu_i.set_values(values)
            fmu_i.set_values({"train.name": name, "train.speed": float(speed)})
            fmu_i.slave.enterInitializationMode()
            fmu_i.slave.exitInitializationMode()
            labels.append(fmu_i.slave.getString([fmu_i.vr("train.label")])[0].decode("utf-8"))
        except Exception as e:
            raise fmu_i.failure(f"train {name} at {speed!r} m/s", e) from None
        finally:
            fmu_i.free()
    seen: dict[str, str] = {}
    for name, label in zip(trains, labels):
        if label in seen:
            raise ValueError(f"--trains: train '{label}' appears twice ({seen[label]}, {name}; "
                             "rows are keyed by the train's name)")
        seen[label] = name
    return labels


#: Communication points whose outputs are gathered before they are reduced.
CHUNK = 2048


def evaluate_check_case(fmu: bytes | str, values: Mapping[str, Any], train: str, speed: float,
                        free_vibration: float) -> dict[str, Any]:
    """One crossing of ``train`` at ``speed`` through TrainBridge.fmu on vbi check's grid.

    Returns the row (``CHECK_COLUMNS``), ``step`` (h), ``t_end``, ``points`` (communication
    points sampled) and ``seconds`` (wall time of this case).
    """
    import numpy as np
    from fmpy import read_model_description
    from fmpy.fmi2 import fmi2True

    wall = time.perf_counter()
    unzipdir = _unzipped(fmu)
    md = read_model_description(unzipdir)
    what = f"train {train} at {speed!r} m/s"
    fmu_i = _Instance(unzipdir, md, f"check_{speed}")
    slave = fmu_i.slave
    try:
        try:
            # No stop time: t_end follows from train.length, read after initialization.
            slave.setupExperiment(startTime=0.0)
            fmu_i.set_values(values)
            fmu_i.set_values({"train.name": train, "train.speed": float(speed)})
            slave.enterInitializationMode()
            slave.exitInitializationMode()
        except Exception as e:
            raise fmu_i.failure(what, e) from None
        h, length, w_qs = slave.getReal([fmu_i.vr(n) for n in (
            "check.samplingStep", "train.length", "quasiStatic.w_mid")])
        label = slave.getString([fmu_i.vr("train.label")])[0].decode("utf-8")
        vehicles = slave.getInteger([fmu_i.vr("train.vehicles")])[0]
        xs = slave.getReal([fmu_i.vr(f"section[{k}].x") for k in range(1, SECTIONS + 1)])
        names = [f"section[{k}].{q}" for q in ("w", "a_band", "M", "V")
                 for k in range(1, SECTIONS + 1)]
        names += [f"vehicle[{j}].acceleration" for j in range(1, vehicles + 1)]
        n = len(names)
        vr = (ctypes.c_uint * n)(*(fmu_i.vr(x) for x in names))
        buf = np.zeros((CHUNK, n))
        rows = [buf[i].ctypes.data_as(ctypes.POINTER(ctypes.c_double)) for i in range(CHUNK)]
        inf = math.inf
        ext = {"max_w": np.full(SECTIONS, -inf), "max_a": np.zeros(SECTIONS),
               "max_m": np.full(SECTIONS, -inf), "max_v": np.zeros(SECTIONS),
               "max_w_mid": -inf, "min_w_mid": inf, "body": 0.0}

        def reduce(count: int) -> None:
            b = buf[:count]
            np.maximum(ext["max_w"], b[:, :SECTIONS].max(axis=0), out=ext["max_w"])
            np.maximum(ext["max_a"], np.abs(b[:, SECTIONS:2 * SECTIONS]).max(axis=0),
                       out=ext["max_a"])
            np.maximum(ext["max_m"], b[:, 2 * SECTIONS:3 * SECTIONS].max(axis=0),
                       out=ext["max_m"])
            np.maximum(ext["max_v"], np.abs(b[:, 3 * SECTIONS:4 * SECTIONS]).max(axis=0),
                       out=ext["max_v"])
            ext["max_w_mid"] = max(ext["max_w_mid"], float(b[:, MID].max()))
            ext["min_w_mid"] = min(ext["min_w_mid"], float(b[:, MID].min()))
            if n > 4 * SECTIONS:
                ext["body"] = max(ext["body"], float(np.abs(b[:, 4 * SECTIONS:]).max()))

        do_step, get_real, c = slave.fmi2DoStep, slave.fmi2GetReal, slave.component
        filled = 0

        def sample() -> None:
            nonlocal filled
            get_real(c, vr, n, rows[filled])
            filled += 1
            if filled == CHUNK:
                reduce(filled)
                filled = 0

        # The grid of sample_crossing in src/analysis/check.rs: i*h for i = 1..count, then
        # t_end; t + (target - t) is the FMU's own time (t + h), which equals target.
        t_end = (float(values["beam.length"]) + length) / float(speed) + free_vibration
        points = 1
        try:
            sample()
            t = 0.0
            count = math.floor(t_end / h * (1.0 + 1e-12))
            for i in range(1, count + 1):
                target = min(i * h, t_end)
                do_step(c, t, target - t, fmi2True)
                t = t + (target - t)
                sample()
            points += count
            if t < t_end:
                do_step(c, t, t_end - t, fmi2True)
                sample()
                points += 1
        except Exception as e:
            raise fmu_i.failure(f"{what}, at t = {t!r} s", e) from None
        reduce(filled)
        slave.terminate()
    finally:
        fmu_i.free()

    def argmax(v) -> int:  # the last of equal maxima, as Rust's Iterator::max_by
        best = 0
        for k in range(1, len(v)):
            if v[k] >= v[best]:
                best = k
        return best

    iw, ia = argmax(ext["max_w"]), argmax(ext["max_a"])
    return {
        "train": label, "speed": float(speed),
        "max_w_mid": ext["max_w_mid"], "min_w_mid": ext["min_w_mid"],
        "max_w": float(ext["max_w"][iw]), "argmax_w_x": xs[iw],
        "max_abs_a_band": float(ext["max_a"][ia]), "argmax_a_x": xs[ia],
        "max_M": float(ext["max_m"].max()), "max_V": float(ext["max_v"].max()),
        "max_body_acc": ext["body"], "daf": ext["max_w_mid"] / w_qs,
        "step": h, "t_end": t_end, "points": points,
        "seconds": time.perf_counter() - wall,
    }


def _client(scheduler: str | None, workers: int | None):
    """A Dask client (a LocalCluster unless ``scheduler``) and the cluster to close, if any."""
    import cloudpickle
    from dask.distributed import Client, LocalCluster

    module = sys.modules[__name__]
    if __name__ != "__main__":
        # Workers need not have scripts/ on their path: ship this module's code by value.
        cloudpickle.register_pickle_by_value(module)
    if scheduler:
        return Client(scheduler), None
    cluster = LocalCluster(n_workers=workers or os.cpu_count() or 1, threads_per_worker=1,
                           processes=True, dashboard_address=None)
    return Client(cluster), cluster


def run_check(fmu: str | Path, trains: Sequence[str], speeds: Sequence[float],
              values: Mapping[str, Any], free_vibration: float, scheduler: str | None = None,
              workers: int | None = None) -> list[dict[str, Any]]:
    """Every train at every speed on a Dask cluster; rows by train, then speed (vbi's order)."""
    train_labels(fmu, values, trains, speeds[0])
    client, cluster = _client(scheduler, workers)
    try:
        blob = client.scatter(Path(fmu).read_bytes(), broadcast=True)
        futures = [client.submit(evaluate_check_case, blob, dict(values), t, v, free_vibration,
                                 pure=False)
                   for t in trains for v in speeds]
        return client.gather(futures)
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def rust_display(x: float) -> str:
    """Rust's ``{}`` of an f64: the shortest round-trip digits, never an exponent."""
    if math.isnan(x):
        return "NaN"
    if math.isinf(x):
        return "inf" if x > 0 else "-inf"
    text = format(Decimal(repr(x)), "f")
    return text.rstrip("0").rstrip(".") if "." in text else text


def rust_exp(x: float, digits: int = 12) -> str:
    """Rust's ``{:.12e}`` of an f64 (``1.234567890123e-3``; both round correctly)."""
    if math.isnan(x):
        return "NaN"
    if math.isinf(x):
        return "inf" if x > 0 else "-inf"
    mantissa, exponent = f"{x:.{digits}e}".split("e")
    return f"{mantissa}e{int(exponent)}"


def csv_field(s: str) -> str:
    """``check::csv_field``: quoted when it holds a comma, a quote or a line break."""
    if any(c in s for c in ',"\n\r'):
        return '"' + s.replace('"', '""') + '"'
    return s


def write_check_csv(rows: Sequence[Mapping[str, Any]], path: str | Path) -> Path:
    """``vbi check``'s FILE.csv: its header, the speed as Rust's ``{}``, the rest ``{:.12e}``."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w") as f:
        f.write(",".join(CHECK_COLUMNS) + "\n")
        for r in rows:
            cells = [csv_field(str(r["train"])), rust_display(float(r["speed"]))]
            cells += [rust_exp(float(r[c])) for c in CHECK_COLUMNS[2:]]
            f.write(",".join(cells) + "\n")
    return path


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--check", action="store_true",
                    help="vbi check's rows through TrainBridge.fmu instead of vbi sweep's")
    ap.add_argument("--fmu", help=f"FMU file (default: {DEFAULT_FMU}, with --check "
                    f"{DEFAULT_TRAIN_FMU})")
    ap.add_argument("--preset", help="preset name or TOML file (default: train-bridge)")
    ap.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                    help="override one parameter (repeatable)")
    ap.add_argument("--speeds", required=True, metavar="FROM:TO:STEP",
                    help="speeds FROM + i*STEP up to TO inclusive [m/s; with --check in "
                    "--speed-unit]")
    ap.add_argument("--free-vibration", type=float, default=DEFAULT_FREE_VIBRATION,
                    metavar="S", help="free vibration after the crossing [s] (default: 2)")
    ap.add_argument("--out", required=True, help="output CSV")
    ap.add_argument("--scheduler", help="address of an existing Dask scheduler "
                    "(default: an in-process LocalCluster)")
    ap.add_argument("--workers", type=int, help="LocalCluster worker processes (default: cores)")
    ap.add_argument("--steps-from", metavar="VBI_SWEEP_CSV",
                    help="take each speed's step h from a `vbi sweep` CSV (not with --check)")
    ap.add_argument("--trains", metavar="LIST",
                    help="with --check: HSLM-A (all ten) or a comma-separated list of built-in "
                    "names and train files (default: HSLM-A)")
    ap.add_argument("--speed-unit", metavar="UNIT",
                    help="with --check: unit of --speeds, m/s or km/h (default: m/s)")
    args = ap.parse_args(argv)
    if not (math.isfinite(args.free_vibration) and args.free_vibration >= 0):
        print(f"error: --free-vibration {args.free_vibration}: must be a finite number of "
              "seconds >= 0", file=sys.stderr)
        return 2
    if args.check:
        return _main_check(args)
    if args.trains is not None or args.speed_unit is not None:
        print("error: --trains and --speed-unit belong to --check", file=sys.stderr)
        return 2
    fmu = args.fmu or str(DEFAULT_FMU)
    try:
        from fmpy import read_model_description

        md = read_model_description(fmu)
        values = model_values(args.preset, args.set, md)
        speeds = parse_speeds(args.speeds)
        steps = read_steps(args.steps_from) if args.steps_from else None
    except (ValueError, OSError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    start = time.perf_counter()
    rows = run_sweep(fmu, speeds, values, args.free_vibration, steps=steps,
                     scheduler=args.scheduler, workers=args.workers)
    wall = time.perf_counter() - start
    path = write_csv(rows, args.out)
    per_case = sum(r["seconds"] for r in rows) / len(rows)
    print(f"wrote {len(rows)} speeds to {path} in {wall:.2f} s wall "
          f"(mean {per_case:.3f} s per case inside the workers)", file=sys.stderr)
    return 0


def _main_check(args: argparse.Namespace) -> int:
    """``--check``: vbi check's FILE.csv through TrainBridge.fmu."""
    fmu = args.fmu or str(DEFAULT_TRAIN_FMU)
    if args.steps_from:
        print("error: --steps-from belongs to the sweep; with --check the FMU reports each "
              "crossing's step (check.samplingStep)", file=sys.stderr)
        return 2
    try:
        from fmpy import read_model_description

        md = read_model_description(fmu)
        names = {v.name: v for v in md.modelVariables}
        if not {"train.label", "section[1].w"} <= names.keys():
            raise ValueError(f"{fmu} has no section outputs and train.label: --check needs "
                             "TrainBridge.fmu (target/fmu/TrainBridge.fmu)")
        speed = names["train.speed"]
        bounds = (float(speed.min), float(speed.max))
        values = check_values(args.preset, args.set, md)
        speeds = parse_check_speeds(args.speeds, args.speed_unit or "m/s", bounds)
        trains = parse_trains(args.trains or "HSLM-A")
    except (ValueError, OSError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    start = time.perf_counter()
    try:
        rows = run_check(fmu, trains, speeds, values, args.free_vibration,
                         scheduler=args.scheduler, workers=args.workers)
    except (ValueError, RuntimeError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 1
    wall = time.perf_counter() - start
    path = write_check_csv(rows, args.out)
    per_case = sum(r["seconds"] for r in rows) / len(rows)
    points = sum(r["points"] for r in rows)
    print(f"wrote {len(rows)} crossings ({len(trains)} trains x {len(speeds)} speeds, "
          f"{points} communication points) to {path} in {wall:.2f} s wall (mean "
          f"{per_case:.3f} s per crossing inside the workers)", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())

#!/usr/bin/env python3
"""Speed sweep through the VehicleBridge FMU with FMPy, distributed with Dask.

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

Examples::

    python scripts/sweep_fmu.py --preset train-bridge --speeds 10:300:2 --out out/sweep_fmu.csv
    python scripts/sweep_fmu.py --speeds 40:120:40 --free-vibration 0.5 --out s.csv \\
        --scheduler tcp://127.0.0.1:8786
"""

from __future__ import annotations

import argparse
import hashlib
import math
import os
import sys
import tempfile
import time
from pathlib import Path
from typing import Any, Mapping, Sequence

sys.path.insert(0, str(Path(__file__).resolve().parent))
import simulate_fmu  # noqa: E402

DEFAULT_FMU = simulate_fmu.DEFAULT_FMU

#: ``vbi sweep``'s header (src/analysis/sweep.rs, SWEEP_CSV_HEADER); the first ten are the contract.
SWEEP_COLUMNS = (
    "speed", "max_w_mid", "min_w_mid", "max_Q1", "min_Q1", "max_Q2", "min_Q2",
    "max_abs_a_mid", "max_M_mid", "daf", "step", "t_end",
)
DEFAULT_FREE_VIBRATION = 2.0
SPEED_RANGE_TOLERANCE = 1e-9

# Mirrors of src/physics/simulation.rs (automatic step).
STEPS_PER_PERIOD = 200.0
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
            else:
                values[v.name] = float(v.start)
    values.update(simulate_fmu.preset_values(preset or "train-bridge"))
    for s in sets:
        name, value = simulate_fmu.parse_assignment(s, md)
        values[name] = value
    return values


def automatic_step(values: Mapping[str, Any]) -> float:
    """Mirror of ``automatic_step`` in src/physics/simulation.rs [s]."""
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
    return min(2.0 * math.pi / (STEPS_PER_PERIOD * fastest), quarter_wave)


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
    import cloudpickle
    from dask.distributed import Client, LocalCluster

    module = sys.modules[__name__]
    if __name__ != "__main__":
        # Workers need not have scripts/ on their path: ship this module's code by value.
        cloudpickle.register_pickle_by_value(module)
    cluster = None
    if scheduler:
        client = Client(scheduler)
    else:
        cluster = LocalCluster(n_workers=workers or os.cpu_count() or 1, threads_per_worker=1,
                               processes=True, dashboard_address=None)
        client = Client(cluster)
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


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--fmu", default=str(DEFAULT_FMU), help="FMU file (default: %(default)s)")
    ap.add_argument("--preset", help="preset name or TOML file (default: train-bridge)")
    ap.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                    help="override one parameter (repeatable)")
    ap.add_argument("--speeds", required=True, metavar="FROM:TO:STEP",
                    help="speeds FROM + i*STEP up to TO inclusive [m/s]")
    ap.add_argument("--free-vibration", type=float, default=DEFAULT_FREE_VIBRATION,
                    metavar="S", help="free vibration after the crossing [s] (default: 2)")
    ap.add_argument("--out", required=True, help="output CSV")
    ap.add_argument("--scheduler", help="address of an existing Dask scheduler "
                    "(default: an in-process LocalCluster)")
    ap.add_argument("--workers", type=int, help="LocalCluster worker processes (default: cores)")
    ap.add_argument("--steps-from", metavar="VBI_SWEEP_CSV",
                    help="take each speed's step h from a `vbi sweep` CSV")
    args = ap.parse_args(argv)
    try:
        from fmpy import read_model_description

        md = read_model_description(args.fmu)
        values = model_values(args.preset, args.set, md)
        speeds = parse_speeds(args.speeds)
        steps = read_steps(args.steps_from) if args.steps_from else None
    except (ValueError, OSError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    start = time.perf_counter()
    rows = run_sweep(args.fmu, speeds, values, args.free_vibration, steps=steps,
                     scheduler=args.scheduler, workers=args.workers)
    wall = time.perf_counter() - start
    path = write_csv(rows, args.out)
    per_case = sum(r["seconds"] for r in rows) / len(rows)
    print(f"wrote {len(rows)} speeds to {path} in {wall:.2f} s wall "
          f"(mean {per_case:.3f} s per case inside the workers)", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())

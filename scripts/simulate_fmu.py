#!/usr/bin/env python3
"""Simulate the VehicleBridge FMU (FMI 2.0 Co-Simulation) with FMPy and write a CSV.

The CSV has the same columns, in the same order, as ``vbi simulate``::

    time,Q1,Q2,w_mid,u,theta,u_rate,theta_rate,w_mid_rate,a_mid,M_mid,V_mid,x_rear,x_front

Examples::

    python scripts/simulate_fmu.py --out out/VehicleBridge_default.csv
    python scripts/simulate_fmu.py --preset hyperloop-tube --step 1e-4 --out out/hyperloop_fmu.csv
    python scripts/simulate_fmu.py --preset train-bridge --set vehicle.speed=80 --out fast.csv

``--preset NAME`` reads ``presets/NAME.toml`` (or any TOML file path of the same layout) and
applies its values as FMU start values; ``--set`` overrides follow. Without ``--stop-time``,
the end time is the model description's DefaultExperiment stop time when no preset is given,
and ``vbi simulate``'s default end time (crossing plus two periods of the first beam mode)
for a preset. The communication step (``--step``) defaults to the DefaultExperiment step size.
Every communication point is an output row.
"""

from __future__ import annotations

import argparse
import math
import sys
import tomllib
from pathlib import Path
from typing import Any, Iterable, Mapping

import numpy as np

REPO_ROOT = Path(__file__).resolve().parent.parent
DEFAULT_FMU = REPO_ROOT / "target" / "fmu" / "VehicleBridge.fmu"
PRESET_DIR = REPO_ROOT / "presets"
#: The committed model description fmu-build packs into DEFAULT_FMU (checked to be current).
MODEL_DESCRIPTION = REPO_ROOT / "modelDescription" / "VehicleBridge.xml"

#: Column order of ``vbi simulate`` (src/bin/vbi.rs, CSV_HEADER); the first six are the contract.
CSV_COLUMNS = (
    "time", "Q1", "Q2", "w_mid", "u", "theta", "u_rate", "theta_rate", "w_mid_rate",
    "a_mid", "M_mid", "V_mid", "x_rear", "x_front",
)


def flatten_toml(table: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    """``{"vehicle": {"mass": 1.0}, "gravity": 9.81}`` -> ``{"vehicle.mass": 1.0, "gravity": 9.81}``."""
    flat: dict[str, Any] = {}
    for key, value in table.items():
        name = f"{prefix}{key}"
        if isinstance(value, Mapping):
            flat.update(flatten_toml(value, prefix=name + "."))
        else:
            flat[name] = value
    return flat


def preset_path(preset: str | Path) -> Path:
    """A preset name (``train-bridge``) or a path to a TOML file of the same layout."""
    p = Path(preset)
    if p.suffix == ".toml" or p.exists():
        return p
    path = PRESET_DIR / f"{preset}.toml"
    if not path.exists():
        names = ", ".join(sorted(q.stem for q in PRESET_DIR.glob("*.toml")))
        raise ValueError(f"unknown preset '{preset}' (known: {names})")
    return path


def preset_values(preset: str | Path) -> dict[str, Any]:
    """The preset's parameters as FMU start values, keyed by FMU variable name."""
    with open(preset_path(preset), "rb") as f:
        return flatten_toml(tomllib.load(f))


def default_end_time(values: Mapping[str, Any]) -> float:
    """``vbi simulate``'s default end time [s]: (L + W)/v + 2 periods of the first beam mode.

    Mirrors ``Params::default_end_time`` (src/physics/params.rs): w1 = (pi/L)^2 sqrt(EI/(rho A)).
    """
    length = float(values["beam.length"])
    wheelbase = float(values["vehicle.wheelbase"])
    speed = float(values["vehicle.speed"])
    omega1 = (math.pi / length) ** 2 * math.sqrt(
        float(values["beam.EI"]) / (float(values["beam.density"]) * float(values["beam.area"]))
    )
    return (length + wheelbase) / speed + 2.0 * 2.0 * math.pi / omega1


def committed_default_experiment() -> dict[str, str]:
    """The DefaultExperiment attributes of MODEL_DESCRIPTION (``{}`` if it cannot be read)."""
    import xml.etree.ElementTree as ET

    try:
        node = ET.parse(MODEL_DESCRIPTION).getroot().find("DefaultExperiment")
    except (OSError, ET.ParseError):
        return {}
    return dict(node.attrib) if node is not None else {}


def parse_assignment(text: str, model_description) -> tuple[str, Any]:
    """``NAME=VALUE`` -> (name, typed value) using the variable's type in the model description."""
    if "=" not in text:
        raise ValueError(f"expected NAME=VALUE, got '{text}'")
    name, raw = (s.strip() for s in text.split("=", 1))
    variables = {v.name: v for v in model_description.modelVariables}
    if name not in variables:
        raise ValueError(f"unknown variable '{name}' (known: {', '.join(variables)})")
    kind = variables[name].type
    if kind == "Boolean":
        # The spelling of `vbi --set`: true/false in any letter case, never 1/0.
        if raw.lower() == "true":
            return name, True
        if raw.lower() == "false":
            return name, False
        raise ValueError(
            f"{name}: cannot read '{raw}' as true or false (any letter case; not 1 or 0)")
    if kind == "Integer":
        return name, int(raw)
    return name, float(raw)


def simulate(
    fmu: str | Path = DEFAULT_FMU,
    preset: str | Path | None = None,
    sets: Iterable[str] = (),
    start_values: Mapping[str, Any] | None = None,
    step: float | None = None,
    stop_time: float | None = None,
) -> np.ndarray:
    """Run the FMU with ``fmpy.simulate_fmu`` (Co-Simulation) and return the structured result.

    Start values are applied in this order: the preset's TOML values, ``start_values``, then
    the ``sets`` (``"NAME=VALUE"`` strings). Every communication point (``step`` apart, the
    last one clipped to ``stop_time``) is recorded.
    """
    from fmpy import read_model_description, simulate_fmu

    fmu = str(fmu)
    md = read_model_description(fmu)
    values: dict[str, Any] = {}
    if preset is not None:
        values.update(preset_values(preset))
    values.update(start_values or {})
    for s in sets:
        name, value = parse_assignment(s, md)
        values[name] = value

    if step is None:
        step = md.defaultExperiment.stepSize if md.defaultExperiment else 1e-3
    step = float(step)
    if stop_time is None:
        if preset is not None or values:
            # Same default as `vbi simulate`, computed from the start values actually used.
            merged = {v.name: v.start for v in md.modelVariables if v.start is not None}
            merged.update(values)
            stop_time = default_end_time(merged)
        else:
            stop_time = float(md.defaultExperiment.stopTime)
    stop_time = float(stop_time)

    outputs = [v.name for v in md.modelVariables if v.causality == "output"]
    return simulate_fmu(
        fmu,
        fmi_type="CoSimulation",
        start_time=0.0,
        stop_time=stop_time,
        step_size=step,
        output_interval=step,
        start_values=values,
        output=outputs,
    )


def result_columns(result: np.ndarray) -> list[str]:
    """vbi's column order first, then any further outputs the FMU has."""
    names = list(result.dtype.names)
    return [c for c in CSV_COLUMNS if c in names] + [c for c in names if c not in CSV_COLUMNS]


def write_csv(result: np.ndarray, path: str | Path) -> Path:
    """Write the result with full double precision (``%.17g``, round-trips exactly)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    cols = result_columns(result)
    data = np.column_stack([np.asarray(result[c], dtype=float) for c in cols])
    np.savetxt(path, data, delimiter=",", header=",".join(cols), comments="", fmt="%.17g")
    return path


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    experiment = committed_default_experiment()
    step = experiment.get("stepSize", "?")
    stop = experiment.get("stopTime", "?")
    ap.add_argument("--fmu", default=str(DEFAULT_FMU), help="FMU file (default: %(default)s)")
    ap.add_argument("--preset", help="preset name (presets/NAME.toml) or TOML file path "
                    "(default: none, i.e. the FMU's start values, those of train-bridge for "
                    "VehicleBridge.fmu)")
    ap.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                    help="override one parameter, e.g. --set vehicle.speed=80 (repeatable; "
                    "default: none)")
    ap.add_argument("--step", type=float,
                    help="communication step and output interval [s] (default: the FMU's "
                    f"DefaultExperiment stepSize, {step} s for VehicleBridge.fmu; 1e-3 s if "
                    "the FMU has none)")
    ap.add_argument("--stop-time", type=float,
                    help="stop time [s] (default: without --preset and --set, the FMU's "
                    f"DefaultExperiment stopTime, {stop} s for VehicleBridge.fmu; with either, "
                    "vbi simulate's default end time for the values used: (L+W)/v plus two "
                    "periods of the first beam mode)")
    ap.add_argument("--out", required=True, help="output CSV file (required)")
    args = ap.parse_args(argv)
    try:
        result = simulate(args.fmu, preset=args.preset, sets=args.set, step=args.step,
                          stop_time=args.stop_time)
    except ValueError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    path = write_csv(result, args.out)
    print(f"wrote {len(result)} rows to {path} (stop time {result['time'][-1]:.6g} s)",
          file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())

#!/usr/bin/env python3
"""Build ``target/fmu/VehicleBridgeCoupled.ssp``: Bridge.fmu and Vehicle2DOF.fmu connected (SSP 1.0).

The SSP is a zip with ``SystemStructure.ssd`` and ``resources/Bridge.fmu``,
``resources/Vehicle2DOF.fmu``. The system ``VehicleBridgeCoupled`` wires, as
``scripts/cosimulate.py`` does::

    Vehicle2DOF.x_rear, x_front  -> Bridge.load[1].position, load[2].position
    Vehicle2DOF.Q1, Q2           -> Bridge.load[1].force,    load[2].force
    Bridge.load[a].deflection    -> Vehicle2DOF.rail[a].deflection   (a = 1 rear, 2 front)
    Bridge.load[a].velocity      -> Vehicle2DOF.rail[a].velocity

and binds the preset's parameters at system level (``ssd:ParameterBindings`` with an inline
``ssv:ParameterSet``, names ``<Component>.<variable>``) plus a ``ssd:DefaultExperiment``.

Run it with FMPy (0.3.32)::

    from fmpy.ssp.ssd import read_ssd
    from fmpy.ssp.simulation import simulate_ssp
    ssd = read_ssd("target/fmu/VehicleBridgeCoupled.ssp")
    params = ssd.system.parameterBindings[0].parameterValues[0]
    result = simulate_ssp("target/fmu/VehicleBridgeCoupled.ssp", stop_time=0.5,
                          step_size=1e-4, parameter_set=params)

What FMPy's SSP master does (fmpy/ssp/simulation.py): a fixed-step Jacobi loop that sets the
inputs, steps every component, then copies outputs to inputs (so inputs lag by one step), with
every connector starting at 0; it applies parameters only through its ``parameter_set``
argument (the SSD's own bindings are read but not applied, hence the snippet above) and it
never calls ``fmi2SetRealInputDerivatives``. Without the loads' position derivative,
``Bridge.load[i].velocity`` is the partial derivative dw/dt, so this run reproduces
``VehicleBridge`` with ``contact.totalDerivative=false`` (first order in the step), not the
default; ``scripts/cosimulate.py`` is the master that reproduces the default.
"""

from __future__ import annotations

import argparse
import sys
import zipfile
from pathlib import Path
from xml.sax.saxutils import quoteattr

SCRIPTS = Path(__file__).resolve().parent
sys.path.insert(0, str(SCRIPTS))

import simulate_fmu  # noqa: E402

FMU_DIR = simulate_fmu.REPO_ROOT / "target" / "fmu"
DEFAULT_OUT = FMU_DIR / "VehicleBridgeCoupled.ssp"
SYSTEM = "VehicleBridgeCoupled"

BRIDGE_CONNECTORS = [
    ("load[1].position", "input"), ("load[2].position", "input"),
    ("load[1].force", "input"), ("load[2].force", "input"),
    ("load[1].deflection", "output"), ("load[1].velocity", "output"),
    ("load[2].deflection", "output"), ("load[2].velocity", "output"),
    ("w_mid", "output"), ("a_mid", "output"), ("M_mid", "output"),
]
VEHICLE_CONNECTORS = [
    ("rail[1].deflection", "input"), ("rail[1].velocity", "input"),
    ("rail[2].deflection", "input"), ("rail[2].velocity", "input"),
    ("Q1", "output"), ("Q2", "output"), ("x_rear", "output"), ("x_front", "output"),
    ("u", "output"), ("theta", "output"),
]
CONNECTIONS = [
    ("Vehicle2DOF", "x_rear", "Bridge", "load[1].position"),
    ("Vehicle2DOF", "x_front", "Bridge", "load[2].position"),
    ("Vehicle2DOF", "Q1", "Bridge", "load[1].force"),
    ("Vehicle2DOF", "Q2", "Bridge", "load[2].force"),
    ("Bridge", "load[1].deflection", "Vehicle2DOF", "rail[1].deflection"),
    ("Bridge", "load[1].velocity", "Vehicle2DOF", "rail[1].velocity"),
    ("Bridge", "load[2].deflection", "Vehicle2DOF", "rail[2].deflection"),
    ("Bridge", "load[2].velocity", "Vehicle2DOF", "rail[2].velocity"),
]


def parameters(preset: str) -> list[tuple[str, str, object]]:
    """(``Component.variable``, type, value) for the preset's values each FMU has."""
    from fmpy import read_model_description

    values = simulate_fmu.preset_values(preset)
    out = []
    for comp in ("Bridge", "Vehicle2DOF"):
        md = read_model_description(str(FMU_DIR / f"{comp}.fmu"))
        kinds = {v.name: v.type for v in md.modelVariables if v.causality == "parameter"}
        for name, value in values.items():
            if name in kinds:
                out.append((f"{comp}.{name}", kinds[name], value))
    return out


def ssd_xml(preset: str, stop_time: float) -> str:
    lines = [
        '<?xml version="1.0" encoding="UTF-8"?>',
        '<ssd:SystemStructureDescription'
        ' xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon"'
        ' xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription"'
        ' xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues"'
        f' version="1.0" name="{SYSTEM}" generationTool="vbi scripts/make_ssp.py">',
        f'  <ssd:System name="{SYSTEM}" description='
        + quoteattr("Bridge.fmu and Vehicle2DOF.fmu connected: reproduces VehicleBridge.fmu")
        + ">",
        "    <ssd:ParameterBindings>",
        "      <ssd:ParameterBinding>",
        "        <ssd:ParameterValues>",
        f'          <ssv:ParameterSet version="1.0" name={quoteattr(preset)}>',
        "            <ssv:Parameters>",
    ]
    for name, kind, value in parameters(preset):
        text = str(value).lower() if isinstance(value, bool) else repr(value)
        lines.append(f"              <ssv:Parameter name={quoteattr(name)}>"
                     f"<ssv:{kind} value={quoteattr(text)}/></ssv:Parameter>")
    lines += [
        "            </ssv:Parameters>",
        "          </ssv:ParameterSet>",
        "        </ssd:ParameterValues>",
        "      </ssd:ParameterBinding>",
        "    </ssd:ParameterBindings>",
        "    <ssd:Elements>",
    ]
    for comp, connectors in (("Bridge", BRIDGE_CONNECTORS), ("Vehicle2DOF", VEHICLE_CONNECTORS)):
        lines.append(f'      <ssd:Component name="{comp}" type="application/x-fmu-sharedlibrary"'
                     f' source="resources/{comp}.fmu">')
        lines.append("        <ssd:Connectors>")
        for name, kind in connectors:
            lines.append(f"          <ssd:Connector name={quoteattr(name)} kind=\"{kind}\">"
                         "<ssc:Real/></ssd:Connector>")
        lines.append("        </ssd:Connectors>")
        lines.append("      </ssd:Component>")
    lines.append("    </ssd:Elements>")
    lines.append("    <ssd:Connections>")
    for se, sc, ee, ec in CONNECTIONS:
        lines.append(f"      <ssd:Connection startElement=\"{se}\" startConnector={quoteattr(sc)}"
                     f" endElement=\"{ee}\" endConnector={quoteattr(ec)}/>")
    lines += [
        "    </ssd:Connections>",
        "  </ssd:System>",
        f'  <ssd:DefaultExperiment startTime="0.0" stopTime="{stop_time!r}"/>',
        "</ssd:SystemStructureDescription>",
        "",
    ]
    return "\n".join(lines)


def make_ssp(out: Path = DEFAULT_OUT, preset: str = "train-bridge") -> Path:
    values = simulate_fmu.preset_values(preset)
    stop = round(simulate_fmu.default_end_time(values), 6)
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    with zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr("SystemStructure.ssd", ssd_xml(preset, stop))
        for comp in ("Bridge", "Vehicle2DOF"):
            z.write(FMU_DIR / f"{comp}.fmu", f"resources/{comp}.fmu")
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--preset", default="train-bridge",
                    help="preset whose parameters the SSD binds (default: %(default)s)")
    ap.add_argument("--out", default=str(DEFAULT_OUT), help="SSP file (default: %(default)s)")
    args = ap.parse_args(argv)
    for comp in ("Bridge", "Vehicle2DOF"):
        if not (FMU_DIR / f"{comp}.fmu").exists():
            print(f"error: {FMU_DIR / comp}.fmu missing; run: make fmu", file=sys.stderr)
            return 2
    print(make_ssp(Path(args.out), args.preset))
    return 0


if __name__ == "__main__":
    sys.exit(main())

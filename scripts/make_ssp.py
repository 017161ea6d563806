#!/usr/bin/env python3
"""Build ``target/fmu/VehicleBridgeCoupled.ssp``: Bridge.fmu and Vehicle2DOF.fmu connected (SSP 1.0).

The SSP is a zip with ``SystemStructure.ssd``, ``resources/Bridge.fmu``,
``resources/Vehicle2DOF.fmu`` and one parameter set per preset, ``resources/<preset>.ssv``
(thesis-appendix, train-bridge, hyperloop-tube: every ``presets/*.toml``). The system
``VehicleBridgeCoupled`` wires, as ``scripts/cosimulate.py`` does::

    Vehicle2DOF.x_rear, x_front  -> Bridge.load[1].position, load[2].position
    Vehicle2DOF.Q1, Q2           -> Bridge.load[1].force,    load[2].force
    Bridge.load[a].deflection    -> Vehicle2DOF.rail[a].deflection   (a = 1 rear, 2 front)
    Bridge.load[a].velocity      -> Vehicle2DOF.rail[a].velocity

Formulation (also in the SSD: the system's ``description`` and the ``ssd:Annotations`` of type
``org.vbi.formulation``): VehicleBridge's default, ``contact.totalDerivative=true``, to first
order in the communication step. The rail velocity wired is ``Bridge.load[i].velocity``, the
total derivative dw/dt + (dx_i/dt) dw/dx. FMPy's SSP master (fmpy/ssp/simulation.py, 0.3.32)
is a fixed-step Jacobi loop that sets the inputs, steps every component, then copies the
outputs to the inputs for the next step, with every connector starting at 0, and it never
calls ``fmi2SetRealInputDerivatives``; Bridge.fmu then infers each load's speed from its
positions at the last two communication points, (x_k - x_{k-1}) / (t_k - t_{k-1}) (0 over the
first step, exact at constant speed), and moves the load within each step at that speed. A
master that passes dx/dt (``scripts/cosimulate.py``) gets the same formulation. For the thesis'
partial derivative (``contact.totalDerivative=false``) connect ``Bridge.load[i].velocityPartial``
instead.

Parameter sets. The SSD binds one of them at system level (``ssd:ParameterBinding
source="resources/<preset>.ssv"``, names ``<Component>.<variable>``; ``--preset``, default
train-bridge) and its ``ssd:DefaultExperiment`` is that preset's whole run: stop time
(L + W)/v plus two periods of the first beam mode (``vbi simulate``'s default end time, and
VehicleBridge.fmu's DefaultExperiment for train-bridge), with the step size in an
``org.vbi.experiment`` annotation. The other presets ship unbound (SSP applies every binding,
later ones overriding earlier ones, so alternatives cannot all be bindings); the
``org.vbi.parameterSets`` annotation lists every set with its stop time and step size, and
``parameter_sets()`` below reads it. The step size is at most 1e-3 s and gives at least 1000
steps per crossing (rounded down to a power of ten).

=================  ============================  =============  =========
parameter set      resource                      stop time [s]  step [s]
=================  ============================  =============  =========
thesis-appendix    resources/thesis-appendix.ssv 12.657227      1e-3
train-bridge       resources/train-bridge.ssv    3.518407       1e-3
hyperloop-tube     resources/hyperloop-tube.ssv  0.511515       1e-4
=================  ============================  =============  =========

Run it with FMPy (0.3.32), which applies parameters only through ``parameter_set`` (it reads
the SSD's binding but does not apply it) and does not read the DefaultExperiment::

    from fmpy.ssp.ssd import read_ssd, read_ssv
    from fmpy.ssp.simulation import simulate_ssp
    ssp = "target/fmu/VehicleBridgeCoupled.ssp"
    # the bound set (train-bridge), over the whole crossing plus free vibration:
    params = read_ssd(ssp).system.parameterBindings[0].parameterValues[0]
    result = simulate_ssp(ssp, stop_time=3.518407, step_size=1e-3, parameter_set=params)
    # another preset: select its .ssv
    params = read_ssv(ssp, resource="resources/hyperloop-tube.ssv")
    result = simulate_ssp(ssp, stop_time=0.511515, step_size=1e-4, parameter_set=params)

Compare with ``VehicleBridge.fmu`` at its defaults: peak w_mid within 3.4e-5, 9.7e-6, 2.5e-5
and peak Q1 within 8.3e-7, 8.1e-7, 5.3e-5 for train-bridge, hyperloop-tube, thesis-appendix at
the steps above (train-bridge: Q1 142229.48 N against 142229.59 N); against
``contact.totalDerivative=false`` the train-bridge peaks differ by 3.8e-4 (w_mid) and 8.8e-5
(Q1, 142216.92 N).
"""

from __future__ import annotations

import argparse
import math
import sys
import zipfile
from pathlib import Path
from typing import Any
from xml.etree import ElementTree
from xml.sax.saxutils import quoteattr

SCRIPTS = Path(__file__).resolve().parent
sys.path.insert(0, str(SCRIPTS))

import simulate_fmu  # noqa: E402

FMU_DIR = simulate_fmu.REPO_ROOT / "target" / "fmu"
DEFAULT_OUT = FMU_DIR / "VehicleBridgeCoupled.ssp"
SYSTEM = "VehicleBridgeCoupled"
DEFAULT_PRESET = "train-bridge"
#: Namespace of this tool's annotation content (org.vbi.* annotation types).
VBI_NS = "urn:vbi:ssp-annotations:1"
SSD_NS = "http://ssp-standard.org/SSP1/SystemStructureDescription"
SSC_NS = "http://ssp-standard.org/SSP1/SystemStructureCommon"
#: What the SSP yields (the system's description attribute).
DESCRIPTION = (
    "Bridge.fmu and Vehicle2DOF.fmu connected. It gives VehicleBridge.fmu at its default "
    "contact.totalDerivative=true (total-derivative rail velocity), first order in the "
    "communication step, also when run by a master that passes no input derivatives (such as "
    "FMPy's SSP runner): Bridge.fmu then infers the loads' speed from their positions; see the "
    "org.vbi.formulation annotation.")
FORMULATION = (
    "The rail velocity is Bridge.load[i].velocity, the total derivative dw(x_i(t),t)/dt = "
    "dw/dt + (dx_i/dt) dw/dx. dx_i/dt is the position input's derivative when the master passes "
    "it (fmi2SetRealInputDerivatives, order 1; scripts/cosimulate.py does); a master that passes "
    "none (FMPy 0.3.32's fmpy.ssp.simulation: fixed-step Jacobi, no input derivatives) gets the "
    "speed Bridge.fmu infers from the positions at the last two communication points, "
    "(x_k - x_{k-1})/(t_k - t_{k-1}) (0 over the first step, exact at constant speed). Either way "
    "this system reproduces VehicleBridge.fmu with contact.totalDerivative=true, its default, "
    "to first order in the communication step (inputs held over each step). For the thesis' "
    "partial derivative (contact.totalDerivative=false) connect Bridge.load[i].velocityPartial "
    "instead.")
#: The formulation the system yields (the org.vbi.formulation annotation's ``yields``).
YIELDS = "contact.totalDerivative=true"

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


def preset_names() -> list[str]:
    """Every preset (``presets/*.toml``), sorted."""
    return sorted(q.stem for q in simulate_fmu.PRESET_DIR.glob("*.toml"))


def experiment(preset: str) -> tuple[float, float]:
    """(stop time, step size) of the preset's whole run: stop = ``vbi simulate``'s default end
    time (L + W)/v + 2 periods of the first beam mode, rounded to 6 decimals; step = the
    largest power of ten <= min(1e-3, (L + W)/v / 1000)."""
    values = simulate_fmu.preset_values(preset)
    crossing = (float(values["beam.length"]) + float(values["vehicle.wheelbase"])) / float(
        values["vehicle.speed"])
    step = 10.0 ** math.floor(math.log10(min(1e-3, crossing / 1000.0)) + 1e-9)
    return round(simulate_fmu.default_end_time(values), 6), float(f"{step:.0e}")


def parameters(preset: str) -> list[tuple[str, str, object]]:
    """(``Component.variable``, type, value) for the preset's values each FMU has, plus
    ``Bridge.loads.count = 2`` (the vehicle's two axles)."""
    from fmpy import read_model_description

    values = dict(simulate_fmu.preset_values(preset))
    values["loads.count"] = 2
    out = []
    for comp in ("Bridge", "Vehicle2DOF"):
        md = read_model_description(str(FMU_DIR / f"{comp}.fmu"))
        kinds = {v.name: v.type for v in md.modelVariables if v.causality == "parameter"}
        for name, value in values.items():
            if name in kinds:
                out.append((f"{comp}.{name}", kinds[name], value))
    return out


def ssv_xml(preset: str) -> str:
    """``resources/<preset>.ssv``: the preset's parameters as an SSV 1.0 parameter set."""
    stop, step = experiment(preset)
    lines = [
        '<?xml version="1.0" encoding="UTF-8"?>',
        '<ssv:ParameterSet xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues"'
        f' version="1.0" name={quoteattr(preset)} description='
        + quoteattr(f"preset {preset} (presets/{preset}.toml); whole run: stop time {stop!r} s, "
                    f"step size {step!r} s")
        + ">",
        "  <ssv:Parameters>",
    ]
    for name, kind, value in parameters(preset):
        text = str(value).lower() if isinstance(value, bool) else repr(value)
        lines.append(f"    <ssv:Parameter name={quoteattr(name)}>"
                     f"<ssv:{kind} value={quoteattr(text)}/></ssv:Parameter>")
    lines += ["  </ssv:Parameters>", "</ssv:ParameterSet>", ""]
    return "\n".join(lines)


def ssd_xml(preset: str, stop_time: float | None = None) -> str:
    """The SSD with ``preset`` bound (``resources/<preset>.ssv``) and its whole run as the
    DefaultExperiment (``stop_time`` overrides the stop time)."""
    presets = preset_names()
    if preset not in presets:
        raise ValueError(f"unknown preset {preset!r} (known: {', '.join(presets)})")
    stop, step = experiment(preset)
    if stop_time is not None:
        stop = stop_time
    lines = [
        '<?xml version="1.0" encoding="UTF-8"?>',
        '<ssd:SystemStructureDescription'
        f' xmlns:ssc="{SSC_NS}"'
        f' xmlns:ssd="{SSD_NS}"'
        ' xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues"'
        f' xmlns:vbi="{VBI_NS}"'
        f' version="1.0" name="{SYSTEM}" generationTool="vbi scripts/make_ssp.py">',
        f'  <ssd:System name="{SYSTEM}" description=' + quoteattr(DESCRIPTION) + ">",
        "    <ssd:ParameterBindings>",
        f'      <ssd:ParameterBinding source="resources/{preset}.ssv"/>',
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
        "    <ssd:Annotations>",
        '      <ssc:Annotation type="org.vbi.formulation">',
        f'        <vbi:Formulation yields="{YIELDS}" railVelocity="Bridge.load[i].velocity"'
        f' withoutInputDerivatives="{YIELDS}" withPositionDerivatives="{YIELDS}"'
        ' orderInStep="1"'
        f" description={quoteattr(FORMULATION)}/>",
        "      </ssc:Annotation>",
        '      <ssc:Annotation type="org.vbi.parameterSets">',
        f"        <vbi:ParameterSets bound={quoteattr(preset)}>",
    ]
    for name in presets:
        s_stop, s_step = experiment(name)
        lines.append(f"          <vbi:ParameterSet name={quoteattr(name)}"
                     f' source="resources/{name}.ssv" stopTime="{s_stop!r}"'
                     f' stepSize="{s_step!r}"/>')
    lines += [
        "        </vbi:ParameterSets>",
        "      </ssc:Annotation>",
        "    </ssd:Annotations>",
        "  </ssd:System>",
        f'  <ssd:DefaultExperiment startTime="0.0" stopTime="{stop!r}">',
        "    <ssd:Annotations>",
        '      <ssc:Annotation type="org.vbi.experiment">',
        f'        <vbi:Experiment parameterSet={quoteattr(preset)} stepSize="{step!r}"/>',
        "      </ssc:Annotation>",
        "    </ssd:Annotations>",
        "  </ssd:DefaultExperiment>",
        "</ssd:SystemStructureDescription>",
        "",
    ]
    return "\n".join(lines)


def make_ssp(out: Path = DEFAULT_OUT, preset: str = DEFAULT_PRESET) -> Path:
    """Write the SSP with ``preset`` bound and every preset's ``resources/<preset>.ssv``."""
    xml = ssd_xml(preset)
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    with zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr("SystemStructure.ssd", xml)
        for name in preset_names():
            z.writestr(f"resources/{name}.ssv", ssv_xml(name))
        for comp in ("Bridge", "Vehicle2DOF"):
            z.write(FMU_DIR / f"{comp}.fmu", f"resources/{comp}.fmu")
    return out


def parameter_sets(ssp: str | Path) -> dict[str, dict[str, Any]]:
    """The SSP's parameter sets from its ``org.vbi.parameterSets`` annotation:
    ``{name: {"source": "resources/<name>.ssv", "stop_time": s, "step_size": h,
    "bound": bool}}`` (load one with ``fmpy.ssp.ssd.read_ssv(ssp, resource=source)``)."""
    with zipfile.ZipFile(ssp) as z:
        root = ElementTree.fromstring(z.read("SystemStructure.ssd"))
    ns = {"ssd": SSD_NS, "ssc": SSC_NS, "vbi": VBI_NS}
    sets = root.find("ssd:System/ssd:Annotations/ssc:Annotation[@type='org.vbi.parameterSets']"
                     "/vbi:ParameterSets", ns)
    if sets is None:
        raise ValueError(f"{ssp}: no org.vbi.parameterSets annotation")
    return {e.get("name"): {"source": e.get("source"), "stop_time": float(e.get("stopTime")),
                            "step_size": float(e.get("stepSize")),
                            "bound": e.get("name") == sets.get("bound")}
            for e in sets.findall("vbi:ParameterSet", ns)}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--preset", default=DEFAULT_PRESET,
                    help="preset the SSD binds and whose whole run is its DefaultExperiment; "
                         "every preset ships as resources/<preset>.ssv (default: %(default)s)")
    ap.add_argument("--out", default=str(DEFAULT_OUT), help="SSP file (default: %(default)s)")
    args = ap.parse_args(argv)
    for comp in ("Bridge", "Vehicle2DOF"):
        if not (FMU_DIR / f"{comp}.fmu").exists():
            print(f"error: {FMU_DIR / comp}.fmu missing; run: make fmu", file=sys.stderr)
            return 2
    try:
        print(make_ssp(Path(args.out), args.preset))
    except ValueError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())

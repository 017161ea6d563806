#!/usr/bin/env python3
"""Regenerate the figures of README.md and docs/*.md that the code produces in seconds.

A generated block in a Markdown file is delimited by two HTML comments::

    <!-- BEGIN generated: NAME -->
    ...text written by this script...
    <!-- END generated: NAME -->

(or both on one line, for a number inside a sentence). Every NAME is one generator below; it
runs ``target/release/vbi`` (simulate, sweep, presets, check) or reads and runs the FMUs in
``target/fmu/`` with FMPy, and renders a Markdown table or phrase.

    .venv/bin/python scripts/docs_figures.py           # --check: exit 1 listing what differs
    .venv/bin/python scripts/docs_figures.py --write   # rewrite the blocks (and images) in place
    .venv/bin/python scripts/docs_figures.py --only presets --only parameters   # a subset

It needs ``target/release/vbi`` and ``target/fmu/*.fmu`` (``make vbi fmu``) and the venv's
numpy and FMPy (``make venv``). The committed pictures in ``IMAGES`` (``docs/img/``, the README's
figures among them) are redrawn by ``vbi plot`` or ``vbi check`` and compared byte for byte.

``--check`` compares the committed text with a fresh run *within the printed digits*: the two
texts must be equal except for numbers with a decimal point or an exponent, each of which may
differ by at most one unit of its last printed digit (a value just at a rounding boundary).
A block whose NAME has no generator, and a generator whose block is in no file, are errors
too. ``scripts/tests/test_docs_figures.py`` runs the check.

Figures that need long runs (benchmarks, fuzzing, valgrind, the thesis' O(steps^2) scheme, the
co-simulation order study) are typed in the docs with the command and date that measured
them; the thesis-scheme peaks that the ``thesis-comparison`` table shows next to fresh ``vbi``
peaks are the constants ``THESIS_SCHEME_PEAKS_MM`` below.
"""

from __future__ import annotations

import argparse
import json
import math
import re
import shutil
import subprocess
import sys
import tempfile
import zipfile
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np

REPO_ROOT = Path(__file__).resolve().parent.parent
DEFAULT_VBI = REPO_ROOT / "target" / "release" / "vbi"
DEFAULT_FMU_DIR = REPO_ROOT / "target" / "fmu"
PRESETS = ("thesis-appendix", "train-bridge", "hyperloop-tube")
FMUS = ("VehicleBridge", "Bridge", "Vehicle2DOF", "TrainBridge")

BLOCK = re.compile(
    r"(<!-- BEGIN generated: (?P<name>[A-Za-z0-9_-]+) -->)(?P<body>.*?)(<!-- END generated: (?P=name) -->)",
    re.S,
)
ANY_MARKER = re.compile(r"<!-- (BEGIN|END) generated: ([A-Za-z0-9_-]+) -->")

#: Peak mid-span deflection [mm] of the thesis' Appendix A scheme (as printed, mode sum fixed,
#: Duhamel integral fixed, both fixed), measured 2026-12-13 with
#: ``python3 scripts/thesis_appendix.py --all --vbi --out peaks.csv`` (about 10 s per variant
#: and preset: too slow for the check). Copied here so that the table can show them next to
#: fresh ``vbi`` peaks.
THESIS_SCHEME_PEAKS_MM = {
    "thesis-appendix": ("67.93", "4.454", "40.40", "2.5683"),
    "train-bridge": ("23.24", "1.588", "17.54", "1.1177"),
    "hyperloop-tube": ("1.563", "0.0978", "1.668", "0.10450"),
}


# ----- number formatting ---------------------------------------------------------------------

def fixed(x: float, decimals: int) -> str:
    s = f"{x:.{decimals}f}"
    return "0" + s[2:] if s.startswith("-0") and float(s) == 0 else s


def sig(x: float, digits: int) -> str:
    """x with `digits` significant digits in fixed-point notation (2.568068, 0.1044974)."""
    if x == 0 or not math.isfinite(x):
        return f"{x:g}"
    decimals = max(0, digits - 1 - math.floor(math.log10(abs(x))))
    return fixed(x, decimals)


def sci(x: float, digits: int = 2) -> str:
    """x in the docs' exponent notation: 8.9e-7, 1.4e-5 (no '+', no leading zero)."""
    mant, exp = f"{x:.{digits - 1}e}".split("e")
    return f"{mant}e{int(exp)}"


def compact(x: float) -> str:
    """A parameter value or range bound as the docs print it: 2400, 6.28e12, 1e-3, 0.5."""
    if x == 0:
        return "0"
    if x == int(x) and abs(x) < 1e9:
        return str(int(x))
    if 1e-3 <= abs(x) < 1e9:
        return f"{x:.15g}"
    mant, exp = f"{x:.15e}".split("e")
    mant = mant.rstrip("0").rstrip(".")
    return f"{mant}e{int(exp)}"


def bound(x: float) -> str:
    """A range bound: powers of ten from 1e4 up and 1e-2 down as 1eN (1e-3, 1e8), else compact."""
    if x > 0 and math.log10(x) == round(math.log10(x)) and not -2 < math.log10(x) < 4:
        return f"1e{round(math.log10(x))}"
    return compact(x)


def percent(x: float) -> str:
    """A relative change as a signed percentage with two significant digits: +0.042 %."""
    return ("+" if x >= 0 else "-") + sig(abs(x) * 100, 2) + " %"


def table(header: list[str], rows: list[list[str]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(lines)


# ----- running vbi and the FMUs ----------------------------------------------------------------

@dataclass
class Run:
    """One ``vbi simulate`` run: the columns the docs use, the internal step and the end time."""

    time: np.ndarray
    q1: np.ndarray
    q2: np.ndarray
    w_mid: np.ndarray
    a_mid: np.ndarray
    step: float
    t_end: float


@dataclass
class Context:
    vbi: Path
    fmu_dir: Path
    tmp: Path
    _runs: dict = field(default_factory=dict)
    _sweeps: dict = field(default_factory=dict)
    _presets: dict | None = None

    def vbi_run(self, *args: str, check: bool = True) -> subprocess.CompletedProcess:
        return subprocess.run([str(self.vbi), *args], capture_output=True, text=True, check=check)

    def simulate(self, preset: str, *sets: str) -> Run:
        key = (preset, sets)
        if key not in self._runs:
            out = self.tmp / f"run{len(self._runs)}.csv"
            args = ["simulate", "--preset", preset, "--out", str(out)]
            for s in sets:
                args += ["--set", s]
            err = self.vbi_run(*args).stderr
            with open(out) as f:
                header = f.readline().strip().split(",")
            names = ("time", "Q1", "Q2", "w_mid", "a_mid")
            cols = np.loadtxt(out, delimiter=",", skiprows=1, ndmin=2,
                              usecols=[header.index(n) for n in names])
            out.unlink()
            # The exact internal step as vbi reports it; else the CSV's first interval (the
            # default output interval is the internal step).
            m = re.search(r"internal step (\S+) s", err)
            step = float(m.group(1)) if m else float(cols[1, 0] - cols[0, 0])
            self._runs[key] = Run(*cols.T, step=step, t_end=float(cols[-1, 0]))
        return self._runs[key]

    def presets(self) -> dict[str, dict]:
        """``vbi presets``: {preset: {"values": {name: (value, unit)}, "end": s, "f1": Hz}}."""
        if self._presets is None:
            text = self.vbi_run("presets").stdout
            result: dict[str, dict] = {}
            cur = None
            for line in text.splitlines():
                if m := re.fullmatch(r"(\S+):", line):
                    cur = result.setdefault(m.group(1), {"values": {}})
                elif m := re.fullmatch(r"  (\S+) = (\S+)(?: (\S+))?", line):
                    cur["values"][m.group(1)] = (m.group(2), m.group(3) or "")
                elif m := re.fullmatch(
                        r"  \(default end time (\S+) s, first beam frequency (\S+) Hz\)", line):
                    cur["end"], cur["f1"] = m.group(1), m.group(2)
            if set(result) != set(PRESETS):
                raise RuntimeError(f"vbi presets lists {sorted(result)}")
            self._presets = result
        return self._presets

    def value(self, preset: str, name: str) -> float:
        text = self.presets()[preset]["values"][name][0]
        return {"true": 1.0, "false": 0.0}[text] if text in ("true", "false") else float(text)

    def half_weight(self, preset: str) -> float:
        return 0.5 * self.value(preset, "vehicle.mass") * self.value(preset, "gravity")

    def static_deflection(self, preset: str) -> float:
        v = lambda n: self.value(preset, n)  # noqa: E731
        return v("vehicle.mass") * v("gravity") * v("beam.length") ** 3 / (48 * v("beam.EI"))

    def sweep(self, speeds: str) -> tuple[dict[str, np.ndarray], dict]:
        if speeds not in self._sweeps:
            out = self.tmp / f"sweep{len(self._sweeps)}.csv"
            self.vbi_run("sweep", "--preset", "train-bridge", "--speeds", speeds, "--out", str(out))
            data = np.genfromtxt(out, delimiter=",", names=True, dtype=float)
            rows = {n: np.atleast_1d(data[n]) for n in data.dtype.names}
            summary = json.loads(out.with_suffix(".summary.json").read_text())
            self._sweeps[speeds] = (rows, summary)
        return self._sweeps[speeds]

    def model_description(self, fmu: str) -> ET.Element:
        with zipfile.ZipFile(self.fmu_dir / f"{fmu}.fmu") as z:
            return ET.fromstring(z.read("modelDescription.xml"))


# ----- generators ------------------------------------------------------------------------------

GENERATORS: dict[str, Callable[[Context], str]] = {}


def generator(name: str):
    def register(f):
        GENERATORS[name] = f
        return f
    return register


def range_text(ctx: Context, name: str) -> str:
    """The allowed range as vbi states it when a value is refused (``--set NAME=-1``)."""
    err = ctx.vbi_run("simulate", "--set", f"{name}=-1", "--out", str(ctx.tmp / "refused.csv"),
                      check=False).stderr
    if "as true or false" in err:
        return "`true` or `false`"
    m = re.search(r"allowed (.*)$", err.strip())
    if not m:
        raise RuntimeError(f"vbi accepted {name}=-1 or said: {err!r}")
    text = m.group(1)
    text = re.sub(r"\[(\S+), (\S+)\]",
                  lambda g: f"{bound(float(g.group(1)))} … {bound(float(g.group(2)))}", text)
    return text


@generator("parameters")
def gen_parameters(ctx: Context) -> str:
    md = ctx.model_description("VehicleBridge")
    rows = []
    for sv in md.iter("ScalarVariable"):
        if sv.get("causality") != "parameter":
            continue
        name = sv.get("name")
        unit = sv[0].get("unit") or "–"
        rows.append([f"`{name}`", "–" if unit == "1" else unit, range_text(ctx, name),
                     sv.get("description")])
    return table(["name", "unit", "valid range", "meaning"], rows)


@generator("preset-values")
def gen_preset_values(ctx: Context) -> str:
    p = ctx.presets()
    names = list(p[PRESETS[0]]["values"])
    rows = []
    for n in names:
        unit = p[PRESETS[0]]["values"][n][1]
        cells = []
        for preset in PRESETS:
            text = p[preset]["values"][n][0]
            cells.append(text if text in ("true", "false") else compact(float(text)))
        rows.append([f"`{n}`" + (f" [{unit}]" if unit else "")] + cells)
    rows.append(["default end time (crossing + 2 first-mode periods) [s]"]
                + [p[x]["end"] for x in PRESETS])
    rows.append(["first beam frequency f₁ [Hz]"] + [p[x]["f1"] for x in PRESETS])
    rows.append(["static mid-span deflection M·g·L³/(48EI) [mm]"]
                + [sig(ctx.static_deflection(x) * 1e3, 4) for x in PRESETS])
    rows.append(["M·g/2 [N]"] + [compact(round(ctx.half_weight(x), 2)) for x in PRESETS])
    return table(["parameter"] + [f"`{x}`" for x in PRESETS], rows)


def peaks(run: Run) -> tuple[float, float, float]:
    return run.w_mid.max(), run.q1.max(), run.q2.max()


@generator("presets")
def gen_presets(ctx: Context) -> str:
    rows = []
    for preset in PRESETS:
        tot = ctx.simulate(preset)
        par = ctx.simulate(preset, "contact.totalDerivative=false")
        g2 = ctx.half_weight(preset)
        w_t, w_p = tot.w_mid.max() * 1e3, par.w_mid.max() * 1e3
        dq = [(r.q1.max() - g2, r.q2.max() - g2) for r in (tot, par)]
        ratio = max(dq[0]) / max(dq[1])
        rows.append([
            preset,
            f"{fixed(w_t, 7)} / {fixed(w_p, 7)} ({percent(w_p / w_t - 1)})",
            f"{sig(dq[0][0], 4)} / {sig(dq[1][0], 4)}",
            f"{sig(dq[0][1], 4)} / {sig(dq[1][1], 4)}",
            sig(ratio, 3),
        ])
    return table(["preset", "peak w_mid total / partial [mm]",
                  "max Q1 − Mg/2 total / partial [N]", "max Q2 − Mg/2 total / partial [N]",
                  "dynamic force total ÷ partial"], rows)


@generator("converged")
def gen_converged(ctx: Context) -> str:
    rows = []
    for preset in PRESETS:
        for total in ("true", "false"):
            for modes in (5, 50):
                sets = [f"beam.modes={modes}"] + ([] if total == "true" else
                                                  ["contact.totalDerivative=false"])
                run = ctx.simulate(preset, *sets)
                half = ctx.simulate(preset, *sets, f"solver.step={run.step / 2!r}")
                p1, p2 = peaks(run), peaks(half)
                change = max(abs(b / a - 1) for a, b in zip(p1, p2))
                # a_mid on the common grid (every other point of the h/2 run).
                n = min(len(run.time), (len(half.time) + 1) // 2)
                if np.abs(half.time[::2][:n] - run.time[:n]).max() > 1e-9 * run.t_end:
                    raise RuntimeError(f"{preset} {sets}: the h/2 grid does not contain the h grid")
                a_scale = np.abs(run.a_mid).max()
                a_change = np.abs(half.a_mid[::2][:n] - run.a_mid[:n]).max() / a_scale
                rows.append([preset, total, str(modes), sci(run.step, 4),
                             fixed(p1[0] * 1e3, 7), fixed(p1[1] * 1e-3, 6),
                             fixed(p1[2] * 1e-3, 6), sci(change), sig(a_scale, 4),
                             sci(a_change)])
    return table(["preset", "total derivative", "N", "h [s]", "peak w_mid [mm]",
                  "peak Q1 [kN]", "peak Q2 [kN]", "change at h/2",
                  "max abs(a_mid) [m/s²]", "a_mid history change at h/2"], rows)


@generator("train-bridge-high-modes")
def gen_train_high_modes(ctx: Context) -> str:
    """Inline: the N from which h <= L/(2Nv) binds for train-bridge (L/(2 v h))."""
    run = ctx.simulate("train-bridge")
    n = ctx.value("train-bridge", "beam.length") / (
        2 * ctx.value("train-bridge", "vehicle.speed") * run.step)
    return f"N ≈ {round(n, -2):.0f}"


@generator("thesis-comparison")
def gen_thesis(ctx: Context) -> str:
    rows = []
    for preset in PRESETS:
        printed, mode_sum, duhamel, both = THESIS_SCHEME_PEAKS_MM[preset]
        ours = ctx.simulate(preset, "contact.totalDerivative=false").w_mid.max() * 1e3
        rows.append([preset, f"{printed} mm", f"{mode_sum} mm", f"{duhamel} mm", f"{both} mm",
                     f"{sig(ours, 5)} mm", f"{sig(ctx.static_deflection(preset) * 1e3, 4)} mm",
                     sig(float(printed) / ours, 3)])
    return table(["preset", "as printed", "mode sum fixed", "Duhamel fixed", "both fixed",
                  "`vbi` (partial derivative)", "static", "as printed ÷ `vbi`"], rows)


@generator("train-history")
def gen_train_history(ctx: Context) -> str:
    run = ctx.simulate("train-bridge")
    v = lambda n: ctx.value("train-bridge", n)  # noqa: E731
    t_cross = (v("beam.length") + v("vehicle.wheelbase")) / v("vehicle.speed")
    on = run.time <= t_cross
    g2 = ctx.half_weight("train-bridge")
    dq = max(np.abs(run.q1 - g2).max(), np.abs(run.q2 - g2).max())
    i_peak = int(np.argmax(run.w_mid))
    rows = [
        ["rear axle leaves the span, (L + W)/v", f"{sig(t_cross, 4)} s"],
        ["peak w_mid (while the train is on the span)",
         f"{sig(run.w_mid[on].max() * 1e3, 4)} mm at t = {sig(run.time[i_peak], 3)} s"],
        ["free vibration after the crossing, max abs(w_mid)",
         f"{sig(np.abs(run.w_mid[~on]).max() * 1e3, 2)} mm at f₁ = "
         f"{ctx.presets()['train-bridge']['f1']} Hz"],
        ["M·g/2", f"{sig(g2 * 1e-3, 4)} kN"],
        ["largest abs(Q − M·g/2), both axles", f"{sig(dq * 1e-3, 2)} kN"],
    ]
    return table(["train-bridge, v = 55.6 m/s, default run", "value"], rows)


def local_extrema(x: np.ndarray, y: np.ndarray, lo: float, hi: float, kind: str) -> list[int]:
    sel = []
    for i in range(1, len(x) - 1):
        if lo <= x[i] <= hi:
            if kind == "max" and y[i] > y[i - 1] and y[i] >= y[i + 1]:
                sel.append(i)
            if kind == "min" and y[i] < y[i - 1] and y[i] <= y[i + 1]:
                sel.append(i)
    return sel


@generator("sweep-summary")
def gen_sweep_summary(ctx: Context) -> str:
    rows, s = ctx.sweep("10:300:2")
    speed, daf = rows["speed"], rows["daf"]
    L, d = s["span"], s["wheelbase"]
    a = (L - d) / 2
    g2 = ctx.half_weight("train-bridge")
    q_dev = max(np.abs(rows[c] - g2).max() for c in ("max_Q1", "min_Q1", "max_Q2", "min_Q2"))
    uplift = -rows["min_w_mid"]
    quiet = local_extrema(speed, uplift, 55, 140, "min")
    loud = local_extrema(speed, uplift, 55, 140, "max")
    slow_rows, _ = ctx.sweep("0.5:1:0.5")
    fast = speed >= 150
    crit = s["critical_speed"]
    out = [
        ["f₁; critical speed of one moving load on mode 1, 2f₁L",
         f"{sig(s['f1'], 5)} Hz; {sig(crit, 5)} m/s"],
        ["axle-spacing resonance v₁ = f₁·d", f"{sig(s['resonance_speeds'][0]['speed'], 5)} m/s"],
        ["local peaks of max w_mid: speed [m/s] (DAF)",
         ", ".join(f"{compact(p['speed'])} ({sig(p['daf'], 5)})" for p in s["peaks"])],
        ["largest DAF (α = v/(2f₁L))",
         f"{sig(s['max_daf'], 5)} at {compact(s['max_daf_speed'])} m/s "
         f"(α = {sig(s['max_daf_speed'] / crit, 2)})"],
        [f"DAF at the slowest swept speed, {compact(speed[0])} m/s; at "
         f"{compact(slow_rows['speed'][0])} m/s (`--speeds 0.5:1:0.5`); the quasi-static value "
         "a(3L²−4a²)/L³ of two axles, a = (L−d)/2",
         f"{sig(daf[0], 4)}; {sig(slow_rows['daf'][0], 4)}; "
         f"{sig(a * (3 * L ** 2 - 4 * a ** 2) / L ** 3, 4)}"],
        ["EN 1991-2 Φ2, Φ3 (L_φ = L)", f"{s['phi2']:.2f}, {s['phi3']:.2f}"],
        ["smallest uplift −min w_mid between 55 and 140 m/s (cancellation α = 1/5, 1/3: "
         f"{sig(crit / 5, 3)}, {sig(crit / 3, 3)} m/s)",
         ", ".join(f"{compact(speed[i])} m/s ({sig(uplift[i] * 1e3, 2)} mm)" for i in quiet)],
        [f"largest uplift between 55 and 140 m/s (α = 1/4: {sig(crit / 4, 3)} m/s)",
         ", ".join(f"{compact(speed[i])} m/s ({sig(uplift[i] * 1e3, 2)} mm)" for i in loud)],
        ["min w_mid above 150 m/s", f"{sig(rows['min_w_mid'][fast].min() * 1e3, 3)} mm"],
        ["largest abs(Q − M·g/2) / (M·g/2), both axles, all speeds",
         f"{sig(q_dev / g2 * 100, 2)} % of {sig(g2 * 1e-3, 4)} kN"],
        ["max abs(a_mid)",
         f"{sig(s['max_abs_a_mid'], 2)} m/s² at {compact(s['max_abs_a_mid_speed'])} m/s "
         f"(limits {compact(s['accel_ballasted']['limit'])} and "
         f"{compact(s['accel_direct_fastening']['limit'])} m/s²)"],
    ]
    return table([f"`vbi sweep --preset train-bridge --speeds 10:300:2` "
                  f"({len(speed)} speeds, N = {s['modes']})", "value"], out)


@generator("sweep-resonances")
def gen_sweep_resonances(ctx: Context) -> str:
    rows, s = ctx.sweep("3:12:0.1")
    out = []
    for r in s["resonance_speeds"]:
        if not s["speed_min"] <= r["speed"] <= s["speed_max"]:
            continue
        near = [p for p in s["peaks"] if p["nearest_i"] == r["i"]]
        out.append([str(r["i"]), sig(r["speed"], 4),
                    ", ".join(f"{p['speed']:.1f} ({sig(p['daf'], 4)})" for p in near) or "–"])
    return table(["i", "v_i = f₁·d/i [m/s]",
                  "local peaks of max w_mid nearest to v_i: speed [m/s] (DAF)"], out)


def variables(md: ET.Element) -> list[dict]:
    result = []
    for sv in md.iter("ScalarVariable"):
        t = sv[0]
        result.append(dict(name=sv.get("name"), causality=sv.get("causality"),
                           type=t.tag, unit=t.get("unit"), start=t.get("start"),
                           description=sv.get("description")))
    return result


def index_letter(prefix: str) -> str:
    """Vehicles are counted by j, as in trains.md and the CLI's columns; sections by k, as in
    vbi check; modes (Model Exchange states) by n and vehicle DOFs by k; everything else by
    i."""
    bare = prefix.removeprefix("der(")
    if bare.startswith("state.q"):
        return "n"
    if bare.startswith("state.y"):
        return "k"
    return {"vehicle": "j", "section": "k"}.get(prefix, "i")


# An indexed name: prefix[index]suffix (load[1].force, state.q[1], der(state.q[1])).
INDEXED = r"([\w.(]+?)\[(\d+)\](.*)"


def collapse(names: list[str]) -> str:
    """``load[1].position``, ``load[1].force`` ... ``load[64].force`` ->
    ``load[i].position``, ``load[i].force`` (i = 1…64)."""
    items: list[list] = []  # [text, indices, index letter]
    seen: dict[tuple, list] = {}
    for n in names:
        m = re.fullmatch(INDEXED, n)
        if not m:
            items.append([f"`{n}`", "", ""])
            continue
        key = (m.group(1), m.group(3))
        if key not in seen:
            letter = index_letter(m.group(1))
            seen[key] = [f"`{m.group(1)}[{letter}]{m.group(3)}`", [], letter]
            items.append(seen[key])
        seen[key][1].append(int(m.group(2)))

    def suffix_of(item: list) -> str:
        return item[1] and f" ({item[2]} = {min(item[1])}…{max(item[1])})"

    parts: list[str] = []
    for k, item in enumerate(items):
        suffix = suffix_of(item)
        nxt = items[k + 1] if k + 1 < len(items) else None
        same = nxt is not None and nxt[1] and suffix == suffix_of(nxt)
        parts.append(item[0] + ("" if same else suffix or ""))
    return ", ".join(parts)


def group_params(names: list[str]) -> str:
    groups: dict[str, list[str]] = {}
    for n in names:
        groups.setdefault(n.split(".")[0] if "." in n else n, []).append(n)
    parts = []
    for g, members in groups.items():
        parts.append(f"`{members[0]}`" if len(members) == 1 else f"`{g}.*` ({len(members)})")
    return ", ".join(parts)


FMU_ROLE = {
    "VehicleBridge": "vehicle and beam coupled",
    "Bridge": "the modal beam under up to 64 moving point loads",
    "Vehicle2DOF": "the 2-DOF vehicle on two rails",
    "TrainBridge": "a train (built-in or a train file, up to 64 axles) on the beam, coupled",
}


@generator("fmus")
def gen_fmus(ctx: Context) -> str:
    rows = []
    for fmu in FMUS:
        md = ctx.model_description(fmu)
        vs = variables(md)
        by = lambda c: [v["name"] for v in vs if v["causality"] == c]  # noqa: E731
        cs = md.find("CoSimulation")
        rows.append([f"`{fmu}.fmu`", FMU_ROLE[fmu], group_params(by("parameter")),
                     collapse(by("input")) or "–", collapse(by("output")),
                     f"{cs.get('canInterpolateInputs')} / {cs.get('maxOutputDerivativeOrder')}"])
    return table(["FMU", "model", "parameters", "inputs", "outputs",
                  "canInterpolateInputs / maxOutputDerivativeOrder"], rows)


def fmu_variables(ctx: Context, fmu: str) -> str:
    md = ctx.model_description(fmu)
    cs, de = md.find("CoSimulation"), md.find("DefaultExperiment")
    rows, done = [], set()
    vs = variables(md)
    for v in vs:
        m = re.fullmatch(INDEXED, v["name"])
        name, desc = v["name"], v["description"]
        if m:
            letter = index_letter(m.group(1))
            name = f"{m.group(1)}[{letter}]{m.group(3)}"
            if name in done:
                continue
            done.add(name)
            same = [w for w in vs if re.fullmatch(
                re.escape(m.group(1)) + r"\[\d+\]" + re.escape(m.group(3)), w["name"])]
            if len({w["start"] for w in same}) != 1:
                raise RuntimeError(f"{fmu}: {name} has different start values")
            desc = re.sub(r"\b(load|axle) 1\b", r"\1 i", desc)
            desc = re.sub(r"\bvehicle 1\b", "vehicle j", desc)
            # The first "section 1" is the row's own section (later ones name the supports).
            desc = re.sub(r"\bsection 1\b", "section k", desc, count=1)
            desc = desc.replace("section[1]", "section[k]")
            desc = desc.replace("the rear (1) axle", "axle i (1 = rear, 2 = front)")
            # Model Exchange states: mode n, vehicle DOF k.
            desc = desc.replace("q_1", "q_n").replace("sin(1*pi", "sin(n*pi")
            desc = re.sub(r"\bDOF 1\b", "DOF k", desc)
            desc = re.sub(r"\[1\]\)?$", lambda mm: f"[{letter}]" + mm.group(0)[3:], desc)
        start = v["start"] if v["start"] is not None else ""
        if start and v["type"] == "Real":
            start = compact(float(start))
        rows.append([f"`{name}`", v["causality"], v["type"], v["unit"] or "–", start or "–",
                     desc])
    me = md.find("ModelExchange")
    me_text = ("" if me is None else
               f" Model Exchange: {len(md.find('ModelStructure').find('Derivatives'))} "
               f"continuous states, providesDirectionalDerivative "
               f"{me.get('providesDirectionalDerivative')}, canGetAndSetFMUstate "
               f"{me.get('canGetAndSetFMUstate')}.")
    head = (f"`{cs.get('modelIdentifier')}`: DefaultExperiment startTime {de.get('startTime')}, "
            f"stopTime {de.get('stopTime')} s, stepSize {de.get('stepSize')} s; "
            f"canInterpolateInputs {cs.get('canInterpolateInputs')}, "
            f"maxOutputDerivativeOrder {cs.get('maxOutputDerivativeOrder')}, "
            f"canGetAndSetFMUstate {cs.get('canGetAndSetFMUstate')}, "
            f"canSerializeFMUstate {cs.get('canSerializeFMUstate')}; "
            f"{len(variables(md))} variables.{me_text}")
    return head + "\n\n" + table(["name", "causality", "type", "unit", "start", "description"],
                                 rows)


for _fmu in FMUS:
    generator(f"fmu-{_fmu}")(lambda ctx, _f=_fmu: fmu_variables(ctx, _f))


def fmu_outputs_at_start(ctx: Context, fmu: str, start: float, names: list[str]) -> list[float]:
    from fmpy import extract
    from fmpy.fmi2 import FMU2Slave

    path = ctx.fmu_dir / f"{fmu}.fmu"
    vr = {v.get("name"): int(v.get("valueReference"))
          for v in ctx.model_description(fmu).iter("ScalarVariable")}
    md = ctx.model_description(fmu)
    unzipped = extract(str(path), unzipdir=str(ctx.tmp / f"unzip-{fmu}"))
    inst = FMU2Slave(guid=md.get("guid"), unzipDirectory=unzipped, modelIdentifier=fmu,
                     instanceName="docs")
    try:
        inst.instantiate()
        inst.setupExperiment(startTime=start)
        inst.enterInitializationMode()
        inst.exitInitializationMode()
        values = inst.getReal([vr[n] for n in names])
        inst.terminate()
    finally:
        inst.freeInstance()
        shutil.rmtree(unzipped, ignore_errors=True)
    return list(values)


@generator("start-time")
def gen_start_time(ctx: Context) -> str:
    t0 = 1.0
    out = ctx.tmp / "start.csv"
    ctx.vbi_run("simulate", "--preset", "train-bridge", "--t-end", str(t0), "--output-interval",
                str(t0), "--out", str(out))
    ref = np.genfromtxt(out, delimiter=",", names=True)
    w_ref, x_ref = float(ref["w_mid"][-1]), float(ref["x_front"][-1])
    w, x, q1 = fmu_outputs_at_start(ctx, "VehicleBridge", t0, ["w_mid", "x_front", "Q1"])
    (wb,) = fmu_outputs_at_start(ctx, "Bridge", t0, ["w_mid"])
    xv, q1v, uv = fmu_outputs_at_start(ctx, "Vehicle2DOF", t0, ["x_front", "Q1", "u"])
    g2 = ctx.half_weight("train-bridge")
    k = ctx.value("train-bridge", "vehicle.stiffness")
    # TrainBridge at its start values: HSLM-A1 at 83.33 m/s over the train-bridge beam.
    out_t = ctx.tmp / "start-train.csv"
    ctx.vbi_run("simulate", "--preset", "train-bridge", "--train", "HSLM-A1", "--set",
                "train.speed=83.33", "--t-end", str(t0), "--output-interval", str(t0),
                "--out", str(out_t))
    w_train_ref = float(np.genfromtxt(out_t, delimiter=",", names=True)["w_mid"][-1])
    wt, xt = fmu_outputs_at_start(ctx, "TrainBridge", t0, ["w_mid", "axle[1].position"])
    rows = [
        ["`VehicleBridge`", f"w_mid = {sig(w * 1e3, 7)} mm, x_front = {compact(x)} m, "
         f"Q1 = {sig(q1, 8)} N",
         f"`vbi simulate --t-end {compact(t0)}` at t = {compact(t0)} s: w_mid = "
         f"{sig(w_ref * 1e3, 7)} mm, x_front = {compact(x_ref)} m"],
        ["`Bridge`", f"w_mid = {compact(wb)} m", "the beam at rest"],
        ["`Vehicle2DOF`", f"x_front = {compact(xv)} m, Q1 = {sig(q1v, 8)} N, u = {sig(uv, 7)} m",
         f"x_front = v·t₀; M·g/2 = {sig(g2, 8)} N, M·g/(2k) = {sig(g2 / k, 7)} m"],
        ["`TrainBridge`", f"w_mid = {sig(wt * 1e3, 7)} mm, axle[1].position = {compact(xt)} m",
         f"`vbi simulate --train HSLM-A1 --set train.speed=83.33 --t-end {compact(t0)}`: "
         f"w_mid = {sig(w_train_ref * 1e3, 7)} mm, leading axle at v·t₀"],
    ]
    return table([f"FMU (train-bridge start values), startTime = {compact(t0)} s",
                  "outputs after fmi2ExitInitializationMode", "expected"], rows)


@generator("cosim-agreement")
def gen_cosim_agreement(ctx: Context) -> str:
    """Bridge.fmu + Vehicle2DOF.fmu (scripts/cosimulate.py) against VehicleBridge.fmu, H = 1 ms."""
    sys.path.insert(0, str(REPO_ROOT / "scripts"))
    import cosimulate as cs

    cs.REFERENCE_FMU = ctx.fmu_dir / "VehicleBridge.fmu"
    step = 1e-3
    rows = []
    for preset in ("train-bridge", "hyperloop-tube"):
        values = cs.parameter_values(preset, [])
        stop = round(cs.default_stop_time(values) / step) * step
        ref = cs.reference(values, step, stop)
        for scheme in cs.SCHEMES:
            for extrapolate in (False, True):
                co = cs.cosimulate(values, step, stop, scheme, extrapolate,
                                   bridge_fmu=ctx.fmu_dir / "Bridge.fmu",
                                   vehicle_fmu=ctx.fmu_dir / "Vehicle2DOF.fmu")
                e = cs.errors(co, ref)
                rows.append([preset, scheme + (" + extrap." if extrapolate else ""),
                             sci(e["peak_w_mid_rel_err"]), sci(e["peak_Q_rel_err"]),
                             sci(e["max_abs_err_w_mid_rel"]),
                             sci(e["max_abs_err_Q_rel_dynamic"])])
    return table(["preset", "scheme", "peak w_mid rel. error", "peak Q rel. error",
                  "max abs(w_mid error) / peak w_mid", "max abs(Q error) / max abs(Q − Q(0))"],
                 rows)


# ----- images --------------------------------------------------------------------------------

#: Committed pictures and how `vbi` draws them; --check compares the bytes, --write rewrites them.
IMAGES: dict[str, Callable[[Context, Path], None]] = {}


def image(relpath: str):
    def register(f):
        IMAGES[relpath] = f
        return f
    return register


@image("docs/img/train-bridge-history.png")
def img_train_history(ctx: Context, out: Path) -> None:
    csv = ctx.tmp / "history.csv"
    ctx.vbi_run("simulate", "--preset", "train-bridge", "--out", str(csv))
    ctx.vbi_run("plot", "history", "--csv", str(csv), "--out", str(out), "--title",
                "train-bridge: passenger train on a 105 m span at 55.6 m/s")


# HSLM-A1 at its first resonance v = f1·D (D = 18 m) over an undamped 15 m span, N = 5, 50 µs
# steps: the case of the unit test `hslm_a1_resonance_builds_up_as_fryba` (train_file.rs).
HSLM_SPAN = {"beam.length": 15.0, "beam.area": 8.0, "beam.EI": 2.0e10, "beam.dampingRatio": 0.0}


def hslm_resonance_csv(ctx: Context) -> tuple[Path, float, float]:
    """The run's CSV, its speed [m/s] and f1 [Hz] (cached in ctx.tmp)."""
    rho_a = ctx.value("train-bridge", "beam.density") * HSLM_SPAN["beam.area"]
    f1 = (math.pi / HSLM_SPAN["beam.length"]) ** 2 * math.sqrt(HSLM_SPAN["beam.EI"] / rho_a) \
        / (2 * math.pi)
    speed = f1 * 18.0
    csv = ctx.tmp / "hslm-a1-resonance.csv"
    if not csv.exists():
        sets = [f"{k}={v!r}" for k, v in HSLM_SPAN.items()]
        sets += [f"train.speed={speed!r}", "solver.step=5e-5"]
        args = ["simulate", "--preset", "train-bridge", "--train", "HSLM-A1", "--out", str(csv),
                "--output-interval", "5e-4"]
        for x in sets:
            args += ["--set", x]
        ctx.vbi_run(*args)
    return csv, speed, f1


@generator("hslm-resonance")
def gen_hslm_resonance(ctx: Context) -> str:
    csv, speed, f1 = hslm_resonance_csv(ctx)
    with open(csv) as f:
        header = f.readline().strip().split(",")
    t, w, a = np.loadtxt(csv, delimiter=",", skiprows=1, ndmin=2,
                         usecols=[header.index(n) for n in ("time", "w_mid", "a_mid")]).T
    front = speed * t
    early = np.abs(w[(front >= 36.0) & (front < 72.0)]).max()
    late = np.abs(w[(front >= 324.0) & (front < 360.0)]).max()
    return (f"f₁ = {sig(f1, 4)} Hz, v = f₁·D = {sig(speed, 5)} m/s: max abs(w_mid) "
            f"{sig(early * 1e3, 3)} mm under the first two coaches, {sig(late * 1e3, 3)} mm under "
            f"the last two intermediate ones (×{fixed(late / early, 1)}); overall "
            f"{sig(np.abs(w).max() * 1e3, 4)} mm, max abs(a_mid) {sig(np.abs(a).max(), 3)} m/s²")


@image("docs/img/hslm-a1-resonance.png")
def img_hslm_resonance(ctx: Context, out: Path) -> None:
    csv, speed, _ = hslm_resonance_csv(ctx)
    ctx.vbi_run("plot", "history", "--csv", str(csv), "--out", str(out), "--title",
                f"HSLM-A1 over an undamped 15 m span at its resonance speed {speed:.2f} m/s")


# The worked example of docs/check.md and the README: `vbi check` of a 15 m simply supported
# prestressed-concrete span on ballasted track (the span of docs/trains.md; 3 modes, those up
# to the band f3 = 64.1 Hz; ζ from EN 1991-2 Table 6.6), all ten HSLM-A trains from 150 km/h
# up to 1.2 × 350 km/h in 5 km/h steps. README.md, docs/check.md and docs/cli.md type this
# command (scripts/tests/test_docs_figures.py checks that they do); scripts/demo.py runs it.
CHECK_EXAMPLE = ("--set", "beam.length=15", "--set", "beam.area=8", "--set", "beam.EI=2e10",
                 "--set", "beam.modes=3", "--damping", "en:prestressed", "--trains", "HSLM-A",
                 "--speeds", "150:420:5", "--speed-unit", "km/h")
KMH = 3.6  # km/h per m/s


@dataclass
class CheckRun:
    """One `vbi check` run: FILE.csv's columns (speeds in km/h), its summary and the step."""

    csv: Path
    rows: dict[str, np.ndarray]
    summary: dict
    step_kmh: float

    def train(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        """(speeds [km/h], max |a_band| [m/s²]) of one train."""
        sel = self.rows["train"] == name
        return self.rows["speed"][sel] * KMH, self.rows["max_abs_a_band"][sel]


def check_run(ctx: Context, args: tuple[str, ...], name: str) -> CheckRun:
    """`vbi check ARGS --out ctx.tmp/NAME/check.csv` (cached in ctx.tmp)."""
    csv = ctx.tmp / name / "check.csv"
    if not csv.exists():
        csv.parent.mkdir(parents=True, exist_ok=True)
        ctx.vbi_run("check", *args, "--out", str(csv))
    data = np.genfromtxt(csv, delimiter=",", names=True, dtype=None, encoding="utf-8")
    rows = {n: np.atleast_1d(data[n]) for n in data.dtype.names}
    step = float(args[args.index("--speeds") + 1].split(":")[2])
    summary = json.loads(csv.with_suffix(".summary.json").read_text())
    return CheckRun(csv, rows, summary, step)


def with_option(args: tuple[str, ...], option: str, value: str) -> tuple[str, ...]:
    """`args` with the value of `option` replaced."""
    i = args.index(option) + 1
    return args[:i] + (value,) + args[i + 1:]


def check_example(ctx: Context) -> CheckRun:
    return check_run(ctx, CHECK_EXAMPLE, "check-example")


def kmh(v_m_s: float) -> str:
    """A speed given in m/s as the example's km/h: 345, 346.3."""
    return compact(round(v_m_s * KMH, 1))


def at(value: str, speed_kmh: float) -> str:
    return f"{value} at {compact(round(speed_kmh, 1))} km/h"


def train_list(names: list[str]) -> str:
    """HSLM names, a run of consecutive numbers as "HSLM-A6 … A10"."""
    nums = [int(n.removeprefix("HSLM-A")) for n in names]
    if len(nums) > 2 and nums == list(range(nums[0], nums[-1] + 1)):
        return f"HSLM-A{nums[0]} … A{nums[-1]}"
    return ", ".join(names)


def near_resonance(run: CheckRun, train: str, v_kmh: float) -> tuple[float, float] | None:
    """The largest max |a_band| of `train` within one speed step of v [km/h]: (speed, value)."""
    v, a = run.train(train)
    sel = np.abs(v - v_kmh) <= run.step_kmh * (1 + 1e-9)
    if not sel.any():
        return None
    i = int(np.argmax(np.where(sel, a, -np.inf)))
    return float(v[i]), float(a[i])


def second_resonance_trains(run: CheckRun) -> tuple[list[str], list[str]]:
    """The trains whose largest max |a_band| lies within one speed step of f₁·D/2, and those
    whose largest is at the highest checked speed."""
    case = run.summary["cases"][0]
    at_v2, at_top = [], []
    for r in case["resonances"]:
        v, a = run.train(r["train"])
        peak = float(v[int(np.argmax(a))])
        v2 = [s for i, s in r["speeds"] if i == 2]
        if v2 and abs(peak - v2[0] * KMH) <= run.step_kmh * (1 + 1e-9):
            at_v2.append(r["train"])
        elif peak == v.max():
            at_top.append(r["train"])
    return at_v2, at_top


@generator("check-example")
def gen_check_example(ctx: Context) -> str:
    run = check_example(ctx)
    s = run.summary
    c = s["cases"][0]
    f1, f2, f3 = c["frequencies"]
    acc = c["max_abs_a_band"]
    j = c["acceleration"]
    g = lambda key: c[key]  # noqa: E731
    where = lambda gv: f"{gv['train']} at {kmh(gv['speed'])} km/h"  # noqa: E731
    # The sampling step of a moving-force train (check::sampling_step): 72 samples per period
    # of the highest band mode or of its travel frequency n·v/(2L), whichever is faster.
    travel = c["band_modes"] * s["speed_max"] / (2 * s["span"])
    fastest = max(c["frequencies"][c["band_modes"] - 1], travel)
    if c["band_modes"] != 3 or fastest != f3:
        raise RuntimeError("the check-example table says the sampling step is 1/(72·f₃)")
    ac = c["annex_c"]
    # Around the governing peak in 0.25 km/h steps.
    v0 = acc["speed"] * KMH
    lo, hi = v0 - 2 * run.step_kmh, v0 + 2 * run.step_kmh
    fine_args = with_option(with_option(CHECK_EXAMPLE, "--trains", acc["train"]), "--speeds",
                            f"{compact(lo)}:{compact(hi)}:0.25")
    fine = check_run(ctx, fine_args, "check-example-fine").summary["cases"][0]["max_abs_a_band"]
    over = run.rows["max_abs_a_band"] > j["limit"]
    first = int(np.argmin(np.where(over, run.rows["speed"], np.inf)))
    trains_over = sorted(set(run.rows["train"][over]), key=s["trains"].index)
    rows = [
        ["ρA", f"{compact(c['mass_per_length'])} kg/m"],
        ["f₁, f₂, f₃", f"{sig(f1, 4)}, {sig(f2, 4)}, {sig(f3, 4)} Hz"],
        ["band max(30 Hz, 1.5·f₁, f₃); modes in it",
         f"{sig(c['band'], 4)} Hz; {c['band_modes']} of the {s['modes']} computed"],
        ["ζ (" + s["damping"]["source"].removeprefix("EN 1991-2 ") + ")",
         f"{fixed(100 * s['damping']['total'], 2)} %"],
        [f"sampling step of every crossing, 1/(72·f₃) (f₃ exceeds the travel frequency "
         f"3v/(2L) ≤ {sig(travel, 3)} Hz)",
         f"{sig(1e6 / (72 * fastest), 4)} µs"],
        ["max abs(a) in the band (governs)",
         f"{sig(acc['value'], 4)} m/s², {where(acc)}, x = {compact(acc['x'])} m"],
        [f"deck acceleration against {compact(j['limit'])} m/s² ({s['track']})",
         f"{fixed(100 * j['utilisation'], 0)} % of the limit, margin {fixed(j['margin'], 2)} "
         f"m/s²: {'PASS' if j['pass'] else 'FAIL'}"],
        [f"trains above {compact(j['limit'])} m/s² at some speed; the lowest such speed",
         f"{len(trains_over)} of {len(s['trains'])}; "
         f"{kmh(run.rows['speed'][first])} km/h ({run.rows['train'][first]}, "
         f"{fixed(run.rows['max_abs_a_band'][first], 2)} m/s²)"],
        [f"{acc['train']} alone, {compact(lo)} … {compact(hi)} km/h in 0.25 km/h steps",
         f"{sig(fine['value'], 4)} m/s² at {kmh(fine['speed'])} km/h "
         f"({percent(fine['value'] / acc['value'] - 1)})"],
        ["max w(L/2)", f"{sig(g('max_w_mid')['value'] * 1e3, 4)} mm, {where(g('max_w_mid'))}"],
        ["max sagging moment; max abs(shear)",
         f"{sig(g('max_m')['value'] * 1e-6, 4)} MN·m; {sig(g('max_v')['value'] * 1e-6, 4)} MN, "
         f"{where(g('max_m'))}" + ("" if where(g("max_v")) == where(g("max_m"))
                                   else f" and {where(g('max_v'))}")],
        ["largest 1 + φ′_dyn = max w(L/2) / quasi-static",
         f"{sig(g('max_daf')['value'], 4)}, {where(g('max_daf'))}"],
        [f"Annex C at {kmh(ac['speed'])} km/h ({ac['maintenance']}): φ′, φ″, 1 + φ′ + "
         f"{'½' if ac['maintenance'].startswith('careful') else ''}φ″",
         f"{sig(ac['phi_prime'], 4)}, {sig(ac['phi_double_prime'], 4)}, {sig(ac['factor'], 4)}"],
    ]
    return table([f"worked example: {len(s['trains'])} trains × {s['speed_count']} speeds, "
                  f"N = {s['modes']}, {s['points']} sections", "value"], rows)


@generator("check-resonances")
def gen_check_resonances(ctx: Context) -> str:
    run = check_example(ctx)
    out = []
    for r in run.summary["cases"][0]["resonances"]:
        speeds = dict((i, v * KMH) for i, v in r["speeds"])
        cells = [r["train"], compact(r["coach_length"])]
        for i in (2, 3):
            if i not in speeds:
                cells += ["–", "–"]
                continue
            near = near_resonance(run, r["train"], speeds[i])
            cells += [fixed(speeds[i], 1),
                      at(f"{fixed(near[1], 2)} m/s²", near[0]) if near else "–"]
        v, a = run.train(r["train"])
        k = int(np.argmax(a))
        cells.append(at(f"{fixed(a[k], 2)} m/s²", v[k]))
        out.append(cells)
    step = compact(run.step_kmh)
    return table(["train", "D [m]", "f₁·D/2 [km/h]", f"largest max abs(a) within {step} km/h",
                  "f₁·D/3 [km/h]", f"largest max abs(a) within {step} km/h",
                  "largest max abs(a) of the train"], out)


@generator("check-readme")
def gen_check_readme(ctx: Context) -> str:
    """Inline: what the README's figure shows."""
    run = check_example(ctx)
    s = run.summary
    c = s["cases"][0]
    at_v2, at_top = second_resonance_trains(run)
    res = {r["train"]: dict((i, v * KMH) for i, v in r["speeds"]) for r in c["resonances"]}
    d = {r["train"]: r["coach_length"] for r in c["resonances"]}
    v1 = [c["frequencies"][0] * d[t] * KMH for t in at_top]
    acc, j = c["max_abs_a_band"], c["acceleration"]
    text = (f"f₁ = {sig(c['frequencies'][0], 4)} Hz and ζ = {fixed(100 * s['damping']['total'], 2)} %. "
            f"{train_list(at_v2)} peak within one speed step of their resonance v = f₁·D/2 "
            f"({fixed(res[at_v2[0]][2], 1)} … {fixed(res[at_v2[-1]][2], 1)} km/h)")
    if at_top:
        text += (f", {train_list(at_top)} climb to the end of the range towards f₁·D = "
                 f"{fixed(min(v1), 1)} … {fixed(max(v1), 1)} km/h")
    return text + (f"; {acc['train']} governs with {sig(acc['value'], 4)} m/s² at "
                   f"{kmh(acc['speed'])} km/h, {fixed(100 * j['utilisation'], 0)} % of the "
                   f"{compact(j['limit'])} m/s² limit: {'PASS' if j['pass'] else 'FAIL'}")


@image("docs/img/check-acceleration.png")
def img_check_acceleration(ctx: Context, out: Path) -> None:
    """FILE.acceleration.png of the worked example, as `vbi check` draws it."""
    shutil.copy(check_example(ctx).csv.with_suffix(".acceleration.png"), out)


# ----- the blocks in the files -----------------------------------------------------------------

def doc_files(root: Path) -> list[Path]:
    return [root / "README.md"] + sorted((root / "docs").glob("*.md"))


def blocks(text: str) -> list[re.Match]:
    return list(BLOCK.finditer(text))


def render(body_old: str, new: str) -> str:
    """Block text in the shape of the old one: on its own lines, or inline in a sentence."""
    return f"\n\n{new}\n\n" if "\n" in body_old or "\n" in new else new


NUMBER = re.compile(r"(?<![\w.])[-+]?\d+(?:\.\d+)?(?:e[-+]?\d+)?(?![\w])")


def within_printed_digits(old: str, new: str) -> bool:
    """Equal text, except numbers with a decimal point or exponent that differ by at most one
    unit of the old number's last printed digit."""
    if old == new:
        return True
    if NUMBER.sub("#", old) != NUMBER.sub("#", new):
        return False
    for a, b in zip(NUMBER.findall(old), NUMBER.findall(new)):
        if a == b:
            continue
        if "." not in a and "e" not in a:
            return False
        mant, _, exp = a.partition("e")
        decimals = len(mant.split(".")[1]) if "." in mant else 0
        unit = 10.0 ** (-decimals + (int(exp) if exp else 0))
        # One unit, plus the rounding of the subtraction itself (for 2.5680656 − 2.5680655 it
        # is 6e-9 of the unit, more than a fixed relative slack of 1e-9 allows).
        x, y = float(a), float(b)
        if abs(x - y) > unit + 8 * sys.float_info.epsilon * max(abs(x), abs(y), unit):
            return False
    return True


def used_names(root: Path) -> dict[str, list[Path]]:
    names: dict[str, list[Path]] = {}
    for path in doc_files(root):
        for m in blocks(path.read_text()):
            names.setdefault(m.group("name"), []).append(path)
    return names


def structure_problems(root: Path) -> list[str]:
    problems = []
    for path in doc_files(root):
        text = path.read_text()
        rel = path.relative_to(root)
        paired = {m.start(1) for m in blocks(text)} | {m.start(4) for m in blocks(text)}
        for m in ANY_MARKER.finditer(text):
            if m.start() not in paired:
                problems.append(f"{rel}: unpaired marker {m.group(0)}")
        for m in blocks(text):
            if m.group("name") not in GENERATORS:
                problems.append(f"{rel}: block {m.group('name')!r} has no generator")
    used = used_names(root)
    for name in GENERATORS:
        if name not in used:
            problems.append(f"generator {name!r} has no block in README.md or docs/*.md")
    return problems


def generate(vbi: Path = DEFAULT_VBI, fmu_dir: Path = DEFAULT_FMU_DIR,
             names: list[str] | None = None, images: bool = True) -> dict[str, str | bytes]:
    """{block name: Markdown text} and, with `images`, {committed PNG path: bytes}."""
    with tempfile.TemporaryDirectory(prefix="docs_figures.") as tmp:
        ctx = Context(Path(vbi), Path(fmu_dir), Path(tmp))
        out: dict[str, str | bytes] = {n: GENERATORS[n](ctx) for n in (names or GENERATORS)}
        for i, (rel, draw) in enumerate(IMAGES.items() if images else ()):
            png = ctx.tmp / f"image{i}.png"
            draw(ctx, png)
            out[rel] = png.read_bytes()
        return out


def compare(root: Path, generated: dict[str, str]) -> list[str]:
    """Every block (in `generated`) whose committed text differs beyond the printed digits."""
    problems = [f"{rel} differs from a fresh drawing (scripts/docs_figures.py --write)"
                for rel, data in generated.items() if rel in IMAGES
                and (not (root / rel).exists() or (root / rel).read_bytes() != data)]
    for path in doc_files(root):
        for m in blocks(path.read_text()):
            name = m.group("name")
            if name in generated and not within_printed_digits(
                    m.group("body").strip(), generated[name].strip()):
                problems.append(f"{path.relative_to(root)}: block {name!r} differs from a "
                                f"fresh run (scripts/docs_figures.py --write)")
    return problems


def write(root: Path, generated: dict[str, str | bytes]) -> list[Path]:
    changed = []
    for rel, data in generated.items():
        if rel in IMAGES and (not (root / rel).exists() or (root / rel).read_bytes() != data):
            (root / rel).parent.mkdir(parents=True, exist_ok=True)
            (root / rel).write_bytes(data)
            changed.append(root / rel)
    for path in doc_files(root):
        text = path.read_text()

        def repl(m: re.Match) -> str:
            name = m.group("name")
            if name not in generated:
                return m.group(0)
            return m.group(1) + render(m.group("body"), generated[name]) + m.group(4)

        new = BLOCK.sub(repl, text)
        if new != text:
            path.write_text(new)
            changed.append(path)
    return changed


def diff_lines(root: Path, generated: dict[str, str]) -> list[str]:
    import difflib
    out = []
    for path in doc_files(root):
        for m in blocks(path.read_text()):
            name = m.group("name")
            if name in generated:
                old, new = m.group("body").strip(), generated[name].strip()
                if not within_printed_digits(old, new):
                    out += difflib.unified_diff(old.splitlines(), new.splitlines(),
                                                f"{name} (committed)", f"{name} (fresh)",
                                                lineterm="")
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    mode = ap.add_mutually_exclusive_group()
    mode.add_argument("--check", action="store_true", help="compare (the default)")
    mode.add_argument("--write", action="store_true", help="rewrite the blocks in place")
    ap.add_argument("--only", action="append", metavar="NAME", choices=sorted(GENERATORS),
                    help="only this block (repeatable; the images are skipped)")
    ap.add_argument("--vbi", type=Path, default=DEFAULT_VBI)
    ap.add_argument("--fmu-dir", type=Path, default=DEFAULT_FMU_DIR)
    ap.add_argument("--root", type=Path, default=REPO_ROOT,
                    help="tree holding README.md and docs/ (default: this repository)")
    ap.add_argument("--diff", action="store_true", help="with --check: print the differences")
    args = ap.parse_args(argv)

    problems = structure_problems(args.root)
    generated = generate(args.vbi, args.fmu_dir, args.only, images=not args.only)
    if args.write:
        for path in write(args.root, generated):
            print(f"wrote {path.relative_to(args.root)}")
        problems = structure_problems(args.root)
    else:
        problems += compare(args.root, generated)
        if args.diff:
            print("\n".join(diff_lines(args.root, generated)))
    for p in problems:
        print(p, file=sys.stderr)
    if not problems and not args.write:
        n_img = sum(1 for k in generated if k in IMAGES)
        print(f"{len(generated) - n_img} generated blocks and {n_img} images match a fresh run")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())

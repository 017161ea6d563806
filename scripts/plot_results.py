#!/usr/bin/env python3
"""Plot a VehicleBridge time history (CSV from ``vbi simulate`` or ``scripts/simulate_fmu.py``).

Writes PNGs in the style of the thesis' chapter 4:

* ``<prefix>_w_mid.png``   mid-span deflection w(L/2, t) vs time   (Figs 4.3 / 4.5)
* ``<prefix>_forces.png``  contact forces Q1 (rear), Q2 (front) vs time (Figs 4.4 / 4.6)
* with ``--zoom`` (default for hyperloop-tube): the same two for the forced-vibration
  window, from the front axle entering the beam (t = 0) to the rear axle leaving it
  (x_rear = L), ``<prefix>_w_mid_forced.png`` and ``<prefix>_forces_forced.png`` (Figs 4.7 / 4.8).
  The span L comes from ``--beam-length`` or the preset's TOML.

Example::

    python scripts/plot_results.py out/hyperloop-tube.csv --preset hyperloop-tube --outdir out
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
from simulate_fmu import preset_values  # noqa: E402

#: Presets whose forced-vibration window is short enough to deserve a zoom (thesis 4.7/4.8).
ZOOM_BY_DEFAULT = {"hyperloop-tube"}


def read_csv(path: str | Path) -> dict[str, np.ndarray]:
    """CSV with a header row -> {column: float array}."""
    data = np.genfromtxt(path, delimiter=",", names=True, dtype=float)
    return {name: np.atleast_1d(data[name]) for name in data.dtype.names}


def forced_window(data: dict[str, np.ndarray], beam_length: float) -> tuple[float, float]:
    """[t at which the front axle enters, t at which the rear axle leaves the beam]."""
    t, xf, xr = data["time"], data["x_front"], data["x_rear"]
    t0 = float(np.interp(0.0, xf, t)) if xf[0] < 0.0 else float(t[0])
    t1 = float(np.interp(beam_length, xr, t)) if xr[-1] > beam_length else float(t[-1])
    return t0, t1


def _finish(fig, ax, title: str, path: Path) -> Path:
    ax.set_title(title)
    ax.grid(True, alpha=0.4)
    fig.tight_layout()
    fig.savefig(path, dpi=150)
    plt.close(fig)
    return path


def _plot_w(data, mask, title, path, marks=()):
    fig, ax = plt.subplots(figsize=(8, 4.5))
    ax.plot(data["time"][mask], 1e3 * data["w_mid"][mask], color="tab:blue", lw=1.2,
            label="w(L/2, t)")
    for t, label in marks:
        ax.axvline(t, color="grey", ls="--", lw=0.8)
        ax.annotate(label, (t, 1.0), xycoords=("data", "axes fraction"), ha="right",
                    va="top", rotation=90, fontsize=8, color="grey")
    ax.set_xlabel("time t [s]")
    ax.set_ylabel("mid-span deflection w(L/2, t) [mm]")
    ax.legend(loc="best")
    return _finish(fig, ax, title, path)


def _plot_q(data, mask, title, path, marks=()):
    fig, ax = plt.subplots(figsize=(8, 4.5))
    ax.plot(data["time"][mask], 1e-3 * data["Q1"][mask], color="tab:red", lw=1.2,
            label="Q1 (rear axle)")
    ax.plot(data["time"][mask], 1e-3 * data["Q2"][mask], color="tab:green", lw=1.2, ls="--",
            label="Q2 (front axle)")
    for t, label in marks:
        ax.axvline(t, color="grey", ls="--", lw=0.8)
        ax.annotate(label, (t, 1.0), xycoords=("data", "axes fraction"), ha="right",
                    va="top", rotation=90, fontsize=8, color="grey")
    ax.set_xlabel("time t [s]")
    ax.set_ylabel("contact force [kN]")
    ax.ticklabel_format(axis="y", useOffset=False)
    ax.legend(loc="best")
    return _finish(fig, ax, title, path)


def plot(
    csv: str | Path,
    outdir: str | Path = "out",
    preset: str | None = None,
    prefix: str | None = None,
    zoom: bool | None = None,
    beam_length: float | None = None,
    label: str | None = None,
) -> list[Path]:
    """Write the PNGs for one CSV; returns their paths.

    ``label`` goes into the titles (default: the preset name, else the CSV's stem).
    ``zoom`` None means: on for the presets in ZOOM_BY_DEFAULT.
    """
    csv = Path(csv)
    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    prefix = prefix or csv.stem
    label = label or preset or csv.stem
    data = read_csv(csv)

    if beam_length is None and preset is not None:
        beam_length = float(preset_values(preset)["beam.length"])
    marks = []
    if beam_length is not None:
        t0, t1 = forced_window(data, beam_length)
        if t1 < data["time"][-1]:
            marks.append((t1, "rear axle leaves"))
    if zoom is None:
        zoom = preset in ZOOM_BY_DEFAULT

    everything = np.ones_like(data["time"], dtype=bool)
    paths = [
        _plot_w(data, everything, f"Mid-span deflection: {label}",
                outdir / f"{prefix}_w_mid.png", marks),
        _plot_q(data, everything, f"Contact forces: {label}",
                outdir / f"{prefix}_forces.png", marks),
    ]
    if zoom:
        if beam_length is None:
            raise ValueError("--zoom needs the span: give --preset or --beam-length")
        t0, t1 = forced_window(data, beam_length)
        mask = (data["time"] >= t0) & (data["time"] <= t1)
        paths += [
            _plot_w(data, mask, f"Forced vibration at mid-span: {label}",
                    outdir / f"{prefix}_w_mid_forced.png"),
            _plot_q(data, mask, f"Contact forces during forced vibration: {label}",
                    outdir / f"{prefix}_forces_forced.png"),
        ]
    return paths


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("csv", help="CSV from vbi simulate or simulate_fmu.py")
    ap.add_argument("--outdir", default="out", help="directory for the PNGs (default: %(default)s)")
    ap.add_argument("--preset", help="preset name, used for the title and the span L")
    ap.add_argument("--label", help="title text (default: preset name or CSV name)")
    ap.add_argument("--prefix", help="PNG file name prefix (default: the CSV's stem)")
    ap.add_argument("--beam-length", type=float, help="span L [m] (default: from the preset)")
    z = ap.add_mutually_exclusive_group()
    z.add_argument("--zoom", dest="zoom", action="store_true", default=None,
                   help="also plot the forced-vibration window (default for hyperloop-tube)")
    z.add_argument("--no-zoom", dest="zoom", action="store_false")
    args = ap.parse_args(argv)
    try:
        paths = plot(args.csv, args.outdir, preset=args.preset, prefix=args.prefix,
                     zoom=args.zoom, beam_length=args.beam_length, label=args.label)
    except ValueError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    for p in paths:
        print(p)
    return 0


if __name__ == "__main__":
    sys.exit(main())

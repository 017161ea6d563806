#!/usr/bin/env python3
"""Re-run the bachelor thesis' Appendix A code and measure how much it misstates w(L/2, t).

The thesis (``/work/shared/thesis.md``, ch. 2 and Appendix A) solves the 2-DOF vehicle on a
simply supported modal beam with a lagged explicit scheme: at step t it evaluates the
Duhamel integrals (2.19)-(2.21) with the trapezoidal rule over all previous forces
(O(steps^2)), takes backward differences for the rates, and computes Q1, Q2 for step t+1
from the state at step t.  This script re-implements that algorithm line by line (same grid,
same indices, same integration ranges, same Heaviside handling), with two switches that
repair the printed defects separately:

``--fix-mode-sum``   the mode sum is printed as ``w[t,x1:x2] += w[t,x1:x2] + phi*(...)``, which
                     doubles the running total at every mode (with 5 modes: mode 1 counted
                     16x, mode 2 8x, mode 3 4x, mode 4 2x, mode 5 1x).  Fixed: ``w += phi*(...)``.
``--fix-duhamel``    the printed code multiplies the Duhamel integral by the mode shape at the
                     *current* load position, phi_n(v t) (and phi_n(v t - W)), outside the
                     integral.  Eq. (2.18) has phi_n(v tau) inside it.  Fixed: phi_n(v tau)
                     is sampled on the tau grid inside the trapezoidal integral.

Repairs needed just to make the printed code run (always applied, not switchable):
``E1`` -> ``EI``; the lost indentation restored (the Heaviside blocks and the mode-sum line
belong to the mode loop, ``wDiff`` and the force update to the time loop); the typeset line
breaks in ``eigenfreq = ...`` and in ``Q1[t+1] = ... + damp*(...)`` read as continuations
(the first is a SyntaxError otherwise; the second would silently drop the damping term --
``--literal-linebreaks`` runs that reading instead); ``xQ1``/``xQ2`` cast to int (float
array indices raise in numpy); ``np.trapz`` -> ``np.trapezoid`` (same rule; trapz is gone
in numpy 2.4); the beam's mode-shape grid built with exactly ``x2 - x1`` points (for the
train preset ``np.arange(0, span, dx)`` and ``x2 - x1`` can disagree by one).

Where the loads are (checked, the code is consistent with eqs. 2.3/2.4): the grid ``x``
starts at the left abutment, i.e. at beam coordinate -W, and the beam occupies
``x[x1:x2]``.  ``xQ1 = round(v t / dx)`` is grid coordinate v t = beam coordinate v t - W:
the *rear* axle Q1; ``xQ2 = round(v t / dx) + x1`` is beam coordinate v t: the *front* axle
Q2.  Both match ``phi1 = phi(v t - W)`` and ``phi2 = phi(v t)``.  Quirk: ``x1 = int(W/dx)``
truncates, so for W = 12.6 (train) x1 = 125 and the rear axle is read 0.1 m off.

Performance: not vectorised -- each Duhamel integral is one ``np.trapezoid`` call over the
full history, exactly as printed (O(steps^2)); the only speed-ups are hoisting the loop-
invariant eigenfrequencies and mode shapes out of the loop.  thesis-appendix: 8343 steps,
~10-13 s per variant.  A run is flagged unstable and stopped when |Q| > 10 M g.

Measured (thesis-appendix, dt = 0.01/omega_1): peak w(L/2) as printed 6.793e-2 m, mode sum
fixed 4.454e-3, Duhamel fixed 4.040e-2, both fixed 2.5683e-3; vbi (totalDerivative=false)
2.5683e-3; static M g L^3/(48 EI) 2.525e-3.  As printed / ours = 26.4.

Usage:  python3 scripts/thesis_appendix.py [--preset thesis-appendix] [--fix-mode-sum]
        [--fix-duhamel] [--all] [--dt-factor 0.01] [--out peaks.csv] [--vbi]
"""

from __future__ import annotations

import argparse
import csv
import math
import subprocess
import sys
import tempfile
import time as _time
from pathlib import Path

import numpy as np

REPO_ROOT = Path(__file__).resolve().parent.parent
VBI = REPO_ROOT / "target" / "release" / "vbi"
G = 9.81

# Values of Appendix A and of Tables 4.1 / 4.2 (identical to presets/*.toml).
PRESETS = {
    "thesis-appendix": dict(mass=140.0, velocity=2.0, spring=5000.0, damp=10000.0, wbase=2.0,
                            inertia=167.0, span=20.0, area=0.4, EI=90666667.0,
                            density=2400.0, modes=5),
    "train-bridge": dict(mass=28950.0, velocity=55.6, spring=8.8e5, damp=6.0e4, wbase=12.6,
                         inertia=60312.5, span=105.0, area=26.15, EI=6.28e12,
                         density=2400.0, modes=5),
    "hyperloop-tube": dict(mass=8000.0, velocity=277.8, spring=6.0e4, damp=4.1e3, wbase=16.0,
                           inertia=2890.0, span=40.0, area=11.38, EI=1.18e12,
                           density=2400.0, modes=5),
}

VARIANTS = (  # (label, fix_mode_sum, fix_duhamel)
    ("as_printed", False, False),
    ("mode_sum_fixed", True, False),
    ("duhamel_fixed", False, True),
    ("both_fixed", True, True),
)


def phi_m(m, x, L):
    return np.sin(m * np.pi * x / L)


def static_midspan(p: dict) -> float:
    """M g L^3 / (48 EI): the whole vehicle weight as one static load at mid-span."""
    return p["mass"] * G * p["span"] ** 3 / (48.0 * p["EI"])


def run_appendix(p: dict, fix_mode_sum: bool = False, fix_duhamel: bool = False,
                 dt_factor: float = 0.01, literal_linebreaks: bool = False,
                 blowup: float = 10.0) -> dict:
    """The Appendix A algorithm.  Returns time, w_mid, Q1, Q2 and a stability flag.

    ``dt = dt_factor / lowestFreq`` (the code has dt_factor = 0.01).  The run stops early
    (``stable = False``) when a contact force exceeds ``blowup`` x M g or is not finite.
    """
    mass, velocity, spring, damp = p["mass"], p["velocity"], p["spring"], p["damp"]
    wbase, inertia, span, area = p["wbase"], p["inertia"], p["span"], p["area"]
    EI, density, excitationModes = p["EI"], p["density"], p["modes"]
    g = G

    trajectory = span + 2 * wbase
    lowestFreq = np.pi ** 2 / (span ** 2) * np.sqrt(EI / (density * area))
    dt = dt_factor / lowestFreq
    time = np.arange(0, (span + wbase) / velocity + dt, dt)
    t1 = int((wbase / velocity) / dt)  # Q1 enters the beam (time index)
    t2 = int((span / velocity) / dt)   # Q2 leaves the beam (time index)

    dx = 0.1
    x = np.arange(0, trajectory + dx, dx)
    x1 = int(wbase / dx)
    x2 = int((wbase + span) / dx)
    nt = len(time)

    w = np.zeros((nt, len(x)))
    wDiff = np.zeros((nt, len(x)))
    u = np.zeros(nt)
    u[0] = 0.5 * mass * g / spring
    uDiff = np.zeros(nt)
    theta = np.zeros(nt)
    thDiff = np.zeros(nt)
    Q1 = np.zeros(nt)
    Q2 = np.zeros(nt)
    Q1[:2] = 0.5 * mass * g
    Q2[:2] = 0.5 * mass * g
    xQ1 = np.zeros(nt, dtype=int)  # repair: int, not float
    xQ2 = np.zeros(nt, dtype=int)

    # Mode shapes on the beam grid (repair: exactly x2 - x1 points, spacing dx).
    xbeam = np.arange(x2 - x1) * dx
    phis = [phi_m(m, xbeam, span) for m in range(1, excitationModes + 1)]
    eigenfreqs = [m ** 2 * np.pi ** 2 / (span ** 2) * np.sqrt(EI / (density * area))
                  for m in range(1, excitationModes + 1)]
    # For the Duhamel fix: phi_n(v tau - W) and phi_n(v tau) on the tau grid.
    phi1_tau = [phi_m(m, velocity * time - wbase, span) for m in range(1, excitationModes + 1)]
    phi2_tau = [phi_m(m, velocity * time, span) for m in range(1, excitationModes + 1)]

    stable = True
    t_blow = None
    damp_c = 0.0 if literal_linebreaks else damp
    with np.errstate(over="ignore", invalid="ignore"):
        for t in range(1, nt):
            xQ1[t] = min(x2, int(round((velocity * time[t]) / dx)))
            xQ2[t] = min(len(x) - 1, int(round((velocity * time[t]) / dx)) + x1)

            tt = time[0:t + 1]
            int_Q1 = np.trapezoid((time[t] - tt) * Q1[0:t + 1], tt)
            int_Q2 = np.trapezoid((time[t] - tt) * Q2[0:t + 1], tt)

            u[t] = 0.5 * mass * g / spring + 0.5 * g * time[t] ** 2 - 1 / mass * (int_Q1 + int_Q2)
            uDiff[t] = (u[t] - u[t - 1]) / dt
            theta[t] = 0.5 * wbase / inertia * (int_Q2 - int_Q1)
            thDiff[t] = (theta[t] - theta[t - 1]) / dt

            for mi in range(excitationModes):
                m = mi + 1
                eigenfreq = eigenfreqs[mi]
                phi1 = phi_m(m, velocity * time[t] - wbase, span)
                phi2 = phi_m(m, velocity * time[t], span)

                if t >= t1:
                    duhamel1 = np.sin(eigenfreq * (time[t] - time[t1:t + 1]))
                    if fix_duhamel:
                        int_w1 = np.trapezoid(phi1_tau[mi][t1:t + 1] * Q1[t1:t + 1] * duhamel1,
                                              time[t1:t + 1])
                    else:
                        int_w1 = np.trapezoid(phi1 * Q1[t1:t + 1] * duhamel1, time[t1:t + 1])
                else:
                    int_w1 = 0

                if t < t2:
                    duhamel2 = np.sin(eigenfreq * (time[t] - time[0:t + 1]))
                    if fix_duhamel:
                        int_w2 = np.trapezoid(phi2_tau[mi][0:t + 1] * Q2[0:t + 1] * duhamel2,
                                              time[0:t + 1])
                    else:
                        int_w2 = np.trapezoid(phi2 * Q2[0:t + 1] * duhamel2, time[0:t + 1])
                else:
                    duhamel2 = np.sin(eigenfreq * (time[t] - time[0:t2]))
                    if fix_duhamel:
                        int_w2 = np.trapezoid(phi2_tau[mi][0:t2] * Q2[0:t2] * duhamel2,
                                              time[0:t2])
                    else:
                        int_w2 = np.trapezoid(phi2 * Q2[0:t2] * duhamel2, time[0:t2])

                phi = phis[mi]
                term = phi * (2 / (density * area * span * eigenfreq) * (int_w1 + int_w2))
                if fix_mode_sum:
                    w[t, x1:x2] += term
                else:
                    w[t, x1:x2] += w[t, x1:x2] + term  # as printed: doubles the running sum

            wDiff[t] = (w[t] - w[t - 1]) / dt

            if t < (nt - 2):
                Q1[t + 1] = (spring * (u[t] + 0.5 * wbase * theta[t] - w[t, xQ1[t]])
                             + damp_c * (uDiff[t] + 0.5 * wbase * thDiff[t] - wDiff[t, xQ1[t]]))
                Q2[t + 1] = (spring * (u[t] - 0.5 * wbase * theta[t] - w[t, xQ2[t]])
                             + damp_c * (uDiff[t] - 0.5 * wbase * thDiff[t] - wDiff[t, xQ2[t]]))
                qmax = max(abs(Q1[t + 1]), abs(Q2[t + 1]))
                if not math.isfinite(qmax) or qmax > blowup * mass * g:
                    stable = False
                    t_blow = time[t]
                    nt_used = t + 1
                    break
        else:
            nt_used = nt

    mid = x1 + int(round(0.5 * span / dx))
    return dict(time=time[:nt_used], w_mid=w[:nt_used, mid], Q1=Q1[:nt_used],
                Q2=Q2[:nt_used], dt=dt, steps=nt, stable=stable, t_blow=t_blow,
                x_mid=xbeam[mid - x1])


def run_vbi(preset: str, out: Path, build: bool = True) -> dict | None:
    """``vbi simulate --preset P --set contact.totalDerivative=false``; None if unavailable."""
    if not VBI.exists() and build:
        try:
            subprocess.run(["cargo", "build", "--release", "--bin", "vbi"], cwd=REPO_ROOT,
                           check=True, capture_output=True)
        except (OSError, subprocess.CalledProcessError):
            return None
    if not VBI.exists():
        return None
    subprocess.run([str(VBI), "simulate", "--preset", preset, "--set",
                    "contact.totalDerivative=false", "--out", str(out)],
                   check=True, capture_output=True)
    d = np.genfromtxt(out, delimiter=",", names=True, dtype=float)
    return {n: np.atleast_1d(d[n]) for n in d.dtype.names}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--preset", default="thesis-appendix", choices=sorted(PRESETS))
    ap.add_argument("--fix-mode-sum", action="store_true")
    ap.add_argument("--fix-duhamel", action="store_true")
    ap.add_argument("--all", action="store_true",
                    help="run all four variants (as printed, each fix, both fixes)")
    ap.add_argument("--dt-factor", type=float, default=0.01,
                    help="dt = factor / lowest eigenfrequency (the code: 0.01)")
    ap.add_argument("--literal-linebreaks", action="store_true",
                    help="read the printed line break in Q1/Q2 literally (damping term dropped)")
    ap.add_argument("--vbi", action="store_true",
                    help="also run vbi simulate with contact.totalDerivative=false")
    ap.add_argument("--out", type=Path, help="CSV of the peak mid-span deflections")
    ap.add_argument("--blowup", type=float, default=10.0,
                    help="flag unstable and stop when |Q| exceeds this multiple of M g")
    args = ap.parse_args(argv)

    p = PRESETS[args.preset]
    variants = VARIANTS if args.all else [
        ("+".join(n for n, f in (("mode_sum_fixed", args.fix_mode_sum),
                                 ("duhamel_fixed", args.fix_duhamel)) if f) or "as_printed",
         args.fix_mode_sum, args.fix_duhamel)]
    if args.all and args.fix_mode_sum + args.fix_duhamel:
        ap.error("--all runs every variant; drop --fix-*")
    if len(variants) == 1 and args.fix_mode_sum and args.fix_duhamel:
        variants = [("both_fixed", True, True)]

    w_static = static_midspan(p)
    rows = []
    for label, fm, fd in variants:
        t0 = _time.perf_counter()
        r = run_appendix(p, fm, fd, args.dt_factor, args.literal_linebreaks, args.blowup)
        el = _time.perf_counter() - t0
        wm = r["w_mid"]
        peak = float(np.nanmax(wm)) if r["stable"] else float("nan")
        rows.append(dict(preset=args.preset, variant=label, dt=r["dt"], steps=r["steps"],
                         stable=r["stable"], t_blowup="" if r["t_blow"] is None else r["t_blow"],
                         peak_w_mid=peak,
                         t_peak=float(r["time"][np.nanargmax(wm)]) if r["stable"] else "",
                         min_w_mid=float(np.nanmin(wm)) if r["stable"] else "",
                         ratio_to_static=peak / w_static, runtime_s=el))
        print(f"{args.preset:16s} {label:16s} dt={r['dt']:.4e} steps={r['steps']:6d} "
              f"{'stable' if r['stable'] else 'UNSTABLE at t=%.4f s' % r['t_blow']:>22s} "
              f"peak w(L/2)={peak:.6e} m  ({peak / w_static:.3f} x static)  [{el:.1f} s]",
              flush=True)

    rows.append(dict(preset=args.preset, variant="static_MgL3_48EI", peak_w_mid=w_static,
                     ratio_to_static=1.0))
    if args.vbi:
        with tempfile.TemporaryDirectory() as td:
            d = run_vbi(args.preset, Path(td) / "vbi.csv")
        if d is None:
            print("vbi: binary missing and cannot be built; skipped", file=sys.stderr)
        else:
            i = int(np.argmax(d["w_mid"]))
            ours = float(d["w_mid"][i])
            rows.append(dict(preset=args.preset, variant="vbi_totalDerivative_false",
                             dt=float(d["time"][1] - d["time"][0]), steps=len(d["time"]),
                             stable=True, peak_w_mid=ours, t_peak=float(d["time"][i]),
                             min_w_mid=float(d["w_mid"].min()),
                             ratio_to_static=ours / w_static))
            print(f"{args.preset:16s} {'vbi (ours)':16s} peak w(L/2)={ours:.6e} m "
                  f"({ours / w_static:.3f} x static) at t={d['time'][i]:.3f} s")
            for r in rows:
                if r["variant"] in dict((v[0], 1) for v in VARIANTS) and r["stable"]:
                    r["ratio_to_vbi"] = r["peak_w_mid"] / ours
                    print(f"  {r['variant']:16s} / ours = {r['ratio_to_vbi']:.4f}")
    print(f"static M g L^3/(48 EI) = {w_static:.6e} m")

    if args.out:
        fields = ["preset", "variant", "dt", "steps", "stable", "t_blowup", "peak_w_mid",
                  "t_peak", "min_w_mid", "ratio_to_static", "ratio_to_vbi", "runtime_s"]
        args.out.parent.mkdir(parents=True, exist_ok=True)
        with open(args.out, "w", newline="") as f:
            wr = csv.DictWriter(f, fieldnames=fields)
            wr.writeheader()
            for r in rows:
                wr.writerow({k: r.get(k, "") for k in fields})
        print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

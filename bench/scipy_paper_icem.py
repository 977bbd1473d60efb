#!/usr/bin/env python3
"""A straightforward SciPy implementation of the paper ICEM (spec shared/spec/model.md, dry road,
differential layout, series damper, paper initial condition), solved with solve_ivp(Radau) at the
same tolerance, timed against motodyn on the same machine in one run.

    pip install -r bench/requirements.txt
    cargo build --release --example profile_run -p motodyn
    python3 bench/scipy_paper_icem.py [repetitions]

It prints the time per 20 s run of both, their ratio, and the largest difference of the speed at
the 0.01 s output steps (SciPy's dense output vs motodyn's time series).
"""
import csv
import math
import os
import subprocess
import sys
import tempfile
import time

import numpy as np
from scipy.integrate import solve_ivp

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
RPM = math.pi / 30.0

# --- parameters of the paper-icem preset (scenarios/paper-icem.toml) ---
PMAX, W0, WMAX, WSTALL, WTHR = 100e3, 5500 * RPM, 7000 * RPM, 200 * RPM, 20 * RPM
JE, TAU = 0.2, 0.2
# (arrays and tuples, so that bench/peers.py can compile these functions with numba)
RW = np.array([0.0, 0.5, 0.6, 0.7, 0.8, 0.87, 0.92, 0.94, 0.96, 0.97, 1.0])
RT = np.array([2.232, 1.5462, 1.4058, 1.2746, 1.1528, 1.0732, 1.0192, 0.9983, 0.9983, 0.9983, 0.9983])
K = [12.2938, 12.8588, 13.1452, 13.6285, 14.6163, 16.2675, 19.3503, 22.1046, 29.9986, 50.0, math.inf]
INVK2 = np.array([0.0 if math.isinf(k) else 1.0 / (k * k) for k in K])
JI, JT = 0.01, 0.01
GFB, GD = 2.0, 4.0
B = (1e-4, 0.0, 1e-5, 0.0, 1e-6)
M, H, A, BB, G = 165.0, 0.5, 1.4, 1.6, 9.81
DRAG = 0.5 * 0.4 * 1.18 * 3.0
R, JW, VTH = 0.3, 0.5, 0.1
MF = (10.0, 1.9, 1.0, 0.97)  # dry


def interp(x, y, v):
    if v <= x[0]:
        return y[0]
    if v >= x[-1]:
        return y[-1]
    i = 1
    while x[i] < v:
        i += 1
    t = (v - x[i - 1]) / (x[i] - x[i - 1])
    return y[i - 1] + t * (y[i] - y[i - 1])


def mu(k):
    b, c, d, e = MF
    bk = b * k
    return d * math.sin(c * math.atan(bk - e * (bk - math.atan(bk))))


def slip(w, v):
    av = abs(v)
    vref = av if av >= VTH else 0.5 * (VTH + v * v / VTH)
    return (R * w - v) / vref


def converter_pos(wi, wt):
    """Impeller and turbine torques for forward flow (not both speeds ≤ 0)."""
    if wt <= wi:
        rw = wt / wi
        ti = wi * wi * interp(RW, INVK2, rw)
        return ti, interp(RW, RT, rw) * ti
    t = -wt * wt * interp(RW, INVK2, wi / wt)
    return t, t


def converter(wi, wt):
    if wi <= 0.0 and wt <= 0.0:
        if wi == 0.0 and wt == 0.0:
            return 0.0, 0.0
        a, b = converter_pos(-wi, -wt)
        return -a, -b
    return converter_pos(wi, wt)


def damper(dw):
    """The nonlinear damper's torque at the speed difference dw across it (eq 15)."""
    a = abs(dw)
    return dw * (B[0] + a * (B[1] + a * (B[2] + a * (B[3] + a * B[4]))))


def tire_forces(wf, wr, vx, m):
    """Fxf, Fxr and the drag at one state of a body of mass m (eqs 17–23; no lift-off in the
    paper cases, motodyn handles it)."""
    muf, mur = mu(slip(wf, vx)), mu(slip(wr, vx))
    fd = DRAG * vx * abs(vx)
    wgt = m * G
    s = wgt * (muf * BB + mur * A) / (A + BB + H * (muf - mur))
    fzf = (-H * s + BB * wgt) / (A + BB)
    fzr = (H * s + A * wgt) / (A + BB)
    return fzf * muf, fzr * mur, fd


def derivatives(u, we, wt, wf, wr, vx):
    """The seven derivatives (u, ωe, ωT, ωf, ωr, vx, x) of the model at one state."""
    w = we / W0
    tmax = PMAX / W0 * (1.0 + w - w * w)
    window = min(max((we - (WSTALL - WTHR)) / WTHR, 0.0), 1.0) * min(max(((WMAX + WTHR) - we) / WTHR, 0.0), 1.0)
    te = u * tmax * window
    ti, tt = converter(we, wt)
    td = damper(wt / GFB - GD * 0.5 * (wf + wr))
    fxf, fxr, fd = tire_forces(wf, wr, vx, M)
    acc = (fxf + fxr - fd) / M
    return (
        (1.0 - u) / TAU,
        (te - ti) / (JE + JI),
        (tt - td / GFB) / JT,
        (GD * 0.5 * td - R * fxf) / JW,
        (GD * 0.5 * td - R * fxr) / JW,
        acc,
        vx,
    )


def rhs(t, y):
    u, we, wt, wf, wr, vx, x = y
    return list(derivatives(u, we, wt, wf, wr, vx))


def main():
    reps = int(sys.argv[1]) if len(sys.argv) > 1 else 5
    w_init = 800 * RPM
    y0 = [0.0, w_init, w_init, w_init / (GFB * GD), w_init / (GFB * GD), 0.0, 0.0]
    rtol = 1e-6
    atol = [rtol * s for s in [1.0, 10.0, 10.0, 1.0, 1.0, 1.0, 1.0]]  # motodyn's scales
    t_eval = np.linspace(0.0, 20.0, 2001)
    start = time.perf_counter()
    for _ in range(reps):
        sol = solve_ivp(rhs, (0.0, 20.0), y0, method="Radau", rtol=rtol, atol=atol, t_eval=t_eval)
    t_scipy = (time.perf_counter() - start) / reps
    assert sol.success, sol.message
    exe = os.path.join(ROOT, "target", "release", "examples", "profile_run")
    out = subprocess.run([exe, "2000"], capture_output=True, text=True, check=True).stdout
    t_motodyn = float([l for l in out.splitlines() if l.startswith("seconds per run")][0].split()[-1])
    with tempfile.TemporaryDirectory() as d:
        subprocess.run(
            [os.path.join(ROOT, "target", "release", "motodyn"), "run", "--preset", "paper-icem", "--out", d,
             "--force", "--no-plots"], capture_output=True, check=True)
        with open(os.path.join(d, "timeseries.csv")) as f:
            rows = list(csv.DictReader(f))
    v_md = np.array([float(r["speed_km_per_h"]) for r in rows])
    v_sp = sol.y[5] * 3.6
    vmax = v_md.max()
    rel = np.abs(v_md - v_sp) / np.maximum(np.abs(v_md), 0.01 * vmax)
    print(f"SciPy solve_ivp(Radau), rtol 1e-6: {t_scipy * 1e3:.1f} ms per 20 s run "
          f"({sol.nfev} rhs evaluations, {sol.njev} Jacobians, {sol.nlu} LU)")
    print(f"motodyn RODAS4, rtol 1e-6:          {t_motodyn * 1e3:.3f} ms per 20 s run (solve only)")
    print(f"ratio: motodyn is {t_scipy / t_motodyn:.0f}x faster")
    print(f"speed at 20 s: SciPy {v_sp[-1]:.4f} km/h, motodyn {v_md[-1]:.4f} km/h")
    print(f"largest speed difference over the 2001 output steps: {rel.max():.2e} relative "
          f"(to the speed, floored at 1 % of the top speed)")


if __name__ == "__main__":
    main()

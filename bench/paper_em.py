"""The paper EM (spec shared/spec/model.md §3.9–3.13 and §4, dry road, differential layout, series
damper, at rest at t = 0, throttle 1 from t = 0) written again in plain Python, for
bench/peers.py: battery → averaged PWM → averaged H-bridge → DC motor → gearbox → damper →
differential → Magic-Formula tires → body. Written with loops and scalars only, so that numba can
compile the same functions.

States: i (armature current, A), ωm (motor speed, rad/s), q (charge, C), ωf, ωr (rad/s), vx (m/s),
x (m) — the spec's "Paper EM states".
"""
import math  # noqa: F401  (the namespace mu and slip are compiled in, bench/peers.py)

import numpy as np

# the damper, the tire, its slip and the body's geometry, drag and gravity are the ICEM's (the spec
# gives both presets the same); bench/peers.py compiles those laws again in this module's namespace
from scipy_paper_icem import (  # noqa: F401
    A, B, BB, DRAG, G, H, JW, MF, R, VTH, damper, mu, slip, tire_forces,
)

# --- parameters of the paper-em preset (scenarios/paper-em.toml) ---
V0, CAP_AH, X1, V1, RB = 72.0, 60.0, 0.5, 68.9976, 0.05
BETA = (V1 - V0 * X1) / (V1 * (1.0 - X1))
CAP_C = CAP_AH * 3600.0
VMIN, VMAX = 0.0, 72.0
RON = 0.01
KM, RA, LA, JM, BM = 0.02, 0.05, 1e-4, 0.01, 0.0
NG = 10.0  # gearbox ratio, ideal
GD = 4.0
M = 80.0  # the EM's mass; the rest of the body is the ICEM's
THROTTLE = 1.0

# motodyn's state scales (absolute tolerance = rtol × scale): i 10, ωm 10, q 100, the rest 1
SCALE = np.array([10.0, 10.0, 100.0, 1.0, 1.0, 1.0, 1.0])
Y0 = np.array([0.0, 0.0, CAP_C, 0.0, 0.0, 0.0, 0.0])


def derivatives(i, wm, q, wf, wr, vx):
    """The seven derivatives (i, ωm, q, ωf, ωr, vx, x) of the model at one state."""
    soc = min(max(q / CAP_C, 0.0), 1.0)
    v_ref = VMIN + THROTTLE * (VMAX - VMIN)
    duty = min(max((v_ref - VMIN) / (VMAX - VMIN), 0.0), 1.0)
    ib = duty * i
    v_oc = V0 * soc / (1.0 - BETA * (1.0 - soc))
    v_term = v_oc - RB * ib
    v_out = duty * v_term - RON * i
    di = (v_out - RA * i - KM * wm) / LA
    t_shaft = KM * i - BM * wm
    td = damper(wm / NG - GD * 0.5 * (wf + wr))
    fxf, fxr, fd = tire_forces(wf, wr, vx, M)
    return (
        di,
        (t_shaft - td / NG) / JM,
        -ib,
        (GD * 0.5 * td - R * fxf) / JW,
        (GD * 0.5 * td - R * fxr) / JW,
        (fxf + fxr - fd) / M,
        vx,
    )

"""The paper EM (spec shared/spec/model.md §3.9–3.13 and §4, dry road, differential layout, series
damper, at rest at t = 0, throttle 1 from t = 0) written again in plain Python, for
bench/peers.py: battery → averaged PWM → averaged H-bridge → DC motor → gearbox → damper →
differential → Magic-Formula tires → body. Written with loops and scalars only, so that numba can
compile the same functions.

States: i (armature current, A), ωm (motor speed, rad/s), q (charge, C), ωf, ωr (rad/s), vx (m/s),
x (m) — the spec's "Paper EM states".
"""
import math

import numpy as np

# --- parameters of the paper-em preset (scenarios/paper-em.toml) ---
V0, CAP_AH, X1, V1, RB = 72.0, 60.0, 0.5, 68.9976, 0.05
BETA = (V1 - V0 * X1) / (V1 * (1.0 - X1))
CAP_C = CAP_AH * 3600.0
VMIN, VMAX = 0.0, 72.0
RON = 0.01
KM, RA, LA, JM, BM = 0.02, 0.05, 1e-4, 0.01, 0.0
NG = 10.0  # gearbox ratio, ideal
GD = 4.0
B = (1e-4, 0.0, 1e-5, 0.0, 1e-6)
M, H, A, BB, G = 80.0, 0.5, 1.4, 1.6, 9.81
DRAG = 0.5 * 0.4 * 1.18 * 3.0
R, JW, VTH = 0.3, 0.5, 0.1
MF = (10.0, 1.9, 1.0, 0.97)  # dry
THROTTLE = 1.0

# motodyn's state scales (absolute tolerance = rtol × scale): i 10, ωm 10, q 100, the rest 1
SCALE = np.array([10.0, 10.0, 100.0, 1.0, 1.0, 1.0, 1.0])
Y0 = np.array([0.0, 0.0, CAP_C, 0.0, 0.0, 0.0, 0.0])


def mu(k):
    b, c, d, e = MF
    bk = b * k
    return d * math.sin(c * math.atan(bk - e * (bk - math.atan(bk))))


def slip(w, v):
    av = abs(v)
    vref = av if av >= VTH else 0.5 * (VTH + v * v / VTH)
    return (R * w - v) / vref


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
    dw = wm / NG - GD * 0.5 * (wf + wr)
    a = abs(dw)
    td = dw * (B[0] + a * (B[1] + a * (B[2] + a * (B[3] + a * B[4]))))
    muf, mur = mu(slip(wf, vx)), mu(slip(wr, vx))
    fd = DRAG * vx * abs(vx)
    wgt = M * G
    s = wgt * (muf * BB + mur * A) / (A + BB + H * (muf - mur))
    fzf = (-H * s + BB * wgt) / (A + BB)
    fzr = (H * s + A * wgt) / (A + BB)
    fxf, fxr = fzf * muf, fzr * mur
    return (
        di,
        (t_shaft - td / NG) / JM,
        -ib,
        (GD * 0.5 * td - R * fxf) / JW,
        (GD * 0.5 * td - R * fxr) / JW,
        (fxf + fxr - fd) / M,
        vx,
    )

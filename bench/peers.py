#!/usr/bin/env python3
"""motodyn against the fastest peers a speed-minded engineer would pick, in one invocation.

The same model as motodyn's preset, written again in Python — paper-icem: bench/scipy_paper_icem.py
(the paper ICEM of shared/spec/model.md, dry road, differential layout, series damper, paper
initial condition); paper-em: bench/paper_em.py (the paper EM, dry road, at rest, throttle 1) —
20 s, 2001 output times, solved by

  (a) SciPy solve_ivp(Radau), the right-hand side compiled by numba (njit);
  (b) LSODA (numbalsoda), the right-hand side a numba cfunc;
  (c) CasADi SX model + CVODES (BDF, exact AD Jacobian), the generated code JIT-compiled by gcc;

and by motodyn (RODAS4, exact Jacobian; target/release/examples/profile_run, timed in its own
process, which excludes the process start, before and after each peer's measurement: each ratio
is taken against the motodyn times beside it, since a shared machine's speed drifts). Every solver's speed trace is checked against a tight
reference — motodyn at rtol 1e-10 — with the error measure of docs/performance.md: the largest
|v - v_ref| / max(|v_ref|, 1 % of the top speed) over the 2001 output times. The reference itself
is checked against LSODA at rtol 1e-12 (an independent implementation of the equations).

Each peer runs at rtol 1e-6 (motodyn's default) and at the loosest tolerance of the ladder
1e-5, 5e-6, 2e-6, 1e-6, … that achieves motodyn's own error at rtol 1e-6 — the fair comparison:
the same accuracy, whatever tolerance it takes.

    apt-get install gfortran                # numbalsoda builds LSODA from Fortran
    pip install -r bench/requirements.txt
    cargo build --release --example profile_run -p motodyn
    python3 bench/peers.py [paper-icem|paper-em] [repetitions]   # default paper-icem, 7 (medians)

The absolute tolerance is rtol × the state's scale for every solver, as motodyn does (paper-icem:
10 for the engine and turbine speeds, 1 for the rest; paper-em: 10 for the current and the motor
speed, 100 for the charge, 1 for the rest): the peers integrate the scaled states z = y / scale
with a scalar atol = rtol.
"""
import os
import statistics
import subprocess
import sys
import time
import types

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

# the models' parameters and component laws are bench/scipy_paper_icem.py's and bench/paper_em.py's
# (compiled here by numba)
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import paper_em as em  # noqa: E402
import scipy_paper_icem as icem  # noqa: E402

N = 7
SPEED = 5  # the index of vx among the seven states, both models
T_END = 20.0
T_EVAL = np.linspace(0.0, T_END, 2001)
LADDER = [1e-5, 5e-6, 2e-6, 1e-6, 5e-7, 2e-7, 1e-7, 5e-8, 2e-8, 1e-8, 5e-9, 2e-9, 1e-9]


class Model:
    """One preset's model: its module of laws, the laws numba compiles, its scales and initial state,
    and its right-hand side as a CasADi expression of the scaled states."""

    def __init__(self, preset, module, laws, scale, y0, casadi_ode):
        self.preset, self.module, self.laws = preset, module, laws
        self.scale, self.y0, self.casadi_ode = scale, y0, casadi_ode


W_INIT = 800 * icem.RPM
ICEM_Y0 = np.array([0.0, W_INIT, W_INIT, W_INIT / (icem.GFB * icem.GD), W_INIT / (icem.GFB * icem.GD), 0.0, 0.0])


# ---------------------------------------------------------------- the model, for numba
def numba_model(model):
    from numba import njit

    # the model module's laws, compiled: each a copy bound to a namespace in which the laws it
    # calls are the compiled ones (the module itself is left as it is)
    namespace = dict(vars(model.module))
    for name in model.laws:
        law = getattr(model.module, name)
        namespace[name] = njit(types.FunctionType(law.__code__, namespace, name))
    derivatives = namespace["derivatives"]
    scale = model.scale

    @njit
    def deriv(z, dz):
        d = derivatives(z[0] * scale[0], z[1] * scale[1], z[2] * scale[2], z[3], z[4], z[5])
        for i in range(N):
            dz[i] = d[i] / scale[i]

    return deriv


def run_lsoda(model, deriv):
    from numba import cfunc, carray
    from numbalsoda import lsoda, lsoda_sig

    @cfunc(lsoda_sig)
    def rhs(t, z, dz, p):
        deriv(carray(z, (N,)), carray(dz, (N,)))

    ptr = rhs.address
    z0 = model.y0 / model.scale

    def solve(rtol):
        usol, ok = lsoda(ptr, z0, T_EVAL, rtol=rtol, atol=rtol, mxstep=100000)
        if not ok:
            raise RuntimeError(f"LSODA failed at rtol {rtol}")
        return usol[:, SPEED]

    return solve


def run_radau(model, deriv):
    from numba import njit
    from scipy.integrate import solve_ivp

    @njit
    def f(t, z):
        dz = np.empty(N)
        deriv(z, dz)
        return dz

    z0 = model.y0 / model.scale

    def solve(rtol):
        sol = solve_ivp(f, (0.0, T_END), z0, method="Radau", rtol=rtol, atol=rtol, t_eval=T_EVAL)
        if not sol.success:
            raise RuntimeError(f"Radau failed at rtol {rtol}: {sol.message}")
        return sol.y[SPEED]

    return solve


# ---------------------------------------------------------------- the models, for CasADi
def casadi_tire(ca, vx, wf, wr, m):
    """The Magic Formula, the slip, the load transfer and the drag (eqs 17–23) in CasADi; the same
    parameters in both presets' modules. Returns Fxf, Fxr and the drag."""
    mfb, mfc, mfd, mfe = m.MF

    def mu(k):
        bk = mfb * k
        return mfd * ca.sin(mfc * ca.atan(bk - mfe * (bk - ca.atan(bk))))

    def slip(w, v):
        av = ca.fabs(v)
        vref = ca.if_else(av >= m.VTH, av, 0.5 * (m.VTH + v * v / m.VTH))
        return (m.R * w - v) / vref

    muf, mur = mu(slip(wf, vx)), mu(slip(wr, vx))
    fd = m.DRAG * vx * ca.fabs(vx)
    wgt = m.M * m.G
    s = wgt * (muf * m.BB + mur * m.A) / (m.A + m.BB + m.H * (muf - mur))
    fzf = (-m.H * s + m.BB * wgt) / (m.A + m.BB)
    fzr = (m.H * s + m.A * wgt) / (m.A + m.BB)
    return fzf * muf, fzr * mur, fd


def casadi_damper(ca, dw, m):
    b0, b1, b2, b3, b4 = m.B
    a = ca.fabs(dw)
    return dw * (b0 + a * (b1 + a * (b2 + a * (b3 + a * b4))))


def casadi_icem(ca, z):
    m = icem

    def interp(xs, ys, v):
        v = ca.fmin(ca.fmax(v, xs[0]), xs[-1])
        out = ys[0]
        for i in range(1, len(xs)):
            slope = (ys[i] - ys[i - 1]) / (xs[i] - xs[i - 1])
            seg = ys[i - 1] + slope * (v - xs[i - 1])
            out = ca.if_else(v > xs[i - 1], seg, out)
        return out

    def converter_pos(wi, wt):
        rw = wt / wi
        ti_f = wi * wi * interp(m.RW, m.INVK2, rw)
        tt_f = interp(m.RW, m.RT, rw) * ti_f
        t_r = -wt * wt * interp(m.RW, m.INVK2, wi / wt)
        fwd = wt <= wi
        return ca.if_else(fwd, ti_f, t_r), ca.if_else(fwd, tt_f, t_r)

    u, we, wt, wf, wr, vx = z[0], z[1] * 10.0, z[2] * 10.0, z[3], z[4], z[5]
    w = we / m.W0
    tmax = m.PMAX / m.W0 * (1.0 + w - w * w)
    window = ca.fmin(ca.fmax((we - (m.WSTALL - m.WTHR)) / m.WTHR, 0.0), 1.0) * ca.fmin(
        ca.fmax(((m.WMAX + m.WTHR) - we) / m.WTHR, 0.0), 1.0)
    te = u * tmax * window
    ti_p, tt_p = converter_pos(we, wt)
    ti_n, tt_n = converter_pos(-we, -wt)
    neg = ca.logic_and(we <= 0.0, wt <= 0.0)
    zero = ca.logic_and(we == 0.0, wt == 0.0)
    ti = ca.if_else(zero, 0.0, ca.if_else(neg, -ti_n, ti_p))
    tt = ca.if_else(zero, 0.0, ca.if_else(neg, -tt_n, tt_p))
    td = casadi_damper(ca, wt / m.GFB - m.GD * 0.5 * (wf + wr), m)
    fxf, fxr, fd = casadi_tire(ca, vx, wf, wr, m)
    return ca.vertcat(
        (1.0 - u) / m.TAU,
        (te - ti) / (m.JE + m.JI) / 10.0,
        (tt - td / m.GFB) / m.JT / 10.0,
        (m.GD * 0.5 * td - m.R * fxf) / m.JW,
        (m.GD * 0.5 * td - m.R * fxr) / m.JW,
        (fxf + fxr - fd) / m.M,
        vx,
    )


def casadi_em(ca, z):
    m = em
    i, wm, q, wf, wr, vx = z[0] * 10.0, z[1] * 10.0, z[2] * 100.0, z[3], z[4], z[5]
    soc = ca.fmin(ca.fmax(q / m.CAP_C, 0.0), 1.0)
    duty = min(max((m.VMIN + m.THROTTLE * (m.VMAX - m.VMIN) - m.VMIN) / (m.VMAX - m.VMIN), 0.0), 1.0)
    ib = duty * i
    v_oc = m.V0 * soc / (1.0 - m.BETA * (1.0 - soc))
    v_out = duty * (v_oc - m.RB * ib) - m.RON * i
    td = casadi_damper(ca, wm / m.NG - m.GD * 0.5 * (wf + wr), m)
    fxf, fxr, fd = casadi_tire(ca, vx, wf, wr, m)
    return ca.vertcat(
        (v_out - m.RA * i - m.KM * wm) / m.LA / 10.0,
        (m.KM * i - m.BM * wm - td / m.NG) / m.JM / 10.0,
        -ib / 100.0,
        (m.GD * 0.5 * td - m.R * fxf) / m.JW,
        (m.GD * 0.5 * td - m.R * fxr) / m.JW,
        (fxf + fxr - fd) / m.M,
        vx,
    )


def run_cvodes(model):
    import casadi as ca

    z = ca.SX.sym("z", N)
    ode = model.casadi_ode(ca, z)
    z0 = model.y0 / model.scale
    jit = {"jit": True, "compiler": "shell", "jit_options": {"flags": ["-O3"], "verbose": False}}
    cache = {}

    def solve(rtol):
        if rtol not in cache:
            opts = {"reltol": rtol, "abstol": rtol, "max_num_steps": 100000}
            opts.update(jit)
            cache[rtol] = ca.integrator("F", "cvodes", {"x": z, "ode": ode}, 0.0, T_EVAL[1:], opts)
        out = cache[rtol](x0=z0)["xf"]
        return np.concatenate(([z0[SPEED]], np.array(out)[SPEED, :]))

    return solve


MODELS = {
    "paper-icem": Model("paper-icem", icem, ("interp", "mu", "slip", "converter_pos", "converter", "damper",
                                     "tire_forces", "derivatives"),
                        np.array([1.0, 10.0, 10.0, 1.0, 1.0, 1.0, 1.0]), ICEM_Y0, casadi_icem),
    "paper-em": Model("paper-em", em, ("mu", "slip", "damper", "tire_forces", "derivatives"), em.SCALE, em.Y0, casadi_em),
}


# ---------------------------------------------------------------- motodyn and the measures
def profile_run(args):
    exe = os.path.join(ROOT, "target", "release", "examples", "profile_run")
    if not os.path.exists(exe):
        sys.exit(f"error: {exe} not found: run `cargo build --release --example profile_run -p motodyn` first")
    out = subprocess.run([exe] + args, capture_output=True, text=True, check=True).stdout.splitlines()
    per_run = float([l for l in out if l.startswith("seconds per run")][0].split()[-1])
    trace = np.array([float(l) for l in out[2:]])
    return per_run, trace


def error(v, ref):
    return float(np.max(np.abs(v - ref) / np.maximum(np.abs(ref), 0.01 * np.max(np.abs(ref)))))


def timed(solve, rtol, reps):
    solve(rtol)  # compile / warm up
    times = []
    for _ in range(reps):
        start = time.perf_counter()
        v = solve(rtol)
        times.append(time.perf_counter() - start)
    return statistics.median(times), v


def main():
    args = sys.argv[1:]
    preset = args.pop(0) if args and not args[0].isdigit() else "paper-icem"
    if preset not in MODELS:
        sys.exit(f"error: preset {preset!r}: expected one of {', '.join(MODELS)}")
    try:
        reps = int(args[0]) if args else 7
    except ValueError:
        sys.exit(f"error: repetitions {args[0]!r}: expected a whole number")
    model = MODELS[preset]
    _, ref = profile_run(["1", preset, "--speeds", "--rtol", "1e-10"])
    _, md_trace = profile_run(["1", preset, "--speeds"])
    md_err = error(md_trace, ref)
    # motodyn is timed beside every peer measurement (before and after it, solve only and with
    # the full rows): a shared machine's speed drifts by tens of per cent within minutes, so
    # each ratio is taken against the motodyn times measured next to it
    md_samples = []

    def md_now():
        solve, _ = profile_run([str(400), preset])
        rows, _ = profile_run([str(400), preset, "--grid"])
        md_samples.append((solve, rows))
        return solve, rows

    deriv = numba_model(model)
    peers = [("LSODA (numbalsoda, numba cfunc)", run_lsoda(model, deriv)),
             ("CasADi SX + CVODES, JIT", run_cvodes(model)),
             ("SciPy Radau (numba njit rhs)", run_radau(model, deriv))]
    print(f"{preset}, dry, 20 s, 2001 output times")
    check = peers[0][1](1e-12)
    print(f"reference: motodyn rtol 1e-10; against LSODA rtol 1e-12 (independent code): "
          f"{error(check, ref):.1e}")
    print(f"motodyn's achieved error at rtol 1e-6: {md_err:.1e}\n")
    lines = []

    def text(name, rtol, err, t, md):
        return f"{name:38} {rtol:>7} {err:8.1e} {t * 1e3:8.3f} {t / md[0]:8.2f} {t / md[1]:8.2f}"

    def row(*a):
        lines.append(text(*a))

    def beside(measure):
        """`measure()` with motodyn timed before and after it: (its result, motodyn's mean)."""
        a = md_now()
        out = measure()
        b = md_now()
        return out, ((a[0] + b[0]) / 2, (a[1] + b[1]) / 2)

    for name, solve in peers:
        (t, v), md = beside(lambda: timed(solve, 1e-6, reps))
        row(name, "1e-06", error(v, ref), t, md)
        for rtol in LADDER:
            v = solve(rtol)
            if error(v, ref) <= md_err:
                (t, v), md = beside(lambda: timed(solve, rtol, reps))
                row("  at motodyn's error", f"{rtol:.0e}", error(v, ref), t, md)
                break
        else:
            lines.append(f"{'  at motodyn' + chr(39) + 's error':38} not reached down to rtol {LADDER[-1]:.0e}")
    solves = sorted(m[0] for m in md_samples)
    rows = sorted(m[1] for m in md_samples)
    md_med = (statistics.median(solves), statistics.median(rows))
    print(f"{'solver':38} {'rtol':>7} {'error':>8} {'ms/run':>8} {'÷ solve':>8} {'÷ rows':>8}")
    print(text("motodyn RODAS4, solve only", "1e-06", md_err, md_med[0], md_med))
    print(text("motodyn RODAS4, 2001 full rows", "1e-06", md_err, md_med[1], md_med))
    print("\n".join(lines))
    print(f"\n÷ solve, ÷ rows: the time over motodyn's solve alone (its trajectory, one row) and over motodyn with "
          f"its 2001 full rows (every output channel and the energy ledger; the peers give the 7 states at the "
          f"2001 times), each against the motodyn times measured just before and after that peer's own "
          f"measurement. Peers: medians of {reps} runs after a warm-up; motodyn: means of 400 runs, timed "
          f"{len(md_samples)} times through the invocation (the motodyn rows show their median; solve only "
          f"{solves[0] * 1e3:.3f}–{solves[-1] * 1e3:.3f} ms, full rows {rows[0] * 1e3:.3f}–{rows[-1] * 1e3:.3f} ms: "
          f"the machine's drift).")


if __name__ == "__main__":
    main()

"""Ride the six-speed bike's FMU from FMPy with its clutch lever: a launch from rest letting the
lever out over 0.8 s, full throttle through the gears, then the lever pulled and the brakes on
to a stop (the engine runs on at idle, the gearbox shifts down by the road's speed), and a
second launch; plot speed, engine speed and gear, and the commands.

    cargo build --release -p motodyn-cli -p motodyn-fmu
    target/release/motodyn export-fmu --preset naked-650 --out six.fmu
    python examples/fmu_clutch.py six.fmu fmu-clutch.png

Needs fmpy and matplotlib (python/requirements-test.txt has both).
"""

from __future__ import annotations

import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import fmpy  # noqa: E402

INPUTS = ["throttle_command", "brake_command_front", "brake_command_rear", "clutch_command",
          "grade_percent", "friction_scale", "gear_command"]


def main(fmu: str, out: str) -> None:
    # FMPy interpolates between rows (the lever let out as a ramp); a repeated time is a step
    rows = [(0.0, 0.3, 0, 0, 1), (1.0, 0.3, 0, 0, 1), (1.8, 1, 0, 0, 0), (10.0, 1, 0, 0, 0),
            (10.0, 0, 0.5, 0.2, 1), (16.0, 0, 0.5, 0.2, 1), (16.0, 0.3, 0, 0, 1),
            (17.0, 0.4, 0, 0, 0), (22.0, 0.4, 0, 0, 0)]
    # a level road of the scenario's grip throughout, the gearbox's own schedule shifting
    u = np.array([row + (0, 1, 0) for row in rows],
                 dtype=[("time", float)] + [(n, float) for n in INPUTS])
    r = fmpy.simulate_fmu(fmu, stop_time=22.0, output_interval=0.01, input=u,
                          output=["speed_km_per_h", "engine_speed_rpm", "gear", "slip_rear",
                                  "energy.clutch_j", "energy.brakes_j"])
    t = r["time"]
    lever = np.interp(t, u["time"], u["clutch_command"])
    throttle = np.interp(t, u["time"], u["throttle_command"])
    fig, ax = plt.subplots(3, 1, figsize=(8, 8.5), sharex=True)
    ax[0].plot(t, r["speed_km_per_h"], color="k")
    ax[0].set_ylabel("speed (km/h)")
    ax[1].plot(t, r["engine_speed_rpm"], color="C3", label="engine")
    ax[1].set_ylabel("engine speed (rpm)")
    g = ax[1].twinx()
    g.step(t, r["gear"], where="post", color="C0", lw=1.0, label="gear (0: shifting)")
    g.set_ylabel("gear")
    g.set_ylim(-0.2, 6.5)
    ax[1].legend(loc="upper left")
    g.legend(loc="upper right")
    ax[2].plot(t, lever, label="clutch_command (1: pulled in)")
    ax[2].plot(t, throttle, label="throttle_command")
    ax[2].set_ylabel("command")
    ax[2].set_xlabel("time (s)")
    ax[2].set_ylim(-0.05, 1.1)
    ax[2].legend(loc="center right")
    for a in ax:
        a.axvline(10.0, color="0.6", lw=0.8, ls="--")
        a.axvline(16.0, color="0.6", lw=0.8, ls=":")
        a.grid(alpha=0.3)
    ax[0].set_title("naked-650 FMU in FMPy: lever pulled and brakes on at 10 s (dashed), "
                    "let out again from 16 s (dotted)", fontsize=10)
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    stopped = (t > 10.0) & (r["speed_km_per_h"] < 0.1)
    at = np.argmax(stopped)
    idle = r["engine_speed_rpm"][np.searchsorted(t, 15.9)]
    onset = r["speed_km_per_h"][np.searchsorted(t, 10.0)]
    print(f"wrote {out}: braked from {onset:.1f} km/h at 10 s, "
          f"stopped at {t[at]:.2f} s in gear {r['gear'][at]:.0f}; "
          f"engine {idle:.0f} rpm at 15.9 s; gear {r['gear'][-1]:.0f} and "
          f"{r['speed_km_per_h'][-1]:.1f} km/h at {t[-1]:.0f} s; "
          f"clutch slip {r['energy.clutch_j'][-1] / 1e3:.1f} kJ, "
          f"brakes {r['energy.brakes_j'][-1] / 1e3:.1f} kJ")


if __name__ == "__main__":
    if len(sys.argv) != 3:
        sys.exit("usage: python examples/fmu_clutch.py SIX.fmu OUT.png")
    main(sys.argv[1], sys.argv[2])

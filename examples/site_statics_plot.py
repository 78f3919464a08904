"""docs/figures/site_statics.png: what a rail-seat load cell reads of one truck of a train
(a 1-car train's leading truck, smooth wheels, 100 km/h) with the group's stretches of 1 m
and the quasi-static reading beyond (the default), with the former 3 m stretches and
nothing beyond, and on one long fixed track (the reference, simulated throughout).

    python examples/site_statics_plot.py [OUT.png]
"""

import sys
from dataclasses import replace

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from rail_dyn import Simulation, load_scenario  # noqa: E402
from rail_dyn.model.consist import train_from_mapping  # noqa: E402
from rail_dyn.stepping.passage import plan_passage  # noqa: E402

KEY = "sensor.sleeper_2.force"


def group_reading(sc, train, lead_m, quasi_static, start_state, steps):
    """The leading group's reading of KEY at ``steps``: its simulated samples, plus (with
    ``quasi_static``) its quasi-static reading outside its stretch."""
    sc = replace(sc, integrator=replace(sc.integrator, start_state=start_state))
    p = plan_passage(sc, train, 18, lead_m=lead_m, tail_m=lead_m)
    g = p.groups[0]
    out = (p.quasi_static(steps, {KEY}, groups=[g])[KEY][:, 0] if quasi_static
           else np.zeros(steps.size))
    for blk, _ in p.run_group(g, keys={KEY}):
        if blk is not None:
            idx = np.searchsorted(steps, blk["step"])
            ok = (idx < steps.size) & (steps[np.minimum(idx, steps.size - 1)] == blk["step"])
            out[idx[ok]] += blk[KEY][ok, 0]
    return p, out


def main(path="docs/figures/site_statics.png"):
    sc = load_scenario("unit_train_100", {"vehicle_start_m": -5.0, "distance_m": 1e5})
    train = train_from_mapping({"cars": [{"type": "coal_286k", "load": "loaded"}]})
    p = plan_passage(sc, train, 18)
    g = p.groups[0]
    step_m = sc.speed * sc.dt
    x0 = sc.vehicle_start_m + g.lead_m
    lo, hi = p.site
    k_a = int(np.ceil((lo - 4.5 - x0) / step_m / 18)) * 18
    k_b = int(np.floor((hi + 4.5 + g.span_m - x0) / step_m / 18)) * 18
    steps = np.arange(k_a, k_b + 1, 18)
    x_lead = x0 + steps * step_m
    fixed = replace(sc, train=None, track=replace(sc.track, mode="fixed"),
                    vehicle_start_m=x_lead[0], distance_m=x_lead[-1] - x_lead[0] + 1e-6,
                    integrator=replace(sc.integrator, start_state="rolling"))
    ref = Simulation(fixed, g.placements, roll_offset_m=steps[0] * step_m).record(
        int(steps[-1] - steps[0]), 18, ("sensors",))[KEY][:, 0]
    _, new = group_reading(sc, train, 1.0, True, "auto", steps)
    _, old = group_reading(sc, train, 3.0, False, "static", steps)
    fig, ax = plt.subplots(2, 1, figsize=(9, 6.5), sharex=True)
    x = x_lead[1:]
    ax[0].plot(x, ref / 1e3, "k", lw=2.5, alpha=0.35, label="one long fixed track (reference)")
    ax[0].plot(x, new[1:] / 1e3, "C0", lw=1, label="1 m stretches, quasi-static beyond (now)")
    ax[0].plot(x, old[1:] / 1e3, "C3", lw=1, ls="--",
               label="3 m stretches, nothing beyond (before)")
    ax[0].set_ylabel("load cell, sleeper 2 (kN)")
    ax[0].legend(fontsize=8)
    peak = np.abs(ref).max()
    for y, c, lab in ((new, "C0", "now"), (old, "C3", "before")):
        ax[1].plot(x, 100 * (y[1:] - ref) / peak, c, lw=1, label=lab)
    ax[1].set_ylabel("difference from the fixed track\n(% of its peak)")
    ax[1].set_xlabel("leading axle chainage (m); the site's sensors lie at "
                     f"{lo:.2f}-{hi:.2f} m")
    ax[1].legend(fontsize=8)
    for a in ax:
        a.axvspan(lo, hi, color="0.9", zorder=0)
        a.grid(alpha=0.3)
    fig.suptitle("A lone loaded 286k truck past the wayside site, 100 km/h, smooth wheels")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    print(f"wrote {path}")


if __name__ == "__main__":
    main(*sys.argv[1:])

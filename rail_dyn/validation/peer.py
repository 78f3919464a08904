"""rail_dyn against a peer code: TRACK_v3.0 (a public FE code of the TU Delft group, point
Hertz contact, implicit Newmark) on its 'Newton 1979' input set with a 50 mm cosine rail dip,
the wheel-flat benchmark of its ``dynamic_main.m``. docs/validation.md, section 'Peer code'.

TRACK's numbers are stored in ``track_v3/`` (written by ``run_track_v3.sh`` and ``--collect``);
rail_dyn runs the same track and wheel (``track_v3/newton_1979.yaml``) in three contact
variants: the paper's patch (``winkler``), Hertz's patch (``hertz``) and a point-like contact
(a 20 mm wheel radius, the patch 4x shorter than Hertz's) that stands in for TRACK's point
spring. Run ``python -m rail_dyn.validation.peer`` for the table and figure.
"""

from __future__ import annotations

import argparse
import csv
import math
from pathlib import Path

import numpy as np

from ..model.scenario import load_scenario
from ..stepping.simulation import Simulation

__all__ = ["SCENARIO", "REFERENCE", "VARIANTS", "reference", "rail_dyn_dip", "comparison",
           "collect", "figure"]

TRACK_DIR = Path(__file__).with_name("track_v3")
SCENARIO = TRACK_DIR / "newton_1979.yaml"
REFERENCE = TRACK_DIR / "track_v3_newton_1979_dip.csv"
HISTORY = TRACK_DIR / "track_v3_newton_1979_history.csv"
#: TRACK's run: the dip starts 0.2 m past the sleeper at 6.4 m (run_dip.m)
TRACK_DIP_START_M = 6.6
DIP_LENGTH_M = 0.05
#: rail_dyn's dip centre (newton_1979.yaml): 0.225 m past a sleeper, as TRACK's
RAIL_DYN_DIP_CENTRE_M = 1.825

VARIANTS = {
    "winkler": {},
    "hertz": {"contact.patch": "hertz"},
    "point": {"vehicle.wheel_radius_m": 0.02, "contact.half_window_m": 0.004},
}


def collect(run_dir: Path) -> list[dict]:
    """Summarise TRACK's run files (``run_track_v3.sh``) into REFERENCE and HISTORY."""
    rows, hist = [], []
    centre = TRACK_DIP_START_M + DIP_LENGTH_M / 2
    for f in sorted(Path(run_dir).glob("track_v3_*kmh_*mm.txt")):
        v, d = f.stem.removeprefix("track_v3_").split("kmh_")
        data = np.loadtxt(f)
        x, F = data[:, 0], data[:, 1]
        before = x < TRACK_DIP_START_M - 0.05
        i = int(np.argmax(F))
        rows.append({"speed_kmh": float(v), "depth_mm": float(d.removesuffix("mm")),
                     "static_n": float(F[before][-20:].mean()), "peak_n": float(F[i]),
                     "min_n": float(F.min()), "peak_after_centre_m": float(x[i] - centre)})
        win = (x > centre - 0.05) & (x < centre + 0.25)
        hist += [(float(v), float(d.removesuffix("mm")), float(a - centre), float(b))
                 for a, b in zip(x[win], F[win])]
    rows.sort(key=lambda r: (r["depth_mm"], r["speed_kmh"]))
    with open(REFERENCE, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    with open(HISTORY, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["speed_kmh", "depth_mm", "x_after_centre_m", "force_n"])
        w.writerows(sorted(hist))
    return rows


def reference() -> list[dict]:
    with open(REFERENCE, newline="") as fh:
        return [{k: float(v) for k, v in r.items()} for r in csv.DictReader(fh)]


def rail_dyn_dip(speed_kmh: float, depth_mm: float, variant: str = "winkler"):
    """(peak N, minimum N, travel of the peak past the dip centre m, Result) of the leading
    left wheel over the dip in rail_dyn."""
    ov = dict(VARIANTS[variant])
    ov["speed_kmh"] = float(speed_kmh)
    ov["defects"] = [{"type": "crushed_head", "rail": "left", "position_m": RAIL_DYN_DIP_CENTRE_M,
                      "length_m": DIP_LENGTH_M, "depth_m": depth_mm * 1e-3}]
    ov["output.sleepers"] = False
    r = Simulation(load_scenario(SCENARIO, ov)).run(every=1)
    F = r.contact_force[:, 0]
    i = int(np.argmax(F))
    return float(F[i]), float(F.min()), float(r.travel[i] - RAIL_DYN_DIP_CENTRE_M), r


def comparison(depths=None, speeds=None, variants=tuple(VARIANTS)) -> list[dict]:
    """TRACK's peak and rail_dyn's per variant, for every reference case selected."""
    out = []
    for ref in reference():
        if depths and ref["depth_mm"] not in depths:
            continue
        if speeds and ref["speed_kmh"] not in speeds:
            continue
        row = dict(ref)
        for v in variants:
            pk, lo, _, _ = rail_dyn_dip(ref["speed_kmh"], ref["depth_mm"], v)
            row[f"{v}_peak_n"], row[f"{v}_min_n"] = pk, lo
        out.append(row)
    return out


def figure(rows: list[dict], path: Path) -> Path:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    depths = sorted({r["depth_mm"] for r in rows})
    fig, axes = plt.subplots(1, len(depths), figsize=(5.5 * len(depths), 4), squeeze=False)
    styles = {"winkler": ("C0", "o-", "rail_dyn, paper's patch (winkler)"),
              "hertz": ("C2", "s-", "rail_dyn, Hertz's patch"),
              "point": ("C1", "^--", "rail_dyn, point-like contact")}
    for ax, d in zip(axes[0], depths):
        sel = [r for r in rows if r["depth_mm"] == d]
        v = [r["speed_kmh"] for r in sel]
        ax.plot(v, [r["peak_n"] / 1e3 for r in sel], "k*-", ms=9, label="TRACK_v3.0 (point Hertz)")
        for k, (c, st, lab) in styles.items():
            if f"{k}_peak_n" in sel[0]:
                ax.plot(v, [r[f"{k}_peak_n"] / 1e3 for r in sel], st, color=c, label=lab)
        ax.set_xlabel("speed (km/h)")
        ax.set_ylabel("peak contact force (kN)")
        ax.set_title(f"50 mm cosine rail dip, {d:g} mm deep, Newton-1979 track")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m rail_dyn.validation.peer", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--collect", type=Path, metavar="DIR",
                    help="summarise TRACK's run files in DIR (run_track_v3.sh) into track_v3/")
    ap.add_argument("--figure", type=Path, metavar="PNG", help="write the comparison figure")
    a = ap.parse_args(argv)
    if a.collect:
        for r in collect(a.collect):
            print(r)
        return 0
    rows = comparison()
    print("speed km/h | depth mm | TRACK kN | " + " | ".join(f"{v} kN (ratio)" for v in VARIANTS))
    for r in rows:
        cells = [f"{r[f'{v}_peak_n'] / 1e3:.1f} ({r[f'{v}_peak_n'] / r['peak_n']:.3f})"
                 for v in VARIANTS]
        print(f"{r['speed_kmh']:g} | {r['depth_mm']:g} | {r['peak_n'] / 1e3:.1f} | "
              + " | ".join(cells))
    if a.figure:
        print(figure(rows, a.figure))
    return 0 if all(math.isfinite(r["peak_n"]) for r in rows) else 1


if __name__ == "__main__":
    raise SystemExit(main())

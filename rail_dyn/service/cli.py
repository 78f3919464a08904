"""Command line: ``rail-dyn simulate | run | detect | wayside | recover | bench | campaign |
evaluate | plot-campaign | scenarios | params``.
A thin layer over the API and the service cores."""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

from .. import Simulation, builtin_scenarios, load_scenario
from ..model.errors import RailDynError, SimulationDiverged
from ..model.yaml_input import load_yaml_value
from ..model.params import WHEEL_NAMES

__all__ = ["main"]


def check_namespace(ns: str) -> None:
    """--namespace as ROS 2 allows it, before any work."""
    from msg_adapters.topics import namespace_problem
    why = namespace_problem(ns)
    if why:
        raise RailDynError(f"--namespace: got {ns!r}; {why}")


def parse_sets(items: list[str], flag: str = "--set") -> dict:
    """``key=value`` pairs; values are read as YAML scalars (160.0, true, per_sleeper)."""
    out = {}
    for item in items or []:
        if "=" not in item:
            raise RailDynError(f"{flag} {item!r}: expected key=value, e.g. "
                               f"{'warn_n=250000.0' if flag != '--set' else 'speed_kmh=160.0'}")
        key, value = item.split("=", 1)
        out[key.strip()] = load_yaml_value(value, f"{flag} {key.strip()}")
    return out


class Progress:
    """A one-line progress bar on stderr (only on a terminal unless forced)."""

    def __init__(self, label: str, enabled: bool):
        self.label, self.enabled, self.t0 = label, enabled, time.monotonic()

    def __call__(self, fraction: float) -> None:
        if not self.enabled:
            return
        n = int(fraction * 30)
        el = time.monotonic() - self.t0
        eta = el / fraction - el if fraction > 0 else 0.0
        sys.stderr.write(f"\r{self.label} [{'#' * n}{'.' * (30 - n)}] {fraction * 100:5.1f}% "
                         f"{el:6.1f} s elapsed, ~{eta:5.1f} s left")
        if fraction >= 1.0:
            sys.stderr.write("\n")
        sys.stderr.flush()


def cmd_simulate(args) -> int:
    sc = load_scenario(args.scenario, parse_sets(args.set))
    if args.npz and not Path(args.npz).resolve().parent.is_dir():
        raise RailDynError(f"--npz: got {args.npz!r}; its directory does not exist (checked "
                           f"before the run)")
    sim = Simulation(sc)
    print(f"{sc.name}: {sc.description}".rstrip(": "))
    print(f"  V = {sc.speed_kmh:g} km/h, dt = {sim.dt:.4g} s, travel {sc.distance_m:g} m, "
          f"{sim.system.layout.n_dof} track DOFs ({sim.system.n_units} sleepers, "
          f"{sc.track.mode}), half bandwidth {sim._track_int.bandwidth}")
    t0 = time.monotonic()
    progress = Progress("  stepping", sys.stderr.isatty() or args.progress)
    # the outputs on disk as they come (memory stays flat however long the travel), in a
    # scratch directory beside the npz (or the system's temporary one) removed at the end
    scratch = tempfile.TemporaryDirectory(
        prefix=".rail_dyn_outputs_", dir=Path(args.npz).resolve().parent if args.npz else None)
    with scratch as store:
        r = sim.run(progress=progress, store=store)
        _simulate_report(args, sim, r, time.monotonic() - t0)
    return 0


def _simulate_report(args, sim, r, wall: float) -> None:
    p0 = sim.system.static_load
    print(f"  {sim.step_index} steps in {wall:.1f} s ({sim.step_index / wall:,.0f} steps/s, "
          f"real-time factor {sim.t / wall:.3g}); static wheel load {p0 / 1e3:.1f} kN")
    print("  wheel      peak kN   min kN   peak/static")
    for i, name in enumerate(WHEEL_NAMES):
        low = r.meta["min_contact_force_n"][i]
        print(f"  {name:9s} {r.peak_contact_force[i] / 1e3:8.1f} {low / 1e3:8.1f}"
              f" {r.peak_contact_force[i] / p0:10.2f}")
    if args.plots:
        from .plots import plot_all
        for p in plot_all(r, Path(args.plots)):
            print(f"  wrote {p}")
    if args.npz:
        r.save_npz(args.npz)
        print(f"  wrote {args.npz}")


def cmd_run(args) -> int:
    """The service core without ROS: the same messages the node publishes, into a bag."""
    from msg_adapters.bag import BagWriter

    from .sim_service import StopOnSignal
    from .train_service import service_for
    from .estimate import check_long, run_estimate
    sc = load_scenario(args.scenario, parse_sets(args.set))
    if args.out is None and args.transport != "dds" and args.foxglove is None:
        raise RailDynError("--out BAG_DIR is required (or --transport dds, or --foxglove, to "
                           "publish live)")
    fox = None
    if args.foxglove is not None:  # a bad address or a missing package: before any work
        from msg_adapters.foxglove_live import FoxgloveSink
        fox = FoxgloveSink(args.foxglove, wait_for_client_s=args.foxglove_wait,
                           say=lambda m: print(f"  {m}", flush=True))
    if args.out is not None and not args.out.strip():
        raise RailDynError(f"--out: got {args.out!r}; allowed: a new bag directory")
    if not (args.rate > 0 and args.rate * sc.dt <= 1.0 + 1e-9):
        raise RailDynError(f"--rate: got {args.rate:g}; allowed: > 0 and <= 1/dt_s = "
                           f"{1 / sc.dt:,.0f} Hz (one sample a step at most)")
    est = run_estimate(sc, args.rate)
    check_long(est.cpu_s, args.allow_long, f"rail-dyn run {args.scenario}")
    if est.cpu_s > 60:
        print(f"  {est.line(record=args.out is not None)}", file=sys.stderr, flush=True)
    bag = BagWriter(args.out) if args.out else None  # refuses an existing one before set-up
    if args.workers < 1:
        raise RailDynError(f"--workers: got {args.workers}; allowed: >= 1")
    if args.workers > 1 and sc.train is None:
        raise RailDynError(f"--workers: got {args.workers}; allowed: 1 for one truck (its run "
                           f"is one simulation; a train's groups of trucks run in parallel)")
    extra = {"workers": args.workers} if sc.train is not None else {}
    svc = service_for(sc, namespace=args.namespace, output_rate_hz=args.rate,
                      wall_clock_diagnostics=args.wall_clock_diagnostics, **extra)
    sinks = []
    if bag is not None:
        sinks.append(bag)
    if args.transport == "dds":
        from msg_adapters.dds import DdsSink, discovery_range, domain_id
        sinks.append(DdsSink(namespace="/" + args.namespace.strip("/"),
                             on_event=lambda m: print(f"  dds: {m}", flush=True)))
        print(f"  dds: ROS_DOMAIN_ID {domain_id()}, discovery range {discovery_range()}",
              flush=True)

    if fox is not None:
        sinks.append(fox)

    stop = StopOnSignal()  # Ctrl-C / SIGTERM: stop at the next sample, close the bag
    what = ""
    if sc.train is not None:
        p = svc.passage
        what = (f", train {svc.train.name}: {svc.train.n_cars} cars, {4 * svc.train.n_cars} "
                f"axles in {len(p.groups)} groups of trucks")
    print(f"{sc.name}: V = {sc.speed_kmh:g} km/h, dt = {sc.dt:.4g} s, outputs every "
          f"{svc.every} steps ({1 / (svc.every * sc.dt):,.0f} Hz), {len(svc.topics)} topics"
          f"{what} -> {args.out or ''} "
          f"{'(live over DDS)' if args.transport == 'dds' else ''}", flush=True)
    progress = Progress("  running", sys.stderr.isatty() or args.progress)
    try:
        summ = svc.run(sinks, pace=args.pace, progress=progress, should_stop=stop)
    except KeyboardInterrupt:  # a second signal: stopped at once
        what = (f"bag closed in {args.out} (if it ends short of its last messages, "
                f"`rail-dyn recover` rewrites it complete)" if bag else "stopped")
        print(f"\ninterrupted again: {what}", file=sys.stderr)
        return 130
    if summ.stopped_early:
        what = (f"bag closed and complete ({bag.message_count} messages) in {args.out}"
                if bag else "stopped")
        print(f"\ninterrupted at t = {summ.sim_time_s:.6f} s: {what}", file=sys.stderr)
        return 130
    print(f"  {summ.steps} steps, {summ.sim_time_s:.4f} s simulated in {summ.wall_s:.1f} s "
          f"({summ.steps_per_second:,.0f} steps/s, real-time factor "
          f"{summ.sim_time_s / summ.wall_s:.3g}); {summ.messages} messages")
    if sc.train is not None:
        worst = sorted(svc.truths, key=lambda w: -w.peak_n)[:3]
        print(f"  {len(svc.truths)} wheels passed; largest true peaks: " + ", ".join(
            f"{w.key} {w.peak_n / 1e3:.1f} kN ({w.ratio:.2f}x)" for w in worst))
    else:
        for name, pk in zip(WHEEL_NAMES, summ.peak_contact_force_n):
            print(f"  {name:9s} peak contact force {pk / 1e3:7.1f} kN")
    if args.out:
        print(f"  wrote {args.out}")
    return 0


def cmd_detect(args) -> int:
    from ..evaluation.truth import scoring_params
    from ..wayside.detector_plugins import detector_spec
    from ..wayside.impact_detector import DetectorParams
    from msg_adapters.replay import is_train_bag

    from .detect_replay import replay, score_bag, unscored
    train = False
    spec = detector_spec(args.detector, parse_sets(args.param))  # before any work
    scoring = scoring_params(parse_sets(args.score_levels, "--score-levels"), "--score-levels")
    # the built-in's parameters also set the feed's presence level and quiet gap
    params = spec.params if isinstance(spec.params, DetectorParams) else DetectorParams()
    interrupted = False
    if args.live:
        from .detect_live import LiveDetector
        live = LiveDetector(args.namespace, params, detector=spec,
                            say=lambda m: print(f"  {m}", file=sys.stderr, flush=True))
        print(f"listening on DDS for {args.namespace}/wayside/cribs ...", file=sys.stderr,
              flush=True)
        try:
            try:
                passages = live.run(idle_timeout=args.idle_timeout,
                                    first_wait=args.wait_for_publisher)
            except KeyboardInterrupt:  # Ctrl-C: the report of what arrived, then exit 130
                interrupted = True
                passages = live.report()
            rows = live.scored(scoring)  # the truth readers, before leaving the domain
        finally:
            live.close()
        if live.never_matched and not interrupted:
            raise RailDynError(f"--live: no simulator published {args.namespace}/wayside/"
                               f"cribs on ROS_DOMAIN_ID {os.environ.get('ROS_DOMAIN_ID', '0')} "
                               f"within --wait-for-publisher {args.wait_for_publisher:g} s "
                               f"(start one: "
                               f"`rail-dyn run ... --transport dds`, or the simulator node)")
        if rows is None:
            print("  the simulator's truth did not wholly arrive (joined late, or no "
                  "wheel-defects message): the passages are not scored", file=sys.stderr)
            rows = unscored(passages)
        source = "live DDS"
        ncribs = len(live.detector.names) if live.detector else 0
    else:
        if args.bag is None:
            raise RailDynError("give a BAG_DIR, or --live to listen on DDS")
        passages, det = replay(args.bag, params, detector=spec)
        rows = score_bag(args.bag, passages, scoring)
        if rows is None:
            print(f"rail-dyn: warning: {args.bag} has no wayside/truth/wheel_defects (recorded "
                  f"by an older rail_dyn): the passages are not scored", file=sys.stderr)
            rows = unscored(passages)
        source, ncribs = args.bag, len(det.names)
        train = is_train_bag(args.bag)
    status = 130 if interrupted else 0
    scored = any("true_condition" in r for r in rows)
    if args.csv:
        _write_csv(sys.stdout, rows)
        return status
    if args.json:
        print(_detect_json(rows, source, spec.name, scored, train, scoring))
        return status
    _print_detect_report(rows, source, ncribs, train, scored, scoring)
    if args.plots and not args.live and train:
        from .plots import plot_train
        out = Path(args.plots)
        out.mkdir(parents=True, exist_ok=True)
        p = plot_train(rows, out / "train_wheels.png", scoring.warn_n, scoring.error_n,
                       f"{Path(args.bag).name}: true and detected peak per wheel")
        print(f"  wrote {p}")
    elif args.plots and not args.live:
        from msg_adapters.replay import contact_forces

        from .plots import plot_wayside
        out = Path(args.plots)
        out.mkdir(parents=True, exist_ok=True)
        tt, truth = contact_forces(args.bag)
        p = plot_wayside(det.t, det.loads, det.names, passages, tt,
                         truth, out / "wayside_detector.png", scoring.warn_n)
        print(f"  wrote {p}")
    return status


def _detect_json(rows, source, detector, scored, train, scoring) -> str:
    """The report as strict JSON (a value a detector left undefined, NaN, is null)."""
    import json
    from dataclasses import asdict
    report = {"source": str(source), "detector": detector, "passages": _strict(rows)}
    if scored:
        from ..evaluation.rates import summary
        from ..evaluation.scoring import confusion
        report["scoring"] = asdict(scoring)
        report["confusion"] = {"condition": confusion(rows, "condition"),
                               "load": confusion(rows, "load")}
        report["summary"] = _strict([summary(rows)])[0]
    if train and scored:
        from .detect_replay import car_table, train_summary
        report["train"] = _strict([train_summary(rows)])[0]
        report["cars"] = _strict(car_table(rows))
    return json.dumps(report, indent=2, allow_nan=False)


def _strict(rows: list) -> list:
    """Rows with NaN/inf as None (strict JSON), nested dicts and lists included."""
    import math

    def clean(v):
        if isinstance(v, float) and not math.isfinite(v):
            return None
        if isinstance(v, dict):
            return {k: clean(x) for k, x in v.items()}
        if isinstance(v, list):
            return [clean(x) for x in v]
        return v
    return [clean(r) for r in rows]


def _write_csv(stream, rows: list) -> None:
    """Rows as CSV, a header of every key in first-seen order; None and NaN as empty."""
    import csv
    import math
    keys: list = []
    for r in rows:
        keys += [k for k in r if k not in keys]
    w = csv.DictWriter(stream, fieldnames=keys, lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow({k: ("" if v is None or (isinstance(v, float) and not math.isfinite(v))
                        else v) for k, v in r.items()})


def _fmt(v, spec: str, width: int) -> str:
    return f"{'-':>{width}s}" if v is None else f"{v:{width}{spec}}"


def _print_detect_report(rows, source, ncribs, train, scored, scoring) -> None:
    import math

    from ..evaluation.scoring import DETECTED, NO_WHEEL, TRUTHS, confusion
    from .detect_replay import car_table, train_summary
    wheels = [r for r in rows if r.get("true_condition") != NO_WHEEL]
    phantoms = len(rows) - len(wheels)
    extra = f", {phantoms} phantom passages (no wheel behind them)" if phantoms else ""
    print(f"{source}: {len(wheels)} {'wheels' if scored else 'wheel passages'}{extra} over "
          f"{ncribs} crib circuits")
    head = (f"  {'wheel':13s} {'side':5s} {'level':6s} {'peak kN':>8s} {'nominal':>8s} "
            f"{'ratio':>6s} {'km/h':>6s}")
    cover = scored and any(r.get("coverage") is not None for r in wheels)
    if scored:
        head += (f" {'true peak':>10s} {'error':>7s} {'in circ.':>8s} {'error':>7s}"
                 f" {'load':>5s} {'condition':11s}"
                 + (f" {'seen':>5s}" if cover else "") + " defects")
    print(head)
    for r in rows:
        name = r.get("key") or ("(no wheel)" if scored else r.get("wheel", ""))
        line = (f"  {name:13s} {r['side']:5s} {r['level']:6s} "
                f"{_fmt(r.get('peak_kn'), '.1f', 8)} {_fmt(r.get('nominal_kn'), '.1f', 8)} "
                f"{_fmt(r.get('impact_ratio'), '.2f', 6)} {_fmt(r.get('speed_kmh'), '.1f', 6)}")
        if scored:
            err, cerr = r.get("error_pct"), r.get("circuit_error_pct")
            line += (f" {_fmt(r.get('true_peak_kn'), '.1f', 10)} "
                     + (f"{'-':>7s}" if err is None else f"{err:+6.1f}%")
                     + f" {_fmt(r.get('true_circuit_peak_kn'), '.1f', 8)} "
                     + (f"{'-':>7s}" if cerr is None else f"{cerr:+6.1f}%")
                     + f" {r['true_load_level']:>5s} {r['true_condition']:11s}"
                     + (f" {_fmt(r.get('coverage'), '.0%', 5)}" if cover else "")
                     + f" {r['defects']}"
                     + (" (struck outside every circuit)" if r.get("defect_observable") is False
                        else f" (struck in {r['defect_struck_in']})"
                        if r.get("defect_struck_in") else ""))
        print(line.rstrip())
    hidden = [r["key"] for r in wheels if r.get("defect_observable") is False]
    if scored:
        print("  true peak: the wheel's largest force in the measuring zone; in circ.: while "
              "between a circuit's gauges (what a perfect crib circuit reads)")
    if cover:
        print("  seen: the fraction of the wheel's circumference that rolled over its rail's "
              "crib circuits")
    if hidden:
        print(f"  not observable at this site (not a detector's miss): {', '.join(hidden)}: "
              f"every defect struck outside the crib circuits")
    if scored:
        from ..evaluation.rates import crosstalk
        xt = crosstalk(rows)
        if xt["n"]:
            print(f"  cross-talk: {xt['n']} sound wheels within 2 axles of a flat or shelling "
                  f"read {xt['mean_pct']:+.1f} % mean, {xt['worst_pct']:+.1f} % worst "
                  f"({xt['worst_key']}) against their own force in the circuits")
        limits = (f"condition truth (a wheel's defects against their limits: flat "
                  f"{scoring.flat_length_m * 1e3:.1f} mm, shelling "
                  f"{scoring.shelling_length_m * 1e3:.1f} mm, out-of-round "
                  f"{scoring.out_of_round_m * 1e3:.2f} mm within 12 in)")
        tiers = (f"load truth (the true peak in the zone: WARN from {scoring.warn_n / 1e3:.1f} "
                 f"kN, ERROR from {scoring.error_n / 1e3:.1f} kN)")
        for truth, what in (("condition", limits), ("load", tiers)):
            table = confusion(rows, truth)
            print(f"  {what}; true (rows) x detected:")
            print(f"  {'':14s}" + "".join(f"{d:>8s}" for d in DETECTED))
            for c in TRUTHS[truth] + (NO_WHEEL,):
                print(f"  {c:>14s}" + "".join(f"{table[c][d]:8d}" for d in DETECTED))
    if train and scored:
        summ = train_summary(rows)
        lv = ", ".join(f"{k} {v}" for k, v in summ["levels"].items() if v)
        e = summ["error"]
        print(f"  train: {summ['wheels']} wheels, {summ['cars']} cars, {summ['weight_kn']:.0f} "
              f"kN as detected; detected levels: {lv}; error detected/true "
              f"{e.get('mean_pct', math.nan):+.1f} % mean, {e.get('std_pct', math.nan):.1f} % "
              f"std over {e['n']} wheels")
        print(f"  {'car':>4s} {'type':12s} {'load':7s} {'worst wheel':12s} {'level':6s} "
              f"{'peak kN':>8s} {'true kN':>8s} {'weight kN':>9s} {'L/R':>5s} {'T1/T2':>5s} "
              f"{'alarms':>6s} {'missed':>6s}")
        for c in car_table(rows):
            print(f"  {c['car']:4d} {c['car_type']:12s} {c['load']:7s} {c['worst_wheel']:12s} "
                  f"{c['worst_level']:6s} {_fmt(c['worst_peak_kn'], '.1f', 8)} "
                  f"{c['worst_true_peak_kn']:8.1f} {_fmt(c['weight_kn'], '.0f', 9)} "
                  f"{_fmt(c['left_right'], '.2f', 5)} {_fmt(c['truck_1_2'], '.2f', 5)} "
                  f"{c['alarms']:6d} {c['missed']:6d}")


def cmd_wayside(args) -> int:
    """The rclpy nodes (real ROS 2 Jazzy) as the launch file starts them."""
    try:
        from ..ros.wayside_launch import run_wayside
    except ImportError as exc:
        raise RailDynError(f"rail-dyn wayside needs ROS 2 Jazzy's rclpy ({exc}): `pip install "
                           f"-e '.[ros]'`, or source a Jazzy install; without ROS, `rail-dyn "
                           f"run` + `rail-dyn detect` do the same offline") from None
    if not args.rate > 0:
        raise RailDynError(f"--rate: got {args.rate}; allowed: > 0 Hz")
    if args.pace < 0:
        raise RailDynError(f"--real-time-factor: got {args.pace}; allowed: >= 0 (0: as fast "
                           f"as possible)")
    from .estimate import check_long, run_estimate
    est = run_estimate(load_scenario(args.scenario, parse_sets(args.set)), args.rate)
    check_long(est.cpu_s, args.allow_long, f"rail-dyn wayside {args.scenario}")
    print(f"rail-dyn wayside: {args.scenario} through the rclpy simulator and impact detector "
          f"nodes (ROS_DOMAIN_ID {os.environ.get('ROS_DOMAIN_ID', '0')})", flush=True)
    if args.foxglove is not None:  # a bad address: here, not in the node
        from msg_adapters.foxglove_live import parse_address
        parse_address(args.foxglove)
    return run_wayside(args.scenario, parse_sets(args.set), namespace=args.namespace,
                       out=args.out, pace=args.pace, rate_hz=args.rate, plots=args.plots,
                       foxglove=args.foxglove or "", foxglove_wait_s=args.foxglove_wait,
                       say=lambda m: print(m, flush=True))


def cmd_info(args) -> int:
    """What ``ros2 bag info`` prints: files, size, duration, start and end, messages, and
    per topic its type, count and recorded QoS."""
    from msg_adapters.bag import bag_summary
    b = bag_summary(args.bag)
    dur = max(0, b.end_ns - b.start_ns) * 1e-9
    print(f"Files:             {b.path.name}")
    print(f"Bag size:          {b.size_bytes / 1024 ** 2:.1f} MiB")
    print("Storage id:        mcap")
    print(f"ROS Distro:        {b.distro or '(no metadata.yaml: `rail-dyn recover` writes it)'}")
    print(f"Duration:          {dur:.9f}s (simulated time)")
    print(f"Start:             {b.start_ns * 1e-9:.9f} s")
    print(f"End:               {b.end_ns * 1e-9:.9f} s")
    print(f"Messages:          {b.messages}")
    width = max((len(t[0]) for t in b.topics), default=0)
    for i, (name, typ, n, qos) in enumerate(b.topics):
        q = qos[0] if qos else {}
        print(f"{'Topic information: ' if i == 0 else ' ' * 19}Topic: {name:{width}s} | "
              f"Type: {typ} | Count: {n} | Serialization Format: cdr | QoS: "
              f"{q.get('reliability', '?')}, {q.get('durability', '?')}")
    return 0


def cmd_site(args) -> int:
    """A scenario's site without running it: its circuits, each wheel's coverage and where
    its defects strike (a train: the wheels with defects); ``--plots``: the site along the
    track."""
    import math

    from ..evaluation.wheels import scenario_wheels
    from ..model.site import site_layout
    sc = load_scenario(args.scenario, parse_sets(args.set))
    lay = site_layout(sc)
    print(f"{sc.name}: {len(lay.cribs)} crib circuits, sleepers every "
          f"{lay.sleeper_spacing_m:g} m, rail {lay.rail_mass_kg_per_m:.1f} kg/m")
    for rail in ("left", "right"):
        mine = [c for c in lay.cribs if c.rail == rail]
        if mine:
            print(f"  {rail:5s} rail: {len(mine)} circuits, {mine[0].gauge_from_m:.3f}-"
                  f"{mine[-1].gauge_to_m:.3f} m, gauge spans {mine[0].gauge_length_m:.3f} m "
                  f"each, {sum(c.gauge_length_m for c in mine):.2f} m in all")
    if lay.cribs:
        wheels = scenario_wheels(sc)
        if sc.train is not None:  # every wheel passes the whole site: list those with defects
            cov = [w.coverage for w in wheels]
            print(f"  {len(wheels)} wheels, coverage {min(cov):.0%}"
                  + (f"-{max(cov):.0%}" if max(cov) - min(cov) > 0.005 else " each"))
            wheels = [w for w in wheels if w.defects]
        for w in wheels:
            struck = "; ".join(("struck in " + s) if s else "struck outside every circuit"
                               for s in w.struck_in if s is not None)
            tail = f"  {struck}" if struck else ""
            print(f"  {w.key:13s} coverage {w.coverage:5.0%}{tail}")
    if args.plots:
        from .plots import plot_site
        out = Path(args.plots)
        out.mkdir(parents=True, exist_ok=True)
        print(f"  wrote {plot_site(sc, out / 'site.png')}")
    return 0 if not math.isnan(lay.sleeper_spacing_m) else 1


def cmd_recover(args) -> int:
    from msg_adapters.bag import recover
    rep = recover(args.bag)
    if rep.action == "intact":
        print(f"{args.bag}: intact ({rep.kept} messages, summary and metadata.yaml agree): "
              f"left as it is")
        return 0
    if rep.action == "metadata":
        print(f"{args.bag}: the MCAP file is intact ({rep.kept} messages); metadata.yaml "
              f"written from it")
        return 0
    print(f"{args.bag}: rewritten with summary and metadata, {rep.kept} messages kept; the "
          f"original file is kept as {rep.backup.name}")
    for offset, start, end, why in rep.dropped:
        span = (f"messages of {start / 1e9:.6f}-{end / 1e9:.6f} s" if start is not None
                and end is not None and end >= start else "its messages")
        print(f"  dropped: {why} at byte {offset} ({span})", file=sys.stderr)
    if rep.torn_tail:
        print("  dropped: the file's last, unfinished chunk (the writer was stopped inside it)",
              file=sys.stderr)
    return 1 if rep.lost_anything else 0


def _one_core() -> str:
    """Run this process on one CPU with single-threaded BLAS (the benchmark's claim is per
    core): re-executes itself once with the thread limits set before NumPy loads, pinned to
    the CPU it runs on (inherited by every thread it starts)."""
    import os
    if os.environ.get("RAIL_DYN_BENCH_CPU"):
        return os.environ["RAIL_DYN_BENCH_CPU"]
    if not hasattr(os, "sched_setaffinity"):
        return "not pinned (no sched_setaffinity here)"
    cpu = min(os.sched_getaffinity(0))
    os.sched_setaffinity(0, {cpu})
    env = dict(os.environ, RAIL_DYN_BENCH_CPU=f"CPU {cpu}, BLAS 1 thread")
    for var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS",
                "NUMBA_NUM_THREADS"):
        env[var] = "1"
    sys.stdout.flush()
    os.execve(sys.executable, [sys.executable, "-m", "rail_dyn", *sys.argv[1:]], env)


def _counts(flag: str, text: str, lo: int, hi: int, what: str, example: str) -> list[int]:
    """A comma-separated list of whole numbers in [lo, hi], or the error naming ``flag``."""
    try:
        ns = [int(x) for x in text.split(",")]
    except ValueError:
        ns = []
    if not ns or min(ns) < lo or max(ns) > hi:
        raise RailDynError(f"{flag}: got {text!r}; allowed: {what} {lo}-{hi}, "
                           f"comma-separated (e.g. {example})")
    return ns


def cmd_bench(args) -> int:
    from .bench import markdown, run_bench
    if args.steps < 1:
        raise RailDynError(f"--steps: got {args.steps}; allowed: >= 1 (timed steps a case)")
    pinned = (_one_core() if not (args.all_cores or args.campaign or args.campaign_scaling)
              else "all CPUs")
    if args.rounds < 1:
        raise RailDynError(f"--rounds: got {args.rounds}; allowed: >= 1")
    if args.campaign_scaling:
        from .bench_campaign import run_scaling_bench
        ns = _counts("--campaign-scaling", args.campaign_scaling, 2, 100_000, "case counts",
                     "10,100,1000")
        print("campaign scaling: flat_speed_sweep grids on a 2-worker LocalCluster, wall time "
              "(the cluster's start included)")
        run_scaling_bench(ns)
        return 0
    if args.campaign:
        from .bench_campaign import run_campaign_bench
        if args.campaign < 1:
            raise RailDynError(f"--campaign: got {args.campaign}; allowed: >= 1 cases")
        print(f"campaign benchmark: {args.campaign} cases, one process against a 2-worker "
              f"LocalCluster, wall time")
        run_campaign_bench(args.campaign)
        return 0
    if args.train:
        from .bench_train import markdown_train, run_train_bench
        cars = _counts("--train", args.train, 1, 1000, "car counts", "10,30,100")
        import os
        workers = min(2, os.cpu_count() or 1)
        print(f"train benchmark, unit trains of {args.train} loaded 286k cars at 100 km/h to a "
              f"bag, {pinned}, CPU time; then each on {workers} worker processes, wall time")
        rows = run_train_bench(cars, workers=workers)
        if args.markdown:
            Path(args.markdown).write_text(markdown_train(rows, pinned))
            print(f"  wrote {args.markdown}")
        return 0
    if args.end_to_end:
        from .bench_end_to_end import markdown_end_to_end, run_end_to_end
        print(f"end-to-end benchmark, {args.steps} steps a case, {pinned}, CPU time "
              "(machine noise: the ratios are the figure)")
        rows = run_end_to_end(steps=args.steps, rounds=args.rounds)
        if args.markdown:
            Path(args.markdown).write_text(markdown_end_to_end(rows, args.steps, pinned))
            print(f"  wrote {args.markdown}")
        return 0
    print(f"stepping benchmark, {args.steps} steps a case, {pinned} "
          "(machine noise: rerun to compare)")
    rows = run_bench(steps=args.steps)
    if args.markdown:
        Path(args.markdown).write_text(markdown(rows, args.steps, pinned))
        print(f"  wrote {args.markdown}")
    return 0


def cmd_campaign(args) -> int:
    from .campaign import load_spec
    from .campaign_runner import run_campaign
    if args.workers is not None and args.workers < 1:
        raise RailDynError(f"--workers: got {args.workers}; allowed: >= 1")
    spec = load_spec(args.spec, allow_long=args.allow_long,  # every case checked first
                     overrides=parse_sets(args.set))
    from .estimate import _duration, check_long
    n = min(len(spec.cases), args.workers or os.cpu_count() or 1) if not args.serial else 1
    if spec.day:
        d = spec.day
        print(f"  the day: {d['trains']} trains ({d['unit']} unit, {d['trains'] - d['unit']} "
              f"manifest), {d['cars']:,} cars ({d['loaded_cars']:,} loaded), "
              f"{d['wheels']:,} wheels over {d['hours']:g} h", file=sys.stderr, flush=True)
    check_long(spec.cpu_s / max(1, n), args.allow_long, f"campaign {spec.name}",
               "Ctrl-C stops it; the same command resumes it, the cases done kept")
    print(f"  {len(spec.cases)} cases, estimated {_duration(spec.cpu_s)} of CPU (about "
          f"{_duration(spec.cpu_s / max(1, n))} on {n} worker{'s' if n > 1 else ''})",
          file=sys.stderr, flush=True)
    summ = run_campaign(spec, args.out, scheduler=args.scheduler, workers=args.workers,
                        serial=args.serial, progress=sys.stderr.isatty() or args.progress)
    print(f"  {summ['done']} cases run, {summ['skipped']} already done, "
          f"{len(summ['failed'])} failed, in {summ['wall_s']:.1f} s "
          f"({summ['cases_per_min']:.1f} cases/min) -> {args.out}/cases")
    for cid, err in summ["failed"].items():
        print(f"  failed: {cid}: {err}", file=sys.stderr)
    return 1 if summ["failed"] else 0


def cmd_evaluate(args) -> int:
    """A campaign's figures per detector, side by side (the rows' truths were fixed by the
    campaign's scoring)."""
    import json

    from ..evaluation.rates import campaign_figures, day_figures
    from .campaign_runner import read_results
    table = read_results(args.dir)
    if table.num_rows == 0:
        raise RailDynError(f"{args.dir}: no finished cases (DIR/cases/*.parquet)")
    rows = table.to_pylist()
    if "true_condition" not in rows[0]:
        raise RailDynError(f"{args.dir}: rows without truth columns (a campaign of an older "
                           f"rail_dyn); run it again into a new --out")
    figs = campaign_figures(rows)
    for label, day in day_figures(rows).items():  # a traffic day's: its trains
        figs[label]["day"] = day
    if args.json:
        print(json.dumps(_strict([figs])[0], indent=2, allow_nan=False))
        return 0
    if args.csv:
        flat = []
        for d, f in figs.items():
            for fig in ("pod_vs_speed", "pod_vs_size", "calibration_vs_speed"):
                for p in f[fig]:
                    flat.append(dict(detector=d, figure=fig, **p))
            s = f["summary"]
            flat.append({"detector": d, "figure": "summary", "value": None,
                         "n": s["wheels"], "pod": s["pod_condemnable"]["pod"],
                         "lo": s["pod_condemnable"]["lo"], "hi": s["pod_condemnable"]["hi"],
                         "auc": s["auc"], "false_alarms_per_1000": s["false_alarms"]["per_1000"],
                         "mean": s["calibration"].get("mean"),
                         "std": s["calibration"].get("std")})
        _write_csv(sys.stdout, flat)
        return 0
    n_cases = len({r["case_id"] for r in rows})
    print(f"{args.dir}: {n_cases} cases, {len(figs)} detectors; condition truth: a wheel is "
          f"condemnable by its defects' limits; load truth: its true peak in the zone")
    print(f"  {'detector':28s} {'wheels':>6s} {'condemn.':>8s} {'PoD (95 % CI)':>20s} "
          f"{'AUC':>6s} {'FA/1000':>8s} {'missed':>6s} {'det/true':>13s}")
    for d, f in figs.items():
        s = f["summary"]
        p = s["pod_condemnable"]
        c = s["calibration"]
        pod = f"{p['pod']:.2f} ({p['lo']:.2f}-{p['hi']:.2f})" if p["n"] else "-"
        cal = f"{c['mean']:.3f}+-{c['std']:.3f}" if c["n"] else "-"
        print(f"  {d:28s} {s['wheels']:6d} {s['condemnable']:8d} {pod:>20s} "
              f"{s['auc']:6.3f} {s['false_alarms']['per_1000']:8.1f} {s['missed']:6d} "
              f"{cal:>13s}")
    for fig, what, unit, scale in (("pod_vs_speed", "PoD of condemnable wheels", "km/h", 1),
                                   ("pod_vs_size", "PoD of wheels with a defect", "mm", 1e3)):
        values = sorted({p["value"] for f in figs.values() for p in f[fig]})
        if not values:
            continue
        print(f"  {what} against {'speed' if unit == 'km/h' else 'defect size'} "
              f"(detected/n):")
        print(f"  {unit:>8s} " + "".join(f"{d[:18]:>20s}" for d in figs))
        for v in values:
            cells = []
            for f in figs.values():
                p = next((p for p in f[fig] if p["value"] == v), None)
                cells.append(f"{p['detected']}/{p['n']} {p['pod']:.2f}" if p else "-")
            print(f"  {v * scale:8.1f} " + "".join(f"{c:>20s}" for c in cells))
    for d, f in figs.items():
        if "day" in f:
            _print_day(d, f["day"])
    return 0


def _print_day(label: str, day: dict) -> None:
    """A traffic day's trains, one line each, and its totals."""
    fa = day["false_alarms"]
    p = day["pod_condemnable"]
    pod = f"{p['pod']:.2f} ({p['lo']:.2f}-{p['hi']:.2f})" if p["n"] else "-"
    print(f"  the day, {label}: {day['trains']} trains, {day['cars']:,} cars, "
          f"{day['wheels']:,} wheels; {day['alarms']} alarms, {fa['alarms']} of them false "
          f"({fa['per_1000']:.2f} per 1,000 wheels); condemnable wheels found {p['detected']}/"
          f"{p['n']} {pod}; CPU {day['cpu_s']:.0f} s ({day['cpu_s_per_car'] or 0:.2f} s a car)")
    for k, q in day["pod_by_kind"].items():
        print(f"    {k:16s} {q['detected']:4d}/{q['n']:<4d} alarmed")
    if day["pod_vs_flat_length"]:
        print("    flats by length: " + ", ".join(
            f"{q['value'] * 1e3:.0f} mm {q['detected']}/{q['n']}"
            for q in day["pod_vs_flat_length"]))
    print(f"    {'train':>5s} {'time':>5s} {'kind':8s} {'cars':>4s} {'km/h':>5s} "
          f"{'WARN':>4s} {'ERROR':>5s} {'false':>5s} {'condemn.':>8s} {'worst true':>10s} "
          f"{'worst read':>10s}")
    for t in day["per_train"]:
        h = t["hour"]
        print(f"    {t['train']:5d} {int(h):02d}:{int((h % 1) * 60):02d} {t['kind']:8s} "
              f"{t['cars']:4d} {t['speed_kmh'] or 0:5.1f} {t['warn']:4d} {t['error']:5d} "
              f"{t['false_alarms']:5d} {t['condemnable_found']:3d}/{t['condemnable']:<4d} "
              f"{t['worst_true_kn']:8.1f}kN {t['worst_read_kn']:8.1f}kN")


def cmd_plot_campaign(args) -> int:
    from .campaign_runner import read_results
    from .plots import plot_campaign
    table = read_results(args.dir)
    if table.num_rows == 0:
        raise RailDynError(f"{args.dir}: no finished cases (DIR/cases/*.parquet)")
    out = Path(args.out or Path(args.dir) / "plots")
    out.mkdir(parents=True, exist_ok=True)
    for p in plot_campaign(table.to_pylist(), out):
        print(f"  wrote {p}")
    return 0


def cmd_foxglove_layout(args) -> int:
    """A Foxglove layout for the scenario's topics (Foxglove: Layouts -> Import from file)."""
    from msg_adapters.foxglove_layout import layout_json, wayside_layout

    from .sim_service import sleeper_channel_names
    sc = load_scenario(args.scenario, parse_sets(args.set))
    kinds = {k: [s.name for s in sc.sensors if s.kind == k] for k in ("crib", "rail")}
    sleepers = sleeper_channel_names([s for s in sc.sensors if s.kind == "sleeper"])
    text = layout_json(wayside_layout("/" + args.namespace.strip("/"), kinds["crib"],
                                      sleepers, kinds["rail"], sc.train is not None))
    if args.out:
        Path(args.out).write_text(text)
        print(f"  wrote {args.out} (Foxglove: Layouts -> Import from file)")
    else:
        sys.stdout.write(text)
    return 0


def cmd_scenarios(args) -> int:
    for name in builtin_scenarios():
        sc = load_scenario(name)
        print(f"{name:22s} {sc.description}")
    return 0


def cmd_params(args) -> int:
    from ..model.paramfile import _render, render_parameters
    if args.scoring:
        from ..evaluation.truth import ScoringParams
        sys.stdout.write("# The scoring's truths (rail-dyn detect --score-levels KEY=VALUE, a "
                         "campaign's scoring: block):\n# condition truth from the wheel "
                         "defects' limits, load truth tiers on the true peak in the zone.\n"
                         "# Each value: unit; meaning; source. A detector's parameters never "
                         "change them.\nscoring:\n" + "\n".join(_render(ScoringParams, 1))
                         + "\n")
        return 0
    sys.stdout.write(render_parameters())
    return 0


def _scenario_args(s) -> None:
    """SCENARIO and --set: every command that loads a scenario."""
    s.add_argument("scenario", help="built-in name or YAML path")
    s.add_argument("--set", action="append", metavar="KEY=VALUE", help="scenario override")


def _publishing_args(s) -> None:
    """What `run` and `wayside` publish and how fast."""
    s.add_argument("--rate", type=float, default=10_000.0, metavar="HZ",
                   help="output rate in simulated time (default 10000)")
    s.add_argument("--wall-clock-diagnostics", action="store_true",
                   help="put steps_per_second and real_time_factor in /diagnostics (off: "
                        "identical inputs give byte-identical bags)")
    s.add_argument("--real-time-factor", "--pace", dest="pace", type=float, default=0.0,
                   metavar="X", help="simulated seconds per wall-clock second (1: real time, "
                   "0.1: ten times slower, to watch; default 0: as fast as possible)")
    s.add_argument("--allow-long", action="store_true", help="run beyond half an hour of "
                   "estimated CPU (refused without it; the estimate is printed for runs over a "
                   "minute)")
    s.add_argument("--foxglove", nargs="?", const="127.0.0.1:8765", metavar="HOST:PORT",
                   help="serve the run live to Foxglove (a WebSocket server; default "
                        "127.0.0.1:8765, this machine only; 0.0.0.0:8765 for the network); "
                        "with --real-time-factor to watch it")
    s.add_argument("--foxglove-wait", type=float, default=0.0, metavar="S",
                   help="with --foxglove: wait up to S seconds for Foxglove to connect "
                        "before the first sample (default 0: start at once)")


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="rail-dyn", description=__doc__)
    sub = p.add_subparsers(dest="command", required=True)
    s = sub.add_parser("simulate", help="run a scenario, print peak contact forces, plot")
    s.add_argument("scenario", help="built-in name or YAML path")
    s.add_argument("--set", action="append", metavar="KEY=VALUE",
                   help="override a scenario field by dotted key (repeatable)")
    s.add_argument("--plots", metavar="DIR", help="write PNG figures into DIR")
    s.add_argument("--npz", metavar="FILE", help="save every output history (NumPy .npz)")
    s.add_argument("--progress", action="store_true", help="progress bar even when not a tty")
    s.set_defaults(func=cmd_simulate)
    s = sub.add_parser("run", help="run the simulator service without ROS and record its "
                       "topics into a rosbag2 (MCAP) bag")
    _scenario_args(s)
    s.add_argument("--out", metavar="BAG_DIR", help="new bag directory (record)")
    s.add_argument("--workers", type=int, default=1, metavar="N",
                   help="a train: run its groups of trucks in N processes (default 1); the "
                        "bag is the same to the byte")
    s.add_argument("--transport", choices=("none", "dds"), default="none",
                   help="dds: also publish live as ROS 2 topics over Cyclone DDS")
    s.add_argument("--namespace", default="rail_dyn", help="topic namespace (default rail_dyn)")
    _publishing_args(s)
    s.add_argument("--progress", action="store_true", help="progress bar even when not a tty")
    s.set_defaults(func=cmd_run)
    s = sub.add_parser("detect", help="wayside impact detector on a recorded bag or live")
    s.add_argument("bag", metavar="BAG_DIR", nargs="?")
    s.add_argument("--live", action="store_true", help="listen on live DDS topics instead")
    s.add_argument("--namespace", default="rail_dyn", help="simulator namespace (--live)")
    s.add_argument("--wait-for-publisher", type=float, default=30.0, metavar="S",
                   help="--live: with no simulator publishing yet, stop after this many "
                        "seconds, exit 2 (default 30: a simulator on a busy machine takes "
                        "seconds to start)")
    s.add_argument("--idle-timeout", type=float, default=10.0,
                   help="--live: with no simulator left, stop after this many seconds without "
                        "data (default 10); a simulator still matched is waited for, and "
                        "its end-of-run status ends the listening after 1 s of quiet")
    s.add_argument("--detector", default="crib", metavar="NAME",
                   help="the detector: 'crib' (built-in crib circuits, default), "
                        "'package.module:Class' or 'path/to/file.py:Class' (your own: "
                        "rail_dyn/wayside/detector_plugins.py says what it is fed and returns)")
    s.add_argument("--param", "--set", dest="param", action="append", metavar="KEY=VALUE",
                   help="detector parameter (the built-in's: warn_n, error_n, ratio_warn, "
                        "presence_n, ...; a plugin's: the fields of its Params)")
    s.add_argument("--score-levels", action="append", metavar="KEY=VALUE",
                   help="the truths' limits, never the detector's: flat_length_m, "
                        "shelling_length_m, out_of_round_m (condition truth), warn_n, error_n "
                        "(load truth tiers); defaults and sources in `rail-dyn params`")
    s.add_argument("--json", action="store_true", help="JSON report")
    s.add_argument("--csv", action="store_true", help="the rows as CSV on stdout")
    s.add_argument("--plots", metavar="DIR", help="write a PNG of the detector's view")
    s.set_defaults(func=cmd_detect)
    s = sub.add_parser("wayside", help="the ROS 2 node service: rclpy simulator + impact "
                       "detector nodes, a bag, the live impacts and the scored report")
    _scenario_args(s)
    s.add_argument("--out", metavar="BAG_DIR", help="new bag directory (default: a temporary "
                   "one)")
    s.add_argument("--namespace", default="rail_dyn", help="nodes' namespace (default rail_dyn)")
    _publishing_args(s)
    s.add_argument("--plots", metavar="DIR", help="write a PNG of the detector's view")
    s.set_defaults(func=cmd_wayside)
    s = sub.add_parser("site", help="a scenario's wayside site: its circuits, each wheel's "
                       "coverage, where defects strike (no run)")
    _scenario_args(s)
    s.add_argument("--plots", metavar="DIR", help="write site.png: the site along the track "
                   "and each wheel's tread coverage")
    s.set_defaults(func=cmd_site)
    s = sub.add_parser("info", help="a bag's topics, types, counts, duration (as `ros2 bag "
                       "info`)")
    s.add_argument("bag", metavar="BAG_DIR")
    s.set_defaults(func=cmd_info)
    s = sub.add_parser("recover", help="rewrite a bag whose writer was killed (SIGKILL); an "
                       "intact bag is left as it is")
    s.add_argument("bag", metavar="BAG_DIR")
    s.set_defaults(func=cmd_recover)
    s = sub.add_parser("bench", help="stepping benchmark: steps/s, us/step, real-time factor")
    s.add_argument("--steps", type=int, default=20_000,
                   help="timed steps a case (default 20000: one wheel revolution and a bit at "
                   "the paper's steps, so a flat strikes once, as in a long run)")
    s.add_argument("--all-cores", action="store_true",
                   help="do not pin the benchmark to one CPU with single-threaded BLAS")
    s.add_argument("--markdown", metavar="FILE", help="also write the table as markdown")
    s.add_argument("--rounds", type=int, default=3,
                   help="--end-to-end: alternated rounds of each path and its stepping-only "
                   "baseline, best kept (default 3)")
    s.add_argument("--campaign", type=int, metavar="N",
                   help="flat_speed_sweep on a grid of about N cases, one process against a "
                   "2-worker LocalCluster")
    s.add_argument("--campaign-scaling", metavar="NS",
                   help="flat_speed_sweep grids of these case counts (e.g. 10,100,1000) on a "
                   "2-worker LocalCluster: wall time a case")
    s.add_argument("--train", metavar="CARS",
                   help="trains of these car counts (e.g. 10,30,100) past the wayside site to "
                   "a bag: CPU time per car")
    s.add_argument("--end-to-end", action="store_true",
                   help="the paths users run (run(), rail-dyn run to a bag, --transport dds, "
                   "the rclpy node's publishers), each against stepping-only of its scenario")
    s.set_defaults(func=cmd_bench)
    s = sub.add_parser("campaign", help="sweep a scenario's parameters on Dask: cases -> a "
                       "Parquet dataset, one row a wheel passage, resumable")
    from .campaign import builtin_campaigns
    s.add_argument("spec", metavar="SPEC", help="a campaign YAML or a built-in "
                   f"({', '.join(builtin_campaigns())})")
    s.add_argument("--out", required=True, metavar="DIR")
    s.add_argument("--set", action="append", metavar="KEY=VALUE", help="change the spec: "
                   "seed=4, traffic.cars=300, set.integrator.dt_rule=paper, "
                   "scoring.warn_n=250000.0")
    s.add_argument("--scheduler", metavar="ADDRESS", help="an existing Dask scheduler "
                   "(tcp://host:8786); default: a LocalCluster here")
    s.add_argument("--workers", type=int, help="LocalCluster worker processes (default: one "
                   "a core)")
    s.add_argument("--serial", action="store_true", help="in this process, no Dask")
    s.add_argument("--allow-long", action="store_true", help="run beyond 20,000 cases or "
                   "half an hour of estimated CPU (refused without it)")
    s.add_argument("--progress", action="store_true", help="progress bar also when not a tty")
    s.set_defaults(func=cmd_campaign)
    s = sub.add_parser("foxglove-layout", help="a Foxglove layout for a scenario's topics "
                       "(contact forces, crib circuits, accelerations, sleepers, verdicts)")
    _scenario_args(s)
    s.add_argument("--namespace", default="rail_dyn", help="topic namespace (default rail_dyn)")
    s.add_argument("--out", metavar="FILE", help="write it here (default: stdout)")
    s.set_defaults(func=cmd_foxglove_layout)
    s = sub.add_parser("plot-campaign", help="PNGs of a campaign directory")
    s.add_argument("dir", metavar="DIR")
    s.add_argument("--out", metavar="PLOT_DIR", help="default DIR/plots")
    s.set_defaults(func=cmd_plot_campaign)
    s = sub.add_parser("evaluate", help="a campaign's detectors compared: PoD with Wilson "
                       "intervals against speed and defect size, AUC, false alarms per 1,000 "
                       "wheels, calibration")
    s.add_argument("dir", metavar="DIR")
    s.add_argument("--json", action="store_true", help="every figure as JSON")
    s.add_argument("--csv", action="store_true", help="the figures as CSV on stdout")
    s.set_defaults(func=cmd_evaluate)
    s = sub.add_parser("scenarios", help="list the built-in scenarios")
    s.set_defaults(func=cmd_scenarios)
    s = sub.add_parser("params", help="print the paper's parameter set as commented YAML")
    s.add_argument("--scoring", action="store_true", help="the scoring's limits instead "
                   "(condition and load truth), each with unit and source")
    s.set_defaults(func=cmd_params)
    return p


def _one_line_warning(message, category, filename, lineno, file=None, line=None):
    return f"rail-dyn: warning: {message}\n"


def main(argv=None) -> int:
    import warnings
    warnings.formatwarning = _one_line_warning
    args = build_parser().parse_args(argv)
    try:
        if getattr(args, "namespace", None) is not None:
            check_namespace(args.namespace)
        return args.func(args)
    except SimulationDiverged as exc:  # a run that started and blew up: not bad input
        print(f"rail-dyn: error: {exc}", file=sys.stderr)
        return 3
    except RailDynError as exc:  # bad input, and bags that cannot be written or read
        print(f"rail-dyn: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("rail-dyn: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # `rail-dyn detect BAG | head`: the reader left, not an error
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())  # no flush error
        return 0


if __name__ == "__main__":
    sys.exit(main())

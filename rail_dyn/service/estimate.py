"""What a run will cost before it starts: CPU time, bag size, memory, from the measured cost
of a step (no simulation here: the train's plan and the step count are cheap).

Costs measured on the development machine (Debian 12, Python 3.11, one core of two, numba
kernels, 2026-12-20): ``rail-dyn run wayside_wheel_flat`` (one truck, 44,000 steps, 2,446
samples of 24 topics) 12.6 s CPU; ``short_mixed_5`` (5 cars, 399,132 simulated steps) 24.4 s;
``unit_train_100`` 326 s (2026-12-21, below); start-up (imports, cached kernels) about 5 s;
bags 41 bytes a message (zstd chunks). Another machine is faster or slower by a factor:
the estimate says the order of magnitude, which is what a limit needs.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..model.errors import RailDynError

__all__ = ["Estimate", "run_estimate", "LONG_RUN_CPU_S", "MAX_CAMPAIGN_CASES", "check_long"]

START_S = 5.0
TRUCK_STEP_S = 1.7e-4     # one truck: the full vehicle/track model a step, with its outputs
#: a train to a bag: a truck's step in a group that is stepped (a group of the same round
#: trucks as an earlier one replays its samples, ``Passage.reuse_key``) and a message
#: encoded and written. Fitted to ``rail-dyn run unit_train_100`` on one core, 2026-12-21:
#: 326 s of CPU at the paper's step (8.97 M stepped truck steps), 226 s at the accuracy
#: step (4.48 M), 10.8 M messages each
TRAIN_STEP_S = 2.2e-5
TRAIN_MESSAGE_S = 1.1e-5
#: a train in memory (a campaign case: the site's sums and the detector, no messages), a
#: stepped truck step: site_day's 300-car day, 4 trains, 464 s of CPU for 8.91 M (2026-12-21,
#: 2 workers; each train within 20 % of it). Dearer a step than the bag's: 61-72 % of a day's
#: stepped steps are in the long windows of the groups with a flat or shelling
CASE_TRAIN_STEP_S = 5.1e-5
#: a campaign case of one truck, in memory (no message encoding, no bag): site_layout_study,
#: 120 cases of 70,667 steps in 302 s on 2 workers beside other load: 7e-5 s a step at most
CASE_STEP_S = 7e-5
BYTES_A_MESSAGE = 41.0
MEMORY_BYTES = 6e8        # measured peak RSS of a five-car `rail-dyn wayside`: 0.54 GB
#: beyond this estimated CPU time a run or campaign needs --allow-long
LONG_RUN_CPU_S = 1800.0
#: beyond this many cases a campaign needs --allow-long (checking each case costs ~35 ms)
MAX_CAMPAIGN_CASES = 20_000


@dataclass(frozen=True)
class Estimate:
    cpu_s: float
    bag_bytes: float
    memory_bytes: float
    steps: int

    def line(self, record: bool = True) -> str:
        bag = f", bag ~{_size(self.bag_bytes)}" if record else ""
        return (f"estimated {_duration(self.cpu_s)} of CPU ({self.steps:,} steps), memory "
                f"~{_size(self.memory_bytes)}{bag} (measured costs, rail_dyn/service/"
                f"estimate.py)")


def run_estimate(scenario, output_rate_hz: float = 10_000.0, in_memory: bool = False
                 ) -> Estimate:
    """The cost of ``rail-dyn run`` of ``scenario``; ``in_memory``: a campaign case (the
    samples go to the detectors as arrays)."""
    from .sim_service import service_topics
    dt = scenario.dt
    every = max(1, math.floor(1.0 / (output_rate_hz * dt)))
    if scenario.train is not None:
        from ..stepping.passage import plan_passage
        plan = plan_passage(scenario, scenario.load_train(), every)
        steps, samples = plan.stepped_truck_steps(), plan.steps // every + 1
        if in_memory:
            cpu = START_S + CASE_TRAIN_STEP_S * steps
        else:
            messages = samples * (len(service_topics(scenario)) - 1)
            cpu = START_S + TRAIN_STEP_S * steps + TRAIN_MESSAGE_S * messages
    else:
        steps = int(round(scenario.distance_m / scenario.speed / dt))
        samples = steps // every + 1
        cpu = START_S + (CASE_STEP_S if in_memory else TRUCK_STEP_S) * steps
    topics = service_topics(scenario)  # a message a sample on each but the latched ones
    return Estimate(cpu_s=cpu, bag_bytes=BYTES_A_MESSAGE * samples * (len(topics) - 1),
                    memory_bytes=MEMORY_BYTES, steps=steps)


def check_long(cpu_s: float, allow_long: bool, what: str,
               stopping: str = "Ctrl-C stops it within a second, the bag complete") -> None:
    """Refuse a job estimated beyond LONG_RUN_CPU_S unless the user said so."""
    if cpu_s > LONG_RUN_CPU_S and not allow_long:
        raise RailDynError(f"{what}: estimated {_duration(cpu_s)} of CPU, beyond the "
                           f"{_duration(LONG_RUN_CPU_S)} a run starts without asking; pass "
                           f"--allow-long to run it ({stopping})")


def _duration(s: float) -> str:
    if s < 120:
        return f"{s:.0f} s"
    if s < 7200:
        return f"{s / 60:.0f} min"
    return f"{s / 3600:.1f} h"


def _size(b: float) -> str:
    for unit, k in (("GB", 1e9), ("MB", 1e6), ("kB", 1e3)):
        if b >= k:
            return f"{b / k:.1f} {unit}"
    return f"{b:.0f} B"

"""What the live Foxglove server costs a run: `rail-dyn run SCENARIO --out BAG` against the
same with `--foxglove` and Foxglove's own client (test/foxglove_client, Node) subscribed to
every channel, alternated PAIRS times; the run's CPU time (user + system, all its threads,
from the kernel's rusage of the child) and the ratio pair by pair. Needs node and the npm
packages (`npm ci` in test/foxglove_client).

    python examples/foxglove_cpu.py [SCENARIO] [PAIRS]
"""

import os
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CLIENT = ROOT / "test" / "foxglove_client" / "client.js"


def _cpu_of(cmd, client=False) -> tuple[float, int]:
    """(CPU seconds of the run, messages the client received)."""
    p = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                         text=True)
    node, got = None, 0
    for line in p.stdout:
        m = re.search(r"foxglove: (ws://[0-9.]+:\d+)", line)
        if client and m and node is None:
            node = subprocess.Popen(["node", str(CLIENT), m.group(1), "--count"],
                                    stdout=subprocess.PIPE, text=True)
    _, status, ru = os.wait4(p.pid, 0)
    p.returncode = os.waitstatus_to_exitcode(status)
    if p.returncode != 0:
        raise SystemExit(f"{' '.join(cmd)}: exit {p.returncode}")
    if node is not None:
        out, _ = node.communicate(timeout=120)
        got = max([int(x) for x in re.findall(r'"messages":(\d+)', out)], default=0)
    return ru.ru_utime + ru.ru_stime, got


def main(scenario: str = "wayside_wheel_flat", pairs: int = 3) -> None:
    tmp = Path(tempfile.mkdtemp(prefix="rail_dyn_foxglove_cpu_"))
    base = [sys.executable, "-m", "rail_dyn", "run", scenario]
    ratios = []
    try:
        for i in range(pairs):
            a, _ = _cpu_of(base + ["--out", str(tmp / f"plain{i}")])
            b, got = _cpu_of(base + ["--out", str(tmp / f"live{i}"), "--foxglove",
                                     "127.0.0.1:0", "--foxglove-wait", "60"], client=True)
            ratios.append(b / a)
            print(f"  pair {i + 1}: run {a:.2f} s CPU, with the server and one client "
                  f"{b:.2f} s ({b / a:.3f}x; the client received {got:,} messages)",
                  flush=True)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    ratios.sort()
    print(f"{scenario}: the live server with one client costs {ratios[len(ratios) // 2]:.3f}x "
          f"the run's CPU (median of {pairs} pairs; range {ratios[0]:.3f}-{ratios[-1]:.3f})")


if __name__ == "__main__":
    main(*(sys.argv[1:2] or ["wayside_wheel_flat"]), *map(int, sys.argv[2:3]))

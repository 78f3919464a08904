"""``rail-dyn bench`` runs every path on a case and writes its table (no timing asserted:
the numbers are measurements on a shared machine, see docs/performance.md)."""

import re
import subprocess
import sys
from pathlib import Path

import pytest

from rail_dyn.service.bench import PATHS, markdown, run_bench

ROOT = Path(__file__).resolve().parents[1]


def test_bench_reports_every_path_with_ratios():
    lines = []
    rows = run_bench(steps=20, warmup=5, cases=[("tiny", 12, 54.0, True)], say=lines.append)
    (row,) = rows
    assert set(PATHS) <= set(row)
    for name in PATHS:
        v = row[name]
        assert v["steps_per_s"] > 0 and v["us_per_step"] > 0 and v["setup_s"] > 0
        assert v["peak_mib"] > 0
    assert row["reference"]["ratio"] == 1.0
    table = markdown(rows, 20)
    assert table.count("| tiny |") == len(PATHS)
    assert len(lines) == len(PATHS)


def test_bench_refuses_a_step_count_below_one(capsys):
    from rail_dyn.service.cli import main
    assert main(["bench", "--steps", "0"]) == 2
    assert "--steps: got 0; allowed: >= 1" in capsys.readouterr().err


def test_campaign_scaling_grids_keep_the_mix_and_bad_counts_are_refused(capsys):
    from rail_dyn.service.bench_campaign import scaling_grid
    from rail_dyn.service.cli import main
    for n in (10, 100, 1000):
        lengths, speeds = scaling_grid(n)
        assert abs(lengths * speeds / n - 1) < 0.1 and 1.0 <= lengths / speeds <= 1.6
    assert main(["bench", "--campaign-scaling", "10,x"]) == 2
    assert "--campaign-scaling: got '10,x'" in capsys.readouterr().err


@pytest.mark.slow
def test_train_bench_gives_a_car_in_yardsticks_of_the_same_run(tmp_path):
    """`rail-dyn bench --train 1`: the yardstick (one truck's passage to a bag) is run in the
    same process before and after the train, and the car's cost is given in their mean as
    well as in seconds."""
    md = tmp_path / "train.md"
    p = subprocess.run([sys.executable, "-m", "rail_dyn", "bench", "--train", "1",
                        "--markdown", str(md)], capture_output=True, text=True, cwd=ROOT,
                       timeout=600)
    assert p.returncode == 0, p.stderr
    before = float(re.search(r"yardstick: .* CPU ([0-9.]+) s", p.stdout).group(1))
    after = float(re.search(r"yardstick after it ([0-9.]+) s", p.stdout).group(1))
    per_car, ratio = map(float, re.search(r"([0-9.]+) s/car = +([0-9.]+) yardsticks",
                                          p.stdout).groups())
    base = (before + after) / 2
    assert before > 0 and after > 0 and ratio == pytest.approx(per_car / base, rel=0.02)
    row = [ln for ln in md.read_text().splitlines() if ln.startswith("| 1 | 8 | 2 |")]
    assert len(row) == 1 and f"| {ratio:.2f} |" in row[0], md.read_text()
    # and the same train on two worker processes, its wall time against the serial run's
    par = float(re.search(r"on 2 workers: wall +[0-9.]+ s = ([0-9.]+)x", p.stdout).group(1))
    assert par > 0 and f"| {par:.2f} (N = 2) |" in row[0], (p.stdout, row[0])

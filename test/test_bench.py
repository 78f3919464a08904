"""``rail-dyn bench`` runs every path on a case and writes its table (no timing asserted:
the numbers are measurements on a shared machine, see docs/performance.md)."""

from rail_dyn.service.bench import PATHS, markdown, run_bench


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

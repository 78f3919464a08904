"""msg_adapters/mcap_writer.py read back by the mcap package (seeking with the summary, and
record by record with every CRC checked), cut short as a kill leaves it, and as
rail-dyn bench --end-to-end drives it."""

import io
import struct
import subprocess
import sys
from pathlib import Path

import pytest
from mcap.reader import NonSeekingReader, make_reader

from msg_adapters.mcap_writer import MAGIC, McapWriter

ROOT = Path(__file__).resolve().parents[1]


def _write(compression, n=3000, chunk_size=4096):
    f = io.BytesIO()
    w = McapWriter(f, chunk_size=chunk_size, compression=compression)
    w.start(profile="ros2", library="test")
    sid = w.register_schema("std_msgs/msg/Float64", "ros2msg", b"float64 data")
    chans = [w.register_channel(f"/t{i}", "cdr", sid, {"k": f"v{i}"}) for i in range(3)]
    sent = []
    for k in range(n):
        c = chans[k % 3]
        data = b"\x00\x01\x00\x00" + struct.pack("<d", k * 0.5)
        w.add_message(channel_id=c, log_time=1000 + k, data=data, publish_time=1000 + k,
                      sequence=k // 3)
        sent.append((c, 1000 + k, data, k // 3))
    w.finish()
    return f.getvalue(), sent


@pytest.mark.parametrize("compression", ["zstd", "none"])
def test_read_back_with_the_summary_and_record_by_record(compression):
    raw, sent = _write(compression)
    assert raw.startswith(MAGIC) and raw.endswith(MAGIC)
    reader = make_reader(io.BytesIO(raw))
    summary = reader.get_summary()
    assert summary.statistics.message_count == len(sent)
    assert summary.statistics.channel_message_counts == {1: 1000, 2: 1000, 3: 1000}
    assert len(summary.chunk_indexes) > 5
    assert {c.topic: c.metadata for c in summary.channels.values()}["/t1"] == {"k": "v1"}
    got = [(ch.id, m.log_time, m.data, m.sequence)
           for _, ch, m in reader.iter_messages(log_time_order=True)]
    assert got == sent
    # one channel through the chunk and message indexes
    only = [m.log_time for _, _, m in make_reader(io.BytesIO(raw)).iter_messages(topics=["/t2"])]
    assert only == [t for c, t, _, _ in sent if c == 3]
    seq = [(ch.id, m.log_time, m.data, m.sequence) for _, ch, m in
           NonSeekingReader(io.BytesIO(raw), validate_crcs=True).iter_messages()]
    assert seq == sent


def test_a_file_cut_short_reads_to_its_last_whole_chunk():
    raw, sent = _write("zstd")
    cut = raw[:len(raw) // 2]
    got = []
    try:
        for _, ch, m in NonSeekingReader(io.BytesIO(cut), validate_crcs=True).iter_messages(
                log_time_order=False):
            got.append((ch.id, m.log_time, m.data, m.sequence))
    except Exception:  # noqa: BLE001 - the torn tail
        pass
    assert 0 < len(got) < len(sent) and got == sent[:len(got)]


def test_bad_compression_is_refused():
    with pytest.raises(ValueError, match="compression"):
        McapWriter(io.BytesIO(), compression="lz4")


@pytest.mark.xdist_group("dds")  # its `--transport dds` row publishes on domain 0
def test_end_to_end_bench_runs_every_installed_path():
    p = subprocess.run([sys.executable, "-m", "rail_dyn", "bench", "--end-to-end",
                        "--steps", "400", "--rounds", "1", "--all-cores"],
                       capture_output=True, text=True, cwd=ROOT, timeout=600)
    assert p.returncode == 0, p.stderr
    rows = [ln for ln in p.stdout.splitlines() if "against stepping-only" in ln]
    assert any(ln.lstrip().startswith("rail-dyn run -> bag") for ln in rows), p.stdout
    assert any(ln.lstrip().startswith("run() every step") for ln in rows), p.stdout

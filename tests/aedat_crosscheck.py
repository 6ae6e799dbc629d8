"""Independent cross-check of perception's event-file formats (run with pytest).

Compared, event for event and exactly (integers, no tolerance):
* Rust-written AEDAT4 read by two independent readers from PyPI: `aedat` (neuromorphicsystems'
  decoder) and `dv-processing` (iniVation's own library). dv-processing's time-range query
  goes through the file data table, so it also checks the table's offsets and timestamps.
* Rust-written `.npy` read by numpy; numpy's `np.save` of the same array is byte-identical.
* Files the product did not write, read by the Rust reader: dv-processing writes the CSV's
  events as AEDAT4 with each compression it offers (NONE, LZ4, LZ4_HIGH, ZSTD, ZSTD_HIGH) and
  numpy writes them as `.npy`; `write_events --read` must report the same count, sensor size
  and FNV-1a checksum as this script computes from the CSV.

The Rust side is `perception/examples/write_events.rs`:
`cargo build --release -p perception --example write_events`.
Pinned packages: tests/requirements-formats.txt.
"""
import subprocess
from pathlib import Path

import numpy as np
import pytest

aedat = pytest.importorskip("aedat")
dv = pytest.importorskip("dv_processing")

REPO = Path(__file__).resolve().parent.parent
BIN = REPO / "target" / "release" / "examples" / "write_events"
pytestmark = pytest.mark.skipif(
    not BIN.exists(),
    reason=f"{BIN} missing: build it first (cargo build --release -p perception --example write_events)")

WIDTH, HEIGHT = 346, 260
N_EVENTS = 20_000  # five 4096-event packets and a partial one
NPY_DTYPE = np.dtype([("t", "<i8"), ("x", "<u2"), ("y", "<u2"), ("p", "u1")])


def run(*args):
    return subprocess.run([str(BIN), *map(str, args)], check=True, capture_output=True, text=True).stdout


def parse_kv(line):
    return dict(item.split("=", 1) for item in line.split())


@pytest.fixture(scope="module")
def written(tmp_path_factory):
    """The Rust files and the CSV truth: (prefix, events as an (N, 4) int64 array t,x,y,p)."""
    prefix = tmp_path_factory.mktemp("formats") / "events"
    out = parse_kv(run(prefix, "--n", N_EVENTS, "--seed", 3))
    csv = np.loadtxt(f"{prefix}.csv", delimiter=",", skiprows=1, dtype=np.int64)
    assert csv.shape == (N_EVENTS, 4)
    assert int(out["events"]) == N_EVENTS
    assert out["checksum"] == fnv1a(csv)
    return prefix, csv


def fnv1a(events):
    """FNV-1a 64 over the packed records t i64, x u16, y u16, p u8 (as write_events does)."""
    packed = np.empty(len(events), dtype=NPY_DTYPE)
    packed["t"], packed["x"], packed["y"], packed["p"] = events.T
    h = 0xCBF29CE484222325
    for b in packed.tobytes():
        h = ((h ^ b) * 0x100000001B3) & 0xFFFFFFFFFFFFFFFF
    return f"{h:016x}"


def as_rows(t, x, y, p):
    return np.stack([np.asarray(c, dtype=np.int64) for c in (t, x, y, p)], axis=1)


# ---------------------------------------------------------------- Rust writes, Python reads
def test_aedat_reads_the_rust_aedat4(written):
    prefix, csv = written
    decoder = aedat.Decoder(f"{prefix}.aedat4")
    assert decoder.id_to_stream() == {0: {"type": "events", "width": WIDTH, "height": HEIGHT}}
    packets = [p["events"] for p in decoder if "events" in p]
    assert len(packets) == 5
    ev = np.concatenate(packets)
    np.testing.assert_array_equal(as_rows(ev["t"], ev["x"], ev["y"], ev["on"]), csv)


def read_dv(path):
    rec = dv.io.MonoCameraRecording(str(path))
    batches = []
    while rec.isRunning():
        batch = rec.getNextEventBatch()
        if batch is not None:
            batches.append(batch.numpy())
    ev = np.concatenate(batches)
    return rec, as_rows(ev["timestamp"], ev["x"], ev["y"], ev["polarity"])


def test_dv_processing_reads_the_rust_aedat4(written):
    prefix, csv = written
    rec, rows = read_dv(f"{prefix}.aedat4")
    assert rec.getEventResolution() == (WIDTH, HEIGHT)
    np.testing.assert_array_equal(rows, csv)
    # The time range and a seek by time come from the file data table.
    start, end = rec.getTimeRange()
    assert start == csv[0, 0] and end in (csv[-1, 0], csv[-1, 0] + 1)
    t0, t1 = int(csv[0, 0]) + 10_000, int(csv[0, 0]) + 30_000
    sliced = dv.io.MonoCameraRecording(f"{prefix}.aedat4").getEventsTimeRange(t0, t1).numpy()
    want = csv[(csv[:, 0] >= t0) & (csv[:, 0] < t1)]
    assert len(want) > 1000
    np.testing.assert_array_equal(
        as_rows(sliced["timestamp"], sliced["x"], sliced["y"], sliced["polarity"]), want)


def test_numpy_reads_the_rust_npy_and_writes_the_same_bytes(written, tmp_path):
    prefix, csv = written
    arr = np.load(f"{prefix}.npy")
    assert arr.dtype == NPY_DTYPE
    np.testing.assert_array_equal(as_rows(arr["t"], arr["x"], arr["y"], arr["p"]), csv)
    np.save(tmp_path / "numpy.npy", arr)
    assert (tmp_path / "numpy.npy").read_bytes() == Path(f"{prefix}.npy").read_bytes()


# ---------------------------------------------------------------- Python writes, Rust reads
@pytest.mark.parametrize("compression", ["NONE", "LZ4", "LZ4_HIGH", "ZSTD", "ZSTD_HIGH"])
def test_rust_reads_aedat4_written_by_dv_processing(written, tmp_path, compression):
    _, csv = written
    path = tmp_path / f"dv_{compression}.aedat4"
    config = dv.io.MonoCameraWriter.EventOnlyConfig("DAVIS346_crosscheck", (WIDTH, HEIGHT))
    config.compression = getattr(dv.CompressionType, compression)
    writer = dv.io.MonoCameraWriter(str(path), config)
    for chunk in np.array_split(csv, 7):  # several packets of uneven size
        store = dv.EventStore()
        for t, x, y, p in chunk.tolist():
            store.push_back(t, x, y, bool(p))
        writer.writeEvents(store)
    del writer  # closes the file: writes the data table and rewrites the header
    # the independent reader agrees on the file before the Rust reader is asked
    _, rows = read_dv(path)
    np.testing.assert_array_equal(rows, csv)
    got = parse_kv(run("--read", path))
    assert got == {"events": str(N_EVENTS), "width": str(WIDTH), "height": str(HEIGHT), "checksum": fnv1a(csv)}


def test_rust_reads_npy_written_by_numpy(written, tmp_path):
    _, csv = written
    arr = np.empty(len(csv), dtype=NPY_DTYPE)
    arr["t"], arr["x"], arr["y"], arr["p"] = csv.T
    np.save(tmp_path / "numpy.npy", arr)
    got = parse_kv(run("--read", tmp_path / "numpy.npy"))
    assert got == {"events": str(N_EVENTS), "checksum": fnv1a(csv)}

"""A Python tracker (numpy only) inside the product: the example numpy centroid tracker of
python/examples must reproduce the built-in centroid tracker byte for byte through a
closed-loop batch and through `pingpong stare` on an exported sequence, the Python client
must speak the same wire format as the Rust reference (`pingpong tracker-server`), and an
exception in a tracker must end the run with its traceback."""
import csv
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parent.parent
BIN = REPO / "target" / "release" / "pingpong"
PY = REPO / "python"
EXAMPLE = PY / "examples" / "centroid_tracker.py"
pytestmark = pytest.mark.skipif(not BIN.exists(), reason=f"{BIN} missing: build it first")
sys.path.insert(0, str(PY))
import pingpong.tracker as pt  # noqa: E402


def run(*args, ok=True):
    p = subprocess.run([str(BIN), *map(str, args)], capture_output=True, text=True)
    if ok:
        assert p.returncode == 0, p.stderr
    return p


def external_sets(command):
    return ["--set", 'perception.tracker.kind="external"',
            "--set", "perception.tracker.command=" + json.dumps(command)]


def test_numpy_tracker_in_the_closed_loop_matches_the_builtin(tmp_path):
    run("batch", "--trials", "4", "--seed", "3", "--out", tmp_path / "rust")
    run("batch", "--trials", "4", "--seed", "3", "--out", tmp_path / "python",
        *external_sets([sys.executable, str(EXAMPLE)]))
    rust = (tmp_path / "rust" / "trials.csv").read_text()
    python = (tmp_path / "python" / "trials.csv").read_text()
    assert python == rust
    rows = list(csv.DictReader(open(tmp_path / "python" / "trials.csv")))
    assert sum(int(r["cycles"]) for r in rows) > 100  # the tracker really ran every cycle
    assert json.loads((tmp_path / "python" / "summary.json").read_text())["complete"] is True


def test_numpy_tracker_under_stare_matches_the_builtin(tmp_path):
    data = tmp_path / "data"
    run("export", "--out", data, "--sequences", "2", "--duration", "0.5", "--seed", "2")
    run("stare", "--dataset", data, "--latency", "fixed:5", "--out", tmp_path / "rust")
    cmd = f"{sys.executable} {EXAMPLE}"
    run("stare", "--dataset", data, "--latency", "fixed:5", "--out", tmp_path / "python",
        "--tracker", "external", "--tracker-command", cmd)
    for name in ["pingpong_0000.txt", "pingpong_0001.txt", "metrics.csv"]:
        assert (tmp_path / "python" / name).read_text() == (tmp_path / "rust" / name).read_text(), name
    # measured latency: the round trip is charged; it runs and scores every GT row
    p = run("stare", "--dataset", data, "--latency", "measured:1", "--out", tmp_path / "measured",
            "--tracker", "external", "--tracker-command", cmd)
    gt = (data / "anno_t" / "pingpong_0000.txt").read_text().splitlines()
    pred = (tmp_path / "measured" / "pingpong_0000.txt").read_text().splitlines()
    assert len(pred) == len(gt), p.stderr


def test_the_python_client_and_the_rust_reference_share_one_wire_format():
    """Python-encoded requests into `pingpong tracker-server`, its replies decoded in Python
    and checked against the numpy tracker on the same windows."""
    sys.path.insert(0, str(EXAMPLE.parent))
    from centroid_tracker import Centroid

    rng = np.random.default_rng(4)
    n = 4000
    cx, cy = 150.0, 90.0
    ang, rad = rng.uniform(0, 2 * np.pi, n), 4.0 * np.sqrt(rng.uniform(0, 1, n))
    x = np.clip(cx + rad * np.cos(ang), 0, 345).astype(np.uint16)
    y = np.clip(cy + rad * np.sin(ang), 0, 259).astype(np.uint16)
    t = np.sort(rng.integers(0, 10_000, n)).astype(np.int64)
    p = rng.integers(0, 2, n).astype(np.uint8)
    server = subprocess.Popen([str(BIN), "tracker-server"], stdin=subprocess.PIPE, stdout=subprocess.PIPE)
    pt.write_frame(server.stdin, pt.hello_body({"cameras": [{"id": 0, "width": 346, "height": 260}], "window_us": 10000}))
    hello = pt.decode_hello(pt.read_frame(server.stdout))
    assert hello == {"name": "centroid"}
    local = Centroid()
    local.hello([pt.Camera(0, 346, 260)], 10_000)
    last = pt.Box.from_center(cx + 2, cy - 1, 8, 8)
    for kind, box in [(pt.INIT, last), (pt.TRACK, last), (pt.TRACK, None)]:
        body = pt.encode_window(kind, 0, 0, 10_000, box, t, x, y, p)
        pt.write_frame(server.stdin, body)
        reply = pt.read_frame(server.stdout)
        window = pt.decode_window(body)
        assert (window.t == t).all() and (window.x == x).all() and (window.p == p).all()
        if kind == pt.INIT:
            assert reply == bytes([pt.INIT])
            local.init(window)
            continue
        flags = reply[1]
        got = np.frombuffer(reply, "<f8", 4, 8)
        want, _ = local.track(window)
        assert flags & 1
        # the same moments in f64, summed in another order: agreement to 1e-9 px
        np.testing.assert_allclose(got, [want.x, want.y, want.w, want.h], atol=1e-9)
        assert abs(got[0] + got[2] / 2 - cx) < 1.0 and abs(got[1] + got[3] / 2 - cy) < 1.0
    pt.write_frame(server.stdin, bytes([pt.BYE]))
    assert server.wait(timeout=5) == 0


def test_an_exception_in_the_tracker_ends_the_run_with_its_traceback(tmp_path):
    script = tmp_path / "broken.py"
    script.write_text(
        "import sys\n"
        f"sys.path.insert(0, {str(PY)!r})\n"
        "import pingpong.tracker as pt\n"
        "class Broken(pt.Tracker):\n"
        "    calls = 0\n"
        "    def track(self, window):\n"
        "        self.calls += 1\n"
        "        print('calls', self.calls)  # goes to stderr, not into the protocol\n"
        "        if self.calls > 3:\n"
        "            raise ValueError('boom at call %d' % self.calls)\n"
        "        return window.box\n"
        "sys.exit(pt.serve(Broken()))\n")
    data = tmp_path / "data"
    run("export", "--out", data, "--sequences", "1", "--duration", "0.4")
    p = run("stare", "--dataset", data, "--latency", "fixed:5", "--out", tmp_path / "out",
            "--tracker", "external", "--tracker-command", f"{sys.executable} {script}", ok=False)
    assert p.returncode == 3, p.stderr
    assert "ValueError: boom at call 4" in p.stderr
    assert "reported an error at TRACK (call 5)" in p.stderr  # INIT is call 1
    status = json.loads((tmp_path / "out" / "status.json").read_text())
    assert status["complete"] is False and status["sequences"] == []

"""The fault matrix of docs/reliability.md, in replay.

Each test makes a trace with the harness's generator (tools/tracegen, fixed
seeds) with one injected fault, replays it through build/bucketd --replay,
decodes every output frame with cantools from the DBC, and checks what
bucketd did and how it said so on the bus: the Stale and Valid bits of
BucketTip, StaleSensors and Reseeded of TrackerStatus, and the per-class
counts of TrackerCounters. Recovery is judged against the truth CSV: the
tip error after a fault must come back to that of the fault-free replay
of the same seed over the same window.

The live-only rows (interface down and up, SIGTERM of the live loop) are in
tests/live/test_live.py; the sockets and system calls in
tests/py/test_faults_syscalls.py.
"""
import math
import os
import random
import re
import signal
import subprocess
import threading
import time
from pathlib import Path

import cantools
import numpy as np
import pytest

from bucketsim import candump, j1939

ROOT = Path(__file__).resolve().parents[2]
BUCKETD = ROOT / os.environ.get("BUILD", "build") / "bucketd"
TRACEGEN = ROOT / "tools" / "tracegen"
CONFIG = ROOT / "etc" / "reference-machine.ini"
DBC = ROOT / "dbc" / "bucketd.dbc"

# From the configuration's [sensors] and [tracker] defaults (bucketd.conf(5)).
RATE_HZ = 200
STALE_S = 0.05
INVALID_S = 0.25
# Periods after which a sample is overdue: the engine's, read from its home.
OVERDUE_PERIODS = int(re.search(r"#define BKD_OVERDUE_PERIODS (\d+)",
                                (ROOT / "include" / "bucketd" / "engine.h").read_text()).group(1))
FAULT_AT = 6.0       # s after the start of the trace
DURATION = 20.0


@pytest.fixture(scope="module")
def db():
    return cantools.database.load_file(str(DBC))


@pytest.fixture(scope="module")
def workdir(tmp_path_factory):
    return tmp_path_factory.mktemp("faults")


class Run:
    """One replay: decoded outputs by message, and the truth."""

    def __init__(self, db, log, truth, out_lines, err):
        self.err = err
        self.t0 = None
        self.frames = {}
        for line in out_lines:
            fr = candump.parse_line(line)
            assert fr, f"not a candump -l line: {line!r}"
            if j1939.is_service(fr.ident, fr.extended):
                self.frames.setdefault("J1939", []).append((fr.t, fr.ident, fr.data))
                continue
            msg = db.get_message_by_frame_id(fr.ident)
            sig = msg.decode(fr.data, decode_choices=False)
            self.frames.setdefault(msg.name, []).append((fr.t, sig))
        tr = np.loadtxt(truth, delimiter=",", skiprows=1, usecols=_truth_cols(truth))
        self.truth_t, self.truth_x, self.truth_y = tr[:, 0], tr[:, 1], tr[:, 2]
        self.t0 = self.truth_t[0]

    def tips(self, start=-1e9, end=1e9):
        """(t since start of trace, signals) of BucketTip in [start, end)."""
        return [(t - self.t0, s) for t, s in self.frames["BucketTip"]
                if start <= t - self.t0 < end]

    def status(self, start=-1e9, end=1e9, name="TrackerStatus"):
        return [(t - self.t0, s) for t, s in self.frames.get(name, [])
                if start <= t - self.t0 < end]

    def tip_errors(self, start, end):
        """Tip errors (m) of valid outputs in [start, end)."""
        errs = []
        for t, s in self.tips(start, end):
            if not s["Valid"]:
                continue
            k = int(round((t + self.t0 - self.truth_t[0]) * RATE_HZ))
            if 0 <= k < len(self.truth_t):
                errs.append(math.hypot(s["TipX"] - self.truth_x[k], s["TipY"] - self.truth_y[k]))
        return np.array(errs)

    def counter(self, name, start=-1e9, end=1e9):
        """The last value of a TrackerCounters signal in [start, end)."""
        vals = [s[name] for t, s in self.status(start, end, "TrackerCounters")]
        return vals[-1] if vals else 0


def _truth_cols(path):
    with open(path) as f:
        header = f.readline().strip().split(",")
    return [header.index(c) for c in ("time", "tip_x", "tip_y")]


def tracegen(workdir, name, *args, scenario="normal", duration=DURATION, seed=11):
    log = workdir / f"{name}.log"
    if not log.exists():
        subprocess.run([str(TRACEGEN), "--config", str(CONFIG), "--scenario", scenario,
                        "--duration", str(duration), "--seed", str(seed), "-o", str(log), *args],
                       check=True, cwd=ROOT, stdout=subprocess.DEVNULL)
    return log, workdir / f"{name}.truth.csv"


def replay(db, log, truth, *args):
    r = subprocess.run([str(BUCKETD), "--replay", str(log), "-c", str(CONFIG), "-q", *args],
                       cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    return Run(db, log, truth, r.stdout.splitlines(), r.stderr)


@pytest.fixture(scope="module")
def baseline(db, workdir):
    log, truth = tracegen(workdir, "base")
    return replay(db, log, truth)


# How much the tip error after a fault may exceed the fault-free replay's
# over the same window (the faulted traces draw the same noise: only the
# fault differs). Measured: the same to 0.001 mm (2.8 to 7.5 mm RMS) after
# every fault of this file; 1.1 lets through well under a millimetre.
RECOVERY_RATIO = 1.1


def assert_recovers(run, end, baseline):
    """After a fault ending at `end`, outputs are valid again and the tip
    error is back to what the fault-free replay of the same seed has over
    the same window."""
    after_valid = [s["Valid"] for t, s in run.tips(end + 0.5, end + 3.0)]
    assert after_valid and all(after_valid), "outputs not valid again 0.5 s after the fault"
    e0, e1 = baseline.tip_errors(end + 0.5, end + 3.0), run.tip_errors(end + 0.5, end + 3.0)
    rms0, rms1 = math.sqrt(np.mean(e0 ** 2)), math.sqrt(np.mean(e1 ** 2))
    assert rms1 <= RECOVERY_RATIO * rms0, \
        f"tip error after the fault {rms1 * 1e3:.2f} mm RMS, fault-free {rms0 * 1e3:.2f} mm"


# ------------------------------------------------------------------ dropouts

@pytest.mark.parametrize("dur", [0.05, 0.5, 5.0])
def test_sensor_dropout(db, workdir, baseline, dur):
    log, truth = tracegen(workdir, f"dropout-{dur}", "--dropout", f"bucket:{FAULT_AT}:{dur}")
    run = replay(db, log, truth)
    end = FAULT_AT + dur
    assert all(s["Valid"] and not s["Stale"] for t, s in run.tips(FAULT_AT - 1.0, FAULT_AT)), \
        "outputs not valid and fresh before the fault"
    window = run.tips(FAULT_AT, end + 0.01)
    if dur > STALE_S + 0.02:
        # The bucket sensor is flagged: Stale on the outputs, its bit in
        # StaleSensors, once its newest sample is overdue: older than
        # OVERDUE_PERIODS of its period (the trace's 200 Hz), long before
        # stale_after_s.
        stale = [t for t, s in window if s["Stale"]]
        assert stale, "dropout never flagged stale"
        assert 0 <= stale[0] - FAULT_AT <= (OVERDUE_PERIODS + 1) / RATE_HZ, stale[0] - FAULT_AT
        bits = [s["StaleSensors"] for t, s in run.status(FAULT_AT + STALE_S + 0.06, end)]
        assert bits and all(b & 4 for b in bits), f"StaleSensors lacks the bucket bit: {bits}"
    if dur > STALE_S + INVALID_S + 0.02:
        # Stale for invalid_after_s: outputs invalid, values zeroed, not guessed.
        inval = [(t, s) for t, s in window if not s["Valid"]]
        assert inval, "a long dropout never made the outputs invalid"
        assert inval[0][0] - FAULT_AT >= STALE_S + INVALID_S - 0.02
        assert all(s["TipX"] == 0 and s["TipY"] == 0 for t, s in inval)
        late = [s["Valid"] for t, s in window if FAULT_AT + STALE_S + INVALID_S + 0.02 < t < end]
        assert late and not any(late), "valid output during a long dropout"
        # ... and recovery re-seeds from exact assembly.
        assert any(s["Reseeded"] for t, s in run.status(end, end + 0.5)), "no re-seed after the dropout"
    else:
        # Shorter than stale + invalid: bucketd rides through on the held sample.
        assert all(s["Valid"] for t, s in window), "a short dropout made outputs invalid"
    assert_recovers(run, end, baseline)


# ------------------------------------------------------------ bad samples

def test_stuck_sensor(db, workdir, baseline):
    # A stuck sensor repeats a plausible value: nothing in one frame tells it
    # from a boom at rest, so the outputs stay valid (documented limitation,
    # docs/reliability.md). When it moves again the jump is rejected as too
    # fast until the held sample goes stale, then bucketd re-seeds.
    log, truth = tracegen(workdir, "stuck", "--stuck", f"boom:{FAULT_AT}:3")
    run = replay(db, log, truth)
    end = FAULT_AT + 3
    assert all(s["Valid"] for t, s in run.tips(FAULT_AT + 0.1, end - 0.1)), \
        "stuck sensor flagged: update docs/reliability.md"
    assert_recovers(run, end, baseline)


def test_glitch_rejected(db, workdir, baseline):
    # One frame 5 cm off: faster than max_speed_mps, rejected and counted;
    # the outputs do not see it.
    log, truth = tracegen(workdir, "glitch", "--glitch", f"boom:{FAULT_AT}:0:0.05")
    run = replay(db, log, truth)
    assert run.counter("TooFast") >= 1, "glitch not counted as too fast"
    e = run.tip_errors(FAULT_AT - 0.1, FAULT_AT + 0.5)
    e_base = baseline.tip_errors(FAULT_AT - 0.1, FAULT_AT + 0.5)
    assert e.max() <= e_base.max() + 0.01, f"glitch reached the outputs: {e.max():.4f} m"
    assert all(s["Valid"] for t, s in run.tips(FAULT_AT - 0.1, FAULT_AT + 0.5))


@pytest.mark.parametrize("kind,spec,counter", [
    ("out-of-range", "bucket:{t}:0.5:0.05", "OutOfRange"),
    ("bad-dlc", "stick:{t}:0.5:5", "BadDlc"),
    ("sensor-fault", "boom:{t}:0.5:17", "SensorFault"),
])
def test_rejected_frames(db, workdir, baseline, kind, spec, counter):
    # 0.5 s of frames that are refused: each counted in its class, the
    # sensor goes stale, the outputs invalid, then it recovers by itself.
    log, truth = tracegen(workdir, kind, f"--{kind}", spec.format(t=FAULT_AT))
    run = replay(db, log, truth)
    before = run.counter(counter, 0, FAULT_AT)
    after = run.counter(counter, FAULT_AT + 0.6, FAULT_AT + 1.0)
    # 0.5 s at 200 Hz is ~100 frames (counters are mod 256 on the bus)
    assert (after - before) % 256 >= 90, f"{counter} went {before} -> {after}"
    window = run.tips(FAULT_AT, FAULT_AT + 0.5)
    assert any(s["Stale"] for t, s in window), "refused frames did not make the sensor stale"
    assert any(not s["Valid"] for t, s in window), "0.5 s of refused frames left outputs valid"
    assert_recovers(run, FAULT_AT + 0.5, baseline)


# ----------------------------------------------------------- bus traffic

def _bits(n_bytes, extended):
    # frame length on the wire without stuffing, plus ~15 % stuff bits
    return int(((67 if extended else 47) + 8 * n_bytes) * 1.15)


def _inject(src, dst, make, per_tick):
    """Copy a candump log, adding per_tick frames (ident, data, extended)
    from make() every 5 ms; returns their rate."""
    frames = candump.read(src)
    t_first, t_last = frames[0].t, frames[-1].t
    merged = [(fr.t, fr.ident, fr.data, fr.extended) for fr in frames]
    n = int((t_last - t_first) * RATE_HZ)
    for k in range(n):
        for j in range(per_tick):
            t = t_first + k / RATE_HZ + (j + 0.5) / (RATE_HZ * per_tick)
            merged.append((t, *make()))
    merged.sort(key=lambda x: x[0])
    candump.write(dst, merged, "vcan0")
    return n * per_tick / (t_last - t_first)


def _positions(run):
    return {name: run.frames[name] for name in ("BucketAngles", "BucketTip") if name in run.frames}


def test_foreign_ids_at_90_percent_load(db, workdir, baseline):
    # Other nodes' traffic at 90 % of a 500 kbit/s bus, including bucketd's
    # own PGNs from other source addresses (spoof-like): all counted as
    # unknown (TrackerCounters.UnknownId), none changes a single position
    # output.
    rng = random.Random(5)
    ours = {m.frame_id for m in db.messages}

    def foreign():
        if rng.random() < 0.3:
            fid = 0x18FF1000 | rng.randrange(0x100, 0x500)  # our PGN range, other SAs
            while fid in ours:
                fid = 0x18FF1000 | rng.randrange(0x100, 0x500)
            return fid, bytes(rng.randrange(256) for _ in range(8)), True
        if rng.random() < 0.5:
            return rng.randrange(0x800), bytes(rng.randrange(256) for _ in range(rng.randrange(9))), False
        fid = rng.randrange(1 << 29)
        while fid in ours:
            fid = rng.randrange(1 << 29)
        return fid, bytes(rng.randrange(256) for _ in range(8)), True

    base_log = workdir / "base.log"
    # our own frames use ~3 x 200 x 150 bits/s; fill the rest to 90 %
    budget = 0.9 * 500000 - 3 * RATE_HZ * _bits(8, True)
    per_tick = int(budget / RATE_HZ / _bits(8, True))
    log = workdir / "foreign90.log"
    rate = _inject(base_log, log, foreign, per_tick)
    run = replay(db, log, workdir / "base.truth.csv", "--stats")
    assert rate * _bits(8, True) + 3 * RATE_HZ * _bits(8, True) >= 0.85 * 500000
    assert _positions(run) == _positions(baseline), "foreign traffic changed the outputs"
    assert any(s["UnknownId"] for t, s in run.status(name="TrackerCounters"))


def test_error_frames_counted(db, workdir, baseline):
    # Error frames (bus-off warnings, protocol violations) at 100 per second:
    # counted, never taken for data.
    classes = [(0x20000004, bytes.fromhex("0000080000000000")), (0x20000002, bytes(8)),
               (0x20000040, bytes(8)), (0x20000080, bytes(8))]
    rng = random.Random(3)
    log = workdir / "errors.log"
    out = []
    for i, fr in enumerate(candump.read(workdir / "base.log")):
        out.append(fr.line())
        if i % 6 == 0:
            ident, data = rng.choice(classes)
            out.append(fr._replace(iface="vcan0", ident=ident, data=data, extended=True).line())
    log.write_text("\n".join(out) + "\n")
    run = replay(db, log, workdir / "base.truth.csv")
    assert _positions(run) == _positions(baseline), "error frames changed the outputs"
    assert any(s["ErrorFrames"] for t, s in run.status(name="TrackerCounters"))


# ------------------------------------------------------ configuration

def test_configuration_that_cannot_assemble(tmp_path, workdir):
    # The bucket cylinder's stroke moved to 1.0..3.6 m: at the pin pose it
    # is 4.41 m, so the linkage cannot be assembled with these cylinders.
    # bucketd refuses to start, names the reason, and writes no output.
    bad = tmp_path / "bad.ini"
    text = CONFIG.read_text()
    assert "bucket_retracted = 3.200" in text
    bad.write_text(text.replace("bucket_retracted = 3.200", "bucket_retracted = 1.000"))
    r = subprocess.run([str(BUCKETD), "--check-config", "-c", str(bad)], capture_output=True, text=True)
    assert r.returncode == 1
    assert "cannot assemble" in r.stdout + r.stderr, r.stdout + r.stderr
    log, _ = tracegen(workdir, "base")
    r = subprocess.run([str(BUCKETD), "--replay", str(log), "-c", str(bad)], capture_output=True, text=True)
    assert r.returncode == 1
    assert r.stdout == ""
    assert "cannot assemble" in r.stderr, r.stderr


# ------------------------------------------- the replay process itself

def test_sigterm_mid_replay(workdir):
    # SIGTERM while replaying from a pipe: bucketd stops at once. What it
    # wrote is whole frames up to the last line, which may be cut short
    # (replay has no SIGTERM handler: docs/reliability.md).
    log, _ = tracegen(workdir, "base")
    p = subprocess.Popen([str(BUCKETD), "--replay", "-", "-c", str(CONFIG), "-q"], cwd=ROOT,
                         stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    got = []

    def read():
        while True:
            b = p.stdout.read1(65536)
            if not b:
                return
            got.append(b)

    reader = threading.Thread(target=read, daemon=True)
    reader.start()
    data = log.read_bytes()
    p.stdin.write(data[:len(data) // 2])  # half the log; stdin stays open
    p.stdin.flush()
    for _ in range(600):  # mid-run: once the first output has arrived
        if got:
            break
        time.sleep(0.1)
    p.send_signal(signal.SIGTERM)
    p.wait(timeout=30)
    reader.join(timeout=30)
    err = p.stderr.read()
    out = b"".join(got)
    assert p.returncode in (0, -signal.SIGTERM), (p.returncode, err)
    lines = out.decode().split("\n")
    whole = lines[:-1]
    assert whole, "nothing written before SIGTERM"
    for l in whole:
        assert l.startswith("(") and "#" in l, l


def test_full_disk(workdir):
    log, _ = tracegen(workdir, "base")
    with open("/dev/full", "wb") as full:
        r = subprocess.run([str(BUCKETD), "--replay", str(log), "-c", str(CONFIG), "-q"],
                           stdout=full, stderr=subprocess.PIPE, text=True)
    assert r.returncode == 1
    assert "No space left on device" in r.stderr


def test_closed_stdout(workdir):
    log, _ = tracegen(workdir, "base")
    r = subprocess.run([str(BUCKETD), "--replay", str(log), "-c", str(CONFIG), "-q"],
                       stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                       preexec_fn=lambda: os.close(1))
    assert r.returncode == 1
    assert "Bad file descriptor" in r.stderr


def test_reader_goes_away(workdir):
    # `bucketd --replay x | head`: EPIPE, a clear message, exit 1, no SIGPIPE death.
    log, _ = tracegen(workdir, "base")
    p = subprocess.Popen([str(BUCKETD), "--replay", str(log), "-c", str(CONFIG), "-q"],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    p.stdout.read(100)
    p.stdout.close()
    err = p.stderr.read().decode()
    p.wait(timeout=60)
    assert p.returncode == 1, (p.returncode, err)
    assert "Broken pipe" in err


# ------------------------------------------- the live process, no bus needed

def test_signal_while_reading_the_configuration(tmp_path):
    # A SIGTERM that arrives while the configuration is still being read
    # (here: a FIFO nobody has written yet) must wait for the loop, which
    # then stops cleanly; unblocked it would kill the daemon by signal.
    fifo = tmp_path / "config.fifo"
    os.mkfifo(fifo)
    p = subprocess.Popen([str(BUCKETD), "-i", "nosuchcan0", "-c", str(fifo)], cwd=ROOT,
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    try:
        fd = None
        for _ in range(300):  # a non-blocking writer opens once the reader waits
            try:
                fd = os.open(fifo, os.O_WRONLY | os.O_NONBLOCK)
                break
            except OSError:
                time.sleep(0.05)
        assert fd is not None, "bucketd never opened its configuration"
        # The reader now waits in read(): still reading the configuration.
        p.send_signal(signal.SIGTERM)
        os.write(fd, CONFIG.read_bytes())
        os.close(fd)
        _out, err = p.communicate(timeout=30)
    finally:
        if p.poll() is None:
            p.kill()
            p.wait()
    assert p.returncode == 0, (p.returncode, err.decode())
    assert b"SIGTERM: stopping" in err, err.decode()

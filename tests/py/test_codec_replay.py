# SPDX-License-Identifier: MIT
"""Cross-check through the daemon: inputs encoded by cantools from the DBC,
replayed through build/bucketd --replay, outputs decoded by cantools.

The outputs must decode, carry the tick index in their rolling counters,
agree with each other (the tip from BucketAngles and the pin distances
equals BucketTip), flag a sensor dropout as stale and then invalid with
zeroed values, recover by themselves, and give the 3-D tip while swing
data are fresh. bucketd-decode must read the same values as cantools.
"""
import math
import subprocess
from pathlib import Path

import cantools
import pytest

from bucketsim import candump, j1939
from bucketsim.geometry import load_machine
from test_codec import parse_described

ROOT = Path(__file__).resolve().parents[2]
DBC = ROOT / "dbc" / "bucketd.dbc"
BUCKETD = ROOT / "build" / "bucketd"
DECODE = ROOT / "build" / "bucketd-decode"

# The reference machine (etc/reference-machine.ini, given with -c).
MACHINE = load_machine(ROOT / "etc" / "reference-machine.ini")
PINS = MACHINE.pins
RETRACTED = dict(zip(("BoomCylinder", "StickCylinder", "BucketCylinder"), MACHINE.retracted))
BOOM_FOOT_HEIGHT, BOOM_FOOT_AHEAD = MACHINE.boom_foot_height, MACHINE.boom_foot_ahead_of_swing
RATE_HZ = int(MACHINE.rate_hz)
T0 = 1700000000.0
DROP = (1.0, 1.6)      # the bucket sensor is silent from .. to (s after T0)
SWING_UNTIL = 0.8      # swing samples stop here


def dist(a, b):
    return math.dist(PINS[a], PINS[b])


def pin_strokes():
    return {"BoomCylinder": dist("c", "e") - RETRACTED["BoomCylinder"],
            "StickCylinder": dist("d", "j") - RETRACTED["StickCylinder"],
            "BucketCylinder": dist("h", "l") - RETRACTED["BucketCylinder"]}


@pytest.fixture(scope="module")
def db():
    return cantools.database.load_file(str(DBC))


@pytest.fixture(scope="module")
def replay(db, tmp_path_factory):
    """Run one scripted input through bucketd --replay; returns the decoded
    outputs as (t_us, name, signals) and the raw output lines."""
    d = tmp_path_factory.mktemp("replay")
    base = pin_strokes()
    lines = []
    n = int(2.0 * RATE_HZ)
    for i in range(n):
        ts = i / RATE_HZ + 0.001
        for j, name in enumerate(("BoomCylinder", "StickCylinder", "BucketCylinder")):
            if name == "BucketCylinder" and DROP[0] <= ts < DROP[1]:
                continue
            # a slow motion, well inside the strokes and away from toggles
            stroke = base[name] + 0.05 * math.sin(2 * math.pi * 0.5 * ts + j)
            m = db.get_message_by_name(name)
            data = m.encode({"Stroke": stroke, "SensorStatus": 0})
            lines.append(candump.format_line(T0 + ts + j * 1e-4, "can0", m.frame_id, data, True))
        if ts < SWING_UNTIL:
            m = db.get_message_by_name("Swing")
            data = m.encode({"SwingAngle": 0.3 + 0.1 * ts, "SensorStatus": 0})
            lines.append(candump.format_line(T0 + ts + 4e-4, "can0", m.frame_id, data, True))
    inp = d / "in.log"
    inp.write_text("\n".join(lines) + "\n")
    r = subprocess.run([str(BUCKETD), "--replay", str(inp), "-c", str(ROOT / "etc" / "reference-machine.ini")],
                       capture_output=True, text=True,
                       cwd=ROOT)
    assert r.returncode == 0, r.stderr
    outputs = []
    for line in r.stdout.splitlines():
        fr = candump.parse_line(line)
        assert fr and fr.extended and fr.comment is None and fr.line() == line, \
            f"not a candump -l line: {line!r}"
        if j1939.is_service(fr.ident, fr.extended):
            continue  # the address claim, DM1: test_j1939_replay.py
        msg = db.get_message_by_frame_id(fr.ident)
        outputs.append((fr.t_us, msg.name, db.decode_message(fr.ident, fr.data, decode_choices=False)))
    assert outputs
    return outputs, r.stdout


def test_outputs_decode_and_counters_follow_tick_index(replay):
    outputs, _ = replay
    names = {n for _, n, _ in outputs}
    assert {"BucketAngles", "BucketRates", "BucketTip", "TrackerStatus", "BucketTip3D"} <= names
    for t_us, name, s in outputs:
        k = t_us * RATE_HZ // 1000000
        assert k * 1000000 // RATE_HZ == t_us, "output not stamped on the tick grid"
        assert s["Counter"] == k % 16, (t_us, name)
        for v in s.values():
            assert math.isfinite(v)


def test_tip_agrees_with_angles(replay):
    """BucketAngles and BucketTip of one tick describe one pose."""
    outputs, _ = replay
    angles = {t: s for t, n, s in outputs if n == "BucketAngles"}
    tips = {t: s for t, n, s in outputs if n == "BucketTip"}
    checked = 0
    for t, a in angles.items():
        tip = tips[t]
        if not a["Valid"]:
            continue
        x = (dist("a", "i") * math.cos(a["BoomAngle"]) + dist("i", "k") * math.cos(a["StickAngle"])
             + dist("k", "t") * math.cos(a["BucketAngle"]))
        y = (dist("a", "i") * math.sin(a["BoomAngle"]) + dist("i", "k") * math.sin(a["StickAngle"])
             + dist("k", "t") * math.sin(a["BucketAngle"]))
        # three angles at 1e-4 rad on arms of up to 9 m, and the tip's own step
        assert abs(x - tip["TipX"]) < 3e-3 and abs(y - tip["TipY"]) < 3e-3, (t, x, y, tip)
        checked += 1
    assert checked > 200


def test_dropout_stale_then_invalid_then_recovers(replay):
    outputs, _ = replay
    phases = {"before": [], "stale": [], "invalid": [], "after": []}
    drop0 = int(round((T0 + DROP[0]) * 1e6))
    drop1 = int(round((T0 + DROP[1]) * 1e6))
    for t, n, s in outputs:
        if n != "BucketAngles":
            continue
        if t < drop0:
            phases["before"].append(s)
        elif drop0 + 60000 <= t <= drop0 + 290000:   # past stale_after, before stale+invalid
            phases["stale"].append(s)
        elif drop0 + 310000 <= t < drop1:
            phases["invalid"].append(s)
        elif t >= drop1 + 10000:
            phases["after"].append(s)
    assert all(phases.values()), {k: len(v) for k, v in phases.items()}
    assert all(s["Valid"] == 1 and s["Stale"] == 0 for s in phases["before"][200:])
    assert all(s["Valid"] == 1 and s["Stale"] == 1 for s in phases["stale"])
    for s in phases["invalid"]:
        assert s["Valid"] == 0 and s["Stale"] == 1
        assert s["BoomAngle"] == 0 and s["StickAngle"] == 0 and s["BucketAngle"] == 0
    assert all(s["Valid"] == 1 and s["Stale"] == 0 for s in phases["after"])
    status = [(t, s) for t, n, s in outputs if n == "TrackerStatus"]
    assert any(s["StaleSensors"] == 4 and s["Valid"] == 0 for t, s in status if drop0 < t < drop1)
    assert any(s["Reseeded"] == 1 for t, s in status if t > drop1)


def test_tip3d_while_swing_fresh(replay):
    outputs, _ = replay
    tips = {t: s for t, n, s in outputs if n == "BucketTip"}
    t3 = [(t, s) for t, n, s in outputs if n == "BucketTip3D"]
    assert t3
    for t, s in t3:
        ts = t / 1e6 - T0
        assert ts <= SWING_UNTIL + 0.05 + 0.006, "3-D tip sent on a stale swing angle"
        tip = tips[t]
        if not s["Valid"]:
            continue
        # the newest swing sample at or before the tick (samples at
        # i / RATE_HZ + 0.001, stamped 0.4 ms later, while ts < SWING_UNTIL)
        i = min(math.floor((ts - 0.001 - 4e-4) * RATE_HZ + 1e-6),
                math.ceil((SWING_UNTIL - 0.001) * RATE_HZ) - 1)
        psi_want = 0.3 + 0.1 * (i / RATE_HZ + 0.001)
        r = BOOM_FOOT_AHEAD + tip["TipX"]
        psi = math.atan2(s["TipY3D"], s["TipX3D"])
        assert abs(math.hypot(s["TipX3D"], s["TipY3D"]) - r) < 2e-3
        assert abs(psi - psi_want) < 3e-4, (ts, psi, psi_want)
        assert abs(s["TipZ3D"] - (BOOM_FOOT_HEIGHT + tip["TipY"])) < 1.5e-3


def test_bucketd_decode_reads_what_cantools_reads(replay, tmp_path):
    outputs, text = replay
    log = tmp_path / "out.log"
    log.write_text(text)
    r = subprocess.run([str(DECODE), str(log)], capture_output=True, text=True)
    assert r.returncode == 0 and r.stderr == ""
    # bucketd-decode passes the J1939 service frames through raw
    lines = [ln for ln in r.stdout.splitlines()
             if not j1939.is_service(candump.parse_line(ln).ident)]
    assert len(lines) == len(outputs)
    for line, (t, name, want) in zip(lines, outputs):
        fr = candump.parse_line(line)
        assert fr and fr.comment, line
        got_name, got = parse_described(fr.comment)
        assert got_name == name
        assert set(got) == set(want)
        for k, v in want.items():
            assert abs(got[k] - v) < 1e-9 + 1e-6 * abs(v) + 5e-7, (name, k, got[k], v)

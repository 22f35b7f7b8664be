"""The safe default: a configuration that does not say it is calibrated
never sends a Valid position, and without any configuration bucketd does
not start.

A normal trace (tests/traces/normal.log) is replayed through
build/bucketd --replay with the reference machine once as it is
(calibrated = yes) and once with calibrated = no; every output frame is
decoded with cantools from the DBC.
"""
import os
import subprocess
from pathlib import Path

import cantools

from bucketsim import candump, j1939

ROOT = Path(__file__).resolve().parents[2]
BUCKETD = ROOT / os.environ.get("BUILD", "build") / "bucketd"
CONFIG = ROOT / "etc" / "reference-machine.ini"
DBC = ROOT / "dbc" / "bucketd.dbc"
TRACE = ROOT / "tests" / "traces" / "normal.log"
POSITIONS = ("BucketAngles", "BucketRates", "BucketTip", "BucketTip3D", "TrackerStatus")


def uncalibrated_config(tmp_path):
    text = CONFIG.read_text()
    assert "\ncalibrated = yes\n" in text
    path = tmp_path / "uncalibrated.ini"
    path.write_text(text.replace("\ncalibrated = yes\n", "\ncalibrated = no\n"))
    return path


def replay(config):
    r = subprocess.run([str(BUCKETD), "--replay", str(TRACE), "-c", str(config)],
                       capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 0, r.stderr
    db = cantools.database.load_file(str(DBC))
    out = []
    for line in r.stdout.splitlines():
        fr = candump.parse_line(line)
        assert fr and fr.line() == line, line
        if j1939.is_service(fr.ident, fr.extended):
            continue  # the address claim, DM1: test_j1939_replay.py
        msg = db.get_message_by_frame_id(fr.ident)
        out.append((msg.name, db.decode_message(fr.ident, fr.data, decode_choices=False)))
    return out, r.stderr


# BucketTip.TipSigma's largest raw value (255 x 0.5 mm): "unknown"
TIP_SIGMA_UNKNOWN = 255 * 0.0005


def test_uncalibrated_replay_never_valid(tmp_path):
    cal, cal_err = replay(CONFIG)
    unc, unc_err = replay(uncalibrated_config(tmp_path))
    # The calibrated run of the same trace does send Valid positions, so
    # the check below can fail.
    assert any(s["Valid"] for name, s in cal if name in POSITIONS)
    assert [n for n, _ in cal] == [n for n, _ in unc]
    for name, s in unc:
        if name in POSITIONS:
            assert s["Valid"] == 0, (name, s)
        if name in ("BucketAngles", "BucketRates", "BucketTip"):
            assert all(v == 0 for k, v in s.items() if k not in ("Valid", "Stale", "Counter",
                                                                  "Distorted", "Saturated",
                                                                  "TipSigma")), s
        if name == "BucketTip":
            # an invalid tip's uncertainty is unknown: TipSigma's top value
            assert s["TipSigma"] == TIP_SIGMA_UNKNOWN, s
    counters = [s for n, s in unc if n == "TrackerCounters"]
    assert counters and all(s["Uncalibrated"] == 1 for s in counters)
    assert all(s["Uncalibrated"] == 0 for n, s in cal if n == "TrackerCounters")
    # Said once, at the start, on stderr.
    assert unc_err.count("calibrated is not 'yes'") == 1
    assert "calibrated" not in cal_err


def test_check_config_uncalibrated_succeeds_with_warning(tmp_path):
    r = subprocess.run([str(BUCKETD), "--check-config", "-c", str(uncalibrated_config(tmp_path))],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert "valid" in r.stdout and "NOT calibrated" in r.stdout
    assert "Valid=0" in r.stderr
    r = subprocess.run([str(BUCKETD), "--check-config", "-c", str(CONFIG)],
                       capture_output=True, text=True)
    assert r.returncode == 0 and "Valid=0" not in r.stdout + r.stderr


def test_no_configuration_refuses_to_start():
    if os.path.exists("/etc/bucketd/bucketd.conf"):
        # Installed here: without -c that file is what bucketd reads.
        r = subprocess.run([str(BUCKETD), "--check-config"], capture_output=True, text=True)
        assert "configuration: /etc/bucketd/bucketd.conf" in r.stdout or \
            "/etc/bucketd/bucketd.conf" in r.stdout + r.stderr
        return
    for args in (["--replay", str(TRACE)], ["--check-config"], ["-i", "vcan0"]):
        r = subprocess.run([str(BUCKETD), *args], capture_output=True, text=True, timeout=30)
        assert r.returncode == 1, (args, r.returncode, r.stderr)
        assert "no configuration" in r.stdout + r.stderr
        assert "/etc/bucketd/bucketd.conf" in r.stdout + r.stderr and "-c" in r.stderr + r.stdout
        assert r.stdout.count("#") == 0  # no frames written

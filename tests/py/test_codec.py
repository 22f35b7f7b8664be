# SPDX-License-Identifier: MIT
"""The C codec against the DBC, both ways.

- tools/gen-codec.sh --check: the checked-in C is a fresh generation of
  dbc/bucketd.dbc (and a DBC edit without regeneration is caught).
- cantools -> C: frames encoded by cantools from the DBC, written as a
  candump -l log, decoded by build/bucketd-decode: same values.
- C -> cantools: frames encoded by src/frames.c (through a small program
  built here against build/libbucketd.a), decoded by cantools: same values,
  with out-of-range values clamped to the signal's range.
"""
import math
import os
import random
import re
import shutil
import subprocess
import sys
from pathlib import Path

import cantools
import pytest

from bucketsim import candump

ROOT = Path(__file__).resolve().parents[2]
DBC = ROOT / "dbc" / "bucketd.dbc"
DECODE = ROOT / "build" / "bucketd-decode"
LIB = ROOT / "build" / "libbucketd.a"

INPUTS = ["BoomCylinder", "StickCylinder", "BucketCylinder", "Swing"]
OUTPUTS = ["BucketAngles", "BucketTip", "TrackerStatus", "BucketTip3D", "TrackerCounters", "BucketRates",
           "BusHealth"]
# The outputs whose clamped value sets Saturated and clears Valid.
CLAMP_INVALIDATES = ("BucketAngles", "BucketTip", "BucketTip3D", "BucketRates")


@pytest.fixture(scope="module")
def db():
    return cantools.database.load_file(str(DBC))


def raw_limits(sig):
    """Physical limits of the raw integer behind a signal."""
    if sig.is_signed:
        lo, hi = -(1 << (sig.length - 1)), (1 << (sig.length - 1)) - 1
    else:
        lo, hi = 0, (1 << sig.length) - 1
    return lo * sig.scale + sig.offset, hi * sig.scale + sig.offset


def probe_values(sig, rng):
    """min, max, zero, mid and a random value inside the DBC range."""
    lo, hi = sig.minimum, sig.maximum
    vals = [lo, hi, 0.0 if lo <= 0.0 <= hi else lo, (lo + hi) / 2, rng.uniform(lo, hi)]
    if sig.scale == 1 and sig.offset == 0:
        vals = [int(round(v)) for v in vals]
    return vals


# ------------------------------------------------------------------ DBC

def test_gen_codec_check_passes():
    r = subprocess.run([str(ROOT / "tools" / "gen-codec.sh"), "--check"], cwd=ROOT,
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr


def test_gen_codec_check_catches_a_dbc_edit(tmp_path):
    """The check must be able to fail: in a copy, edit the DBC only."""
    for rel in ["tools/gen-codec.sh", "dbc/bucketd.dbc", "src/bucketd_dbc.c", "src/bucketd_dbc.h"]:
        (tmp_path / rel).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(ROOT / rel, tmp_path / rel)
    dbc = tmp_path / "dbc" / "bucketd.dbc"
    text = dbc.read_text()
    assert "SG_ TipX : 0|24@1- (0.0001,0)" in text
    dbc.write_text(text.replace("SG_ TipX : 0|24@1- (0.0001,0)", "SG_ TipX : 0|24@1- (0.001,0)"))
    env = dict(os.environ, PYTHON=sys.executable)
    r = subprocess.run([str(tmp_path / "tools" / "gen-codec.sh"), "--check"], cwd=tmp_path,
                       capture_output=True, text=True, env=env)
    assert r.returncode == 1, r.stdout + r.stderr
    assert "differs" in r.stderr


def test_dbc_names_ids_and_comments(db):
    want = {
        "BoomCylinder": ({"Stroke", "SensorStatus"}, 0x18FF1081),
        "StickCylinder": ({"Stroke", "SensorStatus"}, 0x18FF1182),
        "BucketCylinder": ({"Stroke", "SensorStatus"}, 0x18FF1283),
        "Swing": ({"SwingAngle", "SensorStatus"}, 0x18FF1384),
        "BucketAngles": ({"BoomAngle", "StickAngle", "BucketAngle", "Valid", "Distorted", "Counter"}, 0x18FF20B0),
        "BucketTip": ({"TipX", "TipY", "Valid", "Distorted", "Counter"}, 0x18FF21B0),
        "TrackerStatus": ({"Sigma", "Singular", "Distorted", "Residual", "Deformation",
                           "StaleSensors", "Valid", "Rejected", "Counter"}, 0x18FF22B0),
        "BucketTip3D": ({"TipX3D", "TipY3D", "TipZ3D", "Valid", "Counter"}, 0x18FF23B0),
        "TrackerCounters": ({"BadDlc", "OutOfRange", "TooFast", "SensorFault", "UnknownId",
                             "ErrorFrames", "Reseeds", "Uncalibrated", "CanFd", "Counter"}, 0x18FF24B0),
        "BucketRates": ({"BoomRate", "StickRate", "BucketRate", "Valid", "Distorted", "Saturated", "Stale",
                         "SampleAge", "Counter"}, 0x18FF25B0),
        "BusHealth": ({"TxDropped", "LateUnsent", "RxDropped", "BusTrouble", "RequestsDropped",
                       "ClockSteps", "Counter"},
                      0x18FF26B0),
    }
    assert {m.name for m in db.messages} == set(want)
    for m in db.messages:
        sigs, fid = want[m.name]
        assert sigs <= {s.name for s in m.signals}, m.name
        assert m.frame_id == fid and m.is_extended_frame and m.length == 8, m.name
        # J1939 proprietary-B (DP 0, PF 0xFF), priority 6
        assert m.frame_id >> 26 == 6 and (m.frame_id >> 16) & 0x3FF == 0xFF, m.name
        assert m.comment, f"{m.name} has no comment"
        for s in m.signals:
            assert s.comment, f"{m.name}.{s.name} has no comment"
            assert s.byte_order == "little_endian"
        if m.name in OUTPUTS:
            c = m.get_signal_by_name("Counter")
            assert c.length == 4 and c.start == 60, m.name
    # resolutions the brief asks for
    assert db.get_message_by_name("BoomCylinder").get_signal_by_name("Stroke").scale <= 1e-4
    for s in ("BoomAngle", "StickAngle", "BucketAngle"):
        assert db.get_message_by_name("BucketAngles").get_signal_by_name(s).scale <= 1e-4
    for s in ("TipX", "TipY"):
        assert db.get_message_by_name("BucketTip").get_signal_by_name(s).scale <= 1e-3
    # rates to a tenth of issue 16's 0.01 rad/s RMS goal
    for s in ("BoomRate", "StickRate", "BucketRate"):
        assert db.get_message_by_name("BucketRates").get_signal_by_name(s).scale <= 1e-3
    # Any input signal must accept 0 as a valid value.
    for name in INPUTS:
        for s in db.get_message_by_name(name).signals:
            assert s.minimum <= 0 <= s.maximum, f"{name}.{s.name}"


def test_dbc_is_j1939_and_decodes_by_pgn(db):
    """The J1939 attributes (ProtocolType "J1939", VFrameFormat J1939PG):
    cantools sees every message as a J1939 parameter group, and with a
    frame_id_mask of the PGN bits it decodes bucketd's outputs from any
    source address it claimed and with any [bus] priority."""
    assert db.dbc.attributes["ProtocolType"].value == "J1939"
    for m in db.messages:
        assert m.protocol == "j1939", m.name
        assert m.dbc.attributes["VFrameFormat"].value == 3, m.name  # J1939PG
    by_pgn = cantools.database.load_file(str(DBC), frame_id_mask=0x03FFFF00)
    angles = db.get_message_by_name("BucketAngles")
    data = angles.encode({"BoomAngle": 0.5, "StickAngle": -0.25, "BucketAngle": 1.0, "Valid": 1,
                          "Distorted": 0, "Saturated": 0, "Stale": 0, "Counter": 3})
    for prio, sa in ((6, 0xB0), (3, 0x80), (7, 0xF7)):
        fid = (angles.frame_id & 0x03FFFF00) | prio << 26 | sa
        m = by_pgn.get_message_by_frame_id(fid)
        assert m.name == "BucketAngles"
        got = m.decode(data)
        assert got["BoomAngle"] == pytest.approx(0.5) and got["Counter"] == 3
    # another PGN is not bucketd's
    with pytest.raises(KeyError):
        by_pgn.get_message_by_frame_id(0x18FECAB0)  # DM1


# ------------------------------------------------------------------ cantools -> C

def parse_described(text):
    """'Msg(A: 1.5 m, B: 0)' -> ('Msg', {'A': 1.5, 'B': 0.0})."""
    m = re.fullmatch(r"(\w+)\((.*)\)", text)
    assert m, text
    vals = {}
    for field in m.group(2).split(", "):
        name, value = field.split(": ", 1)
        vals[name] = float(value.split(" ")[0])
    return m.group(1), vals


def run_decode(log_path):
    r = subprocess.run([str(DECODE), str(log_path)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    return r.stdout.splitlines(), r.stderr


def decimals(sig):
    return max(0, -int(math.floor(math.log10(sig.scale)))) if sig.scale < 1 else 0


def test_cantools_encoded_frames_decode_in_c(db, tmp_path):
    rng = random.Random(7)
    lines, sent = [], []
    t = 1700000000.0
    for m in db.messages:
        for i in range(5):
            values = {s.name: probe_values(s, rng)[i] for s in m.signals}
            data = m.encode(values)
            t += 0.005
            lines.append(candump.format_line(t, "can0", m.frame_id, data, True))
            sent.append((m, db.decode_message(m.frame_id, data, decode_choices=False)))
    log = tmp_path / "in.log"
    log.write_text("\n".join(lines) + "\n")
    out, err = run_decode(log)
    assert err == ""
    assert len(out) == len(sent)
    for line, (m, want) in zip(out, sent):
        fr = candump.parse_line(line)
        assert fr and fr.line() == line and fr.comment, line
        name, got = parse_described(fr.comment)
        assert name == m.name
        assert set(got) == {s.name for s in m.signals}
        for s in m.signals:
            # the C tool prints each value to its resolution
            assert abs(got[s.name] - want[s.name]) <= 0.5 * 10 ** -decimals(s) + 1e-12, \
                f"{m.name}.{s.name}: C {got[s.name]} cantools {want[s.name]}"


def test_c_tool_shows_strangers_raw_and_flags_bad_dlc(tmp_path):
    log = tmp_path / "odd.log"
    log.write_text("(1700000000.000000) can0 123#0011\n"
                   "(1700000000.000001) can0 18FF1081#00\n"
                   "not a line\n"
                   "(1700000000.000002) can0 18FF20B0#0000000000000140\n")
    out, err = run_decode(log)
    assert out[0] == "(1700000000.000000) can0 123#0011"
    assert out[1].endswith(":: ! BoomCylinder: DLC 1, expected 8")
    assert "BucketAngles(" in out[2] and "Valid: 1" in out[2] and "Counter: 4)" in out[2]
    assert ":3:" in err and "1 bad line" in err


def test_c_tool_names_j1939_frames(tmp_path):
    log = tmp_path / "j1939.log"
    log.write_text("(1700000000.000000) can0 18EEFFB0#0000000000FF00B0\n"
                   "(1700000000.000001) can0 18EEFFFE#0000000000FF00B0\n"
                   "(1700000000.000002) can0 18EAB010#DAFE00\n"
                   "(1700000000.000003) can0 18FECAB0#04FF01F0E901FFFF\n"
                   "(1700000000.000004) can0 1CECFFB0#200F0003FFDAFE00\n"
                   "(1700000000.000005) can0 1CEBFFB0#0102627563606574\n"
                   "(1700000000.000006) can0 18EEFF80#00\n")
    out, _ = run_decode(log)
    assert out[0].endswith(":: J1939 AddressClaimed(NAME 0xB000FF0000000000, SA 0xB0)")
    assert out[1].endswith(":: J1939 CannotClaim(NAME 0xB000FF0000000000)")
    assert out[2].endswith(":: J1939 Request(PGN 65242, from 0x10 to 0xB0)")
    assert out[3].endswith(":: J1939 DM1(lamps 0x04, SPN 520193, FMI 9, OC 1)")
    assert out[4].endswith(":: J1939 TP.CM(BAM, 15 bytes, 3 packets, PGN 65242)")
    assert out[5].endswith(":: J1939 TP.DT(1)")
    assert out[6] == "(1700000000.000006) can0 18EEFF80#00"  # a claim is 8 bytes: raw


# ------------------------------------------------------------------ C -> cantools

# A little program that encodes with src/frames.c: one request per input
# line, "MSG v1 v2 ...", one candump -l line out, prefixed with the
# encoder's return code.
HELPER_C = r"""
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "bucketd/candump.h"
#include "bucketd/frames.h"

int main(void)
{
	char name[64];
	double v[12];
	int lineno = 0;

	while (scanf("%63s", name) == 1) {
		struct bkd_stamped_frame sf = { 1700000000000000ull + 5000ull * (unsigned)lineno++ };
		struct bkd_frame *f = &sf.f;
		char out[BKD_CANDUMP_LINE_MAX];
		int n = 0, rc = -9;

		while (n < 12 && scanf("%lf", &v[n]) == 1)
			n++;
		clearerr(stdin);
#define B(i) { .valid = v[i] != 0, .distorted = v[i + 1] != 0, .saturated = v[i + 2] != 0, \
	       .stale = v[i + 3] != 0, .counter = (unsigned char)v[i + 4] }
		if (!strcmp(name, "BoomCylinder") || !strcmp(name, "StickCylinder") ||
		    !strcmp(name, "BucketCylinder")) {
			struct bkd_cylinder_msg m = { v[0], (unsigned char)v[1] };
			enum bkd_msg id = name[1] == 'o' ? BKD_MSG_BOOM_CYLINDER :
				name[1] == 't' ? BKD_MSG_STICK_CYLINDER : BKD_MSG_BUCKET_CYLINDER;
			rc = frames_encode_cylinder(id, &m, f);
		} else if (!strcmp(name, "Swing")) {
			struct bkd_swing_msg m = { v[0], (unsigned char)v[1] };
			rc = frames_encode_swing(&m, f);
		} else if (!strcmp(name, "BucketAngles")) {
			struct bkd_angles_msg m = { v[0], v[1], v[2], B(3) };
			rc = frames_encode_angles(&m, 0xB0, f);
		} else if (!strcmp(name, "BucketRates")) {
			/* SampleAge in ms on the bus, in s in C */
			struct bkd_rates_msg m = { v[0], v[1], v[2], B(3), v[8] * 1e-3 };
			rc = frames_encode_rates(&m, 0xB0, f);
		} else if (!strcmp(name, "BucketTip")) {
			struct bkd_tip_msg m = { v[0], v[1], B(2) };
			rc = frames_encode_tip(&m, 0xB0, f);
		} else if (!strcmp(name, "BucketTip3D")) {
			struct bkd_tip3d_msg m = { v[0], v[1], v[2], B(3), v[8] != 0 };
			rc = frames_encode_tip3d(&m, 0xB0, f);
		} else if (!strcmp(name, "TrackerStatus")) {
			struct bkd_status_msg m = { v[0], v[1], v[2], v[3] != 0, v[4] != 0, v[5] != 0,
				v[6] != 0, v[7] != 0, (unsigned char)v[8], (unsigned char)v[9],
				(unsigned char)v[10] };
			rc = frames_encode_status(&m, 0xB0, f);
		} else if (!strcmp(name, "TrackerCounters")) {
			struct bkd_counters_msg m = { { (unsigned char)v[0], (unsigned char)v[1],
				(unsigned char)v[2], (unsigned char)v[3], (unsigned char)v[4] },
				(unsigned char)v[5], (unsigned char)v[6], (unsigned char)v[7], v[8] != 0,
				(unsigned char)v[9] };
			rc = frames_encode_counters(&m, 0xB0, f);
		} else if (!strcmp(name, "BusHealth")) {
			struct bkd_bus_health_msg m = { (unsigned short)v[0], (unsigned short)v[1],
				(unsigned short)v[2], v[3] != 0, (unsigned char)v[4], (unsigned char)v[5],
				(unsigned char)v[6] };
			rc = frames_encode_bus_health(&m, 0xB0, f);
		}
		candump_format_line(&sf, "can0", out, sizeof(out));
		printf("%d %s\n", rc, out);
	}
	return 0;
}
"""

# Argument order of each message in the helper, by DBC signal name.
ORDER = {
    "BoomCylinder": ["Stroke", "SensorStatus"],
    "StickCylinder": ["Stroke", "SensorStatus"],
    "BucketCylinder": ["Stroke", "SensorStatus"],
    "Swing": ["SwingAngle", "SensorStatus"],
    "BucketAngles": ["BoomAngle", "StickAngle", "BucketAngle", "Valid", "Distorted", "Saturated", "Stale", "Counter"],
    "BucketTip": ["TipX", "TipY", "Valid", "Distorted", "Saturated", "Stale", "Counter"],
    "BucketRates": ["BoomRate", "StickRate", "BucketRate", "Valid", "Distorted", "Saturated", "Stale", "Counter",
                    "SampleAge"],
    "BucketTip3D": ["TipX3D", "TipY3D", "TipZ3D", "Valid", "Distorted", "Saturated", "Stale", "Counter",
                    "TiltApplied"],
    "TrackerStatus": ["Sigma", "Residual", "Deformation", "Valid", "Singular", "Distorted", "Unresolved",
                      "Reseeded", "StaleSensors", "Rejected", "Counter"],
    "TrackerCounters": ["BadDlc", "OutOfRange", "TooFast", "SensorFault", "CanFd", "UnknownId",
                        "ErrorFrames", "Reseeds", "Uncalibrated", "Counter"],
    "BusHealth": ["TxDropped", "LateUnsent", "RxDropped", "BusTrouble", "ClockSteps", "Counter",
                  "RequestsDropped"],
}
FLAGS = {"Valid", "Distorted", "Saturated", "Stale", "Singular", "Unresolved", "Reseeded",
         "TiltApplied", "BusTrouble"}
# Values the C layer may clamp (the rest are integers taken as given).
CLAMPED = {"Stroke", "SwingAngle", "BoomAngle", "StickAngle", "BucketAngle", "TipX", "TipY",
           "TipX3D", "TipY3D", "TipZ3D", "Sigma", "Residual", "Deformation",
           "BoomRate", "StickRate", "BucketRate", "SampleAge"}


@pytest.fixture(scope="module")
def helper(tmp_path_factory):
    assert LIB.exists(), "build/libbucketd.a missing: run make first"
    d = tmp_path_factory.mktemp("helper")
    src = d / "encode.c"
    src.write_text(HELPER_C)
    exe = d / "encode"
    subprocess.run([os.environ.get("CC", "cc"), "-std=c11", "-Wall", "-Werror",
                    "-I" + str(ROOT / "include"), "-o", str(exe), str(src), str(LIB), "-lm"],
                   check=True)
    return exe


def test_dbc_and_helper_cover_the_same_signals(db):
    for m in db.messages:
        assert set(ORDER[m.name]) == {s.name for s in m.signals}, m.name


def c_encode(helper, requests):
    text = "".join(f"{name} " + " ".join(repr(float(v)) for v in vals) + "\n" for name, vals in requests)
    r = subprocess.run([str(helper)], input=text, capture_output=True, text=True, check=True)
    out = []
    for line in r.stdout.splitlines():
        rc, rest = line.split(" ", 1)
        fr = candump.parse_line(rest)
        assert fr and fr.line() == rest, rest
        out.append((int(rc), fr.ident, fr.data))
    assert len(out) == len(requests)
    return out


def test_c_encoded_frames_decode_in_cantools(db, helper):
    rng = random.Random(11)
    requests, wants = [], []
    for m in db.messages:
        sigs = {s.name: s for s in m.signals}
        for i in range(9):
            vals, want = [], {}
            for name in ORDER[m.name]:
                s = sigs[name]
                lo, hi = raw_limits(s)
                if i < 5:
                    v = probe_values(s, rng)[i]
                elif name in CLAMPED:
                    # outside the signal: the C layer clamps to its range
                    v = [hi * 3 + 1, lo * 3 - 1, rng.uniform(lo, hi), 0.0][i - 5]
                elif name in FLAGS:
                    v = rng.randint(0, 1)
                else:
                    v = rng.randint(0, int(hi))
                vals.append(v)
                want[name] = min(max(v, lo), hi)
            requests.append((m.name, vals))
            wants.append((m, want))
    for (rc, fid, data), (m, want) in zip(c_encode(helper, requests), wants):
        assert fid == m.frame_id
        got = db.decode_message(fid, data, decode_choices=False)
        if rc == 1 and m.name in CLAMP_INVALIDATES:
            # a clamped position is flagged and never claimed valid
            assert got["Saturated"] == 1 and got["Valid"] == 0
        for name, v in want.items():
            s = m.get_signal_by_name(name)
            if name == "Counter":
                v = int(v) & 0x0F
            if rc == 1 and name in ("Valid", "Saturated") and m.name in CLAMP_INVALIDATES:
                continue
            assert abs(got[name] - v) <= 0.5 * s.scale + 1e-9 * abs(v), \
                f"{m.name}.{name}: sent {v}, cantools read {got[name]} (rc {rc})"
        assert rc in (0, 1)


def test_c_encoder_reports_clamping(db, helper):
    out = c_encode(helper, [
        ("BucketTip", [1e4, 1.0, 1, 0, 0, 0, 3]),
        ("BucketTip", [12.0, 1.0, 1, 0, 0, 0, 3]),
        ("BucketAngles", [float("nan"), 0.0, 0.0, 1, 0, 0, 0, 0]),
        ("TrackerStatus", [float("nan"), float("nan"), 0.1, 1, 0, 0, 0, 0, 0, 0, 0]),
        ("BucketRates", [0.1, 50.0, 0.0, 1, 0, 0, 0, 0, 40]),
        ("BucketRates", [0.1, 0.2, 0.0, 1, 0, 0, 0, 0, 900]),
    ])
    (rc0, fid0, d0), (rc1, _, d1), (rc2, fid2, d2), (rc3, fid3, d3), (rc4, fid4, d4), (rc5, _, d5) = out
    assert (rc0, rc1, rc2, rc3, rc4, rc5) == (1, 0, 1, 1, 1, 0)
    r = db.decode_message(fid4, d4, decode_choices=False)
    assert r["Saturated"] == 1 and r["Valid"] == 0 and abs(r["StickRate"] - 32.767) < 1e-9
    # a saturated SampleAge is a figure at its end, not a clamped rate
    r = db.decode_message(fid4, d5, decode_choices=False)
    assert r["SampleAge"] == 255 and r["Valid"] == 1 and r["Saturated"] == 0
    t = db.decode_message(fid0, d0, decode_choices=False)
    assert t["Saturated"] == 1 and t["Valid"] == 0 and abs(t["TipX"] - 838.8607) < 1e-9
    assert db.decode_message(fid0, d1, decode_choices=False)["Valid"] == 1
    a = db.decode_message(fid2, d2, decode_choices=False)
    assert a["BoomAngle"] == 0 and a["Valid"] == 0 and a["Saturated"] == 1
    s = db.decode_message(fid3, d3, decode_choices=False)
    assert s["Sigma"] == 0 and abs(s["Residual"] - 0.065535) < 1e-12


def test_bucketd_decode_usage_and_errors(tmp_path):
    r = subprocess.run([str(DECODE), "--help"], capture_output=True, text=True)
    assert r.returncode == 0 and "--interface" in r.stdout and "candump -l" in r.stdout
    r = subprocess.run([str(DECODE), "--bogus"], capture_output=True, text=True)
    assert r.returncode == 2
    r = subprocess.run([str(DECODE), "-i", "can0", "x.log"], capture_output=True, text=True)
    assert r.returncode == 2
    r = subprocess.run([str(DECODE), "-n", "0"], capture_output=True, text=True)
    assert r.returncode == 2
    r = subprocess.run([str(DECODE), str(tmp_path / "missing.log")], capture_output=True, text=True)
    assert r.returncode == 1 and "missing.log" in r.stderr
    r = subprocess.run([str(DECODE), "-i", "nosuchcan9"], capture_output=True, text=True)
    assert r.returncode == 1 and "nosuchcan9" in r.stderr
    # stdin, --count and --only-ours
    text = ("(1.000000) can0 123#00\n(1.000001) can0 18FF1081#A086010000000000\n"
            "(1.000002) can0 18FF1081#A086010000000000\n")
    r = subprocess.run([str(DECODE), "-o", "-n", "1", "-"], input=text, capture_output=True, text=True)
    assert r.returncode == 0
    assert r.stdout.splitlines() == [
        "(0000000001.000001) can0 18FF1081#A086010000000000 :: BoomCylinder(Stroke: 1.00000 m, SensorStatus: 0)"]


def test_python_can_logs_read_both_ways(db, tmp_path):
    """Logs move between python-can and bucketd without glue."""
    import can

    m = db.get_message_by_name("StickCylinder")
    sent = [can.Message(timestamp=1700000000.0 + i * 0.005, arbitration_id=m.frame_id,
                        is_extended_id=True, data=m.encode({"Stroke": 0.1 * i, "SensorStatus": 0}))
            for i in range(10)]
    path = tmp_path / "pycan.log"
    w = can.CanutilsLogWriter(str(path), channel="vcan0")
    for msg in sent:
        w.on_message_received(msg)
    w.stop()
    out, err = run_decode(path)
    assert err == "" and len(out) == len(sent)
    for i, line in enumerate(out):
        name, vals = parse_described(line.split(" :: ", 1)[1])
        assert name == "StickCylinder" and abs(vals["Stroke"] - 0.1 * i) < 1e-9

    # and python-can reads what bucketd's formatter writes
    r = subprocess.run([str(DECODE), str(path)], capture_output=True, text=True, check=True)
    ours = tmp_path / "ours.log"
    ours.write_text("".join(line.split(" :: ")[0] + "\n" for line in r.stdout.splitlines()))
    back = list(can.CanutilsLogReader(str(ours)))
    assert [(b.arbitration_id, b.is_extended_id, bytes(b.data)) for b in back] == \
        [(s.arbitration_id, True, bytes(s.data)) for s in sent]

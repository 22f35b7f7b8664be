# SPDX-License-Identifier: MIT
"""bucketd-decode --format csv|jsonl against cantools decoding the same log.

- The columns are every signal of the tick's messages in dbc/bucketd.dbc
  (named as ticktable.h says), read here from the DBC with cantools.
- Each row is the frames of one tick; in a replay a tick's frames share a
  time stamp, so the rows here are grouped by time stamp, cantools
  decodes each frame, and every value must match (SI units: ms -> s).
- A signal added to a tick message in the DBC is a column without a code
  change: a copy of bucketd-decode linked with an edited DBC's text shows
  it, with the value cantools encoded.
"""
import csv
import io
import json
import math
import os
import subprocess

import cantools
import pytest

from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
BUILD = ROOT / "build"
DBC = ROOT / "dbc" / "bucketd.dbc"
DECODE = BUILD / "bucketd-decode"
BUCKETD = BUILD / "bucketd"
TICK_MSGS = ["BucketAngles", "BucketRates", "BucketTip", "BucketTip3D", "TrackerStatus"]
SI = {"ms": ("s", 1e-3), "us": ("s", 1e-6), "mm": ("m", 1e-3), "cm": ("m", 1e-2)}


def columns(db):
    """(column name, message, signal, SI scale), by ticktable.h's rule."""
    msgs = [db.get_message_by_name(m) for m in TICK_MSGS]
    uses = {}
    for m in msgs:
        for s in m.signals:
            uses[s.name] = uses.get(s.name, 0) + 1
    cols = []
    for m in msgs:
        for s in m.signals:
            name = s.name if uses[s.name] == 1 else f"{m.name}.{s.name}"
            cols.append((name, m.name, s.name, SI.get(s.unit or "", ("", 1.0))[1]))
    return cols


def expected_rows(db, log_text):
    """Time -> {column: value} from cantools, grouping a tick's frames by time."""
    ids = {db.get_message_by_name(m).frame_id & 0x3FFFF00: m for m in TICK_MSGS}
    by_time = {}
    for line in log_text.splitlines():
        if not line.startswith("("):
            continue
        stamp, _, frame = line.split()
        ident, data = frame.split("#")
        name = ids.get(int(ident, 16) & 0x3FFFF00)
        if name is None:
            continue
        values = db.get_message_by_name(name).decode(bytes.fromhex(data), decode_choices=False)
        by_time.setdefault(stamp.strip("()"), {})[name] = values
    return by_time


@pytest.fixture(scope="module")
def db():
    return cantools.database.load_file(str(DBC))


@pytest.fixture(scope="module")
def replayed(tmp_path_factory):
    """The swing trace replayed: every tick message, BucketTip3D included."""
    out = tmp_path_factory.mktemp("table") / "out.log"
    with open(out, "w") as f:
        subprocess.run([str(BUCKETD), "--replay", str(ROOT / "tests" / "traces" / "swing.log"),
                        "-c", str(ROOT / "etc" / "reference-machine.ini"), "-qqq"],
                       stdout=f, check=True)
    return out


def decode(fmt, path, exe=DECODE):
    r = subprocess.run([str(exe), "--format", fmt, str(path)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    return r.stdout


def check_rows(db, rows, log_text):
    """rows: dicts column -> value (None when absent) with "Time"."""
    want = expected_rows(db, log_text)
    cols = columns(db)
    assert [r["Time"] for r in rows] == sorted(want, key=float)
    assert len(rows) > 100
    seen = set()
    for r in rows:
        tick = want[r["Time"]]
        for name, msg, sig, scale in cols:
            if msg not in tick:
                assert r[name] is None, (r["Time"], name)
                continue
            seen.add(msg)
            v = tick[msg][sig] * scale
            assert r[name] is not None and math.isclose(float(r[name]), v, rel_tol=1e-12,
                                                        abs_tol=1e-9), (r["Time"], name, r[name], v)
    assert seen == set(TICK_MSGS)


def test_csv_matches_cantools(db, replayed):
    text = decode("csv", replayed)
    reader = csv.reader(io.StringIO(text))
    header = next(reader)
    assert header == ["Time"] + [c[0] for c in columns(db)]
    rows = [{k: (v if v != "" else None) for k, v in zip(header, line)} for line in reader]
    check_rows(db, rows, replayed.read_text())


def test_jsonl_matches_cantools(db, replayed):
    lines = decode("jsonl", replayed).splitlines()
    rows = []
    for line in lines:
        obj = json.loads(line)
        assert list(obj) == ["Time"] + [c[0] for c in columns(db)]
        # Time keeps its six decimals in the text; compare it as written.
        obj["Time"] = line.split(",", 1)[0].split(":", 1)[1]
        rows.append(obj)
    check_rows(db, rows, replayed.read_text())


def test_columns_lists_names_units_and_types(db):
    r = subprocess.run([str(DECODE), "--columns"], capture_output=True, text=True, check=True)
    got = list(csv.reader(io.StringIO(r.stdout)))
    assert got[0] == ["name", "unit", "type"] and got[1] == ["Time", "s", "real"]
    cols = columns(db)
    assert [g[0] for g in got[2:]] == [c[0] for c in cols]
    for (name, unit, kind), (_, msg, sig, scale) in zip(got[2:], cols):
        s = db.get_message_by_name(msg).get_signal_by_name(sig)
        assert unit == SI.get(s.unit or "", (s.unit or "", 1.0))[0], name
        assert kind == ("integer" if s.scale * scale == int(s.scale * scale) else "real"), name


def test_a_signal_added_to_the_dbc_is_a_column(db, tmp_path):
    """A signal in the free bits 52-59 of BucketAngles (as TipSigma is in
    BucketTip's): the program linked with the edited DBC's text (it takes
    the place of the Makefile's one) shows it."""
    text = DBC.read_text()
    anchor = ' SG_ Counter : 60|4@1+ (1,0) [0|15] "" Vector__XXX\n\nBO_ 2566857136 BucketTip:'
    assert anchor in text
    edited = text.replace(anchor, ' SG_ ProbeAdded : 52|8@1+ (0.001,0) [0|0.255] "m" Vector__XXX\n'
                          + anchor, 1)
    dbc2 = tmp_path / "edited.dbc"
    dbc2.write_text(edited)
    arr = ",".join(str(b) for b in edited.encode()) + ",0"
    src = tmp_path / "text.c"
    src.write_text(f"const char bkd_bucketd_dbc_text[] = {{ {arr} }};\n")
    exe = tmp_path / "decode"
    # The Makefile's own link line of the program (make -n), with the
    # edited text's object ahead of the library's.
    # Run under `make test`, the environment carries the outer make's
    # MAKEFLAGS (its -j and jobserver): the dry run must not inherit them.
    env = {k: v for k, v in os.environ.items() if k not in ("MAKEFLAGS", "MFLAGS", "MAKELEVEL")}
    dry = subprocess.run(["make", "-s", "--no-print-directory", "-n", "-W", "build/obj/cmd/bucketd-decode.o",
                          "build/bucketd-decode"], cwd=ROOT, capture_output=True, text=True, env=env)
    assert dry.returncode == 0, f"make -n: exit {dry.returncode}\n{dry.stdout}{dry.stderr}"
    lines = [ln for ln in dry.stdout.splitlines() if "-o build/bucketd-decode " in ln]
    assert len(lines) == 1, f"no single link line of build/bucketd-decode in make -n:\n{dry.stdout}"
    link = lines[0].split()
    assert "build/libbucketd.a" in link
    link[link.index("build/bucketd-decode")] = str(exe)
    link.insert(link.index("build/libbucketd.a"), str(src))
    built = subprocess.run(link, cwd=ROOT, capture_output=True, text=True)
    assert built.returncode == 0, f"{' '.join(link)}: exit {built.returncode}\n{built.stderr}"
    db2 = cantools.database.load_file(str(dbc2))
    msg = db2.get_message_by_name("BucketAngles")
    data = msg.encode({"BoomAngle": 1.5, "StickAngle": -2.25, "BucketAngle": 0.5, "Valid": 1,
                       "Distorted": 0, "Saturated": 0, "Stale": 0, "ProbeAdded": 0.042, "Counter": 3})
    log = tmp_path / "one.log"
    log.write_text(f"(1700000000.000000) can0 {msg.frame_id:08X}#{data.hex().upper()}\n")
    out = list(csv.DictReader(io.StringIO(decode("csv", log, exe))))
    assert len(out) == 1
    assert out[0]["ProbeAdded"] == "0.042" and out[0]["BoomAngle"] == "1.5000"
    assert "ProbeAdded" not in decode("csv", log).splitlines()[0].split(",")


def test_format_usage_errors(tmp_path):
    r = subprocess.run([str(DECODE), "--format", "xml", "-"], capture_output=True, text=True)
    assert r.returncode == 2 and "csv or jsonl" in r.stderr
    r = subprocess.run([str(DECODE), "--format", "csv", "-o", "-"], capture_output=True, text=True)
    assert r.returncode == 2


def test_count_limits_rows(replayed):
    r = subprocess.run([str(DECODE), "--format", "csv", "-n", "5", str(replayed)],
                       capture_output=True, text=True, check=True)
    assert len(r.stdout.splitlines()) == 6

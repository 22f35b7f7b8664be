# SPDX-License-Identifier: MIT
"""bucketd's C DBC reader (src/dbcfile.c, through tools/dbcdump) against
cantools on DBC files written by others and by us, field by field and
frame by frame (issue 26).

The files:

- tests/dbc/*.dbc, written for these tests, each reproducing a feature
  of real integrators' files (simple multiplexing, IEEE float and double
  signals, long names and VFrameFormat INT, J1939 multi-packet groups and
  CAN FD lengths, CR line ends with latin-1 text, `//` comments and a BU_
  list over lines), and a 600-message, 5,000-signal, 2 MB database made
  by tests/dbc/make_large.py;
- the test DBC files of the cantools release pinned in
  tools/requirements.txt, from its source distribution on PyPI (MIT
  licence, Erik Moqvist and contributors), which tools/deps.sh unpacks
  into build/dbc-corpus/cantools (docs/sensors.md);
- any directory named in BUCKETD_DBC_CORPUS (colon-separated), to measure
  acceptance on a corpus that is not checked in.

For every file cantools loads (strict=False), dbcdump must load it too
and list the same messages (name as cantools shows it, identifier, frame
format, length, J1939) and signals (start, length, byte order, sign,
factor, offset, unit, multiplexing, float); on random frames of each
message bucketd can map, it must decode the same signals (a multiplexed
one exactly when cantools does) to the same raw and physical values.
Fixed seeds.
"""
import math
import os
import random
import struct
import subprocess
import sys
from pathlib import Path

import cantools
import pytest

ROOT = Path(__file__).resolve().parents[2]
DBCDUMP = ROOT / "build" / "tools" / "dbcdump"
OWN = ROOT / "tests" / "dbc"
CANTOOLS_CORPUS = ROOT / "build" / "dbc-corpus" / "cantools"
FRAMES_PER_MESSAGE = 4
sys.path.insert(0, str(OWN))

import make_large  # noqa: E402


def extra_dirs():
    return [Path(d) for d in os.environ.get("BUCKETD_DBC_CORPUS", "").split(":") if d]


def corpus_files():
    files = sorted(OWN.glob("*.dbc"))
    assert CANTOOLS_CORPUS.is_dir(), f"{CANTOOLS_CORPUS} missing: run tools/deps.sh (make test does)"
    files += sorted(p for p in CANTOOLS_CORPUS.iterdir() if p.suffix.lower() == ".dbc")
    for d in extra_dirs():
        files += sorted(p for p in d.iterdir() if p.suffix.lower() == ".dbc")
    return files


@pytest.fixture(scope="module")
def dbcdump():
    subprocess.run(["make", "-s", "build/tools/dbcdump"], cwd=ROOT, check=True)
    return DBCDUMP


def load_cantools(path):
    """cantools' reading, or None where it refuses the file. Text that is
    valid UTF-8 is read as UTF-8, other text as latin-1 (cantools' own
    default, cp1252, has no character for some bytes)."""
    raw = Path(path).read_bytes()
    try:
        raw.decode("utf-8")
        enc = "utf-8"
    except UnicodeDecodeError:
        enc = "latin-1"
    try:
        return cantools.database.load_file(str(path), database_format="dbc", encoding=enc,
                                           strict=False)
    except Exception:  # noqa: BLE001 - any refusal of cantools' is a refusal
        return None


def listing(dbcdump, path):
    r = subprocess.run([str(dbcdump), "--list", str(path)], capture_output=True, text=True)
    if r.returncode != 0:
        return None, r.stderr
    msgs = []
    for line in r.stdout.splitlines():
        kind, name, *rest = line.split(" ", 2)
        if kind == "M":
            kv = dict(f.split("=", 1) for f in rest[0].split())
            msgs.append({"name": name, **kv, "signals": []})
        else:
            head, unit_and_tail = rest[0].split(' unit="', 1)
            unit, tail = unit_and_tail.rsplit('" ', 1)
            kv = dict(f.split("=", 1) for f in (head + " " + tail).split())
            kv["unit"] = unit
            msgs[-1]["signals"].append({"name": name.split(".", 1)[1], **kv})
    return msgs, ""


def mux_of(m, s):
    if s.is_multiplexer:
        return "M"
    if s.multiplexer_ids:
        return f"m{s.multiplexer_ids[0]}"
    return "-"


def compare_tables(ref, msgs):
    """The listed tables are cantools'; a list of differences."""
    diffs = []
    ours = {(m["name"], int(m["id"], 16), m["ext"] == "1"): m for m in msgs}
    if len(msgs) != len(ref.messages):
        diffs.append(f"{len(msgs)} messages, cantools {len(ref.messages)}")
    for m in ref.messages:
        o = ours.get((m.name, m.frame_id, m.is_extended_frame))
        if o is None:
            diffs.append(f"message {m.name} 0x{m.frame_id:X} missing")
            continue
        if int(o["dlc"]) != m.length or (o["j1939"] == "1") != (m.protocol == "j1939"):
            diffs.append(f"{m.name}: dlc {o['dlc']} j1939 {o['j1939']}, cantools "
                         f"{m.length} {m.protocol}")
        theirs = sorted(s.name for s in m.signals)
        if sorted(s["name"] for s in o["signals"]) != theirs:
            diffs.append(f"{m.name}: signals {sorted(s['name'] for s in o['signals'])} != {theirs}")
            continue
        by_name = {s["name"]: s for s in o["signals"]}
        for s in m.signals:
            g = by_name[s.name]
            want = (s.start, s.length, s.byte_order == "big_endian", s.is_signed,
                    float(s.scale), float(s.offset), s.unit or "",
                    2 if s.is_float and s.length == 64 else 1 if s.is_float else 0)
            got = (int(g["start"]), int(g["len"]), g["be"] == "1", g["signed"] == "1",
                   float(g["factor"]), float(g["offset"]), g["unit"], int(g["type"]))
            if g["mappable"] == "0" and want[6].startswith(got[6]):
                # a unit longer than the table holds is clipped (and the
                # signal not mappable)
                got = got[:6] + (want[6],) + got[7:]
            if got != want:
                diffs.append(f"{m.name}.{s.name}: {got} != cantools {want}")
            if g["mappable"] == "1" and g["mux"] != mux_of(m, s):
                diffs.append(f"{m.name}.{s.name}: mux {g['mux']} != cantools {mux_of(m, s)}")
    return diffs


def phys_equal(ours, theirs, s):
    if isinstance(theirs, float) and math.isnan(theirs):
        return math.isnan(ours)
    if isinstance(s.scale, float) or s.is_float:
        return ours == float(theirs) or (math.isinf(ours) and ours == theirs)
    # an integer factor: cantools multiplies exactly in integers
    return math.isclose(ours, float(theirs), rel_tol=1e-15, abs_tol=0)


def raw_as_dbcdump(s, raw):
    """cantools' raw value as dbcdump prints it (a float's bits)."""
    if not s.is_float:
        return raw
    if s.length == 32:
        return struct.unpack("<I", struct.pack("<f", raw))[0]
    return struct.unpack("<Q", struct.pack("<d", raw))[0]


def random_raw(rng, s):
    if s.is_float:
        return rng.uniform(-1e6, 1e6)
    lo, hi = (-(1 << (s.length - 1)), (1 << (s.length - 1)) - 1) if s.is_signed else (0, (1 << s.length) - 1)
    return rng.randint(lo, hi)


def page_frame(m, rng):
    """A frame of one of m's multiplexed pages, its signals random."""
    mux = next((s for s in m.signals if s.is_multiplexer), None)
    pages = sorted({i for s in m.signals for i in (s.multiplexer_ids or [])})
    if mux is None or not pages:
        return None
    page = rng.choice(pages)
    values = {s.name: random_raw(rng, s) for s in m.signals
              if not s.multiplexer_ids or page in s.multiplexer_ids}
    values[mux.name] = page
    try:
        return m.encode(values, scaling=False, strict=False)
    except Exception:  # noqa: BLE001 - a page cantools cannot encode
        return None


def compare_frames(dbcdump, path, ref, msgs, rng, tmp_path):
    """Random frames of each message bucketd could map, decoded by both."""
    mappable = {(m["name"]): m for m in msgs
                if int(m["dlc"]) <= 8 and all(s["mappable"] == "1" for s in m["signals"])}
    lines, expect = [], []
    for m in ref.messages:
        if m.name not in mappable or not m.signals:
            continue
        ids = [x for x in ref.messages if x.frame_id == m.frame_id and
               x.is_extended_frame == m.is_extended_frame]
        if len(ids) > 1:
            continue
        for _ in range(FRAMES_PER_MESSAGE):
            data = bytes(rng.randrange(256) for _ in range(m.length))
            if m.is_multiplexed() and rng.random() < 0.7:
                page = page_frame(m, rng)
                data = page if page is not None else data
            try:
                raw = m.decode(data, scaling=False, decode_choices=False, allow_truncated=True)
                phys = m.decode(data, scaling=True, decode_choices=False, allow_truncated=True)
            except Exception:  # noqa: BLE001 - cantools decodes no page of it
                continue
            fid = f"{m.frame_id:08X}" if m.is_extended_frame else f"{m.frame_id:03X}"
            lines.append(f"(1.000000) can0 {fid}#{data.hex().upper()}")
            expect.append((m, raw, phys))
    if not lines:
        return [], 0
    log = tmp_path / "frames.log"
    log.write_text("\n".join(lines) + "\n")
    r = subprocess.run([str(dbcdump), "--frames", str(path), str(log)], capture_output=True,
                       text=True)
    assert r.returncode == 0, r.stderr
    got, cur = [], None
    for line in r.stdout.splitlines():
        if line.startswith("F "):
            cur = {}
            got.append(cur)
            continue
        name, *rest = line.split()
        kv = dict(f.split("=", 1) for f in rest) if rest != ["short"] else {}
        cur[name.split(".", 1)[1]] = kv
    diffs = []
    assert len(got) == len(expect)
    for g, (m, raw, phys) in zip(got, expect):
        if set(g) != set(raw):
            diffs.append(f"{m.name}: signals {sorted(g)} != cantools {sorted(raw)}")
            continue
        for s in m.signals:
            if s.name not in raw:
                continue
            r_c = raw_as_dbcdump(s, raw[s.name])
            if int(g[s.name]["raw"]) != r_c:
                diffs.append(f"{m.name}.{s.name}: raw {g[s.name]['raw']} != cantools {r_c}")
            elif not phys_equal(float(g[s.name]["phys"]), phys[s.name], s):
                diffs.append(f"{m.name}.{s.name}: phys {g[s.name]['phys']} != {phys[s.name]!r}")
    return diffs, len(lines)


def test_corpus_agrees_with_cantools(dbcdump, tmp_path):
    rng = random.Random(26)
    loaded = accepted = frames = 0
    failures = []
    for path in corpus_files():
        ref = load_cantools(path)
        if ref is None:
            continue
        loaded += 1
        msgs, err = listing(dbcdump, path)
        if msgs is None:
            failures.append(f"{path.name}: cantools loads it, dbcdump refuses: {err.strip()}")
            continue
        accepted += 1
        diffs = compare_tables(ref, msgs)
        if not diffs:
            d, n = compare_frames(dbcdump, path, ref, msgs, rng, tmp_path)
            diffs, frames = d, frames + n
        failures += [f"{path.name}: {d}" for d in diffs[:5]]
    print(f"cantools loads {loaded} files, dbcdump {accepted}; {frames} frames compared")
    assert loaded >= 80
    assert not failures, "\n".join(failures)


def test_own_files_each_feature(dbcdump):
    """The files written for these tests are loaded by both and show the
    feature each was written for."""
    by = {}
    for p in sorted(OWN.glob("*.dbc")):
        assert load_cantools(p) is not None, p
        msgs, err = listing(dbcdump, p)
        assert msgs is not None, err
        by[p.name] = {m["name"]: m for m in msgs}
    inc = by["multiplexed.dbc"]["Inclination"]["signals"]
    assert [s["mux"] for s in inc] == ["M", "m0", "m0", "m1", "m1", "-", "-"]
    assert all(s["mappable"] == "1" for s in inc)
    assert [s["type"] for s in by["floats.dbc"]["Floats"]["signals"]] == ["1", "1"]
    assert by["floats.dbc"]["Doubles"]["signals"][0]["type"] == "2"
    ln = by["long-names.dbc"]["Boom_Cylinder_Position_Report_From_The_Sensor"]
    assert ln["j1939"] == "1"
    assert ln["signals"][0]["name"] == "Boom_Cylinder_Stroke_Measured_From_Retracted"
    tp = by["j1939-transport-fd.dbc"]
    assert tp["DM1"]["dlc"] == "20" and tp["FD_Status"]["dlc"] == "64"
    assert {s["mappable"] for s in tp["DM1"]["signals"] + tp["FD_Status"]["signals"]} == {"0"}
    assert tp["EEC_Like"]["signals"][0]["mappable"] == "1"
    tilt = by["cr-latin1.dbc"]["Tilt"]["signals"]
    assert [s["unit"] for s in tilt] == ["\u00b0", "\u00b0", "\u00b5m"]


def test_large_database(dbcdump, tmp_path):
    """600 messages and 5,000 signals in 2 MB: read, and the same as
    cantools' reading."""
    path = tmp_path / "large.dbc"
    make_large.write(path)
    assert path.stat().st_size >= 2_000_000
    ref = load_cantools(path)
    assert ref is not None and len(ref.messages) == 600
    assert sum(len(m.signals) for m in ref.messages) >= 5000
    msgs, err = listing(dbcdump, path)
    assert msgs is not None, err
    assert compare_tables(ref, msgs) == []


@pytest.mark.parametrize("text,line,what", [
    ('BO_ 1 A: 8 N\n SG_ S : 0|8@1+ (1,0) [0|0] "" X\nCM_ SG_ 1 S "no end"\n'
     'BO_ 2 B: 8 N\n SG_ T : 0|8@1+ (1,0) [0|0] "" X\nCM_ "later;";\n', 3, "CM_"),
    ('BO_ 1 A: 8 N\n SG_ S : 0|8@1+ (1,0) [0|0] "" X\nVAL_ 1 S 0 "off" 1 "on"\n'
     'BO_ 2 B: 8 N\n SG_ T : 0|8@1+ (1,0) [0|0] "" X\nVAL_ 2 T 0 "a;" ;\n', 3, "VAL_"),
])
def test_missing_semicolon_refused_at_its_line(dbcdump, tmp_path, text, line, what):
    """A statement without its ';' swallows nothing: both readers refuse
    the file, and bucketd names the statement's own line."""
    path = tmp_path / "nosemi.dbc"
    path.write_text(text)
    assert load_cantools(path) is None
    msgs, err = listing(dbcdump, path)
    assert msgs is None
    assert f"nosemi.dbc:{line}: {what} without its ';'" in err, err

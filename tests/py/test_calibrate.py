"""bucketd-calibrate end to end, and every refusal.

A survey session of a machine off its nominal file (tools/surveygen: pins
and sensor zeros up to 5 mm off, random still poses, the tip surveyed
with 2 mm noise) is calibrated with build/bucketd-calibrate; a dig cycle
that the survey never saw is generated on the true machine
(tools/tracegen --config TRUE.ini) and replayed through build/bucketd
with the calibrated and with the nominal configuration; the tip outputs
are compared with the generator's truth at their tick times. The same for
the backhoe front (etc/reference-backhoe.ini): its goal, report and
refusals.

Run as a script it prints the tables of docs/calibration.md:
    .venv/bin/python tests/py/test_calibrate.py --table
    .venv/bin/python tests/py/test_calibrate.py --table-backhoe
"""
import json
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]
BUILD = ROOT / os.environ.get("BUILD", "build")
BUCKETD = BUILD / "bucketd"
CALIBRATE = BUILD / "bucketd-calibrate"
SURVEYGEN = ROOT / "tools" / "surveygen"
TRACEGEN = ROOT / "tools" / "tracegen"
CONFIG = ROOT / "etc" / "reference-machine.ini"
BACKHOE = ROOT / "etc" / "reference-backhoe.ini"
from bucketsim import compare, scenarios, trace
from bucketsim.geometry import load_machine
from bucketsim.sensors import SensorModel

# The goal of issue 14: 20 poses, tip surveyed to 2 mm, pins and zeros up
# to 5 mm off; a dig cycle the survey never saw.
GOAL_RMS = 0.003
GOAL_MAX = 0.008
UNCALIBRATED_MIN = 0.015   # the same machines uncalibrated are far worse
GOAL_SEEDS = (1401, 1402, 1403, 1404)
# Issue 24's goal for the backhoe front, on machines of its own seeds.
BACKHOE_SEEDS = (2401, 2402, 2403)
DIG_DURATION = 40.0


def surveygen(out, seed, poses=20, *extra, config=CONFIG):
    subprocess.run([str(SURVEYGEN), "--config", str(config), "--poses", str(poses),
                    "--seed", str(seed), "-o", str(out), *extra],
                   check=True, stdout=subprocess.DEVNULL)
    return Path(str(out) + ".log"), Path(str(out) + ".survey.csv"), Path(str(out) + ".truth.ini")


def calibrate(log, survey, out, *extra, config=CONFIG):
    return subprocess.run([str(CALIBRATE), "-c", str(config), "--log", str(log),
                           "--survey", str(survey), "-o", str(out), *extra],
                          capture_output=True, text=True)


def without_calibrated(src, dst):
    """A copy of a configuration without its [machine] calibrated line."""
    Path(dst).write_text("".join(l for l in open(src) if not re.match(r"\s*calibrated\s*=", l)))
    return Path(dst)


def replayable(ini, tmp):
    """The calibrated file, which bucketd must take as it is."""
    r = subprocess.run([str(BUCKETD), "--check-config", "-c", str(ini)], capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr
    return ini


def sample_times(log):
    """Timestamps of each cylinder sensor's frames in an input log."""
    db = trace.load_dbc()
    ids = [db.get_message_by_name(trace.MESSAGES[c]).frame_id for c in ("boom", "stick", "bucket")]
    t = {i: [] for i in ids}
    for m in compare.read_log(str(log)):
        if m.arbitration_id in t:
            t[m.arbitration_id].append(m.timestamp)
    return [np.array(t[i]) for i in ids]


def tip_table(log, truth_csv, ini, tmp):
    """Each valid BucketTip frame's tip error against the truth at its
    sample time: the median of the three sensors' newest frame times at
    its tick, as docs/evaluation.md measures (the tick time would add up
    to a sensor period of travel to every error). The errors, the
    BucketTip table and which of its rows they are."""
    out = Path(tmp) / (Path(ini).stem + ".out.log")
    with open(out, "w") as f:
        subprocess.run([str(BUCKETD), "--replay", str(log), "-c", str(ini), "-q"], check=True, stdout=f)
    tip = compare.Outputs.from_log(str(out)).table("BucketTip")
    truth = trace.read_truth(str(truth_csv))
    cols = []
    for st in sample_times(log):
        i = np.searchsorted(st, tip["t"] + 1e-7, side="right") - 1
        cols.append(np.where(i >= 0, st[np.clip(i, 0, None)], np.nan))
    ref = np.median(np.vstack(cols), axis=0)
    sel = (tip["Valid"] == 1) & (ref >= truth["time"][0]) & (ref <= truth["time"][-1])
    e = np.hypot(tip["TipX"][sel] - np.interp(ref[sel], truth["time"], truth["tip_x"]),
                 tip["TipY"][sel] - np.interp(ref[sel], truth["time"], truth["tip_y"]))
    assert len(e) > 1000
    return e, tip, sel


def tip_error(log, truth_csv, ini, tmp):
    """Tip error of each valid BucketTip frame (tip_table())."""
    return tip_table(log, truth_csv, ini, tmp)[0]


def dig_cycle(truth_ini, seed, tmp, clean=False):
    """A normal dig cycle on the true machine. clean: the three sensors
    sampled at the same instants without noise, quantisation or jitter,
    so that what is left of the tip error is the configuration's."""
    log = Path(tmp) / f"dig{seed}{'c' if clean else ''}.log"
    if not clean:
        subprocess.run([str(TRACEGEN), "--config", str(truth_ini), "--scenario", "normal",
                        "--duration", str(DIG_DURATION), "--seed", str(seed + 50000), "-o", str(log)],
                       check=True, stdout=subprocess.DEVNULL)
    else:
        m = load_machine(str(truth_ini))
        _, tm, path, _, dur = scenarios.build("normal", m, DIG_DURATION, seed + 50000)
        sm = SensorModel(rate_hz=m.rate_hz, quant=0.0, noise=0.0, jitter=0.0, phases=[0.0] * 4)
        trace.write_trace(str(log), trace.generate(m, path, sm, dur, seed + 50000, truth_machine=tm))
    return log, trace.sidecar(str(log), ".truth.csv")


def case(tmp, seed, poses=20, clean=True, config=CONFIG):
    """Tip errors of a dig cycle on one random machine with the
    calibrated, the nominal and the true configuration, and the report."""
    tmp = Path(tmp)
    log, survey, truth = surveygen(tmp / f"s{seed}-{poses}", seed, poses, config=config)
    cal = tmp / f"s{seed}-{poses}.cal.ini"
    r = calibrate(log, survey, cal, config=config)
    assert r.returncode == 0, r.stderr
    dlog, dtruth = dig_cycle(truth, seed, tmp, clean)
    return (tip_error(dlog, dtruth, replayable(cal, tmp), tmp),
            tip_error(dlog, dtruth, config, tmp), r.stdout, tip_error(dlog, dtruth, truth, tmp))


def rms(e):
    return float(np.sqrt(np.mean(e ** 2)))


# ------------------------------------------------------------------ the goal
@pytest.mark.parametrize("seed", GOAL_SEEDS)
def test_goal_20_poses(tmp_path, seed):
    cal, nom, _, _ = case(tmp_path, seed)
    assert rms(nom) > UNCALIBRATED_MIN, f"uncalibrated only {rms(nom) * 1e3:.1f} mm"
    assert rms(cal) < GOAL_RMS, f"calibrated RMS {rms(cal) * 1e3:.2f} mm"
    assert cal.max() < GOAL_MAX, f"calibrated max {cal.max() * 1e3:.2f} mm"


@pytest.mark.parametrize("seed", BACKHOE_SEEDS)
def test_backhoe_goal_20_poses(tmp_path, seed):
    """Issue 24: a backhoe 5 mm off its nominal file, 20 poses, the tip
    surveyed to 2 mm; a dig cycle the survey never saw."""
    cal, nom, _, _ = case(tmp_path, seed, config=BACKHOE)
    assert rms(nom) > UNCALIBRATED_MIN, f"uncalibrated only {rms(nom) * 1e3:.1f} mm"
    assert rms(cal) < GOAL_RMS, f"calibrated RMS {rms(cal) * 1e3:.2f} mm"
    assert cal.max() < GOAL_MAX, f"calibrated max {cal.max() * 1e3:.2f} mm"


def test_output_differs_only_in_fitted_values(tmp_path):
    log, survey, _ = surveygen(tmp_path / "o", 1411, 12)
    nominal = without_calibrated(CONFIG, tmp_path / "nominal.ini")
    r = calibrate(log, survey, tmp_path / "o.cal.ini", "--note", "surveyed 2026-12-17", config=nominal)
    assert r.returncode == 0, r.stderr
    before = nominal.read_text().split("\n")
    after = (tmp_path / "o.cal.ini").read_text().split("\n")
    added = [l for l in after if l not in before]
    assert any(l.startswith("; calibrated by bucketd-calibrate") and "2026-12-17" in l for l in added)
    assert "calibrated = yes" in added
    key = re.compile(r"\s*([a-z_]+)\s*=")
    fitted = set("bcdefghijklt") | {"boom_retracted", "stick_retracted", "bucket_retracted"}
    cov = [l for l in added if l.startswith("geometry_cov = ")]
    assert len(cov) == 1 and after.index(cov[0]) == after.index("calibrated = yes") + 1
    rest = [l for l in after if l.strip() != "calibrated = yes" and not l.startswith("; calibrated by")
            and l not in cov]
    assert len(rest) == len(before)
    for a, b in zip(before, rest):
        m = key.match(a)
        if a != b:
            assert m and m.group(1) in fitted, (a, b)
            # the comment after the value is kept
            assert a.partition(";")[2] == b.partition(";")[2]
    replayable(tmp_path / "o.cal.ini", tmp_path)
    # deterministic: the same input gives the same bytes
    r2 = calibrate(log, survey, tmp_path / "o2.cal.ini", "--note", "surveyed 2026-12-17", config=nominal)
    assert r2.returncode == 0 and r2.stdout.replace("o2.cal", "o.cal") == r.stdout
    assert (tmp_path / "o2.cal.ini").read_bytes() == (tmp_path / "o.cal.ini").read_bytes()
    # calibrating a calibrated file replaces its lines, never adds more
    r3 = calibrate(log, survey, tmp_path / "o3.cal.ini", config=tmp_path / "o.cal.ini")
    assert r3.returncode == 0, r3.stderr
    t3 = (tmp_path / "o3.cal.ini").read_text()
    assert t3.count("calibrated = yes") == 1 and t3.count("; calibrated by") == 1
    assert t3.count("geometry_cov =") == 1
    assert t3.split("\n").index("calibrated = yes") == after.index("calibrated = yes")


def test_report_names_parameters(tmp_path):
    log, survey, _ = surveygen(tmp_path / "r", 1412, 12)
    r = calibrate(log, survey, tmp_path / "r.cal.ini")
    assert r.returncode == 0, r.stderr
    out = r.stdout
    assert re.search(r"RMS \d+\.\d+ mm over 12 points", out)
    for name in ("b.x", "l.y", "t.x", "boom_retracted", "bucket_retracted"):
        assert re.search(rf"^\s+{re.escape(name)}\s.*sd\s+\d", out, re.M), name
    assert "not determined by this survey" in out
    assert re.search(r"predicted tip accuracy over the poses' range .* sd \d+\.\d+ mm RMS", out)
    assert len(re.findall(r"^\s+p\d\d\s+t\s", out, re.M)) == 12


@pytest.fixture(scope="module")
def backhoe_session(tmp_path_factory):
    d = tmp_path_factory.mktemp("backhoe")
    log, survey, _ = surveygen(d / "bh", 2421, 12, config=BACKHOE)
    return d, log, survey


def test_backhoe_report_names_its_own_parameters(backhoe_session, tmp_path):
    """The backhoe's report: its pins and zeros, never its unused pin l;
    what a tip-only survey cannot determine among them, each of those
    with a posterior sd near the prior's."""
    d, log, survey = backhoe_session
    r = calibrate(log, survey, tmp_path / "bh.cal.ini", config=BACKHOE)
    assert r.returncode == 0, r.stderr
    out = r.stdout
    for name in ("b.x", "k.y", "t.x", "boom_retracted", "bucket_retracted"):
        assert re.search(rf"^\s+{re.escape(name)}\s.*sd\s+\d", out, re.M), name
    assert not re.search(r"^\s+l\.[xy]\s", out, re.M), "pin l is no backhoe pin"
    und = re.search(r"^not determined by this survey.*:(.*)$", out, re.M).group(1).split()
    assert und and "none" not in und and not any(u.startswith("l.") for u in und), und
    for u in und:
        sd, prior = map(float, re.search(rf"^\s+{re.escape(u)}\s.*sd\s+([\d.]+) /\s+([\d.]+) mm",
                                         out, re.M).groups())
        assert sd > 0.9 * prior, (u, sd, prior)
    # the pins a tip-only survey does see are determined
    assert "k.y" not in und and "boom_retracted" not in und, und
    replayable(tmp_path / "bh.cal.ini", tmp_path)


def test_backhoe_refusals(backhoe_session, tmp_path):
    d, log, survey = backhoe_session
    h, rs = rows(survey)
    refused(calibrate(log, write_rows(tmp_path / "few.csv", h, rs[:5]), tmp_path / "x.ini",
                      config=BACKHOE), "too few poses: 5")
    same = [[f"q{i}", rs[0][1], rs[0][2]] + rs[0][3:] for i in range(10)]
    refused(calibrate(log, write_rows(tmp_path / "bunched.csv", h, same), tmp_path / "x.ini",
                      config=BACKHOE), "poses bunched in one place")
    bad = [list(x) for x in rs]
    bad[6][5] = f"{float(bad[6][5]) - 0.03:.6f}"   # 30 mm off in y
    refused(calibrate(log, write_rows(tmp_path / "blunder.csv", h, bad), tmp_path / "x.ini",
                      config=BACKHOE), "pose p07", "blunder")
    bad = [list(x) for x in rs]
    bad[2][3] = "l"
    refused(calibrate(log, write_rows(tmp_path / "l.csv", h, bad), tmp_path / "x.ini",
                      config=BACKHOE), "pin l is not a pin of this front")
    assert not (tmp_path / "x.ini").exists()


# ------------------------------------------------------------------ the generator
def test_surveygen_same_seed_same_bytes_and_a_machine_off(tmp_path):
    a = surveygen(tmp_path / "a", 1431, 10)
    b = surveygen(tmp_path / "b", 1431, 10)
    for x, y in zip(a, b):
        assert Path(x).read_bytes() == Path(y).read_bytes()
    meta = json.loads(Path(str(tmp_path / "a") + ".meta.json").read_text())
    assert all(0.0025 <= abs(z) <= 0.005 for z in meta["zero_offsets_m"])
    for p, xy in meta["pins_truth"].items():
        d = np.hypot(*(np.array(xy) - meta["pins_nominal"][p]))
        assert (d == 0.0) if p == "a" else (0.0025 <= d <= 0.005 + 1e-12), p
    r = subprocess.run([str(BUCKETD), "--check-config", "-c", str(a[2])], capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr


def test_survey_agrees_with_the_daemons_model(tmp_path):
    """Surveyed without noise and calibrated from the true file itself, the
    points of the Python geometry and the daemon's model must agree: the
    residuals are the sensors' stroke noise averaged over a window (about
    0.01 mm of stroke, under 0.2 mm at the tip), never millimetres."""
    log, survey, truth = surveygen(tmp_path / "z", 1432, 12, "--survey-sd", "0", "--points", "tkli")
    r = calibrate(log, survey, tmp_path / "z.cal.ini", config=truth)
    assert r.returncode == 0, r.stderr
    got = float(re.search(r"RMS (\d+\.\d+) mm over 48 points", r.stdout).group(1))
    assert got < 0.2, r.stdout


# ------------------------------------------------------------------ foreign sensor format
MH_INI = ROOT / "tests" / "traces" / "mh-j1939.ini"
# Zeros off the 0.1 mm grid of MH_*.Position, so that every reading is
# rounded by the foreign signal, not only by the sensor model.
MH_ZEROS = {"boom": 25.03, "stick": 17.06, "bucket": 31.02}
MH_HALF_STEP = 0.05e-3   # m: half of Position's 0.1 mm
FILE_DIGIT = 1e-5        # m: the calibrated file's last digit (two values rounded)


def mh_config(tmp):
    """The reference machine with the Temposonics MH [inputs], its DBC by
    absolute path and its zeros MH_ZEROS."""
    text, n = re.subn(r"^dbc = \.\./\.\./dbc/", f"dbc = {ROOT / 'dbc'}/", MH_INI.read_text(), flags=re.M)
    assert n == 1
    for c, z in MH_ZEROS.items():
        text, n = re.subn(rf"^{c}_zero = [^;\n]*", f"{c}_zero = {z} ", text, flags=re.M)
        assert n == 1, c
    out = Path(tmp) / "mh.ini"
    out.write_text(text)
    return out


def fitted(ini):
    m = load_machine(str(ini))
    return np.concatenate([np.ravel([m.pins[p] for p in sorted(m.pins)]), m.retracted])


def test_foreign_format_calibrates_as_the_own_format(tmp_path):
    """One session written twice, in bucketd's own frames and through the
    MH [inputs] (J1939, 0.1 mm, a health signal): the calibration read
    through [inputs] fits the same pins and zeros as the own-format one,
    each within half a step of the foreign signal (a window's mean stroke
    moves by at most that) and the file's rounding."""
    cfg = mh_config(tmp_path)
    own_log, own_survey, _ = surveygen(tmp_path / "own", 1441, 12)
    mh_log, mh_survey, _ = surveygen(tmp_path / "mh", 1441, 12, "--inputs", str(cfg))
    assert mh_survey.read_bytes() == own_survey.read_bytes()
    assert all(len(t) == 0 for t in sample_times(mh_log)), "own-format frames in the foreign log"
    r = calibrate(own_log, own_survey, tmp_path / "own.cal.ini")
    assert r.returncode == 0, r.stderr
    r = calibrate(mh_log, mh_survey, tmp_path / "mh.cal.ini", config=cfg)
    assert r.returncode == 0, r.stderr
    own, mh, nominal = fitted(tmp_path / "own.cal.ini"), fitted(tmp_path / "mh.cal.ini"), fitted(CONFIG)
    assert np.abs(own - nominal).max() > 1e-3, "the survey moved nothing"
    assert np.abs(mh - own).max() <= MH_HALF_STEP + FILE_DIGIT, np.abs(mh - own).max()
    # without [inputs] the foreign frames are none of bucketd's
    refused(calibrate(mh_log, mh_survey, tmp_path / "x.ini"), "no healthy boom cylinder frame")


def test_foreign_format_faults_are_dropped(tmp_path):
    """In the first pose's window every third MH boom frame is made a
    fault that still carries a reading 100 mm off: an unhealthy ErrorCode,
    J1939 not-available, a short DLC. Read through [inputs] they count as
    if they were not in the log at all; the ErrorCode ones made healthy
    are strokes 100 mm off, and the window is no longer still."""
    cfg = mh_config(tmp_path)
    log, survey, _ = surveygen(tmp_path / "mh", 1442, 12, "--inputs", str(cfg))
    _, rs = rows(survey)
    t0, t1 = float(rs[0][1]), float(rs[0][2])
    logs = {"faulty": [], "dropped": [], "healthy": []}
    k = 0
    for line in log.read_text().splitlines():
        head, _, data = line.partition("#")
        if head.endswith(" 18FF0081") and t0 <= float(head[1:head.index(")")]) <= t1:
            k += 1
        if k % 3 or not head.endswith(" 18FF0081") or not t0 <= float(head[1:head.index(")")]) <= t1:
            for v in logs.values():
                v.append(line)
            continue
        b = bytearray.fromhex(data)
        b[0:2] = (int.from_bytes(b[0:2], "little") + 1000).to_bytes(2, "little")
        kind = ("status", "not-available", "dlc")[k // 3 % 3]
        if kind == "status":
            b[5] = 0
            logs["healthy"].append(f"{head}#{b.hex().upper()}")
            b[5] = 1
        elif kind == "not-available":
            b[0:2] = (0xFF00).to_bytes(2, "little")
        else:
            b = b[:7]
        logs["faulty"].append(f"{head}#{b.hex().upper()}")
    assert k > 30
    for name, lines in logs.items():
        (tmp_path / f"{name}.log").write_text("\n".join(lines) + "\n")
    a = calibrate(tmp_path / "faulty.log", survey, tmp_path / "a.ini", config=cfg)
    b = calibrate(tmp_path / "dropped.log", survey, tmp_path / "b.ini", config=cfg)
    assert a.returncode == 0 and b.returncode == 0, a.stderr + b.stderr
    assert (tmp_path / "a.ini").read_text().replace("faulty.log", "dropped.log") == \
        (tmp_path / "b.ini").read_text()
    refused(calibrate(tmp_path / "healthy.log", survey, tmp_path / "c.ini", config=cfg),
            "pose p01: the machine was not still: the boom stroke")


# ------------------------------------------------------------------ refusals
@pytest.fixture(scope="module")
def session(tmp_path_factory):
    d = tmp_path_factory.mktemp("refuse")
    log, survey, truth = surveygen(d / "base", 1421, 12)
    return d, log, survey


def rows(survey):
    lines = Path(survey).read_text().strip().split("\n")
    return lines[0], [l.split(",") for l in lines[1:]]


def write_rows(path, header, rs):
    Path(path).write_text(header + "\n" + "\n".join(",".join(r) for r in rs) + "\n")
    return path


def refused(r, *words):
    assert r.returncode == 1, (r.returncode, r.stdout, r.stderr)
    for w in words:
        assert w in r.stderr, r.stderr


def test_accepts_the_base_session(session, tmp_path):
    d, log, survey = session
    r = calibrate(log, survey, tmp_path / "ok.ini")
    assert r.returncode == 0, r.stderr


def test_refuses_too_few_poses(session, tmp_path):
    d, log, survey = session
    h, rs = rows(survey)
    r = calibrate(log, write_rows(tmp_path / "few.csv", h, rs[:5]), tmp_path / "x.ini")
    refused(r, "too few poses: 5")
    assert not (tmp_path / "x.ini").exists()


def test_refuses_bunched_poses(tmp_path):
    # poses all within a few cm of stroke: a session in one place
    log, survey, _ = surveygen(tmp_path / "b", 1422, 10)
    h, rs = rows(survey)
    # the same pose's window ten times under ten names
    same = [[f"q{i}", rs[0][1], rs[0][2]] + rs[0][3:] for i in range(10)]
    r = calibrate(log, write_rows(tmp_path / "bunched.csv", h, same), tmp_path / "x.ini")
    refused(r, "poses bunched in one place")


def test_refuses_a_window_that_is_not_still(session, tmp_path):
    d, log, survey = session
    h, rs = rows(survey)
    # pose 3's window stretched back into the move before it
    rs[2][1] = f"{float(rs[2][1]) - 2.0:.6f}"
    r = calibrate(log, write_rows(tmp_path / "moving.csv", h, rs), tmp_path / "x.ini")
    refused(r, "pose p03", "was not still")


BOOM_ID = f"{trace.load_dbc().get_message_by_name(trace.MESSAGES['boom']).frame_id:08X}"
STILL_LIMIT = 0.003   # m, bucketd-calibrate's --still default
GAP_LIMIT = 0.05      # s, stale_after of the reference machine


def edit_boom_in_window(log, out, t0, t1, edit):
    """A copy of log in which edit(t, raw) rewrites each BoomCylinder frame
    stamped within t0..t1 (raw: its Stroke in the DBC's 10 um units): a
    new raw value, or None to leave the frame out."""
    lines = []
    for line in Path(log).read_text().splitlines():
        head, _, data = line.partition("#")
        t = float(head[1:head.index(")")]) if head.startswith("(") else None
        if t is None or not head.endswith(" " + BOOM_ID) or not t0 <= t <= t1:
            lines.append(line)
            continue
        b = bytearray.fromhex(data)
        raw = edit(t, int.from_bytes(b[0:4], "little"))
        if raw is not None:
            b[0:4] = raw.to_bytes(4, "little")
            lines.append(f"{head}#{b.hex().upper()}")
    Path(out).write_text("\n".join(lines) + "\n")
    return out


@pytest.mark.parametrize("moved, ok", [(0.8 * STILL_LIMIT, True), (1.1 * STILL_LIMIT, False)])
def test_still_limit_at_its_value(session, tmp_path, moved, ok):
    """Pose p01's boom frames all at one stroke but one, moved by 0.8 and
    by 1.1 times the --still limit: the first is still, the second is
    refused and the message says by how much it moved."""
    d, log, survey = session
    _, rs = rows(survey)
    t0, t1 = float(rs[0][1]), float(rs[0][2])
    base, mid = [], 0.5 * (t0 + t1)

    def edit(t, raw):
        base.append(base[0] if base else raw)
        return base[0] + (round(moved / 1e-5) if abs(t - mid) < 0.003 else 0)
    edited = edit_boom_in_window(log, tmp_path / "moved.log", t0, t1, edit)
    r = calibrate(edited, survey, tmp_path / "x.ini")
    if ok:
        assert r.returncode == 0, r.stderr
    else:
        refused(r, "pose p01: the machine was not still: the boom stroke",
                f"moved {moved * 1e3:.1f} mm", f"--still {STILL_LIMIT * 1e3:.1f} mm")


@pytest.mark.parametrize("gap, ok", [(0.7 * GAP_LIMIT, True), (1.2 * GAP_LIMIT, False)])
def test_gap_inside_a_window(session, tmp_path, gap, ok):
    """Pose p01's boom frames left out for a stretch in the middle of its
    window, the sensor's other frames there: a gap of 0.7 stale_after is
    taken, one of 1.2 is refused as not covering the window."""
    d, log, survey = session
    _, rs = rows(survey)
    t0, t1 = float(rs[0][1]), float(rs[0][2])
    mid = 0.5 * (t0 + t1)
    # the frames around the stretch are 5 ms apart: the gap is the
    # stretch plus one period at most
    stretch = gap - 0.005
    edited = edit_boom_in_window(log, tmp_path / "gap.log", t0, t1,
                                 lambda t, raw: None if mid < t < mid + stretch else raw)
    r = calibrate(edited, survey, tmp_path / "x.ini")
    if ok:
        assert r.returncode == 0, r.stderr
    else:
        refused(r, "pose p01: the boom cylinder's frames do not cover its window", "longest gap")


def test_refuses_a_blunder_and_names_its_pose(session, tmp_path):
    d, log, survey = session
    h, rs = rows(survey)
    rs[6][4] = f"{float(rs[6][4]) + 0.03:.6f}"   # 30 mm off in x
    r = calibrate(log, write_rows(tmp_path / "blunder.csv", h, rs), tmp_path / "x.ini")
    refused(r, "pose p07", "blunder")
    assert not (tmp_path / "x.ini").exists()


def test_refuses_a_window_the_log_does_not_cover(session, tmp_path):
    d, log, survey = session
    h, rs = rows(survey)
    lines = Path(log).read_text().split("\n")
    end = float(rs[-1][2])
    # the log cut half way through the last pose's window
    cut = [l for l in lines if l and float(l[1:l.index(")")]) < end - 1.0]
    short = tmp_path / "short.log"
    short.write_text("\n".join(cut) + "\n")
    r = calibrate(short, survey, tmp_path / "x.ini")
    refused(r, f"pose {rs[-1][0]}", "do not cover")
    # and a window after the end of the log altogether
    rs2 = [list(r_) for r_ in rs]
    rs2[-1][1], rs2[-1][2] = f"{end + 100:.6f}", f"{end + 101:.6f}"
    r = calibrate(log, write_rows(tmp_path / "late.csv", h, rs2), tmp_path / "x.ini")
    refused(r, f"pose {rs[-1][0]}", "no healthy")


def test_refuses_bad_survey_files(session, tmp_path):
    d, log, survey = session
    h, rs = rows(survey)
    r = calibrate(log, write_rows(tmp_path / "h.csv", "pose,x,y", rs), tmp_path / "x.ini")
    refused(r, "expected the header")
    bad = [list(x) for x in rs]
    bad[1][3] = "z"
    r = calibrate(log, write_rows(tmp_path / "p.csv", h, bad), tmp_path / "x.ini")
    refused(r, "point 'z'")


def test_help_lists_every_option_of_the_man_page():
    out = subprocess.run([str(CALIBRATE), "--help"], capture_output=True, text=True, check=True).stdout
    man = (ROOT / "docs" / "man" / "bucketd-calibrate.1").read_text().replace("\\-", "-")
    man = man[man.index(".SH OPTIONS"):man.index(".SH EXIT STATUS")]
    opts = set(re.findall(r"--([a-z][a-z-]+)", man))
    assert opts, "no options found in the man page"
    for o in opts:
        assert f"--{o}" in out, o
    for o in re.findall(r"--([a-z][a-z-]+)", out):
        assert o in opts, o


# ------------------------------------------------------------------ table
def table(seeds=(1501, 1502, 1503, 1504, 1505), poses=(10, 20, 30), clean=True, config=CONFIG):
    import tempfile
    print(f"{'clean' if clean else 'standard'} dig cycles, {DIG_DURATION:g} s each")
    print("| poses | machine | calibrated RMS | calibrated max | uncalibrated RMS | "
          "uncalibrated max | true configuration RMS / max |")
    print("|---:|---|---:|---:|---:|---:|---:|")
    for n in poses:
        res = []
        with tempfile.TemporaryDirectory() as tmp:
            for s in seeds:
                c, u, _, f = case(tmp, s, n, clean, config)
                res.append((s, c, u, f))
                print(f"| {n} | seed {s} | {rms(c) * 1e3:.2f} mm | {c.max() * 1e3:.2f} mm | "
                      f"{rms(u) * 1e3:.1f} mm | {u.max() * 1e3:.1f} mm | "
                      f"{rms(f) * 1e3:.2f} / {f.max() * 1e3:.2f} mm |", flush=True)
        c, u, f = (np.concatenate([r[i] for r in res]) for i in (1, 2, 3))
        print(f"| **{n}** | **all {len(seeds)}** | **{rms(c) * 1e3:.2f} mm** | **{c.max() * 1e3:.2f} mm** | "
              f"{rms(u) * 1e3:.1f} mm | {u.max() * 1e3:.1f} mm | {rms(f) * 1e3:.2f} / {f.max() * 1e3:.2f} mm |",
              flush=True)


if __name__ == "__main__":
    if "--table" in sys.argv:
        table()
        table(poses=(20,), clean=False)
    if "--table-backhoe" in sys.argv:
        table(seeds=tuple(range(2401, 2409)), poses=(20,), config=BACKHOE)

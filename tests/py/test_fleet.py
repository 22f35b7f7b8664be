# SPDX-License-Identifier: MIT
"""tools/fleet-replay: a small fleet's logs into the Parquet dataset.

Three short traces of two machines (tools/tracegen, 2 s each), one of
them again with corrupt lines in it, one log that is not a log at all,
and a MAP.csv that recalibrates one machine
(a configuration with another output rate) from the day of its second
log. Checked:
- the dataset's rows of each log equal that log replayed by bucketd with
  the configuration of its machine and day, decoded by hand with cantools
  (every column, every tick), in the partition of its machine and day;
- the bad log is reported as refused, the damaged one as ok with its
  corrupt lines counted, and the others complete;
- a second run, on an existing cluster (--scheduler, a loopback cluster
  started here), skips every log done and writes nothing new.
At most two Dask workers at a time.
"""
import datetime
import math
import os
import subprocess
from pathlib import Path

import cantools
import numpy as np
import pyarrow as pa
import pyarrow.dataset as pads
import pytest

from test_decode_table import columns, expected_rows

ROOT = Path(__file__).resolve().parents[2]
BUCKETD = ROOT / "build" / "bucketd"
FLEET = ROOT / "tools" / "fleet-replay"
CONF = ROOT / "etc" / "reference-machine.ini"
DAY = 86400
T0 = 1765584000  # 2025-12-13 00:00 UTC
# (machine, log, start, tracegen arguments)
LOGS = [("shovel-01", "a.log", T0, ["--scenario", "normal", "--seed", "11"]),
        ("shovel-02", "b.log", T0 + 3600, ["--scenario", "swing", "--swing", "--seed", "12"]),
        ("shovel-02", "c.log", T0 + DAY + 60, ["--scenario", "normal", "--seed", "13"])]


def fleet(args, **kw):
    return subprocess.run([str(FLEET), *args, "--no-progress"], capture_output=True, text=True,
                          timeout=600, **kw)


@pytest.fixture(scope="module")
def site(tmp_path_factory):
    d = tmp_path_factory.mktemp("fleet")
    logs = []
    for machine, name, start, extra in LOGS:
        (d / "logs" / machine).mkdir(parents=True, exist_ok=True)
        path = d / "logs" / machine / name
        subprocess.run([str(ROOT / "tools" / "tracegen"), "--duration", "2", "--start-time", str(start),
                        "-o", str(path), *extra], check=True, capture_output=True)
        logs.append(path)
    bad = d / "logs" / "shovel-01" / "broken.log"
    bad.write_bytes(bytes(range(256)) * 8)
    # a.log again with three corrupt lines: replayed, the lines counted
    lines = logs[0].read_text().splitlines(True)
    damaged = d / "logs" / "shovel-01" / "damaged.log"
    damaged.write_text("".join(lines[:50] + ["(17655840\n", "garbage\n"] + lines[50:99] + ["\x01\n"]
                               + lines[99:]))
    # shovel-02 recalibrated from the day of c.log: another output rate,
    # so that which configuration a log got shows in its rows.
    recal = d / "shovel-02-recal.ini"
    assert "[bus]" not in CONF.read_text()
    recal.write_text(CONF.read_text() + "\n[bus]\noutput_rate_hz = 100\n")
    day2 = datetime.datetime.fromtimestamp(T0 + DAY, datetime.timezone.utc).date()
    (d / "map.csv").write_text(f"machine,from,config\nshovel-02,{day2.isoformat()},shovel-02-recal.ini\n")
    out = d / "out"
    r = fleet([*map(str, logs), str(bad), str(damaged), "-c", str(CONF), "-o", str(out),
               "--configs", str(d / "map.csv"), "--workers", "2", "--stats", "--summary"])
    return {"dir": d, "logs": logs, "bad": bad, "damaged": damaged, "out": out, "run": r, "recal": recal}


def dataset(out):
    part = pads.partitioning(pa.schema([("machine", pa.string()), ("day", pa.date32())]), flavor="hive")
    return pads.dataset(str(out), format="parquet", partitioning=part).to_table()


def test_bad_log_is_refused_and_the_others_complete(site):
    r = site["run"]
    assert r.returncode == 1, r.stderr
    lines = r.stdout.splitlines()
    assert any(l.startswith("refused") and "shovel-01/broken.log" in l for l in lines), r.stdout
    for path in site["logs"]:
        assert any(l.startswith("ok") and f"{path.parent.name}/{path.name}" in l for l in lines), r.stdout
    assert any(l.startswith("ok") and "shovel-01/damaged.log" in l and "3 corrupt lines skipped" in l
               for l in lines), r.stdout
    assert "replay stats:" in r.stdout  # --stats
    assert "4 ok, 0 skipped, 1 refused" in r.stderr


def test_summary_has_every_log_and_machine(site):
    import pandas as pd

    logs = pd.read_csv(site["out"] / "_summary" / "logs.csv")
    machines = pd.read_csv(site["out"] / "_summary" / "machines.csv")
    assert sorted(logs["log"]) == ["a.log", "b.log", "c.log", "damaged.log"]
    assert sorted(machines["machine"]) == ["shovel-01", "shovel-02"]
    two = machines.set_index("machine").loc["shovel-02"]
    mine = logs[logs["machine"] == "shovel-02"]
    assert two["logs"] == 2 and math.isclose(two["tip_path_m"], mine["tip_path_m"].sum())
    assert (logs["tip_path_m"] > 0).all() and (logs["span_s"] > 1.5).all()
    # only b.log has the swing sensor, so only it has a 3-D path
    assert logs.set_index("log")["tip_path_3d_m"].notna().to_dict() == {"a.log": False, "b.log": True,
                                                                         "c.log": False, "damaged.log": False}


def test_rows_equal_a_replay_decoded_by_hand(site, tmp_path):
    db = cantools.database.load_file(str(ROOT / "dbc" / "bucketd.dbc"))
    cols = columns(db)
    table = dataset(site["out"])
    confs = {"a.log": CONF, "b.log": CONF, "c.log": site["recal"]}
    for path, (machine, name, start, _) in zip(site["logs"], LOGS):
        rep = subprocess.run([str(BUCKETD), "--replay", str(path), "-c", str(confs[name]), "-qqq"],
                             capture_output=True, text=True, check=True).stdout
        want = expected_rows(db, rep)
        mine = table.filter(pa.compute.equal(table["log"], name)).sort_by("Time").to_pylist()
        assert len(mine) == len(want) > 100, name
        day = datetime.datetime.fromtimestamp(start, datetime.timezone.utc).date()
        for row, stamp in zip(mine, sorted(want, key=float)):
            assert row["machine"] == machine and row["day"] == day
            sec, usec = stamp.split(".")
            assert row["Time"] == datetime.datetime.fromtimestamp(int(sec), datetime.timezone.utc) + \
                datetime.timedelta(microseconds=int(usec))
            tick = want[stamp]
            for col, msg, sig, scale in cols:
                if msg not in tick:
                    assert row[col] is None, (name, stamp, col)
                else:
                    assert math.isclose(row[col], tick[msg][sig] * scale, rel_tol=1e-12, abs_tol=1e-9), \
                        (name, stamp, col, row[col])
    # the recalibrated configuration's 100 Hz against the default 200 Hz
    n = {name: sum(1 for x in table["log"].to_pylist() if x == name) for name in ("b.log", "c.log")}
    assert n["c.log"] < 0.6 * n["b.log"]
    a = sum(1 for x in table["log"].to_pylist() if x == "a.log")
    damaged = sum(1 for x in table["log"].to_pylist() if x == "damaged.log")
    assert 0.9 * a < damaged <= a  # the corrupt lines cost a few ticks at most
    assert len(table) == sum(n.values()) + a + damaged


def test_rerun_on_a_cluster_skips_what_is_done(site):
    from distributed import LocalCluster

    before = sorted((p, p.stat().st_mtime_ns) for p in site["out"].rglob("*.parquet"))
    assert before
    # A cluster of one worker thread in this process (quick to start),
    # reached over TCP on the loopback interface like any other.
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=False, protocol="tcp://",
                      host="127.0.0.1", dashboard_address="127.0.0.1:0") as cluster:
        assert cluster.scheduler_address.startswith("tcp://127.0.0.1:")
        r = fleet([*map(str, site["logs"]), str(site["bad"]), str(site["damaged"]), "-c", str(CONF),
                   "-o", str(site["out"]),
                   "--configs", str(site["dir"] / "map.csv"), "--scheduler", cluster.scheduler_address])
    assert "0 ok, 4 skipped, 1 refused" in r.stderr, r.stdout + r.stderr
    assert sorted((p, p.stat().st_mtime_ns) for p in site["out"].rglob("*.parquet")) == before


def test_usage_errors(tmp_path):
    r = fleet(["x.log", "-o", str(tmp_path)])
    assert r.returncode == 2 and "-c" in r.stderr
    r = fleet(["x.log", "-c", str(CONF), "-o", str(tmp_path), "--workers", "0"])
    assert r.returncode == 2
    bad_map = tmp_path / "map.csv"
    bad_map.write_text("machine,from,config\nshovel-01,yesterday,x.ini\n")
    r = fleet(["x.log", "-c", str(CONF), "-o", str(tmp_path), "--configs", str(bad_map)])
    assert r.returncode == 1 and "map.csv:2" in r.stderr


# ------------------------------------------------------------ summaries

def truth_digs(truth):
    """Times at which the truth's crowd phases begin (the dig), the log's
    first row included when it is in one."""
    crowd = truth["phase"].to_numpy() == "crowd"
    begins = crowd.copy()
    begins[1:] &= ~crowd[:-1]
    return truth["time"].to_numpy()[begins]


@pytest.fixture(scope="module")
def summarized(tmp_path_factory):
    """Two cycle traces (normal and through the bucket toggle, fixed
    seeds) replayed into a dataset without Dask and summarised."""
    from fleet import cycles, job

    d = tmp_path_factory.mktemp("cycles")
    got = {}
    for scenario, seconds, seed in (("normal", 75, 21), ("toggle", 35, 22)):
        log = d / "m" / f"{scenario}.log"
        log.parent.mkdir(exist_ok=True)
        subprocess.run([str(ROOT / "tools" / "tracegen"), "--scenario", scenario, "--duration", str(seconds),
                        "--seed", str(seed), "-o", str(log)], check=True, capture_output=True)
        r = job.replay_log(str(log), "m", str(CONF), {}, str(d / "out"), str(BUCKETD),
                           str(ROOT / "build" / "bucketd-decode"))
        assert r["status"] == "ok", r
        s, c = cycles.summarize_files(str(d / "out"), r["files"])
        got[scenario] = (s, c, cycles.read_log(str(d / "out"), r["files"]), log)
    return got


def test_cycles_and_path_follow_the_truth(summarized):
    import pandas as pd

    s, c, rows, log = summarized["normal"]
    truth = pd.read_csv(log.with_suffix(".truth.csv"))
    digs = truth_digs(truth)
    assert len(digs) >= 3
    assert abs(s["digs"] - len(digs)) <= 1, (s, digs)
    assert s["cycles"] >= 1 and len(c) == s["cycles"]
    want = np.median(np.diff(digs[1:]))  # the first is the log's start
    assert abs(s["cycle_s_median"] - want) < 0.05 * want, (c, np.diff(digs))
    # the path over the valid ticks' span, from the truth's 200 Hz samples
    t0, t1 = rows.loc[rows["BucketTip.Valid"] == 1, "Time"].agg(["min", "max"])
    span = truth[(truth["time"] >= t0) & (truth["time"] <= t1)]
    path = float(np.hypot(np.diff(span["tip_x"]), np.diff(span["tip_y"])).sum())
    assert abs(s["tip_path_m"] - path) < 0.01 * path, (s["tip_path_m"], path)


def test_singular_and_distorted_times_are_the_flagged_ticks(summarized):
    for scenario in ("normal", "toggle"):
        s, _, rows, _ = summarized[scenario]
        status = rows[rows["Singular"].notna()].sort_values("Time")
        period = float(np.median(np.diff(status["Time"])))
        assert abs(s["singular_s"] - period * int((status["Singular"] == 1).sum())) <= 2 * period
        pos = rows[rows["BoomAngle"].notna()].sort_values("Time")
        step = float(np.median(np.diff(pos["Time"])))
        assert abs(s["distorted_s"] - step * int((pos["BucketAngles.Distorted"] == 1).sum())) <= 2 * step
    assert summarized["toggle"][0]["singular_s"] > 0
    assert summarized["normal"][0]["singular_s"] == 0


def test_the_docs_example_reads_the_dataset(site, capsys):
    """docs/fleet.md's pandas example, run on this dataset."""
    text = (ROOT / "docs" / "fleet.md").read_text()
    code = text.split("```python\n", 1)[1].split("```", 1)[0]
    assert 'OUT = "fleet-out"' in code
    exec(compile(code.replace('OUT = "fleet-out"', f'OUT = {str(site["out"])!r}'), "docs/fleet.md", "exec"), {})
    out = capsys.readouterr().out
    assert "{b'unit': b's'}" in out and "shovel-02" in out and "sigma_min" in out

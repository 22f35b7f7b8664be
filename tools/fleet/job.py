# SPDX-License-Identifier: MIT
"""One log of a fleet: replayed by bucketd, decoded into Arrow, written
into the Parquet dataset. A pure function of the log, its configuration
and the programs: what a Dask worker runs (tools/fleet/cli.py submits it).

replay_log() never raises for a bad log: it returns a result whose status
is "ok", "skipped" (done before with this log and configuration) or
"refused" with the reason, and bucketd's --stats text.
"""
import csv
import datetime
import hashlib
import io
import json
import os
import re
import subprocess
import tempfile
import time
from pathlib import Path

import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.csv as pacsv
import pyarrow.dataset as pads

MANIFEST = "_manifest"          # under OUT; "_" hides it from dataset readers
STAMP = re.compile(rb"^\s*\((\d+)\.(\d+)\)")
ARROW_TYPES = {"integer": pa.int64(), "real": pa.float64()}


def file_hash(path, chunk=1 << 20):
    h = hashlib.sha256()
    with open(path, "rb") as f:
        while True:
            b = f.read(chunk)
            if not b:
                return h.hexdigest()
            h.update(b)


def first_time(path, max_lines=10000):
    """The first time stamp of a candump -l log (s since the epoch), or None."""
    with open(path, "rb") as f:
        for i, line in enumerate(f):
            m = STAMP.match(line)
            if m:
                return int(m.group(1))
            if i >= max_lines:
                return None
    return None


def read_map(path):
    """MAP.csv: machine,from,config rows (from: YYYY-MM-DD, the first day
    the configuration holds; config relative to MAP.csv's directory).
    Returns {machine: [(date, config path), ...] sorted by date}."""
    base = Path(path).resolve().parent
    out = {}
    with open(path, newline="") as f:
        for n, row in enumerate(csv.DictReader(f), start=2):
            try:
                day = datetime.date.fromisoformat(row["from"].strip())
                conf = (base / row["config"].strip()).resolve()
                machine = row["machine"].strip()
            except (KeyError, ValueError, AttributeError) as e:
                raise ValueError(f"{path}:{n}: expected machine,from,config with from as YYYY-MM-DD ({e})")
            out.setdefault(machine, []).append((day, str(conf)))
    for rows in out.values():
        rows.sort()
    return out


def pick_config(machine, day, default, conf_map):
    """The configuration of machine on day: the MAP row with the latest
    date not after day, else the default."""
    conf = default
    for since, path in conf_map.get(machine, []):
        if since <= day:
            conf = path
    return conf


def program_version(exe):
    r = subprocess.run([exe, "--version"], capture_output=True, text=True)
    return r.stdout.strip()


def columns(decode):
    """The table's schema from bucketd-decode --columns: [(name, unit, type)]."""
    r = subprocess.run([decode, "--columns"], capture_output=True, text=True, check=True)
    rows = list(csv.reader(io.StringIO(r.stdout)))
    return [tuple(x) for x in rows[1:]]


def arrow_schema(cols):
    """The dataset's schema: the decoder's columns (Time as UTC
    microseconds, units in the fields' metadata), then machine and log,
    and day, the partition key."""
    fields = []
    for name, unit, kind in cols:
        meta = {"unit": unit} if unit else None
        if name == "Time":
            fields.append(pa.field(name, pa.timestamp("us", tz="UTC"), metadata=meta))
        else:
            fields.append(pa.field(name, ARROW_TYPES[kind], metadata=meta))
    fields += [pa.field("machine", pa.string()), pa.field("log", pa.string()),
               pa.field("day", pa.date32())]
    return pa.schema(fields)


def _batches(stream, cols, schema, machine, log_name, counts):
    """The decoder's CSV as record batches of the dataset's schema."""
    types = {n: (pa.float64() if n == "Time" else ARROW_TYPES[k]) for n, _, k in cols}
    reader = pacsv.open_csv(stream, read_options=pacsv.ReadOptions(block_size=1 << 22, use_threads=False),
                            convert_options=pacsv.ConvertOptions(column_types=types))
    for batch in reader:
        n = batch.num_rows
        if not n:
            continue
        us = pc.cast(pc.round(pc.multiply(batch.column("Time"), 1e6)), pa.int64())
        t = pc.cast(us, pa.timestamp("us", tz="UTC"))
        arrays = [t] + [batch.column(name) for name, _, _ in cols[1:]]
        arrays += [pa.array([machine] * n, pa.string()), pa.array([log_name] * n, pa.string()),
                   pc.cast(pc.cast(t, pa.timestamp("us")), pa.date32())]
        counts["rows"] += n
        yield pa.RecordBatch.from_arrays(arrays, schema=schema)


def _remove_outputs(out, manifest):
    for rel in manifest.get("files", []):
        try:
            (Path(out) / rel).unlink()
        except FileNotFoundError:
            pass


def _refused(base, reason, stats=""):
    return dict(base, status="refused", reason=reason, stats=stats)


def _replay_and_write(base, log, conf, out, bucketd, decode, key):
    """bucketd --replay | bucketd-decode --format csv | Parquet."""
    cols = columns(decode)
    schema = arrow_schema(cols)
    counts = {"rows": 0}
    with tempfile.TemporaryFile() as err:
        rp = subprocess.Popen([bucketd, "--replay", log, "-c", conf, "--stats", "-q"],
                              stdout=subprocess.PIPE, stderr=err)
        dp = subprocess.Popen([decode, "--format", "csv", "-"], stdin=rp.stdout,
                              stdout=subprocess.PIPE, stderr=subprocess.DEVNULL)
        rp.stdout.close()
        written = []
        try:
            reader = pa.RecordBatchReader.from_batches(
                schema, _batches(dp.stdout, cols, schema, base["machine"], base["log"], counts))
            pads.write_dataset(reader, out, format="parquet", partitioning=["machine", "day"],
                               partitioning_flavor="hive", basename_template=key + "-{i}.parquet",
                               existing_data_behavior="overwrite_or_ignore",
                               file_visitor=lambda f: written.append(os.path.relpath(f.path, out)))
            broken = None
        except (pa.ArrowInvalid, OSError) as e:
            broken = str(e).splitlines()[0]
        dp.stdout.close()
        rc_d, rc_r = dp.wait(), rp.wait()
        err.seek(0)
        stats = err.read().decode(errors="replace")
    return cols, counts["rows"], written, stats, (rc_r, rc_d, broken)


def stats_figures(stats):
    """The figures of bucketd's --stats that say whether a log was usable."""
    def grab(pattern):
        m = re.search(pattern, stats)
        return int(m.group(1)) if m else None
    return {"lines": grab(r"lines\s+(\d+)"), "corrupt": grab(r"(\d+) corrupt"),
            "frames_fed": grab(r"frames in\s+(\d+) fed"), "ticks": grab(r"ticks\s+(\d+)")}


def replay_log(log, machine, default_conf, conf_map, out, bucketd, decode):
    """Replay one log into the dataset at out; see the module's text. The
    result's "seconds" is the wall time this took on the worker."""
    t0 = time.perf_counter()
    r = _replay_log(log, machine, default_conf, conf_map, out, bucketd, decode)
    r["seconds"] = round(time.perf_counter() - t0, 3)
    return r


def _replay_log(log, machine, default_conf, conf_map, out, bucketd, decode):
    log = str(Path(log).resolve())
    base = {"log": os.path.basename(log), "path": log, "machine": machine}
    try:
        start = first_time(log)
    except OSError as e:
        return _refused(base, f"cannot read: {e.strerror}")
    if start is None:
        return _refused(base, "no candump -l time stamp in its first lines: not a candump log")
    day = datetime.datetime.fromtimestamp(start, datetime.timezone.utc).date()
    conf = pick_config(machine, day, default_conf, conf_map)
    base["config"] = conf
    try:
        log_key = file_hash(log)
        conf_key = hashlib.sha256(Path(conf).read_bytes() + program_version(bucketd).encode()).hexdigest()
    except OSError as e:
        return _refused(base, f"{e.filename}: {e.strerror}")
    # The same bytes under two machines are two logs of the dataset.
    key = hashlib.sha256(f"{machine}\n{log_key}".encode()).hexdigest()[:24]
    mpath = Path(out) / MANIFEST / f"{key}.json"
    old = json.loads(mpath.read_text()) if mpath.exists() else None
    if old and old.get("config_key") == conf_key:
        return dict(base, status="skipped", reason="done before", rows=old.get("rows"),
                    stats=old.get("stats", ""), files=old.get("files", []))
    if old:
        _remove_outputs(out, old)
        mpath.unlink()
    cols, rows, written, stats, (rc_r, rc_d, broken) = _replay_and_write(
        base, log, conf, out, bucketd, decode, key)
    fig = stats_figures(stats)
    reason = None
    if rc_r != 0:
        lines = [l for l in stats.splitlines() if l.strip() and not l.startswith(" ")]
        reason = f"bucketd exit {rc_r}: " + (lines[-1] if lines else "no message")
    elif broken or rc_d != 0:
        reason = f"decoding failed: {broken or f'bucketd-decode exit {rc_d}'}"
    elif not fig["frames_fed"]:
        reason = f"no frames: {fig['corrupt']} of {fig['lines']} lines corrupt"
    elif rows == 0:
        reason = "no output ticks"
    if reason:
        _remove_outputs(out, {"files": written})
        return _refused(base, reason, stats)
    result = dict(base, status="ok", rows=rows, corrupt=fig["corrupt"], stats=stats,
                  day=str(day), config_key=conf_key, log_key=log_key, files=sorted(written))
    mpath.parent.mkdir(parents=True, exist_ok=True)
    tmp = mpath.with_suffix(".tmp")
    tmp.write_text(json.dumps(result, indent=1))
    os.replace(tmp, mpath)
    return result

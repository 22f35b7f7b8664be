# SPDX-License-Identifier: MIT
"""fleet-replay - replay a fleet's gateway logs on Dask into one Parquet
dataset (docs/fleet.md).

  fleet-replay LOG... -c CONF -o OUT [--configs MAP.csv]
               [--scheduler ADDRESS] [--workers N]

Each LOG (a candump -l log of one machine; the machine is the name of the
directory it is in) is replayed by bucketd --replay with the configuration
MAP.csv names for that machine on the log's first day (CONF where it names
none), decoded by bucketd-decode --format csv, and written to OUT as Parquet,
partitioned machine=NAME/day=YYYY-MM-DD (hive style). A log already done
with the same content and configuration is skipped (OUT/_manifest).
"""
import argparse
import logging
import os
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def parse_args(argv):
    p = argparse.ArgumentParser(prog="fleet-replay", description=__doc__.split("\n\n")[0])
    p.add_argument("logs", nargs="+", metavar="LOG", help="candump -l logs, in a directory named after their machine")
    p.add_argument("-c", "--config", required=True, metavar="CONF",
                   help="the configuration of a machine (and day) MAP.csv does not name")
    p.add_argument("-o", "--output", required=True, metavar="OUT", help="the Parquet dataset's directory")
    p.add_argument("--configs", metavar="MAP.csv",
                   help="CSV machine,from,config: the configuration of a machine from that date on")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="run on this existing Dask cluster (tcp://host:8786) instead of a local one")
    p.add_argument("--workers", type=int, metavar="N", default=None,
                   help="local cluster: N worker processes (default: the cores)")
    p.add_argument("--build", metavar="DIR", default=str(ROOT / "build"),
                   help="where bucketd and bucketd-decode are (default: the tree's build/)")
    p.add_argument("--summary", action="store_true",
                   help="then summarise each log and machine (dig cycles, time singular and Distorted, "
                        "tip path) into OUT/_summary/")
    p.add_argument("--stats", action="store_true", help="print bucketd's --stats of each log under its line")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    a = p.parse_args(argv)
    if a.workers is not None and a.workers < 1:
        p.error("--workers: expected a positive number")
    if a.scheduler and a.workers is not None:
        p.error("--workers is for the local cluster; an existing cluster has its own workers")
    return a


def machine_of(log):
    return Path(log).resolve().parent.name


def start_client(a):
    """A client of the cluster at --scheduler, or of a local cluster on the
    loopback interface only, one single-threaded process per worker."""
    from distributed import Client, LocalCluster

    if a.scheduler:
        return Client(a.scheduler), None
    n = a.workers or os.cpu_count() or 1
    cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, host="127.0.0.1",
                           dashboard_address="127.0.0.1:0", silence_logs=logging.CRITICAL)
    return Client(cluster), cluster


def line(r):
    """One result as a line: status, machine/log, then rows or the reason."""
    where = f"{r['machine']}/{r['log']}"
    if r["status"] == "ok":
        extra = f"{r['rows']} rows" + (f", {r['corrupt']} corrupt lines skipped" if r.get("corrupt") else "")
    elif r["status"] == "skipped":
        extra = f"{r['reason']} ({r.get('rows')} rows)"
    else:
        extra = r["reason"]
    return f"{r['status']:8} {where}: {extra}"


def run(a, out=sys.stdout, client=None):
    """Replay a.logs; the results, one dict per log. With client, on its
    cluster (left open); else on the cluster start_client() makes."""
    from distributed import as_completed
    from tqdm import tqdm

    from fleet import job

    conf = str(Path(a.config).resolve())
    conf_map = job.read_map(a.configs) if a.configs else {}
    outdir = str(Path(a.output).resolve())
    Path(outdir).mkdir(parents=True, exist_ok=True)
    bucketd, decode = str(Path(a.build, "bucketd").resolve()), str(Path(a.build, "bucketd-decode").resolve())
    cluster = own = None
    if client is None:
        client, cluster = start_client(a)
        own = client
    results = []
    try:
        futures = {client.submit(job.replay_log, str(log), machine_of(log), conf, conf_map, outdir,
                                 bucketd, decode, pure=False): str(log) for log in a.logs}
        bar = tqdm(total=len(futures), unit="log", disable=a.no_progress, file=sys.stderr)
        for fut in as_completed(futures):
            try:
                r = fut.result()
            except Exception as e:  # a worker lost, an error in the job itself
                log = futures[fut]
                r = {"status": "refused", "log": os.path.basename(log), "machine": machine_of(log),
                     "reason": f"{type(e).__name__}: {e}", "stats": ""}
            results.append(r)
            bar.write(line(r), file=out)
            if a.stats and r.get("stats"):
                bar.write("".join("    " + l for l in r["stats"].splitlines(True)).rstrip("\n"), file=out)
            bar.update()
        bar.close()
        if a.summary:
            write_summary(client, outdir, results, out)
    finally:
        if own:
            own.close()
        if cluster:
            cluster.close()
    return results


def write_summary(client, outdir, results, out):
    """OUT/_summary/logs.csv and machines.csv (tools/fleet/cycles.py),
    each log's summary computed on the cluster; machines printed."""
    import pandas as pd

    from fleet import cycles

    done = [r for r in results if r["status"] in ("ok", "skipped") and r.get("files")]
    futures = [client.submit(cycles.summarize_files, outdir, r["files"], pure=False) for r in done]
    rows, cycle_lists = [], {}
    for r, (s, c) in zip(done, client.gather(futures)):
        rows.append(dict(machine=r["machine"], log=r["log"], **s))
        cycle_lists[(r["machine"], r["log"])] = c
    logs = pd.DataFrame(rows)
    machines = cycles.per_machine(logs, cycle_lists) if rows else pd.DataFrame()
    d = Path(outdir) / "_summary"
    d.mkdir(exist_ok=True)
    logs.to_csv(d / "logs.csv", index=False)
    machines.to_csv(d / "machines.csv", index=False)
    print(f"summary: {d}/logs.csv, {d}/machines.csv", file=out)
    if rows:
        print(machines.to_string(index=False, float_format=lambda v: f"{v:.1f}"), file=out)


def summary(results):
    n = {s: sum(r["status"] == s for r in results) for s in ("ok", "skipped", "refused")}
    return f"fleet-replay: {n['ok']} ok, {n['skipped']} skipped, {n['refused']} refused"


def main(argv=None):
    a = parse_args(sys.argv[1:] if argv is None else argv)
    for exe in ("bucketd", "bucketd-decode"):
        if not os.access(Path(a.build, exe), os.X_OK):
            print(f"fleet-replay: {Path(a.build, exe)} missing (make)", file=sys.stderr)
            return 1
    try:
        results = run(a)
    except (OSError, ValueError) as e:
        print(f"fleet-replay: {e}", file=sys.stderr)
        return 1
    print(summary(results), file=sys.stderr)
    return 1 if any(r["status"] == "refused" for r in results) else 0

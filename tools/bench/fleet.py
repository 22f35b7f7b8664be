# SPDX-License-Identifier: MIT
"""bench.fleet BUILD - `make bench`, fleet part: tools/fleet-replay's
throughput in logs per second with 1 and 2 local Dask workers, and what
the scaling says about a cluster. A figure, never a test.

  PYTHONPATH=tools .venv/bin/python -m bench.fleet build

The logs (BENCH_FLEET_LOGS, default 8, of BENCH_FLEET_SECONDS, default 120
s of normal cycles each, distinct seeds) are generated once and cached in
BUILD/bench-data/fleet. Each worker count replays all of them into a fresh
dataset on a cluster already started (its start is timed apart: a fixed
cost per run, not per log). The serial line is bucketd --replay |
bucketd-decode alone per log, without Dask or Parquet: the floor of the
work per log.
"""
import io
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
CONF = ROOT / "etc" / "reference-machine.ini"


def make_logs(data, n, seconds):
    logs = []
    for i in range(n):
        path = data / f"machine-{i % 4:02d}" / f"log-{seconds}s-{i:02d}.log"
        if not path.exists():
            path.parent.mkdir(parents=True, exist_ok=True)
            subprocess.run([str(ROOT / "tools" / "tracegen"), "--scenario", "normal", "--duration",
                            str(seconds), "--seed", str(100 + i), "--start-time",
                            str(1765584000 + 86400 * i), "-o", str(path)],
                           check=True, capture_output=True)
        logs.append(path)
    return logs


def serial(build, logs):
    t = time.perf_counter()
    for log in logs:
        rp = subprocess.Popen([str(build / "bucketd"), "--replay", str(log), "-c", str(CONF), "-qqq"],
                              stdout=subprocess.PIPE)
        subprocess.run([str(build / "bucketd-decode"), "--format", "csv", "-"], stdin=rp.stdout,
                       stdout=subprocess.DEVNULL, check=True)
        rp.stdout.close()
        rp.wait()
    return time.perf_counter() - t


def on_cluster(build, logs, workers):
    from distributed import Client, LocalCluster

    from fleet import cli

    out = Path(tempfile.mkdtemp(prefix="bench-fleet-"))
    try:
        t0 = time.perf_counter()
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, host="127.0.0.1",
                               dashboard_address="127.0.0.1:0", silence_logs=50)
        client = Client(cluster)
        t1 = time.perf_counter()
        a = cli.parse_args([*map(str, logs), "-c", str(CONF), "-o", str(out), "--build", str(build),
                            "--no-progress"])
        results = cli.run(a, out=io.StringIO(), client=client)
        t2 = time.perf_counter()
        client.close()
        cluster.close()
    finally:
        shutil.rmtree(out, ignore_errors=True)
    bad = [r for r in results if r["status"] != "ok"]
    if bad:
        raise SystemExit(f"bench.fleet: {len(bad)} logs not ok: {bad[0].get('reason')}")
    return t1 - t0, t2 - t1, sum(r["seconds"] for r in results) / len(results)


def main(argv):
    build = Path(argv[1] if len(argv) > 1 else "build").resolve()
    n = int(os.environ.get("BENCH_FLEET_LOGS", "8"))
    seconds = int(os.environ.get("BENCH_FLEET_SECONDS", "120"))
    logs = make_logs(build / "bench-data" / "fleet", n, seconds)
    span = n * seconds
    t_serial = serial(build, logs)
    print(f"{n} logs of {seconds} s (normal cycles, 200 Hz), {os.cpu_count()} cores")
    print(f"  serial replay | decode, no Dask:  {n / t_serial:6.2f} logs/s  "
          f"({span / t_serial:6.0f}x real time)")
    rate = {}
    for w in (1, 2):
        start, t, per_log = on_cluster(build, logs, w)
        rate[w] = n / t
        print(f"  fleet-replay, {w} worker{'s' if w > 1 else ' '}:       {rate[w]:6.2f} logs/s  "
              f"({span / t:6.0f}x real time; {per_log:.2f} s per log on a worker; "
              f"cluster start {start:.1f} s)")
    speedup = rate[2] / rate[1]
    print(f"  2 workers / 1: {speedup:.2f}x (parallel efficiency {speedup / 2:.0%}); "
          f"Dask + Parquet per log: {1 / rate[1] - t_serial / n:+.3f} s over the serial replay")
    # 50 machines for a year, at the measured single-worker rate
    core_h = 50 * 365 * 86400 / (seconds * rate[1]) / 3600
    print(f"  50 machines x 1 year at the 1-worker rate: {core_h:.0f} core-hours; "
          f"on W cores at this efficiency about {core_h / (speedup / 2):.0f} / W hours")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))

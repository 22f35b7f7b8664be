# SPDX-License-Identifier: MIT
"""Instructions per whole replay tick of bucketd, under callgrind.

    python -m bench.replay_tick_ir BUCKETD CONFIG BUDGETS [--check]

Each "tick" row of BUDGETS (tests/bench/budgets.txt: "tick TRACE budget
goal") names a trace, replayed with its configuration: NAME.ini beside
TRACE when there is one (a regression trace's own machine, as
tests/traces/trace-args.sh chooses), else CONFIG. bucketd --replay TRACE
and bucketd --replay of an empty file run under callgrind with that
configuration; the difference of their main() inclusive counts (start-up
cancels), divided by the ticks the replay ran (--stats of a run outside
valgrind), is the whole tick: parsing its input lines, the scheduler, the
engine with the tracker, formatting and writing its outputs. Instruction
counts repeat exactly on a shared machine. With --check the exit status
is 1 when a figure exceeds its budget by more than tracker_ir.TOLERANCE.

Each "frame" row ("frame KIND TRACE budget goal") is the cost of one
frame a J1939 peer sends: TRACE with 5,000 frames of KIND merged in at
1 kHz from its second 2 (flood_frames()), replayed at the default log
level so that every note it causes is formatted and written, less TRACE
alone (each with TRACE's configuration, as a tick row's), over the 5,000
frames. KIND: "defend", a lower-priority NAME
claiming bucketd's address (each claim defended); "storm", 400 NAMEs
claiming addresses 0-127 in turn (each claim noted as taken).
"""
import os
import re
import subprocess
import sys
import tempfile

from .callgrind_shares import inclusive
from .tracker_ir import TOLERANCE


def read_tick_rows(budgets):
    rows = []
    with open(budgets, encoding="utf-8") as f:
        for line in f:
            words = line.split("#", 1)[0].split()
            if words and words[0] == "tick":
                rows.append((words[1], int(words[2]), None if words[3] == "-" else int(words[3])))
    if not rows:
        raise SystemExit(f"replay_tick_ir: {budgets} has no tick row")
    return rows


def trace_config(trace, config):
    """The configuration TRACE replays with: NAME.ini beside it, else config."""
    beside = os.path.splitext(trace)[0] + ".ini"
    return beside if os.path.exists(beside) else config


def read_frame_rows(budgets):
    rows = []
    with open(budgets, encoding="utf-8") as f:
        for line in f:
            words = line.split("#", 1)[0].split()
            if words and words[0] == "frame":
                rows.append((words[1], words[2], int(words[3]),
                             None if words[4] == "-" else int(words[4])))
    return rows


FLOOD_FRAMES = 5000


def flood_frames(kind, t0):
    """The frames of a flood of KIND from t0 + 2 s, candump lines."""
    out = []
    for i in range(FLOOD_FRAMES):
        t = t0 + 2 + i / 1000 + 0.0002
        if kind == "defend":
            name, sa = 0xC000FF0000000009, 0xB0
        else:
            name, sa = 0x8000FF0000000000 + (i * 7919) % 400 * 0x10001, i % 128
        data = name.to_bytes(8, "little").hex().upper()
        out.append((t, f"({t:.6f}) vcan0 18EEFF{sa:02X}#{data}\n"))
    return out


def merged_trace(trace, kind, path):
    lines = []
    with open(trace, encoding="utf-8") as f:
        for line in f:
            if line.startswith("("):
                lines.append((float(line[1:line.index(")")]), line))
    lines += flood_frames(kind, lines[0][0])
    lines.sort(key=lambda x: x[0])
    with open(path, "w", encoding="utf-8") as f:
        f.writelines(line for _, line in lines)


def main_ir(bucketd, config, trace, tmp, quiet="-qqq"):
    """main()'s inclusive instructions of bucketd --replay TRACE. An empty
    log (the start-up measure) is refused with exit status 1, by design
    (bucketd(8): a replay that reads no line exits non-zero); any other
    status is an error."""
    out = os.path.join(tmp, "callgrind.out")
    r = subprocess.run(["valgrind", "--tool=callgrind", f"--callgrind-out-file={out}",
                        bucketd, "-c", config, "--replay", trace] + ([quiet] if quiet else []),
                       stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    empty = os.path.getsize(trace) == 0
    if r.returncode not in ((0, 1) if empty else (0,)):
        raise subprocess.CalledProcessError(r.returncode, r.args)
    return inclusive(out).get("main", 0)


def frame_rows(bucketd, config, budgets, tmp):
    """(ok, report lines) of the frame rows."""
    ok, report = True, []
    for kind, trace, budget, goal in read_frame_rows(budgets):
        flood = os.path.join(tmp, f"{kind}.log")
        merged_trace(trace, kind, flood)
        cfg = trace_config(trace, config)
        per = (main_ir(bucketd, cfg, flood, tmp, None) -
               main_ir(bucketd, cfg, trace, tmp, None)) / FLOOD_FRAMES
        limit = budget * (1 + TOLERANCE)
        verdict = "ok" if per <= limit else "FAIL: over budget"
        if goal is not None and per > goal:
            verdict += " (goal not met)"
        ok &= per <= limit
        report.append(f"  one {kind} claim frame ({trace}): {per:,.0f} instructions/frame; "
                      f"budget {budget:,}, limit {limit:,.0f}, "
                      f"goal {'-' if goal is None else f'{goal:,}'}: {verdict}")
    return ok, report


def ticks(bucketd, config, trace):
    err = subprocess.run([bucketd, "-c", config, "--replay", trace, "--stats", "-qqq"],
                         stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                         check=True).stderr
    m = re.search(r"^\s*ticks\s+(\d+)", err, re.M)
    return int(m.group(1)) if m else 0


def tick_row(bucketd, config, trace, budget, goal, tmp):
    """(ok, report line) of one tick row; ok None when it measured nothing."""
    config = trace_config(trace, config)
    empty = os.path.join(tmp, "empty.log")
    open(empty, "w").close()
    whole, start = main_ir(bucketd, config, trace, tmp), main_ir(bucketd, config, empty, tmp)
    n = ticks(bucketd, config, trace)
    if not whole or not start or not n:
        return None, f"replay_tick_ir: {trace}: no main() in a profile, or no ticks"
    per = (whole - start) / n
    limit = budget * (1 + TOLERANCE)
    verdict = "ok" if per <= limit else "FAIL: over budget"
    if goal is not None and per > goal:
        verdict += " (goal not met)"
    return per <= limit, (f"  whole replay tick ({trace}, {n} ticks): {per:,.0f} instructions/tick "
                          f"(start-up {start:,} excluded); budget {budget:,}, limit {limit:,.0f}, "
                          f"goal {'-' if goal is None else f'{goal:,}'}: {verdict}")


def main(argv=None):
    argv = sys.argv[1:] if argv is None else argv
    check = "--check" in argv
    argv = [a for a in argv if a != "--check"]
    if len(argv) != 3:
        print(__doc__, file=sys.stderr)
        return 2
    bucketd, config, budgets = argv
    ok = True
    with tempfile.TemporaryDirectory() as tmp:
        for trace, budget, goal in read_tick_rows(budgets):
            row_ok, line = tick_row(bucketd, config, trace, budget, goal, tmp)
            if row_ok is None:
                print(line, file=sys.stderr)
                return 1
            ok &= row_ok
            print(line)
        frames_ok, frame_report = frame_rows(bucketd, config, budgets, tmp)
    for line in frame_report:
        print(line)
    return 1 if check and not (ok and frames_ok) else 0


if __name__ == "__main__":
    sys.exit(main())

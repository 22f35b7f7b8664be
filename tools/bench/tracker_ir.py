# SPDX-License-Identifier: MIT
"""Instructions per tracker step, from a callgrind profile of bench_tracker --ir.

    tracker_ir.py CALLGRIND.OUT
    tracker_ir.py --check BUDGETS CALLGRIND.OUT

With --check, each path of BUDGETS (tests/bench/budgets.txt: "path budget
goal" rows) is compared with its figure: the exit status is 1 when one
exceeds its budget by more than 2 % or is missing.

bench_tracker --ir makes every step of a case through a wrapper named after
the case (ir_alg1, ir_alg23, ir_alg23_singular, ...). callgrind_annotate's
call-tree lines give each wrapper's inclusive instruction count and its
number of calls; their ratio is the instructions per step, which repeats
exactly on a shared machine where times do not.
"""
import re
import subprocess
import sys

ROW = re.compile(r"^\s*([\d,]+)\s+\(\s*[\d.]+%\)\s+=>\s+\S+:(ir_\w+)\s+\(([\d,]+)x\)")


def annotate(path, *options):
    """callgrind_annotate's inclusive listing of every function of a
    profile, as text."""
    return subprocess.run(["callgrind_annotate", "--inclusive=yes", *options, "--threshold=100", path],
                          capture_output=True, text=True, check=True).stdout


def per_step(path):
    got = {}
    for line in annotate(path, "--tree=calling").splitlines():
        m = ROW.match(line)
        if m:
            ir, name, calls = (int(m.group(1).replace(",", "")), m.group(2),
                               int(m.group(3).replace(",", "")))
            got[name] = (ir, calls)
    return got


TOLERANCE = 0.02


def read_budgets(path):
    """[(path, budget, goal or None)] and the step count of a budgets file."""
    rows, steps = [], None
    with open(path, encoding="utf-8") as f:
        for line in f:
            words = line.split("#", 1)[0].split()
            if not words:
                continue
            if words[0] == "steps":
                steps = int(words[1])
                continue
            if words[0] in ("tick", "frame"):  # bench/replay_tick_ir.py's rows
                continue
            rows.append((words[0], int(words[1]), None if words[2] == "-" else int(words[2])))
    return rows, steps


def check(budgets, profile):
    rows, _ = read_budgets(budgets)
    got = per_step(profile)
    bad = 0
    print(f"  {'path':<28} {'measured':>9} {'budget':>9} {'limit':>9} {'goal':>9}")
    for name, budget, goal in rows:
        limit = budget * (1 + TOLERANCE)
        if name not in got:
            print(f"  {name:<28} no steps in the profile: FAIL")
            bad += 1
            continue
        ir, calls = got[name]
        per = ir / calls
        verdict = "ok" if per <= limit else "FAIL: over budget"
        goal_txt = "-" if goal is None else f"{goal:,}"
        if goal is not None and per > goal:
            verdict += " (goal not met)"
        print(f"  {name:<28} {per:>9,.0f} {budget:>9,} {limit:>9,.0f} {goal_txt:>9}  {verdict}")
        bad += per > limit
    print(f"bench-check: {len(rows) - bad} of {len(rows)} paths within budget + {TOLERANCE:.0%}")
    return 1 if bad else 0


def main(argv=None):
    argv = sys.argv[1:] if argv is None else argv
    if len(argv) == 3 and argv[0] == "--check":
        return check(argv[1], argv[2])
    if len(argv) != 1:
        print(__doc__, file=sys.stderr)
        return 2
    got = per_step(argv[0])
    if not got:
        print("tracker_ir: no ir_* wrappers in the profile", file=sys.stderr)
        return 1
    for name in ("ir_alg1", "ir_alg23", "ir_alg23_other", "ir_alg23_singular",
                 "ir_undistorted_other", "ir_undistorted", "ir_reseed",
                 "ir_backhoe_alg1", "ir_backhoe_alg23", "ir_backhoe_alg23_other",
                 "ir_backhoe_alg23_singular", "ir_backhoe_undistorted_other",
                 "ir_backhoe_undistorted", "ir_backhoe_reseed"):
        if name in got:
            ir, calls = got[name]
            print(f"  {name:<28} {calls:>6} steps  {ir / calls:>9,.0f} instructions/step")
        else:
            # the toggle trace turns singular after about 2 s (400 steps)
            print(f"  {name:<28} no steps (more steps per case reach it: BENCH_IR_STEPS)")
    return 0


if __name__ == "__main__":
    sys.exit(main())

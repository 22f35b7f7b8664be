# SPDX-License-Identifier: MIT
"""Per-log and per-machine summaries of the dataset fleet-replay writes:
dig cycles found from the tip's trajectory, the time singular and
Distorted, the tip's path length.

A dig cycle is found from TipY alone (the tip's height in the boom plane,
valid ticks only): the dig is the low part of the cycle, so the log's
TipY range (its 5th to 95th percentile) gets two levels, LOW at 30 % and
HIGH at 60 % of it; a cycle begins each time the tip goes below LOW after
having been above HIGH (the hysteresis ignores the small motions of the
dig itself). "digs" counts them, a dig under way when the log's valid
ticks begin included; "cycles" the cycles between two digs, whose time
is the time from one to the next (the last dig begins no cycle that ends
in the log). Times are sums of the ticks' periods (a gap
longer than twice the median period counts as the median period), so a
log with holes is not credited for them. The tip path is measured at
PATH_BIN_S (path_length()).
"""
import numpy as np
import pandas as pd
import pyarrow.dataset as pads
import pyarrow.parquet as pq

LOW, HIGH = 0.30, 0.60
PATH_BIN_S = 0.1  # s: the path's resolution in time
COLUMNS = ["Time", "BoomAngle", "TipX", "TipY", "TipX3D", "TipY3D", "TipZ3D", "BucketTip.Valid",
           "BucketTip3D.Valid", "BucketAngles.Valid", "BucketAngles.Distorted", "Singular",
           "TrackerStatus.Valid"]


def periods(t):
    """Each row's share of time: the step to the next row, a gap longer
    than twice the median step counted as the median; the last row the
    median."""
    if len(t) < 2:
        return np.zeros(len(t))
    dt = np.diff(t)
    med = float(np.median(dt))
    dt = np.where(dt > 2 * med, med, dt)
    return np.append(dt, med)


def dig_starts(t, y):
    """Times at which digs begin (module text), and whether each was seen
    from above HIGH (a dig under way as the valid ticks begin counts, but
    its start is not a cycle's)."""
    if len(y) < 10:
        return np.array([]), np.array([], dtype=bool)
    p5, p95 = np.percentile(y, [5, 95])
    low, high = p5 + LOW * (p95 - p5), p5 + HIGH * (p95 - p5)
    starts, seen, armed, real = [], [], True, False
    for ti, yi in zip(t, y):
        if yi > high:
            armed = real = True
        elif yi < low and armed:
            starts.append(ti)
            seen.append(real)
            armed = False
    return np.array(starts), np.array(seen, dtype=bool)


def cycle_times(starts, seen):
    """The time from each dig seen from above to the next dig."""
    return np.array([b - a for a, b, ok in zip(starts[:-1], starts[1:], seen[:-1]) if ok])


def path_length(t, xyz, valid, bin_s=PATH_BIN_S):
    """The length of the path through the means of the valid rows in each
    bin_s of time, between consecutive bins only: the bucket's travel, not
    the sensors' noise (which, summed tick by tick at 200 Hz, would add
    some 10 %)."""
    t, xyz = t[valid], xyz[valid]
    if len(t) < 2:
        return 0.0
    b = np.floor(t / bin_s).astype(np.int64)
    keys, inv = np.unique(b, return_inverse=True)
    n = np.bincount(inv)
    mean = np.stack([np.bincount(inv, weights=xyz[:, k]) / n for k in range(xyz.shape[1])], axis=1)
    step = np.sqrt((np.diff(mean, axis=0) ** 2).sum(axis=1))
    return float(step[np.diff(keys) == 1].sum())


def _flag_time(df, value_col, flag_col):
    """Seconds of the rows of a message (value_col not null) with flag_col 1."""
    rows = df[df[value_col].notna()]
    if rows.empty:
        return 0.0, 0.0
    t = rows["Time"].to_numpy()
    p = periods(t)
    return float(p[rows[flag_col].to_numpy() == 1].sum()), float(p.sum())


def summarize_log(df):
    """One log's rows (any order, Time in s as float) -> its summary and its
    cycle times."""
    df = df.sort_values("Time")
    tip = df[df["BucketTip.Valid"] == 1]
    t, y = tip["Time"].to_numpy(), tip["TipY"].to_numpy()
    starts, seen = dig_starts(t, y)
    cycle_s = cycle_times(starts, seen)
    singular_s, status_s = _flag_time(df, "Singular", "Singular")
    distorted_s, _ = _flag_time(df, "BoomAngle", "BucketAngles.Distorted")
    valid_s, position_s = _flag_time(df, "BoomAngle", "BucketAngles.Valid")
    rows = df[df["TipX"].notna()]
    path = path_length(rows["Time"].to_numpy(), rows[["TipX", "TipY"]].to_numpy(),
                       rows["BucketTip.Valid"].to_numpy() == 1)
    rows3 = df[df["TipX3D"].notna()]
    path3 = path_length(rows3["Time"].to_numpy(), rows3[["TipX3D", "TipY3D", "TipZ3D"]].to_numpy(),
                        rows3["BucketTip3D.Valid"].to_numpy() == 1) if len(rows3) else None
    return {
        "span_s": float(df["Time"].max() - df["Time"].min()) if len(df) else 0.0,
        "positions_s": position_s, "valid_s": valid_s, "digs": int(len(starts)), "cycles": int(len(cycle_s)),
        "cycle_s_median": float(np.median(cycle_s)) if len(cycle_s) else None,
        "singular_s": singular_s, "status_s": status_s, "distorted_s": distorted_s,
        "tip_path_m": path, "tip_path_3d_m": path3,
    }, [float(c) for c in cycle_s]


def read_log(out, files):
    """The summary's columns of one log's Parquet files, Time in s."""
    names = pq.read_schema(f"{out}/{files[0]}").names if files else []
    table = pads.dataset([f"{out}/{f}" for f in files], format="parquet").to_table(
        columns=[c for c in COLUMNS if c in names])
    df = table.to_pandas()
    df["Time"] = df["Time"].astype("int64") / 1e6 if len(df) else df["Time"]
    for c in COLUMNS:
        if c not in df:
            df[c] = np.nan
    return df


def summarize_files(out, files):
    """A task: the summary of one log from its files in the dataset."""
    return summarize_log(read_log(out, files))


def per_machine(logs, cycle_lists):
    """Per machine: sums of the per-log figures, the median of all its
    cycles."""
    rows = []
    for machine, g in logs.groupby("machine"):
        cycles = [c for log in g["log"] for c in cycle_lists[(machine, log)]]
        rows.append({
            "machine": machine, "logs": len(g), "hours": g["span_s"].sum() / 3600,
            "digs": int(g["digs"].sum()), "cycles": int(g["cycles"].sum()),
            "cycle_s_median": float(np.median(cycles)) if cycles else None,
            "singular_s": g["singular_s"].sum(), "distorted_s": g["distorted_s"].sum(),
            "tip_path_m": g["tip_path_m"].sum(),
        })
    return pd.DataFrame(rows)

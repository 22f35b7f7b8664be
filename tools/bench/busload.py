# SPDX-License-Identifier: MIT
"""CAN bus load of bucketd's outputs at the configured rates, from the DBC.

    python -m bench.busload [--config INI] [--dbc dbc/bucketd.dbc] [--bitrate 250000 500000]

Which frame goes out how often follows src/engine.c (engine_on_tick()): BucketAngles, BucketRates and
BucketTip every 1/output_rate_hz, BucketTip3D too while a swing sensor is
fresh, TrackerStatus, TrackerCounters and BusHealth every 1/status_rate_hz. Rates come
from the [bus] section (defaults: src/config_defaults.c). Bits per frame are
computed from each frame's DLC and identifier width: CAN 2.0 data frame
overhead, and the worst case of bit stuffing (one stuff bit per four bits
of the stuffed region, SOF to CRC), which is the figure a bus budget needs.
With --bucketd BIN the rates are the ones `BIN --check-config` reports for
the file (the daemon's own reading of it, defaults included).
"""
import argparse
import re
import subprocess
import sys

import cantools

from bucketsim import ini

# Defaults of [bus] (src/config_defaults.c) when the file omits them.
DEFAULT_OUTPUT_HZ = 200.0
DEFAULT_STATUS_HZ = 20.0

OUTPUTS = (("BucketAngles", "output"), ("BucketRates", "output"), ("BucketTip", "output"),
           ("TrackerStatus", "status"), ("TrackerCounters", "status"),
           ("BusHealth", "status"))
OPTIONAL = (("BucketTip3D", "output"),)
INPUTS = ("BoomCylinder", "StickCylinder", "BucketCylinder")


def frame_bits(dlc, extended):
    """(nominal, worst-case stuffed) bits of a data frame, with the 3-bit
    interframe space."""
    # SOF, base id, [SRR, IDE, id extension], RTR, IDE+r0 | r1+r0, DLC, data, CRC
    stuffed = 1 + 11 + (1 + 1 + 18 if extended else 0) + 1 + 2 + 4 + 8 * dlc + 15
    fixed = 1 + 2 + 7 + 3  # CRC delimiter, ACK slot + delimiter, EOF, IFS
    worst = stuffed + (stuffed - 1) // 4 + fixed
    return stuffed + fixed, worst


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--config", default="etc/reference-machine.ini")
    ap.add_argument("--dbc", default="dbc/bucketd.dbc")
    ap.add_argument("--bitrate", type=int, nargs="+", default=[250000, 500000])
    ap.add_argument("--bucketd", help="take the rates from BUCKETD --check-config")
    a = ap.parse_args(argv)

    cfg = ini.read(a.config)
    hz = {"output": cfg.number("bus", "output_rate_hz", DEFAULT_OUTPUT_HZ),
          "status": cfg.number("bus", "status_rate_hz", DEFAULT_STATUS_HZ),
          "input": cfg.number("tracker", "rate_hz")}
    if a.bucketd:
        text = subprocess.run([a.bucketd, "--check-config", "-c", a.config],
                              capture_output=True, text=True).stdout
        m = re.search(r"outputs ([0-9.]+) Hz, status ([0-9.]+) Hz", text)
        if not m:
            print(f"busload: no rates in {a.bucketd} --check-config", file=sys.stderr)
            return 1
        hz["output"], hz["status"] = float(m.group(1)), float(m.group(2))
    db = cantools.database.load_file(a.dbc)

    def load(names):
        rows = []
        for name, which in names:
            m = db.get_message_by_name(name)
            nom, worst = frame_bits(m.length, m.is_extended_frame)
            rows.append((name, hz[which], m.length, nom, worst))
        return rows

    outs = load(OUTPUTS)
    opt = load(OPTIONAL)
    ins = load((n, "input") for n in INPUTS)
    print(f"bus load of the outputs at output_rate_hz {hz['output']:g}, "
          f"status_rate_hz {hz['status']:g} ({a.config}; worst-case bit stuffing):")
    for name, r, dlc, nom, worst in outs + opt:
        print(f"  {name:16s} {r:6g} Hz  DLC {dlc}  {nom}-{worst} bit  {r * worst / 1e3:6.1f} kbit/s")

    def total(rows):
        return sum(r * w for _, r, _, _, w in rows)

    t_out, t_opt, t_in = total(outs), total(opt), total(ins)
    for label, bits in (("outputs", t_out), ("outputs + BucketTip3D (swing fitted)", t_out + t_opt),
                        (f"outputs + the three sensors at {hz['input']:g} Hz", t_out + t_in)):
        shares = ", ".join(f"{100 * bits / b:.1f} % of {b // 1000} kbit/s" for b in a.bitrate)
        print(f"  {label}: {bits / 1e3:.1f} kbit/s = {shares}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

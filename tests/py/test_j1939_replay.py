"""J1939 peers that flood, starve or leave (issue 23), end to end: crafted
candump logs (tests/traces/normal.log with frames of other ECUs merged in)
replayed through build/bucketd --replay, so each case is reproducible.

- a claim flood writes a bounded number of log lines, whose counts add up
  to every claim;
- 8 requesters asking the ECU identification at 10 Hz each do not starve
  a DM2 request at 1 Hz: every one is answered at the next tick;
- after Cannot Claim, bucketd claims its address again once its holder
  has moved away, and its outputs resume.
"""
import os
import re
import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
BUCKETD = ROOT / os.environ.get("BUILD", "build") / "bucketd"
CONFIG = ROOT / "etc" / "reference-machine.ini"
TRACE = ROOT / "tests" / "traces" / "normal.log"

LOWER_PRIO = 0xC000FF0000000009   # loses against the default NAME
HIGHER_PRIO = 0x0000010000000001  # wins against it
LINE = re.compile(r"^\((\d+\.\d+)\) (\S+) ([0-9A-F]+)#([0-9A-F]*)$")


def frames(path):
    out = []
    for line in Path(path).read_text().splitlines():
        m = LINE.match(line)
        if m:
            out.append((float(m.group(1)), m.group(3), m.group(4)))
    return out


def name_bytes(name):
    return name.to_bytes(8, "little").hex().upper()


def claim(t, name, sa):
    return (t, "18EEFF%02X" % sa, name_bytes(name))


def request(t, pgn, sa, da):
    return (t, "18EA%02X%02X" % (da, sa), pgn.to_bytes(3, "little").hex().upper())


def replay(tmp_path, extra, *args):
    base = frames(TRACE)
    merged = sorted(base + extra, key=lambda f: f[0])
    log = tmp_path / "crafted.log"
    log.write_text("".join("(%.6f) vcan0 %s#%s\n" % f for f in merged))
    r = subprocess.run([str(BUCKETD), "--replay", str(log), "-c", str(CONFIG), "-q", *args],
                       capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 0, r.stderr
    out = [(float(m.group(1)), m.group(3), m.group(4))
           for m in map(LINE.match, r.stdout.splitlines()) if m]
    return base[0][0], out, r.stderr.splitlines()


def test_claim_flood_log_bounded(tmp_path):
    """1 kHz claims of 0xB0 by a lower-priority NAME for 5 s: bucketd
    defends each, and logs the first, then one line a second with the
    count; the counts add up to the 5000 claims."""
    t0 = frames(TRACE)[0][0]
    flood = [claim(t0 + 2 + i / 1000 + 0.0002, LOWER_PRIO, 0xB0) for i in range(5000)]
    _, _, err = replay(tmp_path, flood)
    defended = [l for l in err if "defended" in l]
    total = 0
    for line in defended:
        m = re.search(r"\((\d+) times in ", line)
        total += int(m.group(1)) if m else 1
    print("%d log lines, %d of them for %d defences" % (len(err), len(defended), total))
    assert total == 5000
    assert len(defended) <= 5 + 2
    assert len(err) <= 20


def test_requests_not_starved(tmp_path):
    """8 requesters x 10 Hz of ECU identification (a BAM each) and a DM2
    request at 1 Hz: every DM2 request is answered at the next tick, and
    ECU identification BAMs keep going."""
    t0 = frames(TRACE)[0][0]
    reqs = []
    for k in range(8):
        reqs += [request(t0 + 1 + i / 10 + k / 80 + 0.0003, 0xFDC5, 0x10 + k, 0xFF)
                 for i in range(80)]
    dm2 = [request(t0 + 1.5 + i + 0.0001, 0xFECB, 0x40, 0xB0) for i in range(8)]
    _, out, _ = replay(tmp_path, reqs + dm2)
    answers = [t for t, cid, _ in out if cid == "18FECBB0"]
    bams = [t for t, cid, d in out if cid == "1CECFFB0" and d[10:16] == "C5FD00"]
    print("%d DM2 requests, %d answers; %d ECU identification BAMs" %
          (len(dm2), len(answers), len(bams)))
    for t, _, _ in dm2:
        assert any(t < a <= t + 0.0051 for a in answers), "DM2 request at %.4f unanswered" % t
    assert len(bams) >= 8 * 1000 // 450  # one about every 400 ms for 8 s


def test_reclaim_after_cannot_claim(tmp_path):
    """A higher-priority NAME takes 0xB0 at 2 s (no range: Cannot Claim,
    outputs stop) and moves to 0x90 at 4 s: bucketd claims 0xB0 again
    (within the 153 ms of its delay and a tick), and sends from it after
    its 250 ms wait."""
    t0 = frames(TRACE)[0][0]
    _, out, err = replay(tmp_path, [claim(t0 + 2.0003, HIGHER_PRIO, 0xB0),
                                    claim(t0 + 4.0003, HIGHER_PRIO, 0x90)])
    ours = [(t, cid) for t, cid, d in out if cid.startswith("18EEFF")]
    cc = [t for t, cid in ours if cid == "18EEFFFE"]
    again = [t for t, cid in ours if cid == "18EEFFB0" and t > t0 + 4]
    assert cc and t0 + 2 < cc[0] < t0 + 2.01
    assert again and again[0] - (t0 + 4.0003) <= 0.160
    outputs = [t for t, cid, _ in out if cid.startswith("18FF") and cid.endswith("B0")]
    assert not [t for t in outputs if t0 + 2.01 < t < again[0] + 0.25]
    assert [t for t in outputs if t >= again[0] + 0.25]
    assert any("claiming address 0xB0" in l for l in err if "at %d." % int(t0 + 4) in l)


def test_requests_dropped_counted(tmp_path):
    """20 requests to 0xB0 alone for a PGN bucketd does not send, from 20
    requesters within 1 ms: 8 NACKs wait, 12 are dropped, and BusHealth's
    RequestsDropped (bits 49-51, mod 8) says 12 mod 8 = 4 from then on."""
    t0 = frames(TRACE)[0][0]
    reqs = [request(t0 + 3.0001 + i / 100000, 0xFEE5, 0x10 + i, 0xB0) for i in range(20)]
    _, out, _ = replay(tmp_path, reqs)
    nacks = [t for t, cid, _ in out if cid == "18E8FFB0"]
    health = [(t, int(d, 16).to_bytes(8, "big")) for t, cid, d in out if cid == "18FF26B0"]
    dropped = [(t, b[6] >> 1 & 7) for t, b in health]
    assert len(nacks) == 8
    assert all(n == 0 for t, n in dropped if t < t0 + 3)
    assert all(n == 4 for t, n in dropped if t > t0 + 3.01)

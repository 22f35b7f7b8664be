"""candump's output forms through bucketd --replay and bucketd-decode.

A -l trace rewritten as candump -ta prints it replays and decodes to the
same output byte for byte; the forms without absolute time (-td, -tz, no
-t, -tA) are refused with what to record instead, with a non-zero exit;
so are a log with no frame line and one with no frame the engine accepts.
"""
import re
import subprocess

import pytest

from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
BUILD = ROOT / "build"
BUCKETD = BUILD / "bucketd"
DECODE = BUILD / "bucketd-decode"
CONFIG = ROOT / "etc" / "reference-machine.ini"
TRACE = ROOT / "tests" / "traces" / "normal.log"
HINT = "record with candump -l or candump -ta"

LINE = re.compile(r"\((\d+)\.(\d{6})\) (\S+) ([0-9A-F]+)#(R?)([0-9A-F]*)$")


def frames(text):
    """(seconds, microseconds, interface, id, remote, data bytes) per frame line."""
    for line in text.splitlines():
        m = LINE.match(line)
        if m:
            sec, usec, ifname, ident, rtr, data = m.groups()
            yield int(sec), int(usec), ifname, ident, rtr, data


def long_frame(ident, rtr, data):
    """The frame as can-utils' snprintf_long_canframe() prints it."""
    if rtr:
        return f"{ident}   [{data or 0}]  remote request"
    b = [data[i:i + 2] for i in range(0, len(data), 2)]
    return f"{ident}   [{len(b)}]  " + " ".join(b)


def rewrite(text, stamp):
    """The frames of a -l log as candump prints them with stamp(sec, usec, first)."""
    out, first = [], None
    for sec, usec, ifname, ident, rtr, data in frames(text):
        t = sec * 1_000_000 + usec
        first = t if first is None else first
        out.append(f"{stamp(t, first)} {ifname}  {long_frame(ident, rtr, data)}")
    return "\n".join(out) + "\n"


def absolute(t, first):
    return f" ({t // 1_000_000:010d}.{t % 1_000_000:06d}) "


def zero_based(t, first):
    d = t - first
    return f" ({d // 1_000_000:03d}.{d % 1_000_000:06d}) "


def untimed(t, first):
    return " "


def local_date(t, first):
    return f" (2025-12-13 00:00:00.{t % 1_000_000:06d}) "


def replay(path):
    return subprocess.run([str(BUCKETD), "--replay", str(path), "-c", str(CONFIG), "-qq"],
                          capture_output=True, text=True)


def decode(path):
    return subprocess.run([str(DECODE), str(path)], capture_output=True, text=True)


@pytest.fixture(scope="module")
def trace_text():
    return TRACE.read_text()


def test_absolute_time_form_replays_as_the_l_form(trace_text, tmp_path):
    ta = tmp_path / "ta.log"
    ta.write_text(rewrite(trace_text, absolute))
    a, b = replay(TRACE), replay(ta)
    assert a.returncode == 0 and b.returncode == 0, b.stderr
    assert a.stdout and a.stdout == b.stdout
    assert "corrupt" not in b.stderr


def test_absolute_time_form_decodes_as_the_l_form(trace_text, tmp_path):
    ta = tmp_path / "ta.log"
    ta.write_text(rewrite(trace_text, absolute))
    a, b = decode(TRACE), decode(ta)
    assert a.returncode == 0 and b.returncode == 0, b.stderr
    assert a.stdout.count("\n") == sum(1 for _ in frames(trace_text))
    assert a.stdout == b.stdout


@pytest.mark.parametrize("stamp,says", [(zero_based, "candump -td or -tz"),
                                        (untimed, "no time stamps"),
                                        (local_date, "candump -tA")])
def test_forms_without_absolute_time_are_refused(trace_text, tmp_path, stamp, says):
    log = tmp_path / "rel.log"
    log.write_text(rewrite(trace_text, stamp))
    r = replay(log)
    assert r.returncode == 1
    assert r.stdout == ""
    assert "no line of the log could be read; line 1:" in r.stderr
    assert says in r.stderr and HINT in r.stderr
    d = decode(log)
    assert d.returncode == 1
    assert f"{log}:1: " in d.stderr and says in d.stderr and HINT in d.stderr
    assert "no line could be read" in d.stderr


def test_a_log_without_frame_lines_fails(tmp_path):
    log = tmp_path / "empty.log"
    log.write_text("# only a comment\n\n")
    r = replay(log)
    assert r.returncode == 1 and "no frame lines" in r.stderr


def test_a_log_of_frames_nobody_asked_for_fails(tmp_path):
    log = tmp_path / "other.log"
    log.write_text("".join(f"(1765584000.{i:06d}) can0 123#00\n" for i in range(0, 100000, 1000)))
    r = replay(log)
    assert r.returncode == 1
    assert "accepted none of the log's 100 frames" in r.stderr

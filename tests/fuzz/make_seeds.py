#!/usr/bin/env python3
# make_seeds.py - write the binary seed inputs of the tracker, engine,
# frames and j1939 targets into tests/fuzz/corpus/ (the text targets'
# seeds are plain files).
#
# Seeds only give the fuzzer a start deep inside the state space (a
# tracked, valid linkage moving through its stroke); they assert nothing.
# The layouts are those documented at the top of fuzz_tracker.c and
# fuzz_engine.c. Run from anywhere; commit the result.
import math
import os
import struct

HERE = os.path.dirname(os.path.abspath(__file__))
STROKE = (2.500, 2.900, 2.600)          # etc/reference-machine.ini
BACKHOE_STROKE = (2.400, 2.000, 1.750)  # etc/reference-backhoe.ini
# The targets' machine bits (fuzz_tracker.c: byte 0 bit 4; fuzz_engine.c:
# a first byte, bit 0): the reference backhoe instead of the face shovel.
TRACKER_BACKHOE = 16
ENGINE_BACKHOE = 1


def write(target, name, data):
    d = os.path.join(HERE, "corpus", target)
    os.makedirs(d, exist_ok=True)
    with open(os.path.join(d, name), "wb") as f:
        f.write(data)


def clamp16(v):
    return max(-32768, min(32767, int(round(v))))


def tracker_seeds():
    # A smooth sweep: first an absolute record (op 0b010101 = all 1) to
    # mid-stroke, then small steps of up to 2 mm a tick (value * 20 um).
    for settings, name in ((0, "robust-undistorted"), (1, "newton"), (2, "robust-deformed"),
                           (TRACKER_BACKHOE, "backhoe-robust-undistorted"),
                           (TRACKER_BACKHOE | 1, "backhoe-newton")):
        rec = [bytes([settings])]
        rec.append(struct.pack("<Bhhh", 0x15, 0, 0, 0))
        for i in range(400):
            v = [clamp16(100 * math.sin(i / 40.0 + p)) for p in (0, 1, 2)]
            rec.append(struct.pack("<Bhhh", 0x00, *v))
        write("tracker", name, b"".join(rec))
    # Walk the bucket to both ends of its stroke, hold, specials, back.
    # (on the backhoe the bucket passes the four-bar's dead point)
    for settings, name in ((0, "bucket-ends-and-specials"), (TRACKER_BACKHOE, "backhoe-bucket-ends")):
        rec = [bytes([settings]), struct.pack("<Bhhh", 0x15, 0, 0, 0)]
        rec += [struct.pack("<Bhhh", 0x00, 0, 0, 200)] * 175
        rec += [struct.pack("<Bhhh", 0x3f, 0, 0, 0)] * 5
        rec += [struct.pack("<Bhhh", 0x20, 0, 0, s) for s in range(16)]
        rec += [struct.pack("<Bhhh", 0x15, 0, 0, 0)] * 3
        rec += [struct.pack("<Bhhh", 0x00, 0, 0, -200)] * 350
        write("tracker", name, b"".join(rec))


def engine_frame(kind_sel, dt_100us, data, length=8, flags=0):
    op = (kind_sel[0] & 3) | (min(length, 15) << 2) | flags
    out = struct.pack("<Bh", op, dt_100us)
    if kind_sel[0] in (0, 1):
        out += bytes([kind_sel[1] & 0xff])
    return out + data[:min(length, 8)]


def cyl(stroke_m, status=0):
    return struct.pack("<IB3x", int(round(stroke_m / 1e-5)), status)


def engine_seeds():
    for machine, stroke, prefix in ((0, STROKE, ""), (ENGINE_BACKHOE, BACKHOE_STROKE, "backhoe-")):
        engine_machine_seeds(bytes([machine]), stroke, prefix)


def engine_machine_seeds(machine, STROKE, prefix):
    # Three sensors at 200 Hz, mid-stroke, moving slowly: the engine
    # tracks and emits valid outputs. Filter order: boom, stick, bucket, swing.
    rec = [machine]
    for i in range(300):
        for c in range(3):
            s = STROKE[c] * (0.5 + 0.2 * math.sin(i / 60.0 + c))
            rec.append(engine_frame((0, c), 50 if c == 0 else 0, cyl(s)))
        if i % 4 == 0:
            rec.append(engine_frame((0, 3), 0, struct.pack("<iB3x", int(0.3e6), 0)))
    write("engine", prefix + "three-sensors", b"".join(rec))

    # Faults mixed in: wrong DLC, out of range, a jump, sensor status,
    # foreign ids, error frames, a dropout of 0.5 s, then recovery.
    rec = [machine]
    for i in range(200):
        for c in range(3):
            s = STROKE[c] * 0.5
            if i == 50 and c == 1:
                rec.append(engine_frame((0, c), 0, cyl(s), length=5))
            elif i == 60 and c == 2:
                rec.append(engine_frame((0, c), 0, cyl(STROKE[c] + 0.5)))
            elif i == 70 and c == 0:
                rec.append(engine_frame((0, c), 50, cyl(s + 0.4)))
            elif i == 80 and c == 0:
                rec.append(engine_frame((0, c), 50, cyl(s, status=3)))
            elif 100 <= i < 200 and c == 2:
                pass  # bucket sensor silent for 0.5 s
            else:
                rec.append(engine_frame((0, c), 50 if c == 0 else 0, cyl(s)))
        if i % 10 == 0:
            rec.append(engine_frame((1, i), 0, bytes(8)))
            rec.append(engine_frame((2, 0), 0, bytes([0, 4, 0, 0, 0, 0, 0, 0])))
    write("engine", prefix + "faults", b"".join(rec))

    # A clock step back by 3 s, sensors on, then one forward by 3 s (op 3
    # with bit 7: engine_clock_step() at the new time).
    rec = []
    for part, step in ((0, -30000), (1, 30000), (2, None)):
        for i in range(150):
            for c in range(3):
                s = STROKE[c] * (0.5 + 0.2 * math.sin((part * 150 + i) / 60.0 + c))
                rec.append(engine_frame((0, c), 50 if c == 0 else 0, cyl(s)))
            if i % 4 == 0:
                rec.append(engine_frame((0, 3), 0, struct.pack("<iB3x", int(0.3e6), 0)))
        if step is not None:
            rec.append(engine_frame((3, 0), step, b"", length=0, flags=0x80))
    write("engine", "clock-steps", b"".join(rec))


def frames_seeds():
    # Decode (byte 0 even): each of bucketd's messages by index, source
    # address 0xB0, extended, DLC 8, and a DLC-3 and an RTR variant.
    for m in range(9):
        raw = struct.pack("<I", m | 0xB0 << 8)
        write("frames", f"decode-{m}", b"\x00" + raw + b"\x01" + bytes([0x80]) + bytes(range(1, 9)))
    write("frames", "decode-dlc3", b"\x00" + struct.pack("<I", 1) + b"\x01\x30" + b"\x10\x27\x00")
    write("frames", "decode-rtr", b"\x00" + struct.pack("<I", 2) + b"\x01\x84")
    write("frames", "decode-foreign", b"\x00" + struct.pack("<I", 0x123) + b"\x00\x80" + bytes(8))
    # Encode (byte 0 odd): in range, NaN, infinities, huge, tiny.
    for name, vals in (("encode-normal", (1.25, -0.5, 3.0)),
                       ("encode-nan", (math.nan, math.inf, -math.inf)),
                       ("encode-huge", (1e300, -1e300, 5e-324)),
                       ("encode-edge", (42949.67295, -838.8608, 6.5535))):
        write("frames", name, b"\x01" + struct.pack("<ddd", *vals) + b"\x07")


def j1939_rec(op, dt_100us, a=0, b=0, c=0, x=bytes(8)):
    return struct.pack("<BHBBB", op, dt_100us, a, b, c) + x[:8].ljust(8, b"\0")


def j1939_seeds():
    # Layout of fuzz_j1939.c: setup (preferred, range lo, hi, arbitrary),
    # then 14-byte records. Ticks every 10 ms (100 * 100 us).
    tick = j1939_rec(0, 100)
    held = [tick] * 30                          # claim, 250 ms, held
    stale_and_lost = (0x01 | 0x02) | 0x100000   # boom and stick stale, tracking lost
    for name, setup, middle in (
        # defend against a lower-priority NAME, lose to a higher one and
        # move within 128..131, answer requests, DTCs with a BAM
        ("move", bytes([0xB0, 128, 131, 1]),
         [j1939_rec(1, 5, 0xB0, 0x01), tick,
          j1939_rec(2, 5, 0xFF, 0xFE), tick,
          j1939_rec(5, 5, x=struct.pack("<I", stale_and_lost) + bytes(4))]
         + [tick] * 120
         + [j1939_rec(6, 5, 0xFF, 0), j1939_rec(6, 5, 0xFF, 2), j1939_rec(6, 5, 0xFF, 3)]
         + [tick] * 60
         + [j1939_rec(1, 5, 0xB0, 0xFF), tick] + [tick] * 40
         + [j1939_rec(5, 5)] + [tick] * 150
         + [j1939_rec(6, 5, 0xFF, 1), j1939_rec(3, 5)] + [tick] * 30),
        # not arbitrary capable: Cannot Claim, the delayed answer, reset
        ("cannot-claim", bytes([0x20, 128, 247, 0]),
         [j1939_rec(5, 5, x=b"\x10" + bytes(7)), tick, j1939_rec(1, 5, 0x20, 0xF0),
          j1939_rec(2, 5, 0xFF, 0x10)] + [tick] * 30 + [j1939_rec(3, 5)] + [tick] * 30),
        # the whole range claimed by others first
        ("range-full", bytes([0xB0, 0x80, 0x81, 1]),
         [j1939_rec(1, 5, 0x80, 0x10, 1, bytes([1] * 8)),
          j1939_rec(1, 5, 0x81, 0x10, 1, bytes([2] * 8)),
          j1939_rec(1, 5, 0xB0, 0x80)] + [tick] * 30),
        # moving between addresses that need no wait, during a DM1 BAM
        ("move-low", bytes([0x20, 0x10, 0x13, 1]),
         [j1939_rec(5, 5, x=struct.pack("<I", stale_and_lost) + bytes(4)), tick,
          j1939_rec(1, 5, 0x20, 0x80), tick, tick, tick, tick, tick]
         + [j1939_rec(1, 5, 0x10, 0x80), tick] * 3 + [tick] * 30),
        # raw frames with our PGNs in the identifier
        ("raw", bytes([0xB0, 1, 0, 1]),
         [j1939_rec(4, 5, 1, 8, 3, bytes.fromhex("0000ff0000b000b0")),
          j1939_rec(4, 5, 1, 3, 1, bytes.fromhex("00ee000000000000"))] + [tick] * 30),
    ):
        write("j1939", name, setup + b"".join(held + middle))


def sched_rec(op, arg, mm=0):
    return struct.pack("<BH", (op & 7) | (mm << 3), arg & 0xFFFF)


def sched_seeds():
    # fuzz_sched.c: 2 s of sensors at their pace (op 6), then a clock step
    # back of 1000 s, forward of 5 s, a stall, bursts and frames ahead.
    steady = [sched_rec(6, 200, i % 32) for i in range(600)]
    write("sched", "steady", b"".join(steady))
    write("sched", "step-back", b"".join(steady[:300] + [sched_rec(1, -10000 & 0xFFFF)]
                                         + steady[:300]))
    write("sched", "step-forward", b"".join(steady[:300] + [sched_rec(1, 500)] + steady[:300]))
    write("sched", "stall-burst-ahead", b"".join(
        steady[:200] + [sched_rec(2, 150), sched_rec(4, 0x2F), sched_rec(5, 300),
                        sched_rec(3, 20)] + steady[:200]))


def replay_line(t_us, can_id, data):
    return "(%d.%06d) vcan0 %08X#%s\n" % (t_us // 1000000, t_us % 1000000, can_id, data.hex().upper())


def replay_seeds():
    # fuzz_replay.c: a short candump log of the three cylinders, and the
    # same with a stamp 1000 s ahead, a step back, a NUL, a long line.
    t0 = 1765584000000000
    lines = []
    for i in range(20):
        for c in range(3):
            stroke = int((STROKE[c] / 2 + 0.001 * i) * 1e5)
            lines.append(replay_line(t0 + i * 5000 + c * 700, 0x18FF1081 + c * 0x101,
                                     struct.pack("<IB3x", stroke, 0)))
    write("replay", "steady", "".join(lines).encode())
    jump = lines[:30] + [replay_line(t0 + 1000 * 1000000, 0x18FF1081, bytes(8))] + lines[30:]
    write("replay", "jump-ahead", "".join(jump).encode())
    back = lines[:30] + [l.replace("(1765584", "(1765583") for l in lines[30:]]
    write("replay", "step-back", "".join(back).encode())
    nul = "".join(lines[:30]).encode() + lines[30].encode()[:20] + b"\0" + "".join(lines[30:]).encode()
    write("replay", "nul", nul)
    write("replay", "long-line", ("".join(lines[:30]) + "#" * 700 + "\n" + "".join(lines[30:])).encode())


if __name__ == "__main__":
    sched_seeds()
    replay_seeds()
    tracker_seeds()
    engine_seeds()
    frames_seeds()
    j1939_seeds()

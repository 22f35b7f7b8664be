#!/usr/bin/env python3
# make_seeds.py - write the binary seed inputs of the tracker and engine
# targets into tests/fuzz/corpus/ (the text targets' seeds are plain files).
#
# Seeds only give the fuzzer a start deep inside the state space (a
# tracked, valid linkage moving through its stroke); they assert nothing.
# The layouts are those documented at the top of fuzz_tracker.c and
# fuzz_engine.c. Run from anywhere; commit the result.
import math
import os
import struct

HERE = os.path.dirname(os.path.abspath(__file__))
RETRACTED = (5.850, 3.600, 3.200)   # etc/reference-machine.ini
STROKE = (2.500, 2.900, 2.600)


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
    for settings, name in ((0, "robust-undistorted"), (1, "newton"), (2, "robust-deformed")):
        rec = [bytes([settings])]
        rec.append(struct.pack("<Bhhh", 0x15, 0, 0, 0))
        for i in range(400):
            v = [clamp16(100 * math.sin(i / 40.0 + p)) for p in (0, 1, 2)]
            rec.append(struct.pack("<Bhhh", 0x00, *v))
        write("tracker", name, b"".join(rec))
    # Walk the bucket to both ends of its stroke, hold, specials, back.
    rec = [b"\x00", struct.pack("<Bhhh", 0x15, 0, 0, 0)]
    rec += [struct.pack("<Bhhh", 0x00, 0, 0, 200)] * 175
    rec += [struct.pack("<Bhhh", 0x3f, 0, 0, 0)] * 5
    rec += [struct.pack("<Bhhh", 0x20, 0, 0, s) for s in range(16)]
    rec += [struct.pack("<Bhhh", 0x15, 0, 0, 0)] * 3
    rec += [struct.pack("<Bhhh", 0x00, 0, 0, -200)] * 350
    write("tracker", "bucket-ends-and-specials", b"".join(rec))


def engine_frame(kind_sel, dt_100us, data, length=8, flags=0):
    op = (kind_sel[0] & 3) | (min(length, 15) << 2) | flags
    out = struct.pack("<Bh", op, dt_100us)
    if kind_sel[0] in (0, 1):
        out += bytes([kind_sel[1] & 0xff])
    return out + data[:min(length, 8)]


def cyl(stroke_m, status=0):
    return struct.pack("<IB3x", int(round(stroke_m / 1e-5)), status)


def engine_seeds():
    # Three sensors at 200 Hz, mid-stroke, moving slowly: the engine
    # tracks and emits valid outputs. Filter order: boom, stick, bucket, swing.
    rec = []
    for i in range(300):
        for c in range(3):
            s = STROKE[c] * (0.5 + 0.2 * math.sin(i / 60.0 + c))
            rec.append(engine_frame((0, c), 50 if c == 0 else 0, cyl(s)))
        if i % 4 == 0:
            rec.append(engine_frame((0, 3), 0, struct.pack("<iB3x", int(0.3e6), 0)))
    write("engine", "three-sensors", b"".join(rec))

    # Faults mixed in: wrong DLC, out of range, a jump, sensor status,
    # foreign ids, error frames, a dropout of 0.5 s, then recovery.
    rec = []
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
    write("engine", "faults", b"".join(rec))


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


if __name__ == "__main__":
    tracker_seeds()
    engine_seeds()
    frames_seeds()

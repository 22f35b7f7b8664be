# SPDX-License-Identifier: MIT
"""Write a DBC the size of a whole machine's J1939 database: 600
messages, about 5,000 signals, with comments and attributes to 2 MB
(tests/py/test_dbc_corpus.py, tools/bench). Deterministic.

    make_large.py OUT.dbc
"""
import random
import sys


def write(path, seed=600):
    rng = random.Random(seed)
    out = ['VERSION ""\n\nNS_ :\n\tCM_\n\tBA_DEF_\n\tBA_\n\nBS_:\n\nBU_: ECU Gateway\n\n']
    comments, attrs = [], []
    n_sig = 0
    for i in range(600):
        fid = 0x80000000 | (6 << 26) | ((0xF000 + i) << 8) | 0x21
        out.append(f"BO_ {fid} PGN_{0xF000 + i:05X}_Message_{i}: 8 ECU\n")
        bit, k = 0, 0
        while bit < 64 and (k < 8 or n_sig < 5010 * (i + 1) / 600):
            length = rng.choice([1, 2, 4, 8, 8, 16]) if bit + 16 <= 64 else 64 - bit
            length = min(length, 64 - bit)
            out.append(f" SG_ SPN_{i}_{k}_Parameter : {bit}|{length}@1+ "
                       f"({rng.choice([1, 0.5, 0.125, 0.001])},{rng.choice([0, -40, -125])}) "
                       f"[0|0] \"{rng.choice(['', 'rpm', 'kPa', 'degC', 'mm', '%'])}\" Gateway\n")
            comments.append(f'CM_ SG_ {fid} SPN_{i}_{k}_Parameter "Parameter {k} of group '
                            f'{i}: ' + "a description as long as a standard's. " * 6 + '";\n')
            attrs.append(f'BA_ "SPN" SG_ {fid} SPN_{i}_{k}_Parameter {i * 16 + k};\n')
            bit += length
            k += 1
            n_sig += 1
        out.append("\n")
    out += comments
    out.append('BA_DEF_ SG_ "SPN" INT 0 524287;\nBA_DEF_ BO_ "VFrameFormat" ENUM "StandardCAN",'
               '"ExtendedCAN","reserved","J1939PG";\nBA_DEF_DEF_ "SPN" 0;\n'
               'BA_DEF_DEF_ "VFrameFormat" "J1939PG";\n')
    out += attrs
    text = "".join(out)
    with open(path, "w", encoding="ascii") as f:
        f.write(text)
    return len(text)


if __name__ == "__main__":
    print(write(sys.argv[1]))

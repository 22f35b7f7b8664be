"""TipSigma carries the geometry's own uncertainty ([machine]
geometry_cov, pin_tolerance: bucketd.conf(5)).

- A machine whose pins are off the file by up to 5 mm (the trace tools'
  pin-error model) and a file that says nothing of its geometry: nearly
  every tip is more than 3 x TipSigma off. The same file stating
  pin_tolerance = 0.005: at most 2 % are, and the tips say Distorted.
- A machine calibrated from a poor survey (10 poses, 6 mm): the file
  bucketd-calibrate writes carries geometry_cov, and on a dig cycle the
  fit never saw at most 2 % of the tips are more than 3 x TipSigma off
  (more are without that line).
"""
import re
import subprocess

import numpy as np

import test_calibrate as tc
from bucketsim import trace

PIN_ERROR_SEED = 211
CAL_SEED = 1402
HONEST = 0.02


def tips(log, truth_csv, ini, tmp):
    """Tip error and TipSigma of every valid BucketTip, and its Distorted."""
    e, tip, sel = tc.tip_table(log, truth_csv, ini, tmp)
    return e, tip["TipSigma"][sel], tip["Distorted"][sel]


def over(e, s):
    return float(np.mean(e > 3.0 * s))


def test_pin_tolerance_makes_an_uncalibrated_geometry_honest(tmp_path):
    log = tmp_path / "pinerr.log"
    subprocess.run([str(tc.TRACEGEN), "--config", str(tc.CONFIG), "--scenario", "pin-error",
                    "--duration", "20", "--seed", str(PIN_ERROR_SEED), "-o", str(log)],
                   check=True, stdout=subprocess.DEVNULL)
    truth = trace.sidecar(str(log), ".truth.csv")
    text = tc.CONFIG.read_text()
    assert "\ncalibrated = yes\n" in text
    tol = tmp_path / "tolerance.ini"
    tol.write_text(text.replace("\ncalibrated = yes\n", "\ncalibrated = yes\npin_tolerance = 0.005\n"))
    e0, s0, _ = tips(log, truth, tc.CONFIG, tmp_path)
    e1, s1, d1 = tips(log, truth, tol, tmp_path)
    print(f"> 3 sigma: {100 * over(e0, s0):.1f} % exact, {100 * over(e1, s1):.1f} % with "
          f"pin_tolerance; median TipSigma {1e3 * np.median(s1):.1f} mm, tip error "
          f"{1e3 * np.sqrt(np.mean(e1 ** 2)):.1f} mm RMS")
    assert over(e0, s0) > 0.5, "the pin-error model did not move the tip beyond TipSigma"
    assert over(e1, s1) <= HONEST
    assert np.mean(d1) > 0.9, "a tip some centimetres off said it was as good as the limit"


def test_calibrated_file_carries_its_covariance(tmp_path):
    out = tmp_path / "s"
    log, survey, truth = tc.surveygen(out, CAL_SEED, 10, "--survey-sd", "0.006")
    cal = tmp_path / "cal.ini"
    r = tc.calibrate(log, survey, cal, "--survey-sd", "0.006")
    assert r.returncode == 0, r.stderr
    lines = [l for l in cal.read_text().splitlines() if re.match(r"geometry_cov\s*=", l)]
    assert len(lines) == 1 and len(lines[0].split("=", 1)[1].split(",")) == 21
    off = tmp_path / "off.ini"
    off.write_text("".join(l + "\n" for l in cal.read_text().splitlines() if l not in lines))
    dlog, dtruth = tc.dig_cycle(truth, CAL_SEED, tmp_path)
    e1, s1, _ = tips(dlog, dtruth, tc.replayable(cal, tmp_path), tmp_path)
    e0, s0, _ = tips(dlog, dtruth, off, tmp_path)
    print(f"> 3 sigma: {100 * over(e1, s1):.2f} % with geometry_cov, {100 * over(e0, s0):.2f} % "
          f"without; median TipSigma {1e3 * np.median(s1):.1f} / {1e3 * np.median(s0):.1f} mm")
    assert over(e0, s0) > HONEST, "the poor survey's fit was good enough without its covariance"
    assert over(e1, s1) <= HONEST
    assert np.median(s1) > np.median(s0)

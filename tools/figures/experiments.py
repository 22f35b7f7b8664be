"""What `make figures` runs: scenarios, methods, seeds, sweeps.

Two disjoint seed sets. The tuning figures (Fig. 7, the sigma_t sweep)
use TUNE_SEEDS; the table and Figs. 4 to 6 use EVAL_SEEDS, so the
defaults chosen from the tuning figures are judged on noise draws they
were not chosen on. Neither set meets the seeds of the regression traces
(tests/traces/make-traces.sh: 1 to 5) or of the Python tests (2 to 11).
"""

import numpy as np

EVAL_SEEDS = (9101, 9102, 9103)
TUNE_SEEDS = (9201, 9202, 9203)

# (generator preset, name in the table)
SCENARIOS = (
	("normal", "normal"),
	("toggle", "bucket toggle"),
	("stick-toggle", "stick toggle"),
	("pin-error", "5 mm pin error"),
	("dropout", "dropouts"),
)

# The same on the reference backhoe (runner.BACKHOE_CONFIG): its normal
# dig cycles, its dump into the bucket four-bar's dead point, its stick
# stroke end, its pins 5 mm off.
BACKHOE_SCENARIOS = (
	("normal", "backhoe normal"),
	("toggle", "backhoe bucket dead point"),
	("stick-toggle", "backhoe stick toggle"),
	("pin-error", "backhoe 5 mm pin error"),
)

# (key, name in the table, bucketd options). Algorithm and output are
# always given, so a changed default in the configuration cannot swap
# what a row means; sigma_t, alpha and beta are the configuration's.
METHODS = (
	("alg1", "Algorithm 1", {"algorithm": "newton"}),
	("deformed", "Algorithms 2+3, deformed output", {"algorithm": "robust", "output": "deformed"}),
	("undistorted", "Algorithms 2+3, undistorted output", {"algorithm": "robust", "output": "undistorted"}),
)

RATES = (10, 20, 25, 40, 50, 100, 200)
ALPHAS = tuple(float(x) for x in np.logspace(-5, 1, 7))
BETAS = tuple(float(x) for x in np.logspace(-1, 5, 7))
SIGMA_TS = (0.025, 0.05, 0.075, 0.1, 0.15, 0.2, 0.3)
# The sigma_t sweep again at a low rate: a threshold that holds at 200 Hz
# must still hold where each step covers five times the motion.
ST_RATE = 40
# [tracker] smoothing_window of the undistorted output stage, s (0: none).
WINDOWS = (0.0, 0.02, 0.04, 0.08, 0.16, 0.32)


class Plan:
	"""The full plan, or the reduced one of FIGURES_QUICK=1 (one seed,
	short traces, coarse sweeps: the same code paths in about a minute)."""

	def __init__(self, quick=False):
		self.quick = quick
		if quick:
			self.eval_seeds = EVAL_SEEDS[:1]
			self.tune_seeds = TUNE_SEEDS[:1]
			self.rates = (10, 40, 200)
			self.alphas = (1e-4, 1e-1)
			self.betas = (1e0, 1e3)
			self.sigma_ts = (0.05, 0.15)
			self.windows = (0.0, 0.08)
			# The bucket toggle of the toggle preset comes at about 14 s.
			self.duration = {"toggle": 20, "normal": 15, "stick-toggle": 20, "pin-error": 15, "dropout": 15,
					 # The backhoe's dump into its dead point comes at about 24 s.
					 "backhoe-toggle": 28}
		else:
			self.eval_seeds = EVAL_SEEDS
			self.tune_seeds = TUNE_SEEDS
			self.rates = RATES
			self.alphas = ALPHAS
			self.betas = BETAS
			self.sigma_ts = SIGMA_TS
			self.windows = WINDOWS
			self.duration = {}

	def dur(self, scenario, machine=None):
		"""The trace length of a preset (on machine, when it has its own)."""
		return self.duration.get(f"{machine}-{scenario}", self.duration.get(scenario))

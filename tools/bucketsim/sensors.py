"""The sensor model: what the three cylinder sensors (and the optional
swing sensor) put on the bus for a true motion.

Each sensor samples at its own rate with a fixed phase and a Gaussian
timing jitter; the sampled stroke gets Gaussian noise, is quantised and
saturates at the stroke ends like a real position sensor. Faults are
applied on top, each on a given sensor and time interval, and each one
recorded so that a test can find it again in the output.
"""

import numpy as np

SENSORS = ("boom", "stick", "bucket")
FAULT_KINDS = ("dropout", "stuck", "glitch", "out-of-range", "bad-dlc", "sensor-fault")


class Fault:
	"""One fault: kind, sensor index, start and duration in seconds from the
	start of the trace, and a kind-specific value (glitch offset in m,
	out-of-range excess in m, wrong DLC, SensorStatus code)."""

	def __init__(self, kind, sensor, start, duration, value=None):
		if kind not in FAULT_KINDS:
			raise ValueError(f"unknown fault {kind!r} (known: {', '.join(FAULT_KINDS)})")
		if isinstance(sensor, str):
			if sensor not in SENSORS:
				raise ValueError(f"unknown sensor {sensor!r} (known: {', '.join(SENSORS)})")
			sensor = SENSORS.index(sensor)
		if duration < 0 or start < 0:
			raise ValueError("fault start and duration must be >= 0")
		defaults = {"glitch": 0.05, "out-of-range": 0.05, "bad-dlc": 6, "sensor-fault": 0x11}
		self.kind = kind
		self.sensor = int(sensor)
		self.start = float(start)
		self.duration = float(duration)
		self.value = defaults.get(kind) if value is None else value

	@classmethod
	def parse(cls, kind, spec):
		"""From 'SENSOR:START:DURATION[:VALUE]' (seconds)."""
		parts = spec.split(":")
		if len(parts) not in (3, 4):
			raise ValueError(f"--{kind} {spec!r}: expected SENSOR:START:DURATION[:VALUE]")
		try:
			start, dur = float(parts[1]), float(parts[2])
			val = None
			if len(parts) == 4:
				val = int(parts[3], 0) if kind in ("bad-dlc", "sensor-fault") else float(parts[3])
		except ValueError:
			raise ValueError(f"--{kind} {spec!r}: START, DURATION and VALUE must be numbers") from None
		if kind == "bad-dlc" and val is not None and not (0 <= val <= 8 and val != 8):
			raise ValueError(f"--bad-dlc {spec!r}: the wrong DLC must be 0..7")
		return cls(kind, parts[0], start, dur, val)

	def as_dict(self, t0=0.0):
		return {"kind": self.kind, "sensor": SENSORS[self.sensor],
			"start": t0 + self.start, "end": t0 + self.start + self.duration,
			"value": self.value}


class SensorModel:
	"""Parameters of the sensors. Defaults: 0.1 mm quantisation, 0.2 mm
	noise, 0.1 ms timing jitter, random phases (seeded)."""

	def __init__(self, rate_hz=200.0, quant=1e-4, noise=2e-4, jitter=1e-4, phases=None,
		     faults=(), seed=0):
		if rate_hz <= 0:
			raise ValueError("sensor rate must be > 0")
		self.rate_hz = float(rate_hz)
		self.quant = float(quant)
		self.noise = float(noise)
		self.jitter = float(jitter)
		self.faults = list(faults)
		rng = np.random.default_rng([seed, 1])
		if phases is None:
			phases = rng.uniform(0.0, 1.0 / self.rate_hz, 4)
		self.phases = np.asarray(phases, float)
		self.seed = seed

	def sample_times(self, sensor, duration, rng):
		"""Sample times of one sensor, s from the trace start: a fixed
		phase on the nominal grid plus jitter (clipped to +-3 sigma and to
		less than half a period, so samples never swap order)."""
		period = 1.0 / self.rate_hz
		n = int(np.floor((duration - self.phases[sensor]) / period)) + 1
		t = self.phases[sensor] + np.arange(max(n, 0)) * period
		if self.jitter > 0 and len(t):
			lim = min(3 * self.jitter, 0.45 * period)
			t = t + np.clip(rng.normal(0.0, self.jitter, len(t)), -lim, lim)
		t = t[(t >= 0) & (t < duration)]
		return t

	def measure(self, stroke_true, stroke_max, rng):
		"""Noisy, quantised, saturated strokes."""
		v = stroke_true + (rng.normal(0.0, self.noise, len(stroke_true)) if self.noise > 0 else 0.0)
		if self.quant > 0:
			v = np.round(v / self.quant) * self.quant
		return np.clip(v, 0.0, stroke_max)

	def apply_faults(self, sensor, t, value, status, dlc, stroke_max, rng):
		"""Apply this sensor's faults in place; returns the keep mask
		(False where a dropout removed the sample) and, per fault, the
		number of frames it touched."""
		keep = np.ones(len(t), bool)
		touched = []
		for f in self.faults:
			if f.sensor != sensor:
				touched.append(None)
				continue
			if f.kind == "glitch":
				# A glitch is one bad sample, at the first sample at or
				# after the start (the duration is ignored).
				idx = np.nonzero(t >= f.start)[0][:1]
				sel = np.zeros(len(t), bool)
				sel[idx] = True
			else:
				sel = (t >= f.start) & (t < f.start + f.duration)
			n = int(sel.sum())
			touched.append(n)
			if n == 0:
				continue
			if f.kind == "dropout":
				keep &= ~sel
			elif f.kind == "stuck":
				first = np.nonzero(sel)[0][0]
				value[sel] = value[first]
			elif f.kind == "glitch":
				# Within the stroke when possible, so it is a glitch and
				# not an out-of-range value.
				g = value[sel] + f.value
				if np.any(g > stroke_max):
					g = value[sel] - f.value
				value[sel] = g
			elif f.kind == "out-of-range":
				value[sel] = stroke_max + abs(f.value)
			elif f.kind == "bad-dlc":
				dlc[sel] = int(f.value)
			elif f.kind == "sensor-fault":
				status[sel] = int(f.value)
		return keep, touched

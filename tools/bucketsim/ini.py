"""bucketd's configuration format, read the way src/config_ini.c reads it.

A file is lines of `[section]` and `key = value`; ';' and '#' start a
comment anywhere on a line; blank lines are skipped. Pins are `x, y`
in metres. Only the syntax lives here: which keys a section needs is
the reader's business (geometry.load_machine for the machine).
"""

_MISSING = object()


class Ini(dict):
	"""{section: {key: value text}} of one file, in file order, with the
	file name for error messages."""

	def __init__(self, source):
		super().__init__()
		self.source = str(source)

	def text(self, section, key, default=_MISSING):
		"""The value text of [section] key; default when absent, or a
		ValueError naming the key if no default is given."""
		v = self.get(section, {}).get(key)
		if v is not None:
			return v
		if default is _MISSING:
			raise ValueError(f"{self.source}: [{section}] {key}: missing")
		return default

	def number(self, section, key, default=_MISSING):
		"""[section] key as a float (default, a number, when absent)."""
		v = self.text(section, key, None)
		if v is None:
			if default is _MISSING:
				raise ValueError(f"{self.source}: [{section}] {key}: missing")
			return float(default)
		return number(v, f"{self.source}: [{section}] {key}")

	def pin(self, section, key):
		"""[section] key as an (x, y) pair of floats."""
		return pin(self.text(section, key), f"{self.source}: [{section}] {key}")


def number(text, where):
	"""float(text), or a ValueError that says where the text came from."""
	try:
		return float(text)
	except ValueError:
		raise ValueError(f"{where}: expected a number, got {text!r}") from None


def pin(text, where):
	"""'x, y' -> (x, y)."""
	parts = text.split(",")
	if len(parts) != 2:
		raise ValueError(f"{where}: expected 'x, y', got {text!r}")
	return tuple(number(s.strip(), where) for s in parts)


def parse(text, source="<string>"):
	"""An Ini from the text of a configuration file."""
	ini = Ini(source)
	section = None
	for n, line in enumerate(text.splitlines(), 1):
		for c in ";#":
			line = line.split(c, 1)[0]
		line = line.strip()
		if not line:
			continue
		if line.startswith("["):
			if not line.endswith("]") or not line[1:-1].strip():
				raise ValueError(f"{source}:{n}: expected [section], got {line!r}")
			section = line[1:-1].strip()
			if section in ini:
				raise ValueError(f"{source}:{n}: [{section}] appears twice")
			ini[section] = {}
			continue
		key, eq, value = line.partition("=")
		key = key.strip()
		if not eq or not key:
			raise ValueError(f"{source}:{n}: expected key = value, got {line!r}")
		if section is None:
			raise ValueError(f"{source}:{n}: {key} outside a [section]")
		if key in ini[section]:
			raise ValueError(f"{source}:{n}: [{section}] {key} appears twice")
		ini[section][key] = value.strip()
	return ini


def with_keys(text, sections):
	"""The text of a configuration file with keys set, its layout and
	comments kept: sections = {"tracker": {"alpha": "0.01"}, ...}. A key
	the text already has is replaced on its line, a missing one is added
	at the top of its section, a missing section at the end."""
	lines = text.splitlines()
	for sec, keys in sections.items():
		head = [n for n, l in enumerate(lines) if l.strip().lower() == f"[{sec}]"]
		if not head:
			lines += ["", f"[{sec}]"] + [f"{k} = {v}" for k, v in keys.items()]
			continue
		start = head[0] + 1
		end = next((n for n in range(start, len(lines)) if lines[n].lstrip().startswith("[")), len(lines))
		missing = []
		for k, v in keys.items():
			at = [n for n in range(start, end) if lines[n].split("=")[0].strip() == k]
			if at:
				lines[at[0]] = f"{k} = {v}"
			else:
				missing.append(f"{k} = {v}")
		lines[start:start] = missing
	return "\n".join(lines) + "\n"


def read(path):
	"""An Ini from the file at path."""
	with open(path, encoding="utf-8") as f:
		return parse(f.read(), path)

"""The documentation against the program, so the two cannot drift apart.

From the README, docs/*.md and the man pages (docs/man/) this takes
- every configuration key: `[section] key` mentions, `key = value` lines
  of INI blocks (a whole example file, or a fragment under `[section]`
  headers), and the keys the man page lists under `.SS [section]`;
- every key name with a unit glued on (`stale_after_s` for `stale_after`),
  the spelling of a C field, not of the file;
- every example command of bucketd and bucketd-decode, in code blocks and
  inline code, and the repository files they name with -c;
and checks each with the program: `build/bucketd --check-config -c FILE`
on the reference configuration with that key set (the parser must know
it; a key the docs show being refused as unknown must be refused), and
`--help` of that program for every option an example uses.

Also: no tracked file cites a file the repository does not have (design
notes that stayed outside it, `../shared/...`), and every relative link
of a Markdown file resolves.
"""

import os
import re
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
BUILD = ROOT / os.environ.get("BUILD", "build")
PROGRAMS = {"bucketd": BUILD / "bucketd", "bucketd-decode": BUILD / "bucketd-decode",
	    "fleet-replay": ROOT / "tools" / "fleet-replay"}
REFERENCE = ROOT / "etc" / "reference-machine.ini"
# [inputs] keys only make sense together: each is checked inside this
# worked example's complete mapping, its DBCs beside the file under test
# (and the MH one also as "sensors.dbc", the name of the syntax examples).
INPUTS_EXAMPLE = ROOT / "dbc" / "sensors" / "temposonics-mh-j1939.ini.example"
SENSOR_DBCS = sorted((ROOT / "dbc" / "sensors").glob("*.dbc"))
PLACEHOLDER = re.compile(r"[A-Z][A-Z0-9_]*\.[A-Z][A-Z0-9_]*")  # MESSAGE.SIGNAL
# Units a C field name carries and a configuration key does not.
UNIT_SUFFIXES = ("s", "ms", "us", "m", "mm", "mps", "rad", "hz")


def doc_files(root=ROOT):
	files = [root / "README.md", *sorted((root / "docs").glob("*.md")), *sorted((root / "docs" / "man").glob("*.[1-8]"))]
	return [f for f in files if f.exists()]


def is_man(path):
	return re.fullmatch(r"\.[1-8]", path.suffix) is not None


def roff_text(line):
	"""A roff line as plain text: fonts, escapes and requests dropped."""
	line = re.sub(r"\\f[BIRP]|\\f\(..|\\&|\\\(bu", "", line)
	line = line.replace("\\-", "-").replace("\\e", "\\").replace("\\(aq", "'")
	m = re.match(r"^\.(B|I|BR|RB|IR|RI|BI|IB)\s+(.*)", line)
	if m:
		try:
			parts = shlex.split(m.group(2), posix=True)
		except ValueError:  # an odd quote, or a backslash at the end
			parts = m.group(2).split()
		return "".join(parts) if m.group(1) != "B" and m.group(1) != "I" else " ".join(parts)
	if line.startswith("."):
		return ""
	return line


def lines_of(path):
	"""(line number, plain text, in_block) for each line; in_block marks a
	code block (``` or 4-space indented in Markdown, .nf/.EX in roff)."""
	out = []
	raw = path.read_text(errors="replace").splitlines()
	block = False
	if is_man(path):
		for n, line in enumerate(raw, 1):
			if line.startswith((".nf", ".EX")):
				block = True
				continue
			if line.startswith((".fi", ".EE")):
				block = False
				continue
			out.append((n, roff_text(line), block))
		return out
	prev_blank = True
	indented = False
	for n, line in enumerate(raw, 1):
		if line.startswith("```"):
			block = not block
			continue
		if not block:
			if line.startswith("    ") and (prev_blank or indented) and line.strip():
				indented = True
			elif line.strip():
				indented = False
		out.append((n, line, block or indented))
		prev_blank = not line.strip()
	return out


# ------------------------------------------------------------ the keys
MENTION = re.compile(r"(?<![\w\]])\[([a-z][a-z_]*)\] +([a-z][a-z0-9_]*)(:? *(unknown key|unknown section))?")


def ini_blocks(path):
	"""The INI blocks of a file: lists of (line number, section, key,
	value), from code blocks that have a `[section]` header."""
	blocks, cur, sec = [], [], None
	for n, text, block in lines_of(path) + [(0, "", False)]:
		if not block:
			if cur:
				blocks.append(cur)
			cur, sec = [], None
			continue
		t = text.strip()
		m = re.fullmatch(r"\[([a-z][a-z_]*)\]", t)
		if m:
			# "[section]" over "key = value" is the syntax, not a key
			sec = m.group(1) if m.group(1) != "section" else None
			continue
		m = re.fullmatch(r"([a-z][a-z0-9_]*) *= *([^;#]*?) *(?:[;#].*)?", t)
		if m and sec:
			cur.append((n, sec, m.group(1), m.group(2)))
	return blocks


def key_uses(files=None):
	"""Every key the docs name: (file, line, section, key, value or None,
	expect) with expect 'known' or 'unknown key' / 'unknown section'."""
	uses = []
	for f in files or doc_files():
		rel = f.relative_to(ROOT) if f.is_relative_to(ROOT) else f
		for blk in ini_blocks(f):
			for n, sec, key, val in blk:
				uses.append((str(rel), n, sec, key, val, "known"))
		man_sec = None
		lines = lines_of(f)
		raw = f.read_text(errors="replace").splitlines()
		for n, text, block in lines:
			if block:
				# INI lines were taken above; error examples are mentions.
				if re.fullmatch(r"\s*(\[[a-z_]+\]|[a-z][a-z0-9_]* *=.*)", text):
					continue
			for m in MENTION.finditer(text):
				uses.append((str(rel), n, m.group(1), m.group(2), None, m.group(4) or "known"))
		if is_man(f):
			for i, line in enumerate(raw):
				m = re.match(r"^\.SS \[([a-z_]+)\]", line)
				if m:
					man_sec = m.group(1)
				elif line.startswith((".SH", ".SS")):
					man_sec = None
				elif man_sec and line.startswith(".TP") and i + 1 < len(raw):
					k = re.match(r"^\.B ([a-z][a-z0-9_]*)\s*$", raw[i + 1])
					if k:
						uses.append((str(rel), i + 2, man_sec, k.group(1), None, "known"))
	return uses


def with_key(sec, key, val):
	"""The reference configuration with `key = val` set in [sec]."""
	out, in_sec, done = [], None, False
	base = REFERENCE.read_text()
	if sec == "inputs":
		base += "\n" + INPUTS_EXAMPLE.read_text()
	for line in base.splitlines():
		h = re.match(r"^\s*\[([a-z_]+)\]", line)
		if h:
			if in_sec == sec and not done:
				out.append(f"{key} = {val}")
				done = True
			in_sec = h.group(1)
			out.append(line)
			continue
		if in_sec == sec and re.match(rf"^\s*{re.escape(key)}\s*=", line):
			if not done:
				out.append(f"{key} = {val}")
				done = True
			continue
		out.append(line)
	if not done:
		if in_sec != sec:
			out.append(f"[{sec}]")
		out.append(f"{key} = {val}")
	return "\n".join(out) + "\n"


def check_config(text, tmp_path, name="doc.ini"):
	p = tmp_path / name
	p.write_text(text)
	for dbc in SENSOR_DBCS:
		shutil.copyfile(dbc, tmp_path / dbc.name)
	shutil.copyfile(ROOT / "dbc" / "sensors" / "temposonics-mh-j1939.dbc", tmp_path / "sensors.dbc")
	r = subprocess.run([str(PROGRAMS["bucketd"]), "--check-config", "-c", str(p)], capture_output=True, text=True)
	return r.returncode, r.stdout + r.stderr


def value_for(sec, key, uses):
	"""A value to set: one the docs give, else the reference file's, else
	a placeholder (then only the parser's knowing the key is checked)."""
	for _, _, s, k, v, _ in uses:
		if (s, k) == (sec, key) and v is not None and not PLACEHOLDER.fullmatch(v):
			return v
	m = re.search(rf"^\[{re.escape(sec)}\][^\[]*?^\s*{re.escape(key)}\s*=\s*([^;\n]*?)\s*(;.*)?$",
		      REFERENCE.read_text(), re.M | re.S)
	return m.group(1) if m else "@@"


def key_problems(uses, tmp_path):
	"""What the program says against the docs' keys, one line each."""
	problems = []
	seen = {}
	for f, n, sec, key, val, expect in uses:
		if val is not None and PLACEHOLDER.fullmatch(val):
			val = None  # syntax, not an example: only the key is checked
		v = val if val is not None else value_for(sec, key, uses)
		sig = (sec, key, v, expect, val is None)
		if sig not in seen:
			rc, msg = check_config(with_key(sec, key, v), tmp_path)
			if expect != "known":
				ok = expect in msg
			elif val is not None:
				ok = rc == 0  # an example value must be accepted
			else:
				ok = rc == 0 or (f"[{sec}] {key}:" in msg and "unknown key" not in msg
						 and "unknown section" not in msg)
			seen[sig] = None if ok else msg.strip().splitlines()[-1]
		if seen[sig]:
			problems.append(f"{f}:{n}: [{sec}] {key}" + (f" = {val}" if val is not None else "")
					+ f" (expected {expect}): {seen[sig]}")
	return problems


def unit_suffix_problems(known, files=None):
	"""Key names with a unit glued on, anywhere in the docs' text."""
	problems = []
	for f in files or doc_files():
		rel = f.relative_to(ROOT) if f.is_relative_to(ROOT) else f
		for n, text, _ in lines_of(f):
			for w in re.findall(r"(?<![\w.-])([a-z][a-z0-9]*(?:_[a-z0-9]+)+)(?![\w(])", text):
				if w in known:
					continue
				base, _, suffix = w.rpartition("_")
				if base in known and suffix in UNIT_SUFFIXES:
					problems.append(f"{rel}:{n}: {w}: not a configuration key (the key is {base})")
	return problems


@pytest.fixture(scope="module")
def built():
	for name, p in PROGRAMS.items():
		if not os.access(p, os.X_OK):
			pytest.fail(f"{p} missing: make cmds")
	return PROGRAMS


def test_docs_name_keys_the_parser_knows(built, tmp_path):
	uses = key_uses()
	assert len({(s, k) for _, _, s, k, _, e in uses if e == "known"}) >= 20, "too few keys found in the docs"
	problems = key_problems(uses, tmp_path)
	assert not problems, "keys in the docs that the parser disagrees with:\n" + "\n".join(problems)


def test_docs_spell_keys_without_units(built, tmp_path):
	uses = key_uses()
	known = {k for _, _, _, k, _, e in uses if e == "known"}
	problems = unit_suffix_problems(known)
	assert not problems, "\n".join(problems)


def test_example_files_are_valid(built, tmp_path):
	"""Whole INI blocks (they have [pins]) are complete example files."""
	n = 0
	for f in doc_files():
		for blk in ini_blocks(f):
			secs = {s for _, s, _, _ in blk}
			if "pins" not in secs:
				continue
			text, last = [], None
			for _, s, k, v in blk:
				if s != last:
					text.append(f"[{s}]")
					last = s
				text.append(f"{k} = {v}")
			rc, msg = check_config("\n".join(text) + "\n", tmp_path)
			assert rc == 0, f"{f}: the example configuration at line {blk[0][0]} is refused: {msg}"
			n += 1
	assert n >= 1, "no complete example configuration found in the docs"


# ------------------------------------------------------- the commands
PROG_WORD = re.compile(r"^(?:\S*/)?(bucketd|bucketd-decode|fleet-replay)$")


def example_commands(files=None):
	"""(file, line, program, [args]) for each bucketd or bucketd-decode
	command in a code block, or in inline code in the text."""
	cmds = []
	for f in files or doc_files():
		rel = f.relative_to(ROOT) if f.is_relative_to(ROOT) else f
		lines = lines_of(f)
		i = 0
		while i < len(lines):
			n, text, block = lines[i]
			spans = []
			if block:
				t = text
				while t.rstrip().endswith("\\") and i + 1 < len(lines):
					i += 1
					t = t.rstrip()[:-1] + " " + lines[i][1]
				spans.append(t)
			else:
				spans += re.findall(r"`([^`]+)`", text)
			i += 1
			for s in spans:
				s = re.sub(r"^\s*\$ ", "", s)
				s = re.sub(r"\s#.*$", "", s)
				for seg in re.split(r"\||;|&&|>|<", s):
					try:
						words = shlex.split(seg)
					except ValueError:
						words = seg.split()
					if not words:
						continue
					m = PROG_WORD.match(words[0])
					# "bucketd --replay: ticks: ..." is a log line, not a command
					if m and len(words) > 1 and not words[1].endswith(":"):
						cmds.append((str(rel), n, m.group(1), words[1:]))
	return cmds


def help_text(prog):
	r = subprocess.run([str(PROGRAMS[prog]), "--help"], capture_output=True, text=True)
	assert r.returncode == 0, r.stderr
	return r.stdout


def option_problems(cmds, helps):
	problems = []
	for f, n, prog, args in cmds:
		h = helps[prog]
		for a in args:
			if not a.startswith("-") or a == "-" or re.fullmatch(r"-\d.*", a):
				continue
			if a.startswith("--"):
				opt = a.split("=", 1)[0]
				ok = re.search(rf"(?<![\w-]){re.escape(opt)}(?![\w-])", h) is not None
			else:
				ok = all(re.search(rf"(?<![\w-])-{re.escape(c)}(?![\w-])", h) for c in a[1:])
			if not ok:
				problems.append(f"{f}:{n}: {prog} {' '.join(args)}: {a} is not in {prog} --help")
	return problems


def test_example_commands_use_real_options(built):
	cmds = example_commands()
	assert len(cmds) >= 10, f"only {len(cmds)} example commands found"
	helps = {p: help_text(p) for p in PROGRAMS}
	problems = option_problems(cmds, helps)
	assert not problems, "\n".join(problems)


def test_example_command_files_exist_and_are_valid(built, tmp_path):
	"""A repository file an example passes with -c exists and is a valid
	configuration (generated files under build/ and placeholders aside)."""
	for f, n, prog, args in example_commands():
		for opt, val in zip(args, args[1:]):
			if opt not in ("-c", "--config") or "/" not in val or val.startswith(("/", "build/", "<")):
				continue
			p = ROOT / val
			assert p.exists(), f"{f}:{n}: {val} is not in the repository"
			r = subprocess.run([str(PROGRAMS["bucketd"]), "--check-config", "-c", str(p)], capture_output=True, text=True)
			assert r.returncode == 0, f"{f}:{n}: {val}: {r.stderr}"


# ------------------------------------------------ the test can fail
BAD_DOC = """# a page

The sensors go stale after `stale_after_s`; see `[sensors] invalid_after_s`.
Run `bucketd --replay in.log --no-such-option`.

    [tracker]
    sigma_thresh = 0.1
"""


def test_checks_catch_bad_names(built, tmp_path):
	"""The checks above find what issue 11 found: field names for keys,
	an option the program does not have, an unknown key in an INI block."""
	bad = tmp_path / "bad.md"
	bad.write_text(BAD_DOC)
	uses = key_uses([bad])
	problems = key_problems(uses, tmp_path)
	assert any("[sensors] invalid_after_s" in p and "unknown key" in p for p in problems), problems
	assert any("[tracker] sigma_thresh = 0.1" in p for p in problems), problems
	known = {k for _, _, _, k, _, e in key_uses() if e == "known"}
	assert any("stale_after_s" in p for p in unit_suffix_problems(known, [bad]))
	helps = {p: help_text(p) for p in PROGRAMS}
	assert any("--no-such-option" in p for p in option_problems(example_commands([bad]), helps))


# ----------------------------------------------- citations stay inside
def tracked_files():
	r = subprocess.run(["git", "ls-files", "-z"], cwd=ROOT, capture_output=True, text=True)
	if r.returncode != 0:
		pytest.fail(f"git ls-files: {r.stderr}")
	return [p for p in r.stdout.split("\0") if p]


def citation_problems(files, present):
	"""Citations of files that are not in `present` (paths relative to
	the root): any NAME.md by its name, ../shared or /work/shared paths,
	and relative Markdown links."""
	names = {os.path.basename(p) for p in present}
	problems = []
	for rel in files:
		p = ROOT / rel
		try:
			text = p.read_text()
		except (UnicodeDecodeError, OSError):
			continue
		for n, line in enumerate(text.splitlines(), 1):
			for m in re.finditer(r"(?<![\w/.-])((?:[\w.-]+/)*[A-Za-z][\w-]*\.md)\b", line):
				if os.path.basename(m.group(1)) not in names:
					problems.append(f"{rel}:{n}: cites {m.group(1)}, which is not in the repository")
			if re.search(r"\.\./shared\b|/work/shared\b", line):
				problems.append(f"{rel}:{n}: cites a path outside the repository: {line.strip()[:80]}")
			if rel.endswith(".md"):
				for m in re.finditer(r"\]\(([^)#\s]+)(#[^)]*)?\)", line):
					target = m.group(1)
					if re.match(r"^[a-z]+:", target):
						continue
					if os.path.normpath(os.path.join(os.path.dirname(rel), target)) not in present:
						problems.append(f"{rel}:{n}: links {target}, which is not in the repository")
	return problems


def test_no_citation_outside_the_repository():
	files = tracked_files()
	present = set(files)
	for f in files:  # directories count as present too
		d = os.path.dirname(f)
		while d:
			present.add(d)
			d = os.path.dirname(d)
	# This file names its probes of the check itself.
	me = str(Path(__file__).resolve().relative_to(ROOT))
	problems = citation_problems([f for f in files if f != me], present)
	assert not problems, "\n".join(problems)


def test_citation_check_can_fail(tmp_path):
	bad = ROOT / "build" / "citation-probe.md"
	bad.parent.mkdir(exist_ok=True)
	bad.write_text("See ALGORITHM.md section 5, ../shared/design/ENVIRONMENT.md and [the notes](notes/gone.md).\n")
	try:
		problems = citation_problems(["build/citation-probe.md"], {"README.md"})
	finally:
		bad.unlink()
	for what in ("cites ALGORITHM.md", "cites ../shared/design/ENVIRONMENT.md", "outside the repository",
		     "links notes/gone.md"):
		assert any(what in p for p in problems), (what, problems)


def live_limits_in_docs(text):
	"""{row name: (tip RMS, max) in mm} of the live suite's table in
	docs/testing.md, for the rows that state both."""
	out = {}
	for m in re.finditer(r"^\| ([^|]+?) \|[^\n]*?tip RMS <= ([\d.]+) mm, max <= ([\d.]+) mm", text, re.M):
		out[m.group(1)] = (float(m.group(2)), float(m.group(3)))
	return out


def test_live_limits_as_documented():
	"""docs/testing.md states the live suite's accuracy limits as
	tests/live/test_live.py has them."""
	import test_live as T
	doc = live_limits_in_docs((ROOT / "docs" / "testing.md").read_text())
	want = {"normal accuracy": (T.NORMAL_RMS, T.NORMAL_MAX), "bucket toggle": (T.TOGGLE_RMS, T.TOGGLE_MAX)}
	for row, (rms, mx) in want.items():
		assert row in doc, f"docs/testing.md has no '{row}' row with tip RMS and max limits"
		assert doc[row] == pytest.approx((rms * 1000, mx * 1000)), \
			f"docs/testing.md, {row}: tip RMS <= {doc[row][0]} mm, max <= {doc[row][1]} mm; " \
			f"test_live.py: {rms * 1000:g} mm, {mx * 1000:g} mm"
	assert live_limits_in_docs("| bucket toggle | x | tip RMS <= 15 mm, max <= 80 mm |") == \
		{"bucket toggle": (15.0, 80.0)}


NUMBER_WORDS = ("zero one two three four five six seven eight nine ten eleven twelve thirteen fourteen "
		"fifteen sixteen seventeen eighteen nineteen").split()
TENS_WORDS = {"twenty": 20, "thirty": 30, "forty": 40}


def number_word(word):
	"""The value of an English number word up to 49 ("twenty-seven")."""
	head, _, unit = word.partition("-")
	if head in TENS_WORDS:
		return TENS_WORDS[head] + (NUMBER_WORDS.index(unit) if unit else 0)
	return NUMBER_WORDS.index(head)


def live_test_counts(text):
	"""Every "all N tests" of a text, N spelled in words."""
	return [number_word(m.group(1)) for m in re.finditer(r"\ball ([a-z]+(?:-[a-z]+)?) tests\b", text)]


def test_live_test_count_as_documented():
	"""README and docs/testing.md say how many tests the live suite has:
	as many as pytest collects from tests/live."""
	got = subprocess.run([sys.executable, "-m", "pytest", "--collect-only", "-q",
			      str(ROOT / "tests" / "live")], capture_output=True, text=True, cwd=ROOT)
	m = re.search(r"^(\d+) tests? collected", got.stdout, re.M)
	assert m, got.stdout[-2000:] + got.stderr[-2000:]
	collected = int(m.group(1))
	for name in ("README.md", "docs/testing.md"):
		counts = live_test_counts((ROOT / name).read_text())
		assert counts, f"{name} does not say how many tests the live suite has"
		assert all(c == collected for c in counts), f"{name} says {counts}; pytest collects {collected}"
	assert live_test_counts("runs all twenty-seven tests, all nine tests") == [27, 9]


def preset_mentions(text):
	"""(preset, seconds) for each "`NAME` (N s)" of a scenario table."""
	return [(m.group(1), float(m.group(2))) for m in re.finditer(r"`([a-z][a-z-]*)` \((\d+) s\)", text)]


def test_scenario_presets_as_documented():
	"""The scenario tables of the docs name tracegen's presets at their
	lengths, and `tracegen --list-scenarios` says, for every preset whose
	cycles differ per front, what it does on each front."""
	from bucketsim import cli, scenarios
	from bucketsim.geometry import FRONT_PINS
	import io
	problems = []
	for f in doc_files():
		for name, secs in preset_mentions(f.read_text(errors="replace")):
			sc = scenarios.PRESETS.get(name)
			if sc is None:
				problems.append(f"{f.name}: `{name}` is not a tracegen preset")
			elif sc.duration != secs:
				problems.append(f"{f.name}: `{name}` ({secs:g} s); the preset lasts {sc.duration:g} s")
	assert not problems, "\n".join(problems)
	assert preset_mentions("| x | `toggle` (35 s) | y |") == [("toggle", 35.0)]
	out = io.StringIO()
	cli.list_scenarios(out)
	listing = out.getvalue()
	for name, sc in scenarios.PRESETS.items():
		assert re.search(rf"^{re.escape(name)} +{sc.duration:.0f} s  ", listing, re.M), name
		kinds = set(sc.mix or ([sc.cycles] if isinstance(sc.cycles, str) else sc.cycles))
		if sc.fronts:
			assert set(sc.fronts) == set(FRONT_PINS), name
			for front, note in sc.fronts.items():
				assert f"{front}: {note}" in listing and note in sc.describe(front), (name, front)
		elif name == "normal" or kinds & (set(scenarios.FRONT_NOTES) - {"normal"}):
			# Its cycles differ per front: it refers to the preset that says how.
			assert re.search(r"`[a-z-]+`", sc.doc), f"{name}: no word of what it does per front"


def drawn_pins(text, marker, width=46):
	"""{pin: (column, line)} of the single letters in the left `width`
	columns of the first code block after `marker`."""
	block = text[text.index(marker):].split("```")[1].splitlines()
	out = {}
	for n, line in enumerate(block):
		for m in re.finditer(r"(?<![A-Za-z])[a-z](?![A-Za-z])", line[:width]):
			out[m.group(0)] = (m.start(), n)
	return out


def test_backhoe_drawing_to_scale():
	"""docs/model.md draws the backhoe's loops to scale (4 columns and 2
	lines a metre) from etc/reference-backhoe.ini: every pin, where its
	coordinates put it, to a character."""
	from bucketsim.geometry import load_machine
	m = load_machine(str(ROOT / "etc" / "reference-backhoe.ini"))
	got = drawn_pins((ROOT / "docs" / "model.md").read_text(), "The backhoe's four loops, drawn to scale")
	assert set(got) == set(m.pins), sorted(got)
	ca, la = got["a"]
	for p, (x, y) in m.pins.items():
		col, line = got[p]
		assert abs(col - ca - 4 * x) <= 1 and abs(line - la + 2 * y) <= 1, (p, got[p], (x, y))

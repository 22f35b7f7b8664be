"""The live suite's tick recovery (tests/live/livebus.py,
ticks_from_counters), checked without a bus: each output frame's tick
from its rolling counter (tick index mod 16) and its arrival, through a
stall that delays 30 ticks of outputs into one burst and through a link
loss that drops two seconds of them."""

import numpy as np
import pytest

import livebus

RATE = 200.0
K0 = 352_468_800_000 // 5000 * 5  # some tick of 2025, not a multiple of 16


def frames(ticks, arrive):
	"""Three output frames per tick (as bucketd sends), arriving at
	arrive(k) + 0.1 ms per frame."""
	k = np.repeat(np.asarray(ticks, np.int64), 3)
	arr = np.array([arrive(int(x)) for x in k]) + np.tile([0.0, 1e-4, 2e-4], len(ticks))
	return k, arr, k % 16


def steady(k):
	return k / RATE + 0.0007


def test_steady_latency():
	k, arr, ctr = frames(range(K0, K0 + 400), steady)
	np.testing.assert_array_equal(livebus.ticks_from_counters(arr, ctr, RATE), k)


def test_stall_then_burst():
	"""The guest stops for 30 ticks; bucketd then runs them in order and
	their outputs arrive in one burst. Each keeps its own tick, where
	counter-nearest-to-arrival would put the burst 16 ticks off."""
	stall = range(K0 + 100, K0 + 130)

	def arrive(k):
		return (K0 + 130) / RATE + 0.001 if k in stall else steady(k)
	k, arr, ctr = frames(range(K0, K0 + 300), arrive)
	got = livebus.ticks_from_counters(arr, ctr, RATE)
	np.testing.assert_array_equal(got, k)
	# A burst that opens the recording is placed as well.
	sel = k >= K0 + 100
	np.testing.assert_array_equal(livebus.ticks_from_counters(arr[sel], ctr[sel], RATE), k[sel])


def test_outputs_lost_over_a_link_loss():
	"""No outputs for 2.015 s (403 ticks: the counter cannot tell how
	many): the outputs after the gap are placed by their arrival."""
	for lost in (403, 400):
		ticks = list(range(K0, K0 + 200)) + list(range(K0 + 200 + lost, K0 + 400 + lost))
		k, arr, ctr = frames(ticks, steady)
		np.testing.assert_array_equal(livebus.ticks_from_counters(arr, ctr, RATE), k)


def test_wrong_counter_shows():
	"""The recovery is not a copy of arrival: a frame whose counter says
	another tick is put on that tick, which the counter checks catch."""
	k, arr, ctr = frames(range(K0, K0 + 100), steady)
	ctr = ctr.copy()
	ctr[150:] = (ctr[150:] + 1) % 16
	got = livebus.ticks_from_counters(arr, ctr, RATE)
	assert np.any(got != k)


def replay_of(k, content):
	"""The replay's frames by tick: content(k, n) for the three frames."""
	rep = {}
	for x in k:
		rep.setdefault(int(x), [])
	for n, x in enumerate(k):
		rep[int(x)].append(content(int(x), n % 3))
	return rep


def ok_frame(k, n):
	return (0x18FF0000 + n, bytes([k % 256, (k >> 8) % 256, n]))


def late_segment(late_ticks=40):
	"""Steady outputs, then a stall after which every frame of the next
	segment comes late_ticks after its tick: causality alone puts it a
	multiple of 16 ticks off."""
	stall = K0 + 200

	def arrive(k):
		return (k + late_ticks) / RATE + 0.001 if k >= stall else steady(k)
	k, arr, ctr = frames(range(K0, K0 + 400), arrive)
	return k, arr, ctr, k >= stall


def test_late_segment_placed_by_the_replay():
	"""Every frame of a segment 40 ticks late: the counter and causality
	put it 32 ticks late, the replay's content puts it on its ticks, and
	its placement counts as known."""
	k, arr, ctr, late = late_segment()
	rep = replay_of(k, ok_frame)
	fr = [ok_frame(int(x), n % 3) for n, x in enumerate(k)]
	causal = livebus.ticks_from_counters(arr, ctr, RATE)
	assert np.all(causal[late] - k[late] == 32) and np.all(causal[~late] == k[~late])
	got, placed = livebus.place_outputs(arr, ctr, RATE, frames=fr, replay=rep)
	np.testing.assert_array_equal(got, k)
	assert placed.all()


def test_late_segment_the_replay_cannot_place():
	"""The same segment, but most of its frames are not the replay's
	(late frames changed what bucketd computed): no placement is borne
	out, and place_outputs() says so for that segment only."""
	k, arr, ctr, late = late_segment()
	rep = replay_of(k, ok_frame)
	fr = [ok_frame(int(x), n % 3) if not late[n] or n % 3 == 0 else (0x18FF0000, b"held")
	      for n, x in enumerate(k)]
	got, placed = livebus.place_outputs(arr, ctr, RATE, frames=fr, replay=rep)
	np.testing.assert_array_equal(placed, ~late)
	np.testing.assert_array_equal(got[~late], k[~late])
	# a steady run the replay confirms everywhere
	k2, arr2, ctr2 = frames(range(K0, K0 + 400), steady)
	_, placed2 = livebus.place_outputs(arr2, ctr2, RATE, frames=[ok_frame(int(x), n % 3) for n, x in enumerate(k2)],
					   replay=replay_of(k2, ok_frame))
	assert placed2.all()


PER_LATE = 40


def verdict_rows():
	"""1000 judged rows: 100 differ from the replay in a segment the
	recorder could not place, 10 differ in a placed one."""
	n = 1000
	replayed, placed, keep = np.ones(n), np.ones(n), np.ones(n, bool)
	replayed[500:600] = 0
	placed[480:640] = 0
	replayed[100:110] = 0
	return replayed, placed, keep


def test_unplaced_excused_only_beyond_reach():
	replayed, placed, keep = verdict_rows()
	# bucketd ran 20 ticks at once: the 100 unplaced rows are excused,
	# the 10 placed ones need a late frame, which it counted
	stats = {"most_ticks_at_once": 20, "late_frames": 1}
	ok, differ, excused = livebus.replay_verdict(replayed, placed, keep, stats, PER_LATE)
	assert (differ, excused) == (110, 100)
	assert not ok[500:600].any() and not ok[100:110].any() and ok.sum() == 890
	# a grid restart is a stall beyond the reach as well
	assert livebus.replay_verdict(replayed, placed, keep, {"grid_restarts": 1, "late_frames": 1},
				      PER_LATE)[2] == 100
	# without a stall that long, the unplaced rows are differences as any other
	with pytest.raises(AssertionError, match="could not place.*never ran 16 ticks at once"):
		livebus.replay_verdict(replayed, placed, keep, {"most_ticks_at_once": 15, "late_frames": 1}, PER_LATE)
	# and enough late frames still explain them
	assert livebus.replay_verdict(replayed, placed, keep, {"most_ticks_at_once": 8, "late_frames": 3},
				      PER_LATE)[1:] == (110, 0)


def test_other_differences_still_fail():
	"""A stall beyond the reach excuses only the unplaced segment: a
	difference elsewhere that no late frame explains fails the run."""
	replayed, placed, keep = verdict_rows()
	with pytest.raises(AssertionError, match="differ from the replay of the recorded inputs at 10 ticks"):
		livebus.replay_verdict(replayed, placed, keep, {"most_ticks_at_once": 40, "late_frames": 0}, PER_LATE)
	# rows not judged (keep False) are not counted
	keep[100:110] = False
	ok, differ, excused = livebus.replay_verdict(replayed, placed, keep, {"most_ticks_at_once": 40}, PER_LATE)
	assert (differ, excused) == (100, 100)

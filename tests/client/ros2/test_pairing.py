"""Pairing by stamp and the latest-frame-wins slot."""

from __future__ import annotations

import threading

import pytest
from hypothesis import given
from hypothesis import strategies as st

from fuzzygrasp.client.ros2.pairing import LatestSlot, StampPairer


def test_equal_stamps_pair_once_camera_info_is_known():
    p = StampPairer()
    assert p.add_color(10, "c10") is None
    assert p.add_depth(10, "d10") is None  # no camera info yet
    f = p.add_camera_info(10, "i10")
    assert f is not None and (f.stamp_ns, f.color, f.depth, f.camera_info) == (10, "c10", "d10", "i10")
    assert p.add_depth(10, "again") is None  # that pair is used up


def test_different_stamps_do_not_pair_unless_within_slop():
    exact = StampPairer()
    exact.add_camera_info(0, "i")
    exact.add_color(100, "c")
    assert exact.add_depth(101, "d") is None
    loose = StampPairer(slop_ns=5)
    loose.add_camera_info(0, "i")
    loose.add_color(100, "c")
    f = loose.add_depth(104, "d")
    assert f is not None and (f.color, f.depth) == ("c", "d")


def test_a_camera_that_stamps_its_info_gets_each_frame_its_own_info():
    p = StampPairer()
    p.add_camera_info(5, "i5")
    p.add_camera_info(9, "i9")
    p.add_color(5, "c5")
    assert p.add_depth(5, "d5").camera_info == "i5"
    p.add_color(7, "c7")
    assert p.add_depth(7, "d7") is None  # waits for its own info (topics arrive in any order)...
    f = p.add_camera_info(7, "i7")
    assert f is not None and (f.stamp_ns, f.camera_info) == (7, "i7")  # ...and gets it


def test_a_camera_whose_info_has_its_own_clock_gets_the_newest_info():
    p = StampPairer()
    p.add_camera_info(3, "i3")
    p.add_camera_info(9, "i9")
    p.add_color(5, "c5")
    assert p.add_depth(5, "d5").camera_info == "i9"
    p.add_color(7, "c7")
    assert p.add_depth(7, "d7").camera_info == "i9"


@given(st.permutations(["color", "depth", "info"] * 3))
def test_any_arrival_order_pairs_each_frame_with_its_own_info(order):
    """Three frames (stamps 1, 2, 3) whose messages arrive in any order, after one stamped frame."""
    p = StampPairer()
    p.add_camera_info(0, "i0")
    p.add_color(0, "c0")
    assert p.add_depth(0, "d0").camera_info == "i0"
    counts = {"color": 0, "depth": 0, "info": 0}
    frames = []
    for kind in order:
        counts[kind] += 1
        n = counts[kind]
        add = {"color": p.add_color, "depth": p.add_depth, "info": p.add_camera_info}[kind]
        f = add(n, f"{kind[0]}{n}")
        if f is not None:
            frames.append(f)
    assert frames, order
    for f in frames:
        assert (f.color, f.depth, f.camera_info) == (f"c{f.stamp_ns}", f"d{f.stamp_ns}", f"i{f.stamp_ns}")
    assert [f.stamp_ns for f in frames] == sorted({f.stamp_ns for f in frames})  # never an older one after


def test_a_late_message_never_makes_a_stale_frame():
    p = StampPairer()
    p.add_camera_info(0, "i")
    p.add_color(1, "c1")
    p.add_color(2, "c2")
    f = p.add_depth(2, "d2")
    assert f is not None and f.stamp_ns == 2
    assert p.add_depth(1, "d1") is None  # colour 1 went with the newer pair


def test_the_newest_complete_pair_is_taken():
    p = StampPairer()
    p.add_depth(1, "d1")
    p.add_depth(2, "d2")
    p.add_color(1, "c1")
    p.add_color(2, "c2")
    assert p.add_camera_info(0, "i").stamp_ns == 2


@given(st.lists(st.integers(0, 50), min_size=1, max_size=40))
def test_buffers_stay_bounded_and_only_equal_stamps_pair(stamps):
    p = StampPairer(keep=4)
    p.add_camera_info(0, "i")
    for s in stamps:
        assert p.add_color(s, ("c", s)) is None  # no depth has come yet
    frames = [p.add_depth(s, ("d", s)) for s in stamps]
    for f in frames:
        if f is not None:
            assert f.color == ("c", f.stamp_ns) and f.depth == ("d", f.stamp_ns)
    assert len(p._color) <= 4 and len(p._depth) <= 4


def test_bad_parameters_are_refused():
    with pytest.raises(ValueError, match="slop_ns"):
        StampPairer(slop_ns=-1)
    with pytest.raises(ValueError, match="keep"):
        StampPairer(keep=0)


def test_latest_slot_keeps_only_the_newest_and_counts_the_dropped():
    slot: LatestSlot[int] = LatestSlot()
    assert slot.put(1) is False
    assert slot.put(2) is True and slot.put(3) is True
    assert slot.take(0.1) == 3 and slot.dropped == 2
    assert slot.take(0.01) is None


def test_latest_slot_take_wakes_on_put_and_on_close():
    slot: LatestSlot[str] = LatestSlot()
    got: list = []
    t = threading.Thread(target=lambda: got.append(slot.take(10.0)))
    t.start()
    slot.put("x")
    t.join(5)
    assert got == ["x"]
    t = threading.Thread(target=lambda: got.append(slot.take(10.0)))
    t.start()
    slot.close()
    t.join(5)
    assert got == ["x", None] and not t.is_alive()


def test_without_camera_info_colour_and_depth_pair_alone():
    p = StampPairer(needs_info=False)
    assert p.add_color(4, "c4") is None
    f = p.add_depth(4, "d4")
    assert f is not None and (f.stamp_ns, f.color, f.depth, f.camera_info) == (4, "c4", "d4", None)
    assert p.add_depth(5, "d5") is None  # no colour of that stamp

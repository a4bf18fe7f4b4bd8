"""The live folder's watcher (:class:`artrack.tracking.follow.FrameWatcher`) and the follow loop's ends, without
tracking: which files are given, when, in what order."""

from __future__ import annotations

import numpy as np
import pytest

from artrack.errors import ArgumentError, PointCloudError
from artrack.tracking.follow import FrameSkippedWarning, FrameWatcher, follow_folder


def _names(paths):
    return [p.name for p in paths]


def test_a_file_is_given_once_it_is_unchanged_over_two_looks(tmp_path):
    w = FrameWatcher(tmp_path)
    np.save(tmp_path / "f1.npy", np.zeros((3, 3)))
    assert w.look() == []                       # just appeared
    assert _names(w.look()) == ["f1.npy"]       # unchanged since the last look
    assert w.look() == []                       # given once
    with open(tmp_path / "f2.npy", "wb") as fh:
        fh.write(b"\x93NUMPY")
        fh.flush()
        assert w.look() == []
        fh.write(b"more")
        fh.flush()
        assert w.look() == []                   # it grew: still being written
    assert _names(w.look()) == ["f2.npy"]
    (tmp_path / "f3.npy").write_bytes(b"")
    w.look()
    assert w.look() == []                       # an empty file is not complete


def test_natural_order_hidden_files_other_types_and_late_frames(tmp_path):
    w = FrameWatcher(tmp_path)
    for name in ("frame10.npy", "frame2.npy", ".frame3.npy", "notes.txt", "frame9.ply"):
        (tmp_path / name).write_bytes(b"x")
    w.look()
    with pytest.warns(FrameSkippedWarning, match="frame9.ply: a .ply file in a folder of .npy frames"):
        assert _names(w.look()) == ["frame2.npy", "frame10.npy"]
    (tmp_path / "frame5.npy").write_bytes(b"x")
    w.look()
    with pytest.warns(FrameSkippedWarning, match="frame5.npy: it sorts before a frame already tracked"):
        assert w.look() == []
    assert w.left_out == ["frame9.ply", "frame5.npy"]


def test_a_later_file_waits_for_an_earlier_one_still_being_written(tmp_path):
    w = FrameWatcher(tmp_path)
    (tmp_path / "f1.npy").write_bytes(b"x")
    (tmp_path / "f2.npy").write_bytes(b"x")
    w.look()
    (tmp_path / "f1.npy").write_bytes(b"xx")    # f1 still growing: f2 waits too
    assert w.look() == []
    assert _names(w.look()) == ["f1.npy", "f2.npy"]


def test_too_few_frames_make_no_run_and_bad_arguments_are_refused(tmp_path):
    np.save(tmp_path / "f0.npy", np.zeros((3, 3)))
    with pytest.raises(ArgumentError, match="1 frame.s. arrived before the end .interrupt.; tracking needs at least 2"):
        follow_folder(tmp_path, stop=lambda: 1, poll=0.05)
    with pytest.raises(ArgumentError, match="0 frame.s. arrived before the end .idle."):
        follow_folder(_empty(tmp_path), idle=0.2, poll=0.05)
    with pytest.raises(ArgumentError, match="idle must be a positive"):
        follow_folder(tmp_path, idle=0)
    with pytest.raises(PointCloudError, match="not one"):
        follow_folder(tmp_path / "f0.npy")


def test_a_broken_frame_is_a_clear_error(tmp_path):
    (tmp_path / "f0.npy").write_bytes(b"not a numpy file")
    with pytest.raises(PointCloudError, match="f0.npy"):
        follow_folder(tmp_path, idle=5, poll=0.05)


def _empty(tmp_path):
    d = tmp_path / "empty"
    d.mkdir()
    return d

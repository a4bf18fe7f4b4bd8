"""The terminal note for a block that compiles Numba kernels (tracking/warmup.announcing_compilation)."""

import time

import artrack.tracking.warmup as W


def _run(monkeypatch, capsys, counts, seconds):
    monkeypatch.setattr(W, "NOTICE_AFTER_S", 0.05)
    it = iter(counts)
    last = [0]

    def compilations():
        last[0] = next(it, last[0])
        return last[0]

    monkeypatch.setattr(W, "_compilations", compilations)
    with W.announcing_compilation("the start"):
        time.sleep(seconds)
    return capsys.readouterr().err


def test_a_block_that_compiles_is_announced_with_its_time(monkeypatch, capsys):
    err = _run(monkeypatch, capsys, [0, 3], 0.3)
    assert "artrack: compiling the Numba kernels of the start (first run on this machine only" in err
    assert "artrack: kernels of the start compiled in 0 s" in err


def test_a_slow_block_that_only_loads_the_cache_says_nothing(monkeypatch, capsys):
    assert _run(monkeypatch, capsys, [2, 2], 0.3) == ""


def test_a_quick_block_says_nothing(monkeypatch, capsys):
    assert _run(monkeypatch, capsys, [0, 5], 0.0) == ""


def test_an_error_in_the_block_still_ends_the_watcher(monkeypatch, capsys):
    import pytest

    monkeypatch.setattr(W, "NOTICE_AFTER_S", 5.0)
    t0 = time.perf_counter()
    with pytest.raises(ValueError):
        with W.announcing_compilation("the start"):
            raise ValueError("bad cloud")
    assert time.perf_counter() - t0 < 1.0 and capsys.readouterr().err == ""

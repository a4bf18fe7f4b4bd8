"""A sweep's (and a study's) output folder: which folders a sweep may write into, and which files it owns there.

A sweep writes into a folder that is new, empty, or a sweep folder: one whose
:data:`artrack.io.outputs.FOLDER_MARKER` says ``"kind": "sweep"``, or — from
before the marker — one whose ``sweep.json`` is a sweep's (a JSON object with
its ``fingerprint``) or whose ``.sweep.lock`` is a sweep's, or, with ``--adopt``,
one holding orphan run files.
Anything else is refused before any work (:class:`~artrack.errors.SweepError`
naming the folder): a user's folder, and a track run folder too.

In a sweep folder the sweep writes only the paths of :func:`sweep_writes`
(``sweep.json``, ``results.csv``, ``report.md``, ``config.toml``, ``runs/``,
and each clip's figures and data); its manifest lists them, and it is written
(:func:`claim_sweep_folder`) before they are. A file at one of those paths
that the manifest does not list — a user's ``report.md`` put there — is
refused by name, never overwritten; other files in the folder are left alone.

A study's folder holds one sweep folder a regime (``<regime>/``) and
``study.md``, ``study.png`` and ``config.toml``; it follows the same rule with
``"kind": "study"`` (older study folders: ``study.md`` or a regime's sweep
folder inside).
"""

from __future__ import annotations

from pathlib import Path

from ...errors import SweepError, SweepSettingsError
from ...io._reading import peek_json
from ...io.outputs import check_folder, claim_folder, folder_manifest

__all__ = ["SWEEP_FILES", "CLIP_FILES", "STUDY_FILES", "sweep_writes", "is_sweep_folder", "check_sweep_folder",
           "claim_sweep_folder", "adoption_error", "study_writes", "check_study_folder", "claim_study_folder"]

#: what a sweep writes at the top of its folder (``runs/`` holds one sealed file a run)
SWEEP_FILES = ("sweep.json", "results.csv", "report.md", "config.toml", ".sweep.lock", "runs/")
#: what a sweep writes in ``<clip>/`` for each of its clips
CLIP_FILES = ("fig4.png", "error_vs_time.png", "sensitivity.png", "clip.json", "fair-library.json",
              "fair-regimes.json", "pseudo_truth.npy")
#: what a study writes at the top of its folder, beside one sweep folder a regime
STUDY_FILES = ("study.md", "study.png", "verdicts.json", "config.toml")


def sweep_writes(clip_names) -> list[str]:
    """The relative paths a sweep of ``clip_names`` writes in its folder."""
    return list(SWEEP_FILES) + [f"{c}/{f}" for c in clip_names for f in CLIP_FILES]


def _sweep_json_of_a_sweep(folder: Path) -> bool:
    data = peek_json(Path(folder) / "sweep.json", 16 * 1024 * 1024)
    return isinstance(data, dict) and isinstance(data.get("fingerprint"), dict)


def _locked_by_a_sweep(folder: Path) -> bool:
    """A sweep of an older version in progress: its lock (JSON with a pid) before its sweep.json."""
    from .guard import LOCK_NAME

    info = peek_json(Path(folder) / LOCK_NAME, 64 * 1024)
    return isinstance(info, dict) and "pid" in info


def adoption_error(out, n: int) -> SweepSettingsError:
    """What a folder with ``n`` run files but no ``sweep.json`` is told (it names ``--adopt``)."""
    return SweepSettingsError(f"{out} holds {n} run files but no sweep.json, so the settings they were made with "
                              "are unknown; rerun with --adopt to keep those whose recorded settings match these "
                              "(the others are run again), or choose another --out")


def _orphan_runs(folder: Path) -> bool:
    runs = Path(folder) / "runs"
    return runs.is_dir() and not (Path(folder) / "sweep.json").exists() and any(runs.glob("*.json"))


def is_sweep_folder(folder) -> bool:
    """Whether ``folder`` is a sweep's: marked as one, or (older) holding a sweep's ``sweep.json``."""
    folder = Path(folder)
    mark = folder_manifest(folder, "sweep")
    return (mark is not None and mark[0] == "sweep") or (mark is None and _sweep_json_of_a_sweep(folder))


def check_sweep_folder(out, clip_names, inputs=(), adopt: bool = False, option: str = "--out") -> None:
    """Refuse, before any work, a folder a sweep of ``clip_names`` may not write into (module docstring).

    ``inputs``: ``[(label, path)]`` of the sweep's clips; one at a path the sweep writes is refused. A
    ``--config OUT/config.toml`` is not among them: it is read whole when the command starts, and the sweep
    writes the same options back (that is how a sweep is resumed)."""
    out = Path(out)
    if out.is_dir() and folder_manifest(out) is None and _orphan_runs(out) and not adopt:
        raise adoption_error(out, sum(1 for _ in (out / "runs").glob("*.json")))

    def older(d):
        return _sweep_json_of_a_sweep(d) or _locked_by_a_sweep(d) or (adopt and _orphan_runs(d))

    check_folder(out, "sweep", sweep_writes(clip_names), legacy=older, inputs=inputs, option=option,
                 error=SweepError)


def claim_sweep_folder(out, clip_names) -> None:
    """Mark ``out`` as a sweep folder listing what a sweep of ``clip_names`` writes (before writing it)."""
    claim_folder(out, "sweep", sweep_writes(clip_names))


def study_writes(regimes) -> list[str]:
    """The relative paths a study of ``regimes`` writes in its folder (``<regime>/``: a sweep folder)."""
    return list(STUDY_FILES) + [f"{r}/" for r in regimes]


def check_study_folder(out, regimes, clip_names, inputs=(), option: str = "--out") -> None:
    """Refuse, before any work, a folder a study may not write into: the study's own rule for its top, and
    the sweep rule for each regime's folder."""
    out = Path(out)

    def older(d):
        return (d / "study.md").is_file() or any(is_sweep_folder(d / r) for r in regimes)

    check_folder(out, "study", study_writes(regimes), legacy=older, inputs=inputs, option=option, error=SweepError)
    for r in regimes:
        check_sweep_folder(out / r, clip_names, inputs, option=option)


def claim_study_folder(out, regimes) -> None:
    """Mark ``out`` as a study folder listing what a study of ``regimes`` writes at its top."""
    claim_folder(out, "study", study_writes(regimes))

"""The sweep's folder on disk: ``sweep.json`` (the settings' fingerprint), ``runs/*.json`` (one a run), per-clip data.

Nothing read back is trusted: a run file counts as done only when it passes
:func:`artrack.experiments.sweep.guard.verify` (its checksum, its settings, its
key and seed, finite metrics) against the folder's ``sweep.json``; the
others are listed in :attr:`RunStore.rejected` and run again. A folder with
run files but no ``sweep.json`` is refused (their settings are unknown) unless
``adopt=True``, which keeps the runs whose sealed settings match the new ones.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ...errors import ArtrackError, SweepSettingsError
from ...io._npz import read_npy
from . import guard
from ...io._files import atomic_path, write_text_atomic
from ...io._json import _default as _json_default
from .spec import RunKey, SweepSpec, run_seed, tasks


def _atomic_write(path: Path, text: str) -> None:
    # durable: a resumed sweep trusts every run file it finds
    write_text_atomic(path, text, durable=True)


def _dumps(obj) -> str:
    # NaN stays NaN here (Python's json reads it back), unlike artrack.io._json.dumps
    return json.dumps(obj, indent=1, default=_json_default) + "\n"


class RunStore:
    """The sweep's folder: ``sweep.json``, ``runs/*.json``, per-clip ``<clip>/clip.json``."""

    def __init__(self, out):
        self.out = Path(out)
        self.runs = self.out / "runs"
        self._fp = None       # the folder's fingerprint, read from sweep.json once
        self.rejected = {}    # RunKey -> why its run file was not trusted

    def fingerprint(self) -> dict | None:
        """The fingerprint recorded in ``sweep.json`` (None without a readable one)."""
        if self._fp is None:
            try:
                fp = json.loads(self.settings_path.read_text())["fingerprint"]
            except (OSError, ValueError, KeyError, TypeError):
                return None
            self._fp = fp if isinstance(fp, dict) else None
        return self._fp

    def orphan_runs(self) -> int:
        """Run files in a folder that has no ``sweep.json`` (0 when it has one)."""
        if self.settings_path.exists() or not self.runs.is_dir():
            return 0
        return sum(1 for _ in self.runs.glob("*.json"))

    def check_adoption(self, adopt: bool) -> None:
        """Refuse a folder holding run files but no ``sweep.json``, unless ``adopt``."""
        from .folder import adoption_error

        n = self.orphan_runs()
        if n and not adopt:
            raise adoption_error(self.out, n)

    @property
    def settings_path(self) -> Path:
        return self.out / "sweep.json"

    def clip_dir(self, clip: str) -> Path:
        return self.out / clip

    def check(self, fingerprint: dict) -> dict:
        """The stored fingerprint (``{}`` for a new folder); :class:`SweepSettingsError` when the folder
        holds a sweep with other settings."""
        if not self.settings_path.exists():
            return {}
        try:
            stored = json.loads(self.settings_path.read_text())["fingerprint"]
            if not isinstance(stored, dict) or not isinstance(stored.get("clips", {}), dict):
                raise TypeError("the fingerprint is not a JSON object")
        except (OSError, ValueError, KeyError, TypeError) as exc:
            raise SweepSettingsError(f"{self.settings_path} is unreadable ({exc}); use another output "
                                     f"folder or remove it") from None
        stored_clips = stored.get("clips", {})
        diffs = [f"{k}: {stored.get(k)!r} there, {v!r} now" for k, v in fingerprint.items()
                 if k != "clips" and stored.get(k) != v]
        diffs += [f"clip {c}: file changed (sha256 {stored_clips[c][:12]}… there, {h[:12]}… now)"
                  for c, h in fingerprint["clips"].items() if c in stored_clips and stored_clips[c] != h]
        if diffs:
            raise SweepSettingsError(f"{self.out} holds a sweep made with other settings ("
                                     + "; ".join(diffs) + "); rerun with the same settings to resume, "
                                     "or choose another --out")
        return stored

    def init(self, spec: SweepSpec, fingerprint: dict | None = None, adopt: bool = False) -> dict:
        """Check the folder against ``spec`` (its ``fingerprint()`` unless given) and record the settings.

        A folder with run files but no ``sweep.json`` is refused unless ``adopt``."""
        fp = spec.fingerprint() if fingerprint is None else fingerprint
        self.check_adoption(adopt)
        stored_clips = self.check(fp).get("clips", {})
        merged = dict(fp)
        merged["clips"] = {**stored_clips, **fp["clips"]}
        self.runs.mkdir(parents=True, exist_ok=True)
        grid = {"clips": list(spec.clips), "priors": list(spec.priors), "particles": list(spec.particles),
                "trials": spec.trials}
        _atomic_write(self.settings_path, _dumps({"format": "artrack-sweep", "fingerprint": merged, "last_grid": grid}))
        self._fp = merged
        return merged

    def path(self, key: RunKey) -> Path:
        return self.runs / key.filename

    def load(self, key: RunKey) -> dict | None:
        """``key``'s row when its run file exists and passes every check, else None (and the reason in
        :attr:`rejected` when a file was there)."""
        path = self.path(key)
        try:
            row = json.loads(path.read_text())
        except FileNotFoundError:
            return None
        except (OSError, ValueError, RecursionError) as exc:
            self.rejected[key] = f"unreadable ({type(exc).__name__})"
            return None
        fp = self.fingerprint()
        why = "the folder has no readable sweep.json" if fp is None else guard.verify(row, key, fp)
        if why is not None:
            self.rejected[key] = why
            return None
        self.rejected.pop(key, None)
        return {k: v for k, v in row.items() if k not in ("settings", "checksum")}

    def done(self, key: RunKey) -> bool:
        return self.load(key) is not None

    def save(self, row: dict) -> None:
        key = RunKey(row["clip"], row["prior"], int(row["particles"]), int(row["trial"]),
                     float(row.get("factor", 0.0)))
        fp = self.fingerprint()
        if fp is None:
            raise SweepSettingsError(f"{self.settings_path} is missing: init() the folder before saving runs")
        _atomic_write(self.path(key), _dumps(guard.seal(row, fp)))

    def load_clip_info(self, clip: str) -> dict | None:
        try:
            info = json.loads((self.clip_dir(clip) / "clip.json").read_text())
        except (OSError, ValueError, RecursionError):
            return None
        return info if isinstance(info, dict) else None

    def save_clip_info(self, clip: str, info: dict) -> None:
        _atomic_write(self.clip_dir(clip) / "clip.json", _dumps(info))

    def library_path(self, clip: str, kind: str = "pooled") -> Path:
        """The fair protocol's prior library for scored ``clip`` (trained without it): the pooled one
        (``fair-library.json``) or the default pipeline's two-regime one (``fair-regimes.json``)."""
        return self.clip_dir(clip) / ("fair-regimes.json" if kind == "regimes" else "fair-library.json")

    def load_training(self, clip: str, kind: str = "pooled"):
        """The fair protocol's library of ``clip`` (a PriorLibrary, or a RegimeLibrary for ``kind``
        "regimes"), or None when not trained yet."""
        from ...errors import LibraryError
        from ...priors.library.files import load_prior_library
        from ...priors.library.pooled import PriorLibrary, load_library
        from ...priors.library.regimes import RegimeLibrary

        path = self.library_path(clip, kind)
        try:
            if not path.exists():
                return None
            lib = load_prior_library(path) if kind == "regimes" else load_library(path)
        except LibraryError:
            return None  # a torn or foreign file: trained again
        return lib if isinstance(lib, RegimeLibrary if kind == "regimes" else PriorLibrary) else None

    def save_training(self, clip: str, library, kind: str = "pooled") -> None:
        from ...priors.library.pooled import save_library
        from ...priors.library.regimes import save_regimes

        self.clip_dir(clip).mkdir(parents=True, exist_ok=True)
        (save_regimes if kind == "regimes" else save_library)(library, self.library_path(clip, kind))

    def pseudo_truth_path(self, clip: str) -> Path:
        return self.clip_dir(clip) / "pseudo_truth.npy"

    def load_pseudo_truth(self, clip: str):
        info = self.load_clip_info(clip) or {}
        p = self.pseudo_truth_path(clip)
        if not isinstance(info.get("pseudo_truth"), dict) or not p.exists():
            return None
        try:
            truth = read_npy(p, SweepSettingsError)
        except ArtrackError:
            return None  # damaged: the filter runs again
        if truth.ndim != 3 or truth.shape[2] != 3 or truth.dtype.kind != "f" or not np.all(np.isfinite(truth)):
            return None
        return truth, info["pseudo_truth"]

    def save_pseudo_truth(self, clip: str, truth: np.ndarray, stats: dict) -> None:
        with atomic_path(self.pseudo_truth_path(clip), durable=True) as tmp:
            np.save(tmp, np.asarray(truth))
        info = self.load_clip_info(clip) or {}
        info["pseudo_truth"] = stats
        self.save_clip_info(clip, info)


def plan(spec: SweepSpec, out, adopt: bool = False) -> list[tuple[RunKey, int, bool]]:
    """``(key, seed, done)`` of every run of the grid; reads ``out`` but writes nothing (a folder a sweep
    may not write into is refused: :func:`artrack.experiments.sweep.folder.check_sweep_folder`)."""
    from .folder import check_sweep_folder

    store = RunStore(out)
    check_sweep_folder(out, spec.clip_names, adopt=adopt)
    if store.out.exists():
        fp = spec.fingerprint()
        store.check(fp)
        store.check_adoption(adopt)
        if store.fingerprint() is None:
            store._fp = fp  # adopting: the runs that would be kept are those sealed with these settings
    return [(k, run_seed(spec.seed, k), store.done(k)) for k in tasks(spec)]

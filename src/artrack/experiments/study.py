"""``artrack study``: the fair comparison of the priors across the regimes where a prior should matter.

A study is a set of sweeps (:mod:`artrack.experiments.sweep`), one a regime and
tracker, in subfolders ``DIR/<pipeline>/<regime>/`` (``pipeline``: "paper", the
paper's filter, or "default", ``artrack track``'s) and, for the ablations of the
default pipeline (one part switched off at a time, at the baseline regime),
``DIR/default-no-<part>/baseline/`` — each an ordinary, resumable sweep folder with
its own ``sweep.json``, run files, ``report.md`` and figures — all run with the
fair protocol (:mod:`artrack.experiments.fair`) on one Dask cluster. The regimes
(:data:`REGIMES`) are sweep options (:mod:`artrack.simulation.perturbations`):

==============  =====================================================
``baseline``    1000 points a frame, the camera's depth noise, every frame
``points-300``  300 points a frame
``points-100``  100 points a frame
``depth-x3``    the depth noise × 3
``occluded``    an occluder hides the image-right half of the body over the middle 40 % of each clip
``15hz``        every other frame (30 Hz clips tracked at 15 Hz)
==============  =====================================================

The motion type is the clips' own axis: every regime's sweep scores each clip
(arms, punch, wave, walk …) on its own, trained on the others.

``DIR/verdicts.json`` holds each spatial prior's paired gain over the angular prior with its
clustered-bootstrap interval and verdict, and what each ablated part buys
(:mod:`artrack.experiments.verdicts`). ``DIR/study.md`` gives the section "When do the spatial
priors help?" made from it (:func:`when_spatial_helps`), the ablation table
(:func:`ablation_lines`), and per sweep the error ordering, the winner at equal compute and the
verdict on each of the paper's claims (:func:`artrack.experiments.paper.findings`), per clip.
Rerunning the command resumes every sweep.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from ..errors import ArgumentError
from ..io._files import write_text_atomic
from .paper import findings
from .stats import equal_compute, orderings, summarise
from .sweep.spec import ABLATIONS, PIPELINES
from .verdicts import BOOTSTRAP

__all__ = ["REGIMES", "parse_regimes", "parse_pipelines", "parse_ablations", "arm_path", "arm_of", "study_specs",
           "run_study", "write_study", "when_spatial_helps", "ablation_lines", "study_summary", "study_rows"]

#: regime name -> (description, SweepSpec overrides)
REGIMES = {
    "baseline": ("1000 points a frame, the camera's own depth noise, every frame", {}),
    "points-300": ("300 points a frame", {"points": 300}),
    "points-100": ("100 points a frame", {"points": 100}),
    "depth-x3": ("depth noise × 3", {"depth_noise": 3.0}),
    "occluded": ("an occluder hides the image-right half of the body over the middle 40 % of each clip",
                 {"occlusion": (0.3, 0.7)}),
    "15hz": ("every other frame kept (30 Hz clips at 15 Hz)", {"frame_step": 2}),
}

def parse_regimes(text: str | None) -> tuple:
    """``"baseline,points-100"`` -> a tuple of known regime names (all of :data:`REGIMES` for None)."""
    return _parse_list(text, tuple(REGIMES), "regime")


def parse_pipelines(text: str | None) -> tuple:
    """``"paper,default"`` -> a tuple of :data:`~.sweep.spec.PIPELINES` (both for None)."""
    return _parse_list(text, PIPELINES, "pipeline")


def parse_ablations(text: str | None) -> tuple:
    """``"recovery,layers"`` (or ``"all"``) -> a tuple of :data:`~.sweep.spec.ABLATIONS` (none for None)."""
    if text is not None and text.strip() == "all":
        return ABLATIONS
    return _parse_list(text, ABLATIONS, "ablation") if text else ()


def _parse_list(text, known, what) -> tuple:
    if not text:
        return tuple(known)
    names = tuple(dict.fromkeys(r.strip() for r in text.split(",") if r.strip()))
    bad = [r for r in names if r not in known]
    if bad or not names:
        raise ArgumentError(f"unknown {what}(s) {', '.join(bad) or 'none'}; choose from {', '.join(known)}")
    return names


def arm_path(pipeline: str, regime: str, ablate: str | None = None) -> str:
    """The subfolder of one sweep of a study: ``<pipeline>/<regime>`` or ``default-no-<part>/<regime>``."""
    return f"{'default-no-' + ablate if ablate else pipeline}/{regime}"


def arm_of(path: str) -> tuple:
    """``(regime, pipeline, ablate)`` of a study's subfolder (:func:`arm_path`)."""
    label, regime = path.split("/")
    if label.startswith("default-no-"):
        return regime, "default", label[len("default-no-"):]
    return regime, label, None


def study_specs(base, regimes, pipelines=("paper",), ablations=(), ablate_particles=None) -> dict:
    """``{subfolder: SweepSpec}``: ``base`` (a fair-protocol :class:`SweepSpec`) with each regime's options
    in each pipeline, and one default-pipeline sweep a part in ``ablations`` at the baseline regime (every
    prior; particle counts ``ablate_particles``, default the grid's)."""
    if base.protocol != "fair":
        raise ArgumentError("a study runs the fair protocol; give a SweepSpec with protocol='fair'")
    out = {arm_path(p, r): dataclasses.replace(base, pipeline=p, **REGIMES[r][1]) for p in pipelines for r in regimes}
    counts = tuple(ablate_particles) if ablate_particles else base.particles
    for a in ablations:
        out[arm_path("default", "baseline", a)] = dataclasses.replace(base, pipeline="default", ablate=a,
                                                                      particles=counts)
    return out


def run_study(base, regimes, out, *, pipelines=PIPELINES, ablations=(), ablate_particles=None,
              scheduler: str | None = None, n_workers: int | None = None, progress: Callable | None = None,
              on_status: Callable | None = None, track_fn=None, resamples: int = BOOTSTRAP) -> dict:
    """Run every sweep of :func:`study_specs` into ``out/<subfolder>`` on one cluster; write ``study.md`` and
    ``verdicts.json`` (with the wall time of this call). Returns the outcomes."""
    from .sweep import open_client, run_sweep
    from .sweep.folder import check_study_folder, claim_study_folder

    t0 = time.perf_counter()
    out = Path(out)
    specs = study_specs(base, regimes, pipelines, ablations, ablate_particles)
    check_study_folder(out, list(specs), base.clip_names)  # before the cluster starts
    claim_study_folder(out, list(specs))
    outcomes = {}
    say = on_status or (lambda m: None)
    with open_client(scheduler, n_workers) as client:
        address = client.scheduler.address
        workers = len(client.scheduler_info()["workers"])
        for a, spec in specs.items():
            regime, pipeline, ablate = arm_of(a)
            say(f"{a}: {pipeline} pipeline{f' without the {ablate}' if ablate else ''}, {REGIMES[regime][0]}")
            # the arms run so far whose libraries were trained on the same data: trained once, used by all
            shared = [out / b for b in outcomes if training_key(specs[b]) == training_key(spec)]
            outcomes[a] = run_sweep(spec, out / a, scheduler=address, progress=progress, on_status=on_status,
                                    track_fn=track_fn, shared_training=shared)
    ran = sum(o.ran for o in outcomes.values())
    write_study(specs, out, wall_s=time.perf_counter() - t0, workers=workers, ran=ran, resamples=resamples)
    return outcomes


def training_key(spec) -> tuple:
    """What a fair-protocol sweep's libraries are trained from: the clips (as prepared: frames and frame
    step), the training clips, the seed and the library's kind. Arms of a study with equal keys — the
    regimes that change only the sensor (points, depth noise, occlusion), an ablation of a part of the
    filter — train the same libraries, so the study trains them once."""
    from .fair import library_kind

    return (spec.clips, spec.train, spec.frames, spec.frame_step, spec.seed, library_kind(spec))


def study_rows(specs: dict, out) -> list[dict]:
    """Every finished run of the study, each with its ``regime``, ``pipeline`` and ``ablate``."""
    from .sweep import read_results

    rows = []
    for a, spec in specs.items():
        if (Path(out) / a).is_dir():
            regime, pipeline, ablate = arm_of(a)
            rows += [{**r, "regime": regime, "pipeline": pipeline, "ablate": ablate}
                     for r in read_results(spec, Path(out) / a)]
    return rows


def study_summary(specs: dict, out) -> dict:
    """``{subfolder: {clip: summary}}`` from the sweeps' run files (sweeps without runs are left out)."""
    from .sweep import read_results

    res = {}
    for a, spec in specs.items():
        folder = Path(out) / a
        if not folder.is_dir():
            continue
        s = summarise(read_results(spec, folder))
        if s:
            res[a] = s
    return res


def _pct(g: float) -> str:
    return "—" if not np.isfinite(g) else f"{100 * g:+.1f} %"


def _interval(r: dict) -> str:
    if not np.isfinite(r["ci_low"]):
        return f"{_pct(r['gain'])} (no interval: a single paired run)"
    return f"{_pct(r['gain'])} (95 % CI {_pct(r['ci_low'])} to {_pct(r['ci_high'])})"


def _arm_name(pipeline, ablate) -> str:
    return f"default pipeline without the {ablate}" if ablate else f"{pipeline} pipeline"


def when_spatial_helps(doc: dict) -> list[str]:
    """The section "When do the spatial priors help?" in plain sentences, from ``verdicts.json``'s rows:
    each spatial prior on its own against the angular one, a verdict only where the interval excludes 0."""
    rows = [r for r in doc["verdicts"] if r["ablate"] is None]
    if not rows:
        return ["No finished runs yet."]
    iv = doc["interval"]
    L = [f"Each spatial prior is compared with the angular prior on its own (no best-of): the gain is "
         f"1 − the geometric mean of E_spatial / E_angular over the runs paired by clip and trial, every clip "
         f"weighted equally (the relative change of the error on a typical clip; > 0 means the spatial "
         f"prior's error is lower), with a {iv['level']:.0%} "
         f"percentile interval from a clustered bootstrap ({iv['resamples']} resamples of the clips, then of "
         f"the trials within each clip; seed {iv['seed']}). A prior **helps** or **hurts** only where the "
         f"interval excludes 0; otherwise there is no detectable difference. The same for the smoothness S.", ""]
    err = [r for r in rows if r["metric"] == "error_m"]
    for word in ("helps", "hurts"):
        hit = [r for r in err if r["verdict"] == word]
        cells = "; ".join(f"{r['prior']} in the {r['pipeline']} pipeline, {r['regime']}, N={r['particles']}: "
                          f"{_interval(r)}" for r in hit)
        verb = "lowers" if word == "helps" else "raises"
        L.append(f"- A spatial prior {verb} the error in {len(hit)} of {len(err)} cells" +
                 (f": {cells}." if hit else "."))
    none = sum(r["verdict"] == "no detectable difference" for r in err)
    L.append(f"- No detectable difference in the error in {none} of {len(err)} cells.")
    widths = [r["ci_high"] - r["ci_low"] for r in err if np.isfinite(r["ci_low"])]
    if widths:
        L.append(f"- The error intervals reached are {100 * min(widths):.1f} to {100 * max(widths):.1f} "
                 f"percentage points wide (median {100 * float(np.median(widths)):.1f}), with "
                 f"{min(r['clips'] for r in err)} to {max(r['clips'] for r in err)} clips and "
                 f"{min(r['seeds'] for r in err)} to {max(r['seeds'] for r in err)} trials a clip.")
    L.append("")
    for pipeline in dict.fromkeys(r["pipeline"] for r in rows):
        L += [f"### {_arm_name(pipeline, None).capitalize()}", "",
              "| regime | N | prior | E: gain over angular (95 % CI) | E verdict | S: gain (95 % CI) | S verdict |",
              "|---|---|---|---|---|---|---|"]
        cell = {(r["regime"], r["particles"], r["prior"], r["metric"]): r for r in rows if r["pipeline"] == pipeline}
        for (regime, n, prior, metric), r in cell.items():
            if metric != "error_m":
                continue
            s = cell.get((regime, n, prior, "smoothness_m"))
            L.append(f"| {regime} | {n} | {prior} | {_interval(r)} | {r['verdict']} | "
                     f"{_interval(s) if s else '—'} | {s['verdict'] if s else '—'} |")
        L.append("")
    return L


def ablation_lines(doc: dict) -> list[str]:
    """The section "What each part of the default pipeline buys", from ``verdicts.json``'s ablation rows, and
    whether the prior verdicts change with the part off."""
    rows = [r for r in doc["ablations"] if r["metric"] == "error_m"]
    if not rows:
        return []
    full = {(r["regime"], r["particles"], r["prior"]): r["verdict"] for r in doc["verdicts"]
            if r["pipeline"] == "default" and r["ablate"] is None and r["metric"] == "error_m"}
    off = {(r["ablate"], r["regime"], r["particles"], r["prior"]): r["verdict"] for r in doc["verdicts"]
           if r["ablate"] is not None and r["metric"] == "error_m"}
    L = ["## What each part of the default pipeline buys", "",
         "The gain of a part is 1 − the geometric mean of E_full / E_part off, the default pipeline's runs "
         "paired with the same runs "
         "(same clip, prior, particle count, trial and seed) with that part switched off; > 0: the part lowers "
         "the error. The last column: the spatial prior's verdict against the angular one with the part off "
         "(and in the full default pipeline).", "",
         "| part off | regime | N | prior | what the part buys (95 % CI) | verdict | prior verdict, part off (full) |",
         "|---|---|---|---|---|---|---|"]
    for r in rows:
        k = (r["regime"], r["particles"], r["prior"])
        change = "—" if r["prior"] == "angular" else (f"{off.get((r['ablate'],) + k, '—')} "
                                                      f"({full.get(k, '—')})")
        L.append(f"| {r['ablate']} | {r['regime']} | {r['particles']} | {r['prior']} | {_interval(r)} | "
                 f"{r['verdict']} | {change} |")
    return L + [""]


def _equal_compute_winner(sc: dict) -> str:
    eq = equal_compute(sc)
    wins: dict = {}
    for i in range(len(eq["budgets"])):
        vals = {p: eq["error"][p][i] for p in sc if eq["error"][p][i] is not None}
        if vals:
            b = min(vals, key=vals.get)
            wins[b] = wins.get(b, 0) + 1
    if not wins:
        return "—"
    top = max(wins.values())
    return " and ".join(p for p, w in wins.items() if w == top) + f" ({top} of {len(eq['budgets'])} budgets)"


def write_study(specs: dict, out, *, wall_s: float | None = None, workers: int | None = None,
                ran: int | None = None, resamples: int = BOOTSTRAP) -> Path:
    """``out/verdicts.json`` and ``out/study.md`` (and ``out/study.png`` via :mod:`artrack.viz.study` when
    called from the CLI); ``wall_s``, ``workers``, ``ran``: this call's wall time, workers and runs."""
    from ..io._json import write_json
    from .verdicts import verdicts_document

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    summary = study_summary(specs, out)
    any_spec = next(iter(specs.values()))
    doc = verdicts_document(study_rows(specs, out), resamples=resamples, seed=any_spec.seed)
    write_json(out / "verdicts.json", doc)
    L = ["# Do the spatial priors help? A fair comparison across regimes and trackers", "",
         f"Every sweep uses the **fair protocol**: each prior from a prior library learned and "
         f"calibrated on clips other than the one scored "
         f"({'the --train clips' if any_spec.train else 'leave-one-clip-out'}); the default pipeline's "
         f"regime library is learned the same way. "
         f"Clips: {', '.join(any_spec.clip_names)}; priors {', '.join(any_spec.priors)}; particles "
         f"{', '.join(map(str, any_spec.particles))}; {any_spec.trials} trial(s); "
         f"{'whole clips' if any_spec.frames is None else f'{any_spec.frames} frames a clip'}; ground truth "
         f"{any_spec.ground_truth}. Each sweep's own report: `<pipeline>/<regime>/report.md`; the numbers "
         f"below are in `verdicts.json`.", ""]
    if wall_s is not None:
        L += [f"Wall time of the call that wrote this page: {wall_s / 60:.1f} min on {workers} worker(s), "
              f"{ran} runs (a resumed study counts only the runs it made).", ""]
    L += ["![gain over the angular prior by regime](study.png)", "", "## When do the spatial priors help?", ""]
    L += when_spatial_helps(doc) + [""]
    L += ablation_lines(doc)
    word = {True: "agrees", False: "does not agree", None: "not assessed"}
    for a, spec in specs.items():
        regime, pipeline, ablate = arm_of(a)
        L += [f"## {a}: {_arm_name(pipeline, ablate)}, {REGIMES[regime][0]}", ""]
        sr = summary.get(a)
        if not sr:
            L += ["No finished runs yet.", ""]
            continue
        L += ["| clip | error ordering (by particle count) | lowest error at equal compute |", "|---|---|---|"]
        for clip, sc in sr.items():
            oe = orderings(sc, "error_m")
            L.append(f"| {clip} | " + "; ".join(f"N={n}: {o}" for n, o in oe.items()) + f" | "
                     f"{_equal_compute_winner(sc)} |")
        L.append("")
        verdicts = {c: findings(sc) for c, sc in sr.items()}
        names = list(verdicts)
        L += ["| the paper's claim | " + " | ".join(names) + " |", "|---|" + "---|" * len(names)]
        for i, (text, _, _) in enumerate(verdicts[names[0]]):
            L.append(f"| {text} | " + " | ".join(word[verdicts[c][i][1]] for c in names) + " |")
        L += ["", "Figures: " + ", ".join(f"[{c}]({a}/{c}/fig4.png)" for c in names) + ".", ""]
    path = out / "study.md"
    write_text_atomic(path, "\n".join(L) + "\n")
    return path

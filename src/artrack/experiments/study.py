"""``artrack study``: the fair comparison of the priors across the regimes where a prior should matter.

A study is a set of sweeps (:mod:`artrack.experiments.sweep`), one a regime, in
subfolders ``DIR/<regime>/`` — each an ordinary, resumable sweep folder with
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

``DIR/study.md`` gives, per regime, the error ordering, the winner at equal
compute and the verdict on each of the paper's claims (:func:`artrack.experiments.paper.findings`),
per clip; and a section "When do the spatial priors help?" whose sentences are
made from the numbers (:func:`when_spatial_helps`). Rerunning the command resumes
every sweep.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from pathlib import Path

import numpy as np

from ..errors import ArgumentError
from ..io._files import write_text_atomic
from .paper import findings
from .stats import equal_compute, orderings, summarise

__all__ = ["REGIMES", "parse_regimes", "regime_specs", "run_study", "write_study", "when_spatial_helps",
           "study_summary"]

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

#: the relative gain in E (best spatial prior over angular) below which the priors are called equal
EQUAL_WITHIN = 0.05


def parse_regimes(text: str | None) -> tuple:
    """``"baseline,points-100"`` -> a tuple of known regime names (all of :data:`REGIMES` for None)."""
    if not text:
        return tuple(REGIMES)
    names = tuple(dict.fromkeys(r.strip() for r in text.split(",") if r.strip()))
    bad = [r for r in names if r not in REGIMES]
    if bad or not names:
        raise ArgumentError(f"unknown regime(s) {', '.join(bad) or 'none'}; choose from {', '.join(REGIMES)}")
    return names


def regime_specs(base, regimes) -> dict:
    """``{regime: SweepSpec}``: ``base`` (a fair-protocol :class:`SweepSpec`) with each regime's options."""
    if base.protocol != "fair":
        raise ArgumentError("a study runs the fair protocol; give a SweepSpec with protocol='fair'")
    return {r: dataclasses.replace(base, **REGIMES[r][1]) for r in regimes}


def run_study(base, regimes, out, *, scheduler: str | None = None, n_workers: int | None = None,
              progress: Callable | None = None, on_status: Callable | None = None, track_fn=None) -> dict:
    """Run every regime's sweep into ``out/<regime>`` on one cluster; write ``study.md``. Returns the outcomes."""
    from .sweep import open_client, run_sweep
    from .sweep.folder import check_study_folder, claim_study_folder

    out = Path(out)
    specs = regime_specs(base, regimes)
    check_study_folder(out, list(specs), base.clip_names)  # before the cluster starts
    claim_study_folder(out, list(specs))
    outcomes = {}
    say = on_status or (lambda m: None)
    with open_client(scheduler, n_workers) as client:
        address = client.scheduler.address
        for r, spec in specs.items():
            say(f"regime {r}: {REGIMES[r][0]}")
            outcomes[r] = run_sweep(spec, out / r, scheduler=address, progress=progress, on_status=on_status,
                                    track_fn=track_fn)
    write_study(specs, out)
    return outcomes


def study_summary(specs: dict, out) -> dict:
    """``{regime: {clip: summary}}`` from the regimes' run files (regimes without runs are left out)."""
    from .sweep import read_results

    res = {}
    for r, spec in specs.items():
        folder = Path(out) / r
        if not folder.is_dir():
            continue
        s = summarise(read_results(spec, folder))
        if s:
            res[r] = s
    return res


def _clip_gain(sc: dict, n: int):
    """(best spatial prior, its relative gain over angular, E angular, E best) on one clip at ``n``."""
    if "angular" not in sc or n not in sc["angular"]:
        return None
    ang = sc["angular"][n]["error_m"][0]
    spatial = {p: sc[p][n]["error_m"][0] for p in ("projected", "tangent", "brownian") if p in sc and n in sc[p]}
    if not spatial:
        return None
    best = min(spatial, key=spatial.get)
    return best, (ang - spatial[best]) / ang, ang, spatial[best]


def _verb(g: float) -> str:
    if g > EQUAL_WITHIN:
        return "help"
    if g < -EQUAL_WITHIN:
        return "hurt"
    return "make no real difference"


def _short(clip: str) -> str:
    return clip.replace("_normal_001", "")


def when_spatial_helps(summary: dict) -> list[str]:
    """Plain sentences, made from the numbers: in which regimes, at which particle counts and on which
    motions the best spatial prior beats the angular one. A clip's gain is (E_angular − E_best spatial) /
    E_angular; a regime's is the mean over its clips (each clip counts once, whatever its error's size);
    'no real difference' is within :data:`EQUAL_WITHIN`."""
    lines, verdict = [], {}
    for r, sr in summary.items():
        counts = sorted({n for sc in sr.values() for p in sc for n in sc[p]})
        parts, means = [], []
        for n in counts:
            gains = {c: g for c, g in ((c, _clip_gain(sc, n)) for c, sc in sr.items()) if g is not None}
            if not gains:
                continue
            mean = float(np.mean([g[1] for g in gains.values()]))
            means.append(mean)
            won = [f"{_short(c)} {g[1]:+.0%} ({g[0]})" for c, g in gains.items() if g[1] > EQUAL_WITHIN]
            lost = [f"{_short(c)} {g[1]:+.0%}" for c, g in gains.items() if g[1] < -EQUAL_WITHIN]
            tie = [_short(c) for c, g in gains.items() if abs(g[1]) <= EQUAL_WITHIN]
            txt = f"at N={n} the best spatial prior beats the angular one on {len(won)} of {len(gains)} clips"
            txt += (" (" + ", ".join(won) + ")") if won else ""
            txt += ("; it loses on " + ", ".join(lost)) if lost else ""
            txt += ("; no real difference on " + ", ".join(tie)) if tie else ""
            parts.append(txt + f" (mean gain {mean:+.0%})")
        if not means:
            continue
        verdict[r] = _verb(float(np.mean(means)))
        trend = ""
        if len(means) > 1 and abs(means[0] - means[-1]) > EQUAL_WITHIN:
            trend = (" The gain is larger with few particles." if means[0] > means[-1]
                     else " The gain is larger with more particles.")
        lines.append(f"- **{r}** ({REGIMES.get(r, ('', {}))[0]}): on average the spatial priors {verdict[r]} — "
                     + "; ".join(parts) + "." + trend)
    head = []
    for verb, text in (("help", "The spatial priors lower the error, on average over the clips, in"),
                       ("hurt", "The spatial priors raise the error, on average over the clips, in"),
                       ("make no real difference",
                        f"The spatial priors are within {EQUAL_WITHIN:.0%} of the angular prior, on average, in")):
        rs = [r for r, v in verdict.items() if v == verb]
        if rs:
            head.append(f"{text}: {', '.join(rs)}.")
    # by motion: each clip's mean gain over every regime and particle count
    by_clip: dict = {}
    for sr in summary.values():
        for c, sc in sr.items():
            counts = sorted(set.intersection(*(set(sc[p]) for p in sc))) if sc else []
            by_clip.setdefault(c, []).extend(g[1] for g in (_clip_gain(sc, n) for n in counts) if g is not None)
    motion = [f"{_short(c)}: {_verb(float(np.mean(g)))} ({float(np.mean(g)):+.0%})" for c, g in by_clip.items() if g]
    if motion:
        head.append(f"By motion (each clip trained on the others; mean gain over the {len(summary)} regime(s) "
                    f"and the particle counts): " + "; ".join(motion) + ".")
    return head + [""] + lines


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


def write_study(specs: dict, out) -> Path:
    """``out/study.md`` (and ``out/study.png`` via :mod:`artrack.viz.study` when called from the CLI)."""
    out = Path(out)
    summary = study_summary(specs, out)
    any_spec = next(iter(specs.values()))
    L = ["# When do the spatial priors help? A fair comparison across regimes", "",
         f"Every regime is a sweep with the **fair protocol**: each prior from a prior library learned and "
         f"calibrated on clips other than the one scored "
         f"({'the --train clips' if any_spec.train else 'leave-one-clip-out'}). "
         f"Clips: {', '.join(any_spec.clip_names)}; priors {', '.join(any_spec.priors)}; particles "
         f"{', '.join(map(str, any_spec.particles))}; {any_spec.trials} trial(s); "
         f"{'whole clips' if any_spec.frames is None else f'{any_spec.frames} frames a clip'}; ground truth "
         f"{any_spec.ground_truth}. Each regime's own report: `<regime>/report.md`.", "",
         "![E by regime](study.png)", ""]
    L += ["## When do the spatial priors help?", ""]
    L += (when_spatial_helps(summary) if summary else ["No finished runs yet."]) + [""]
    word = {True: "agrees", False: "does not agree", None: "not assessed"}
    for r, spec in specs.items():
        L += [f"## {r}: {REGIMES[r][0]}", ""]
        sr = summary.get(r)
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
        L += ["", "Figures: " + ", ".join(f"[{c}]({r}/{c}/fig4.png)" for c in names) + ".", ""]
    path = out / "study.md"
    out.mkdir(parents=True, exist_ok=True)
    write_text_atomic(path, "\n".join(L) + "\n")
    return path


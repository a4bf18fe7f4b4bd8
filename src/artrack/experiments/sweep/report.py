"""``report.md``: the sweep's tables, the ordering of the priors and the verdict on each of the paper's findings."""

from __future__ import annotations

from pathlib import Path


from ...io._files import write_text_atomic
from ..paper import _mm, findings
from ..stats import METRICS, equal_compute, orderings, sensitivity, summarise
from .spec import SweepSpec, tasks
from .store import RunStore
from .results import read_results, write_results_csv


_METRIC_TITLES = {"error_m": ("Error E (Eq. 10), metres", 4), "smoothness_m": ("Smoothness S (Eq. 11), metres", 4),
                  "seconds_per_frame": ("Running time, seconds per frame", 4), "mean_ess": ("Mean effective sample size", 1)}


def _fmt(v: float, digits: int, metric: str) -> str:
    if metric == "seconds_per_frame":
        return f"{v:.4g}"
    return f"{v:.{digits}f}"


def write_report(spec: SweepSpec, out, rows: list[dict] | None = None) -> Path:
    """``out/report.md``: settings, ground truth, per clip the tables, orderings, equal compute and findings
    (``rows``: :func:`read_results`, if already read)."""
    store = RunStore(out)
    if rows is None:
        rows = read_results(spec, out)
    summary = summarise(rows)
    sens = sensitivity(read_results(spec, out, sensitivity=True)) if spec.std_factors else {}
    n_total = len([k for k in tasks(spec) if not k.factor])
    L = ["# Comparison of the priors (Hauberg, Sommer & Pedersen, ECCV 2010, Sec. 5, Figs. 4 and 6)", ""]
    if spec.ground_truth == "recorded":
        gt = ("**Ground truth: the recorded motion capture** — the recording's end-effector positions "
              "(not the paper's pseudo-ground-truth).")
    else:
        gt = (f"**Ground truth: a {spec.gt_particles}-particle filter with the projected prior** (the paper's "
              f"pseudo-ground-truth); its own error against the recording is given per clip.")
    frames = "whole clips" if spec.frames is None else f"first {spec.frames} frames"
    L += [gt, "",
          f"Settings: priors {', '.join(spec.priors)}; particles {', '.join(map(str, spec.particles))}; "
          f"{spec.trials} trials; {frames}; {spec.points} points a frame; root seed {spec.seed}; sensor seed "
          f"{spec.sensor_seed}; resampling {spec.resampling} (ESS threshold {spec.ess_threshold}); estimator "
          f"{spec.estimator}; solver {spec.run_solver or 'default'}. {_protocol_text(spec)} E and S over the "
          f"tracked frames (the given first frame excluded). Mean ± sd over trials (sd with ddof 1).", "",
          *_regime_lines(spec),
          f"Runs: {len(rows)} of {n_total} done." + ("" if len(rows) == n_total else
                                                      " **The sweep is incomplete: rerun the command to finish.**"),
          ""]
    verdicts = {c: findings(summary[c]) for c in spec.clip_names if c in summary}
    if verdicts:
        names = list(verdicts)
        L += ["## Summary of the paper's findings", "", "| finding | " + " | ".join(names) + " |",
              "|---|" + "---|" * len(names)]
        word = {True: "agrees", False: "does not agree", None: "not assessed"}
        for i, (text, _, _) in enumerate(verdicts[names[0]]):
            L.append(f"| {text} | " + " | ".join(word[verdicts[c][i][1]] for c in names) + " |")
        L += ["", "Details, with the numbers, under each clip.", ""]
    for clip in spec.clip_names:
        L += [f"## {clip}", ""]
        info = store.load_clip_info(clip) or {}
        if info:
            L.append(f"{info.get('frames')} frames ({info.get('tracked_frames')} tracked) at "
                     f"{1 / info['frame_time']:.0f} Hz; tracking model fitted to the recording with mean "
                     f"end-effector residual {_mm(info.get('fit_residual_m', float('nan')))}; the recording's "
                     f"own S = {_mm(info.get('truth_smoothness_m', float('nan')))}.")
            pt = info.get("pseudo_truth")
            if spec.ground_truth == "pf" and pt:
                L.append(f"Pseudo-ground-truth ({pt['particles']} particles, projected prior, seed {pt['seed']}): "
                         f"error against the recording E = {pt['error_m']:.4f} m ({_mm(pt['error_m'])}), "
                         f"S = {pt['smoothness_m']:.4f} m, {pt['seconds_per_frame']:.3g} s/frame.")
            L.append("")
        if clip not in summary:
            L += ["No finished runs yet.", ""]
            continue
        sc = summary[clip]
        priors = list(sc)
        L += [f"![Fig. 4 for {clip}]({clip}/fig4.png)", ""]
        for m in METRICS:
            title, digits = _METRIC_TITLES[m]
            L += [f"### {title}", "", "| particles | " + " | ".join(priors) + " |",
                  "|---:|" + "---:|" * len(priors)]
            for n in sorted(set().union(*(sc[p].keys() for p in priors))):
                cells = []
                for p in priors:
                    if n in sc[p]:
                        mu, sd, k = sc[p][n][m]
                        cells.append(f"{_fmt(mu, digits, m)} ± {_fmt(sd, digits, m)}"
                                     + ("" if k == spec.trials else f" (n={k})"))
                    else:
                        cells.append("—")
                L.append(f"| {n} | " + " | ".join(cells) + " |")
            L.append("")
        if len(priors) > 1:
            oe, os_, ot = orderings(sc, "error_m"), orderings(sc, "smoothness_m"), orderings(sc, "seconds_per_frame")
            L += ["### Ordering of the priors (by mean; lowest first)", "",
                  "| particles | error E | smoothness S | time |", "|---:|---|---|---|"]
            for n in oe:
                L.append(f"| {n} | {oe[n]} | {os_[n]} | {ot[n]} |")
            L.append("")
            eq = equal_compute(sc)
            if eq["budgets"]:
                L += ["### Error at equal compute", "",
                      ("Mean error interpolated linearly in log(time) between particle counts, at budgets "
                       "spaced over the time range every prior covers." if eq["overlap"] else
                       "The priors' time ranges do not overlap: each entry is the prior's best mean error "
                       "among particle counts at or under the budget (— : none that fast)."), "",
                      "| budget (ms/frame) | " + " | ".join(priors) + " | lowest |", "|---:|" + "---:|" * len(priors) + "---|"]
                for i, b in enumerate(eq["budgets"]):
                    vals = {p: eq["error"][p][i] for p in priors}
                    ok = {p: v for p, v in vals.items() if v is not None}
                    best = min(ok, key=ok.get) if ok else "—"
                    L.append(f"| {1e3 * b:.3g} | " + " | ".join("—" if v is None else f"{v:.4f}" for v in vals.values())
                             + f" | {best} |")
                L.append("")
        lib = store.load_training(clip) if spec.protocol == "fair" else None
        L += _training_lines(spec, lib)
        L += _sensitivity_lines(spec, clip, sens.get(clip), lib)
        L += ["### The paper's findings on this clip", ""]
        for text, agrees, ev in verdicts[clip]:
            verdict = {True: "**agrees**", False: "**does not agree**", None: "not assessed"}[agrees]
            L.append(f"- {text}: {verdict} — {ev}.")
        L.append("")
    path = store.out / "report.md"
    write_text_atomic(path, "\n".join(L))
    return path


def _protocol_text(spec: SweepSpec) -> str:
    if spec.protocol == "paper":
        return ("**Protocol: paper** — the variances of each prior learned from the recorded motion of the clip "
                "it is scored on, std factor 1.")
    where = ("the training clips " + ", ".join(Path(c).stem for c in spec.train) + " (never the scored clip)"
             if spec.train else "the sweep's other clips (leave-one-clip-out)")
    if len(spec.clips) < 2 and not spec.train:
        where = "the bundled prior library (which has not seen the scored clip)"
    return (f"**Protocol: fair** — each prior from a prior library learned on {where}: variances pooled there "
            f"and calibrated there (a global std factor and per-point corrections, "
            f"artrack.priors.library.calibration); the scored clip gives only its first pose and, as ground "
            f"truth, the score." + _pipeline_text(spec))


def _pipeline_text(spec: SweepSpec) -> str:
    if spec.pipeline == "paper":
        return " Tracker: the paper's filter (one layer, no body-part recovery)."
    text = (" Tracker: **the default pipeline** (artrack track's: annealed layers, body-part recovery, the "
            "trunk prior, the measured head, the rays), its two-regime library learned on the same clips")
    return text + (f", with **the {spec.ablate} switched off**." if spec.ablate else ".")


def _regime_lines(spec: SweepSpec) -> list:
    parts = []
    if spec.frame_step != 1:
        parts.append(f"every {spec.frame_step}th frame kept (frame rate ÷ {spec.frame_step})")
    if spec.depth_noise != 1.0:
        parts.append(f"depth noise × {spec.depth_noise:g}")
    if spec.occlusion is not None:
        a, b = spec.occlusion
        parts.append(f"an occluder hides the image-right half of the body from {a:.0%} to {b:.0%} of each clip")
    return [f"Regime: {'; '.join(parts)}.", ""] if parts else []


def _training_lines(spec: SweepSpec, lib) -> list:
    if spec.protocol != "fair" or lib is None:
        return []
    from ..fair import calibrated_factor

    clips = ", ".join(c.get("name", "?") for c in lib.provenance.get("clips", ()))
    L = ["### Fair training", "", f"Prior library learned on: {clips} ({lib.provenance.get('frames')} frames).", "",
         "| prior | calibrated global std factor c* |", "|---|---:|"]
    for p in spec.priors:
        L.append(f"| {p} | {calibrated_factor(lib, p):.3g} |")
    return L + [""]


def _sensitivity_lines(spec: SweepSpec, clip: str, sc: dict | None, lib) -> list:
    if not spec.std_factors or not sc:
        return []
    from ..fair import calibrated_factor

    fair = {p: calibrated_factor(lib, p) for p in spec.priors} if lib is not None else {}
    L = ["### Sensitivity to the std factor", "",
         "E (S) in mm, mean over trials, with every standard deviation of the prior × the factor "
         + ("(the calibrated factor c* of each prior: the table above and the dotted lines; a column at c* "
            "in **bold**)." if fair else "(the paper protocol's factor is 1)."),
         "", f"![sensitivity for {clip}]({clip}/sensitivity.png)", ""]
    factors = list(spec.std_factors)
    L += ["| prior | particles | " + " | ".join(f"×{f:g}" for f in factors) + " |",
          "|---|---:|" + "---:|" * len(factors)]
    for p, by_n in sc.items():
        cal = fair.get(p, 1.0)
        for n, by_f in sorted(by_n.items()):
            cells = []
            for f in factors:
                if f not in by_f:
                    cells.append("—")
                    continue
                txt = f"{1e3 * by_f[f]['error_m'][0]:.1f} ({1e3 * by_f[f]['smoothness_m'][0]:.1f})"
                cells.append(f"**{txt}**" if abs(f - cal) < 1e-9 else txt)
            L.append(f"| {p} | {n} | " + " | ".join(cells) + " |")
    L.append("")
    # how much the verdict depends on the scale: the best prior at each factor
    for n in sorted({n for by_n in sc.values() for n in by_n}):
        best = []
        for f in factors:
            vals = {p: by_n[n][f]["error_m"][0] for p, by_n in sc.items() if n in by_n and f in by_n[n]}
            if vals:
                best.append(f"×{f:g}: {min(vals, key=vals.get)}")
        L.append(f"- N={n}, lowest E at each factor: " + "; ".join(best) + ".")
    return L + [""]


def write_outputs(spec: SweepSpec, out) -> list[dict]:
    """``results.csv`` and ``report.md`` from the run files, read once; returns their rows
    (figures: :mod:`artrack.viz.sweep`)."""
    rows = read_results(spec, out)
    write_results_csv(spec, out, rows)
    write_report(spec, out, rows)
    return rows

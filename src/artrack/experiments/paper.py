"""The paper's claims, and how a sweep's numbers are judged against them.

Hauberg, Sommer & Pedersen (ECCV 2010), Sec. 5 and Figs. 4-6, claim that
(i) the spatial priors track with a lower error E than the angular prior,
projected < tangent < angular; (ii) they are much smoother (lower S, Fig. 4b);
(iii) the projected prior is only slightly more expensive than the angular
one. This module holds what those words are taken to mean here
(:data:`MUCH_SMOOTHER`) and :func:`findings`, the verdict on each claim for
one clip of a sweep; the generic sweep machinery knows none of it.
"""

from __future__ import annotations

from ..tracking.config import PAPER_PRIORS as PRIOR_NAMES
from .stats import equal_compute, orderings


# "much smoother" (the paper's Fig. 4b) is read as at least this much lower S
MUCH_SMOOTHER = 0.20


def _mm(v: float) -> str:
    return f"{1e3 * v:.1f} mm"


def findings(summary_clip: dict) -> list[tuple[str, bool | None, str]]:
    """The paper's findings, checked on one clip: ``(finding, agrees, evidence)``; agrees None = not assessable."""
    out = []
    full = summary_clip
    # the claims are about the paper's three priors; others in the sweep (brownian) are left out here
    summary_clip = {p: v for p, v in summary_clip.items() if p in PRIOR_NAMES}
    have = set(summary_clip)
    counts = sorted(set.intersection(*(set(summary_clip[p]) for p in have))) if have else []

    def mean(p, n, m):
        return summary_clip[p][n][m][0]

    f1 = "Error: projected < tangent < angular at every particle count (Figs. 4a, 6a)"
    if have >= set(PRIOR_NAMES) and counts:
        ok = [n for n in counts if mean("projected", n, "error_m") < mean("tangent", n, "error_m")
              < mean("angular", n, "error_m")]
        bad = [n for n in counts if n not in ok]
        ev = f"holds at {len(ok)} of {len(counts)} particle counts"
        if bad:
            ev += "; not at " + "; ".join(
                f"N={n} (" + ", ".join(f"{p} {_mm(mean(p, n, 'error_m'))}" for p in PRIOR_NAMES) + ": "
                + orderings(summary_clip)[n] + ")" for n in bad)
        pt = [mean("tangent", n, "error_m") - mean("projected", n, "error_m") for n in counts]
        ta = [mean("angular", n, "error_m") - mean("tangent", n, "error_m") for n in counts]
        ev += (f". Margins: tangent − projected {_mm(min(pt))} to {_mm(max(pt))}; "
               f"angular − tangent {_mm(min(ta))} to {_mm(max(ta))}")
        out.append((f1, not bad, ev))
    else:
        out.append((f1, None, "needs all three priors"))

    f2 = (f"Smoothness: both spatial priors much smoother than the angular prior (Figs. 4b, 6b; "
          f"'much' read as S at least {MUCH_SMOOTHER:.0%} lower at every particle count)")
    spatial = [p for p in ("projected", "tangent") if p in have]
    if "angular" in have and len(spatial) == 2 and counts:
        ratios = {p: [mean(p, n, "smoothness_m") / mean("angular", n, "smoothness_m") for n in counts]
                  for p in spatial}
        smoother = all(r < 1 for rs in ratios.values() for r in rs)
        much = all(r <= 1 - MUCH_SMOOTHER for rs in ratios.values() for r in rs)
        ev = "; ".join(f"S({p}) / S(angular) = {min(rs):.2f} to {max(rs):.2f}" for p, rs in ratios.items())
        ev += (" — smoother at every count" if smoother else " — not smoother at every count")
        if smoother and not much:
            ev += f", but not by {MUCH_SMOOTHER:.0%} everywhere"
        n0, n1 = counts[0], counts[-1]
        ev += (f". At N={n0}: " + ", ".join(f"{p} {_mm(mean(p, n0, 'smoothness_m'))}" for p in PRIOR_NAMES)
               + f"; at N={n1}: " + ", ".join(f"{p} {_mm(mean(p, n1, 'smoothness_m'))}" for p in PRIOR_NAMES))
        out.append((f2, much, ev))
    else:
        out.append((f2, None, "needs all three priors"))

    f3 = "Fixed compute budget: the projected prior gives the lowest error (Figs. 4c, 6c with 4a, 6a)"
    if have >= set(PRIOR_NAMES) and counts:
        eq = equal_compute(summary_clip)
        wins, rows = 0, []
        usable = 0
        for i, b in enumerate(eq["budgets"]):
            vals = {p: eq["error"][p][i] for p in PRIOR_NAMES if eq["error"][p][i] is not None}
            if len(vals) < 2:
                continue
            usable += 1
            best = min(vals, key=vals.get)
            wins += best == "projected"
            rows.append(f"{1e3 * b:.3g} ms/frame: best {best} ("
                        + ", ".join(f"{p} {_mm(v)}" for p, v in vals.items()) + ")")
        how = ("interpolated in log time over the common range" if eq["overlap"]
               else "best run within each budget (the priors' time ranges do not overlap)")
        ev = f"projected best at {wins} of {usable} budgets, {how}: " + "; ".join(rows)
        out.append((f3, (wins == usable and usable > 0) if usable else None, ev))
    else:
        out.append((f3, None, "needs all three priors"))

    f4 = ("Running time: projected only slightly more expensive than angular, tangent more expensive than "
          "both (Figs. 4c, 6c)")
    if have >= set(PRIOR_NAMES) and counts:
        r_pa = [mean("projected", n, "seconds_per_frame") / mean("angular", n, "seconds_per_frame") for n in counts]
        r_ta = [mean("tangent", n, "seconds_per_frame") / mean("angular", n, "seconds_per_frame") for n in counts]
        r_tp = [mean("tangent", n, "seconds_per_frame") / mean("projected", n, "seconds_per_frame") for n in counts]
        ok = all(1.0 <= r for r in r_pa) and all(r < 1.5 for r in r_pa) and all(r > 1.0 for r in r_tp)
        ev = (f"time(projected)/time(angular) = {min(r_pa):.2f} to {max(r_pa):.2f}; "
              f"time(tangent)/time(angular) = {min(r_ta):.2f} to {max(r_ta):.2f}; "
              f"time(tangent)/time(projected) = {min(r_tp):.2f} to {max(r_tp):.2f} "
              f"('slightly' read as at most 1.5×)")
        out.append((f4, ok, ev))
    else:
        out.append((f4, None, "needs all three priors"))
    if "brownian" in full:
        out.append(approximation_finding(full))
    return out


#: the projected prior is taken to approximate the Brownian motion well where their mean errors differ
#: by less than this fraction (or by less than twice the standard error of the difference)
APPROXIMATION_TOLERANCE = 0.10


def approximation_finding(summary_clip: dict) -> tuple[str, bool | None, str]:
    """The paper's Sec. 7 remark, checked: is the projected prior a good stand-in for the Brownian motion
    on the manifold (the prior it approximates)? Compares their mean E at every common particle count."""
    text = (f"Approximation (Sec. 7): the projected prior tracks as well as the Brownian motion on the manifold "
            f"it approximates (mean E within {APPROXIMATION_TOLERANCE:.0%} or two standard errors)")
    if not {"projected", "brownian"} <= set(summary_clip):
        return (text, None, "needs the projected and the brownian prior")
    counts = sorted(set(summary_clip["projected"]) & set(summary_clip["brownian"]))
    if not counts:
        return (text, None, "no common particle count")
    close, parts = [], []
    for n in counts:
        (mp, sp, kp), (mb, sb, kb) = (summary_clip[p][n]["error_m"] for p in ("projected", "brownian"))
        se = (sp * sp / kp + sb * sb / kb) ** 0.5
        ok = abs(mp - mb) <= max(APPROXIMATION_TOLERANCE * mb, 2 * se)
        close.append(ok)
        parts.append(f"N={n}: projected {_mm(mp)}, brownian {_mm(mb)}")
    return (text, all(close), f"close at {sum(close)} of {len(counts)} particle counts: " + "; ".join(parts))

"""Sweeps: the paper's comparison of the priors (Sec. 5, Figs. 4 and 6), on Dask.

A sweep runs the tracker for every clip × prior × particle count × trial and
measures E, S and the running time of each run. Three properties matter more
than speed:

* **Reproducible.** Every run's seed is a child of one root
  ``numpy.random.SeedSequence(seed)``, addressed by the run's *key* rather
  than by its position in a list: the child of run ``(clip, prior, N, trial)``
  is ``SeedSequence(seed, spawn_key=(0, h(clip), prior index, N, trial))`` —
  exactly what nested ``SeedSequence.spawn`` calls give for those indices —
  so a run's seed does not depend on which other runs exist, on the order
  the scheduler picks or on the number of workers. ``h`` is a fixed hash of
  the clip's name; the prior index is its place in
  :data:`artrack.tracking.run.PRIOR_NAMES`. The seed recorded in the CSV is an
  integer drawn from that child; ``run_tracking(clip, config, seed)`` with
  that integer repeats the run exactly.
* **Resumable.** Each finished run is one small JSON file
  ``DIR/runs/<clip>__<prior>__<particles>__<trial>.json``, written to a
  temporary file and moved into place with ``os.replace`` (atomic), by the
  client, so a killed worker or an interrupted sweep loses only the runs in
  flight and works with a remote cluster that does not share the disk. The
  settings that change results (clip file hashes, frames, points, seeds,
  ground truth, filter options, a hash of the code that shapes results) are
  fingerprinted in ``DIR/sweep.json``;
  rerunning into the same folder with other settings is an error rather than
  a mix. The grid itself (priors, particle counts, trials, clips) may grow
  between reruns: the seeds of the runs already done stay valid.
* **One task a run** on a ``dask.distributed`` cluster: an embedded
  ``LocalCluster`` (one single-threaded worker process a core, Numba limited
  to one thread a worker) or an existing scheduler. Each clip is prepared
  once in the client and broadcast to the workers.

Ground truth is the recorded motion (default) or, as in the paper, the
estimate of a 10,000-particle filter with the projected prior
(``ground_truth="pf"``).

Protocols. ``protocol="paper"`` (default) learns each prior's variances from
the scored clip's recording, as the paper does. ``protocol="fair"`` learns and
calibrates a prior library without it (:mod:`artrack.experiments.fair`: the
other clips, ``train`` clips, or the bundled library), stored per clip in
``DIR/<clip>/fair-library.json``. ``std_factors`` add sensitivity runs (every
std × a factor; files ``...__x<factor>.json``, the seed of the protocol's own
run) and the regimes of :mod:`artrack.simulation.perturbations` (``frame_step``,
``depth_noise``, ``occlusion``) change how the clips are filmed; all of these
are in the fingerprint, and a paper-protocol sweep's fingerprint and rows are
what they were. :func:`write_report` states which, with the tables, the ordering
of the priors and a verdict on each of the paper's findings.
"""

from ...errors import SweepError, SweepSettingsError
from ..paper import MUCH_SMOOTHER, findings
from .execute import SweepOutcome, open_client, pseudo_ground_truth, run_one, run_sweep
from .report import write_outputs, write_report
from ..stats import equal_compute, orderings, summarise
from .results import read_results, write_results_csv
from ..stats import METRICS
from .spec import (CSV_COLUMNS, GROUND_TRUTHS, PAPER_PARTICLES, PROTOCOLS, RunKey, SweepSpec, clip_name,
                   code_fingerprint, gt_seed, package_root, run_seed, sensitivity_tasks, tasks)
from .store import RunStore, plan

__all__ = [
    "SweepSpec", "RunKey", "SweepOutcome", "CSV_COLUMNS", "METRICS", "GROUND_TRUTHS", "PAPER_PARTICLES",
    "run_seed", "gt_seed", "tasks", "plan", "RunStore", "run_one", "pseudo_ground_truth", "open_client",
    "run_sweep", "read_results", "write_results_csv", "write_outputs", "summarise", "orderings",
    "equal_compute", "findings", "write_report", "SweepError", "SweepSettingsError", "MUCH_SMOOTHER",
    "clip_name", "code_fingerprint", "package_root", "PROTOCOLS", "sensitivity_tasks",
]

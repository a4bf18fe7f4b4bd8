import os, time, csv, shutil
from pathlib import Path
from artrack import sweep as sw
from artrack.experiment import run_tracking

def kill_each(clip, config, seed, *, learn_from=None):
    d = os.environ["KDIR"]
    name = f"{d}/{config.prior}-{config.particles}-{seed}"
    if config.particles in (20, 30):
        try:
            os.close(os.open(name, os.O_CREAT | os.O_EXCL | os.O_WRONLY))
        except FileExistsError:
            pass
        else:
            time.sleep(0.2)
            os._exit(1)
    if learn_from is None:
        return run_tracking(clip, config, seed)
    return run_tracking(clip, config, seed, learn_from=learn_from)

def rows(p):
    return [{k: v for k, v in r.items() if "second" not in k and "fps" not in k} for r in csv.DictReader(open(p))]

if __name__ == "__main__":
    d = Path("/tmp/stress"); shutil.rmtree(d, ignore_errors=True); (d / "k").mkdir(parents=True)
    os.environ["KDIR"] = str(d / "k")
    s = sw.SweepSpec(clips=(None,), particles=(10, 20), trials=2, frames=6, points=100,
                     ground_truth="pf", gt_particles=30)
    lines = []
    out = sw.run_sweep(s, d / "out", n_workers=2, track_fn=kill_each, on_status=lines.append)
    ref = sw.run_sweep(s, d / "ref", n_workers=2)
    a, b = rows(d / "out/results.csv"), rows(d / "ref/results.csv")
    print(lines)
    for x, y in zip(a, b):
        if x != y: print(x["prior"], x["particles"], x["trial"], {k: (x[k], y[k]) for k in x if x[k] != y[k]})

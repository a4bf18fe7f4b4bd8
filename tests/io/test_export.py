"""``artrack export`` (issue 31): a run's joint positions read back by each format's own reader equal
``estimate.npz`` to 0.1 mm, with the time stamps, joint names and units; the command's refusals exit 2."""

from __future__ import annotations

import json
import shutil

import numpy as np
import pytest
from typer.testing import CliRunner

from artrack import export_run
from artrack.cli.app import app
from artrack.errors import ArgumentError, RunDirError
from artrack.io.export import FORMATS, format_of
from artrack.io.export.trc import TRC_KEYS, read_trc
from artrack.io.outputs import written_by_artrack

TOL = 1e-4  # metres: 0.1 mm
runner = CliRunner()


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    """A tiny real run folder: the built-in motion, 4 frames, 20 particles, 60 points a frame."""
    from artrack.io.rundir import save_run
    from artrack.tracking.clip import prepare_clip
    from artrack.tracking.config import TrackConfig
    from artrack.tracking.run import run_tracking

    clip = prepare_clip(None, 4, points=60)
    res = run_tracking(clip, TrackConfig.paper(prior="angular", particles=20), 0)
    return save_run(tmp_path_factory.mktemp("export") / "run", res, clip)


@pytest.fixture(scope="module")
def npz(run_dir):
    with np.load(run_dir / "estimate.npz") as d:
        return {k: d[k] for k in d.files}


def _times(npz):
    return np.arange(len(npz["positions"])) * float(npz["frame_time"])


def test_csv_reads_back_with_pandas(run_dir, npz, tmp_path):
    pd = pytest.importorskip("pandas")
    out = export_run(run_dir, tmp_path / "run.csv")
    df = pd.read_csv(out)
    names = [str(n) for n in npz["joint_names"]]
    assert list(df.columns) == ["frame", "time_s"] + [f"{n}_{a}" for n in names for a in "xyz"]
    T, J, _ = npz["positions"].shape
    assert df["frame"].tolist() == list(range(T))
    np.testing.assert_allclose(df["time_s"], _times(npz), atol=1e-9)
    got = df[[f"{n}_{a}" for n in names for a in "xyz"]].to_numpy().reshape(T, J, 3)
    np.testing.assert_allclose(got, npz["positions"], atol=TOL)
    assert written_by_artrack(out)  # recognised by its exact header: a second export replaces it
    export_run(run_dir, out)


def test_json_holds_names_times_units_and_the_run(run_dir, npz, tmp_path):
    out = export_run(run_dir, tmp_path / "run.json")
    doc = json.loads(out.read_text())
    assert next(iter(doc)) == "format" and doc["format"] == "artrack-export" and doc["units"] == "m"
    assert doc["joints"] == [str(n) for n in npz["joint_names"]]
    assert doc["frame_time_s"] == pytest.approx(float(npz["frame_time"]))
    np.testing.assert_allclose([f["t"] for f in doc["frames"]], _times(npz), atol=1e-12)
    np.testing.assert_allclose([f["positions"] for f in doc["frames"]], npz["positions"], atol=TOL)
    metrics = json.loads((run_dir / "metrics.json").read_text())
    assert doc["run"]["error_m"] == pytest.approx(metrics["error_m"]) and doc["run"]["particles"] == 20
    assert "frame" in doc and doc["bones"] == npz["bones"].tolist()
    assert written_by_artrack(out)


def test_trc_follows_opensims_layout(run_dir, npz, tmp_path):
    out = export_run(run_dir, tmp_path / "run.trc")
    lines = out.read_text().splitlines()
    T, J, _ = npz["positions"].shape
    head = lines[0].split("\t")
    assert head[:4] == ["PathFileType", "4", "(X/Y/Z)", "run.trc"] and head[4].startswith("artrack ")
    assert lines[1].split("\t") == list(TRC_KEYS)
    assert lines[2].split("\t") == ["30", "30", str(T), str(J), "mm", "30", "1", str(T)]
    assert lines[3].split("\t")[:2] == ["Frame#", "Time"] and lines[5] == ""
    back = read_trc(out)
    assert back["meta"] == dict(zip(TRC_KEYS, lines[2].split("\t")))
    assert back["markers"] == tuple(str(n) for n in npz["joint_names"])
    assert back["frame"].tolist() == list(range(1, T + 1))  # OpenSim numbers frames from 1
    np.testing.assert_allclose(back["time"], _times(npz), atol=1e-9)
    np.testing.assert_allclose(back["positions"], npz["positions"], atol=TOL)  # read in mm, back in metres
    assert all(len(r.split("\t")) == 2 + 3 * J for r in lines[6:])  # as many fields as OpenSim expects
    assert written_by_artrack(out)


def test_c3d_reads_back_with_ezc3d(run_dir, npz, tmp_path):
    ezc3d = pytest.importorskip("ezc3d", reason="ezc3d (the 'export' extra) is not installed")
    out = export_run(run_dir, tmp_path / "run.c3d")
    c = ezc3d.c3d(str(out))
    p = c["parameters"]
    assert p["POINT"]["UNITS"]["value"] == ["mm"]
    assert p["POINT"]["LABELS"]["value"] == [str(n) for n in npz["joint_names"]]
    assert p["POINT"]["RATE"]["value"][0] == pytest.approx(1 / float(npz["frame_time"]))
    assert p["MANUFACTURER"]["SOFTWARE"]["value"][0].startswith("artrack ")
    assert p["ARTRACK"]["FRAME"]["value"][0]
    scale = {"mm": 1e-3, "m": 1.0}[p["POINT"]["UNITS"]["value"][0]]
    got = np.transpose(c["data"]["points"][:3], (2, 1, 0)) * scale  # (xyz, joint, frame) -> (frame, joint, xyz)
    np.testing.assert_allclose(got, npz["positions"], atol=TOL)
    assert c["header"]["points"]["last_frame"] - c["header"]["points"]["first_frame"] + 1 == len(npz["positions"])
    assert written_by_artrack(out)
    export_run(run_dir, out)  # artrack's own C3D is replaced


def test_bvh_is_the_runs_motion(run_dir, npz, tmp_path):
    from artrack import forward_kinematics
    from artrack.io.bvh import read_bvh

    out = export_run(run_dir, tmp_path / "run.bvh")
    motion = read_bvh(out, scale="m")
    assert motion.frame_time == pytest.approx(float(npz["frame_time"]))
    names = list(motion.skeleton.joint_names)
    pos = forward_kinematics(motion.skeleton, motion.theta)
    idx = [names.index(str(n)) for n in npz["joint_names"]]
    np.testing.assert_allclose(pos[:, idx], npz["positions"], atol=TOL)


def test_rrd_reads_back_with_rerun(run_dir, npz, tmp_path):
    pytest.importorskip("rerun", reason="rerun-sdk (the 'rerun' extra) is not installed")
    chunk = pytest.importorskip("rerun.chunk", reason="this rerun-sdk has no RrdReader to read the file back")
    out = export_run(run_dir, tmp_path / "run.rrd")
    by_entity = {}
    for c in chunk.RrdReader(out).stream():
        by_entity.setdefault(c.entity_path, []).append(c.to_record_batch().to_pydict())
    assert {"/world/skeleton/joints", "/world/skeleton/bones", "/world/points", "/curves/error"} <= set(by_entity)
    rows = {}
    for b in by_entity["/world/skeleton/joints"]:
        for frame, pos, labels in zip(b["frame"], b["Points3D:positions"], b["Points3D:labels"]):
            rows[frame] = (np.array(pos, float), labels)
    T = len(npz["positions"])
    assert sorted(rows) == list(range(T))
    for i in range(T):
        np.testing.assert_allclose(rows[i][0], npz["positions"][i], atol=TOL)
        assert list(rows[i][1]) == [str(n) for n in npz["joint_names"]]
    times = {f: t for b in by_entity["/world/skeleton/joints"] for f, t in zip(b["frame"], b["time"])}
    np.testing.assert_allclose([times[i].total_seconds() if hasattr(times[i], "total_seconds") else times[i] / 1e9
                                for i in range(T)], _times(npz), atol=1e-6)
    strips = [s for b in by_entity["/world/skeleton/bones"] for s in b["LineStrips3D:strips"]]
    assert len(strips) == T and len(strips[0]) == len(npz["bones"])
    errs = {f: v for b in by_entity["/curves/error"] for f, v in zip(b["frame"], b["Scalars:scalars"])}
    assert sorted(errs) == list(range(1, T))  # frame 0 is given, not tracked
    np.testing.assert_allclose([errs[i][0] for i in range(1, T)], npz["error_per_frame"], rtol=1e-6)
    assert written_by_artrack(out)


def test_the_format_comes_from_the_suffix_or_is_given(tmp_path):
    assert format_of("a.TRC") == "trc" and format_of("a.txt", "csv") == "csv"
    for bad in (("a.txt", None), ("a.csv", "xls")):
        with pytest.raises(ArgumentError):
            format_of(*bad)
    assert set(FORMATS) == {"csv", "json", "c3d", "trc", "bvh", "rrd"}


def test_export_never_writes_into_the_run_folder_or_over_a_users_file(run_dir, tmp_path):
    with pytest.raises(ArgumentError, match="never writes over its input"):
        export_run(run_dir, run_dir / "estimate.bvh")
    mine = tmp_path / "mine.csv"
    mine.write_text("a,b\n1,2\n")
    with pytest.raises(ArgumentError, match="not written by artrack"):
        export_run(run_dir, mine)
    assert mine.read_text() == "a,b\n1,2\n"
    with pytest.raises(RunDirError):
        export_run(tmp_path / "nothing", tmp_path / "x.csv")
    assert not (tmp_path / "x.csv").exists()


def test_a_missing_library_names_the_extra(run_dir, tmp_path, monkeypatch):
    import sys

    monkeypatch.setitem(sys.modules, "ezc3d", None)  # import ezc3d now raises ImportError
    monkeypatch.setitem(sys.modules, "rerun", None)
    for fmt, extra in (("c3d", "artrack[export]"), ("rrd", "artrack[rerun]")):
        res = runner.invoke(app, ["export", str(run_dir), "--out", str(tmp_path / f"x.{fmt}")])
        assert res.exit_code == 2 and extra in res.output, res.output
        assert not (tmp_path / f"x.{fmt}").exists()


@pytest.mark.parametrize("args, words", [
    (["{missing}", "--out", "{tmp}/a.csv"], "no such run folder"),
    (["{run}", "--out", "{tmp}/a.csv", "--format", "xls"], "xls"),
    (["{run}", "--out", "{tmp}/a.xls"], "cannot tell the format"),
    (["{run}", "--out", "{tmp}/user.csv"], "not written by artrack"),
    (["{run}", "--out", "{tmp}/user.trc", "--format", "trc"], "not written by artrack"),
])
def test_the_command_exits_2_with_one_line(run_dir, tmp_path, args, words):
    (tmp_path / "user.csv").write_text("frame,time\n0,0\n")
    (tmp_path / "user.trc").write_text("PathFileType\t4\t(X/Y/Z)\tuser.trc\n")
    argv = [a.format(missing=tmp_path / "nope", run=run_dir, tmp=tmp_path) for a in args]
    res = runner.invoke(app, ["export"] + argv)
    assert res.exit_code == 2, res.output
    assert words in res.output and "Traceback" not in res.output
    assert (tmp_path / "user.csv").read_text() == "frame,time\n0,0\n" and not (tmp_path / "a.csv").exists()


def test_the_command_writes_every_format(run_dir, tmp_path):
    copy = tmp_path / "run"
    shutil.copytree(run_dir, copy)
    for fmt in FORMATS:
        if fmt == "c3d":
            pytest.importorskip("ezc3d")
        if fmt == "rrd":
            pytest.importorskip("rerun")
        res = runner.invoke(app, ["export", str(copy), "-o", str(tmp_path / "out.dat"), "--format", fmt])
        assert res.exit_code == 0, res.output
        assert f"({fmt})" in res.output
        (tmp_path / "out.dat").unlink()


def test_a_run_in_the_canonical_frame_says_so_with_its_rotation(run_dir, tmp_path):
    copy = tmp_path / "run"
    shutil.copytree(run_dir, copy)
    metrics = json.loads((copy / "metrics.json").read_text())
    R = [[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]]  # Z up -> Y up
    metrics["initialisation"] = {"rotation": R}
    (copy / "metrics.json").write_text(json.dumps(metrics))
    doc = json.loads(export_run(copy, tmp_path / "run.json").read_text())
    assert doc["rotation"] == R and "canonical" in doc["frame"]
    ezc3d = pytest.importorskip("ezc3d")
    c = ezc3d.c3d(str(export_run(copy, tmp_path / "run.c3d")))
    np.testing.assert_allclose(np.reshape(c["parameters"]["ARTRACK"]["ROTATION"]["value"], (3, 3)), R)
    assert "canonical" in c["parameters"]["ARTRACK"]["FRAME"]["value"][0]


def test_estimate_npz_is_as_the_readme_says(npz):
    """The three 'quirks' of issue 31, documented: spine at the pelvis, truth = the end-effectors of
    truth_positions, per-tracked-frame arrays one row shorter (row i is frame i + 1)."""
    names = [str(n) for n in npz["joint_names"]]
    T, J, _ = npz["positions"].shape
    np.testing.assert_array_equal(npz["positions"][:, names.index("spine")], npz["positions"][:, names.index("pelvis")])
    assert names.index("spine") not in npz["end_effectors"].tolist() and len(npz["end_effectors"]) == J - 1
    np.testing.assert_allclose(npz["truth"], npz["truth_positions"][:, npz["end_effectors"]], atol=1e-9)
    for key in ("ess", "log_likelihood", "fit_share", "fit_distance", "lost", "error_per_frame"):
        assert npz[key].shape == (T - 1,), key
    err = np.linalg.norm(npz["positions"][1:, npz["end_effectors"]] - npz["truth"][1:], axis=-1).mean(axis=1)
    np.testing.assert_allclose(npz["error_per_frame"], err, atol=1e-9)  # row i is frame i + 1


def test_existing_user_files_of_every_format_are_refused(run_dir, tmp_path):
    for fmt in FORMATS:
        user = tmp_path / f"user.{fmt}"
        user.write_bytes(b"mine\n")
        with pytest.raises(ArgumentError, match="not written by artrack"):
            export_run(run_dir, user)
        assert user.read_bytes() == b"mine\n"


def test_a_run_without_a_recording_carries_the_fit_measure(run_dir, npz, tmp_path):
    from artrack.io.export.track import track_of
    from artrack.io.rundir import load_run

    copy = tmp_path / "run"
    shutil.copytree(run_dir, copy)
    kept = {k: v for k, v in npz.items() if k not in ("truth", "error_per_frame", "truth_positions")}
    np.savez_compressed(copy / "estimate.npz", **kept)
    track = track_of(load_run(copy))
    metrics = json.loads((copy / "metrics.json").read_text())
    assert track.curve[0] == "fit_share" and np.isnan(track.curve[2][0])
    np.testing.assert_allclose(track.curve[2][1:], metrics["fit_share_per_frame"])
    chunk = pytest.importorskip("rerun.chunk", reason="rerun-sdk (the 'rerun' extra) with its RrdReader")
    out = export_run(copy, tmp_path / "run.rrd")
    assert "/curves/fit_share" in {c.entity_path for c in chunk.RrdReader(out).stream()}

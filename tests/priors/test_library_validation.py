"""Every value of a prior-library file checked at load: LibraryError naming the file and the key, short."""

import copy
import json
import math

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from artrack.core.humans import default_human
from artrack.errors import LibraryError
from artrack.priors.library.files import load_prior_library
from artrack.priors.library.mixture import DEFAULT_MIXTURE_PATH
from artrack.priors.library.pooled import DEFAULT_LIBRARY_PATH, load_library
from artrack.priors.library.regimes import DEFAULT_REGIMES_PATH

RAW = "@@RAW@@"


@pytest.fixture(scope="module")
def template():
    return json.loads(DEFAULT_LIBRARY_PATH.read_text())


def _set(d, keys, value):
    for k in keys[:-1]:
        d = d[k]
    d[keys[-1]] = value


def _write(tmp_path, d, raw=None, name="lib.json"):
    """``d`` as JSON; the string ``RAW`` replaced by the text ``raw`` (a literal JSON cannot spell: 1e999)."""
    text = json.dumps(d)
    if raw is not None:
        text = text.replace(json.dumps(RAW), raw)
    p = tmp_path / name
    p.write_text(text)
    return p


def _refused(path, *parts):
    with pytest.raises(LibraryError) as info:
        load_prior_library(path)
    msg = str(info.value)
    assert msg.startswith(f"{path}"), msg
    for part in parts:
        assert part in msg, msg
    assert len(msg) < 300 + len(str(path)), msg
    return msg


DOF = "pelvis.Tx"
CASES = [
    # (keys, value, raw JSON text or None, what the message must hold)
    (["trunk", "frames"], RAW, "1e999", ["trunk.frames must be an integer"]),
    (["trunk", "frames"], [1], None, ["trunk.frames must be an integer", "[1]"]),
    (["trunk", "frames"], 0.5, None, ["trunk.frames"]),
    (["trunk", "frames"], -3, None, ["trunk.frames"]),
    (["velocity", DOF, "noise"], "abc", None, [f"velocity.{DOF}.noise must be a variance", "'abc' (str)"]),
    (["velocity", DOF, "noise"], math.inf, None, [f"velocity.{DOF}.noise must be a finite number"]),
    (["velocity", DOF, "noise"], math.nan, None, [f"velocity.{DOF}.noise must be a finite number"]),
    (["velocity", DOF, "damping"], True, None, [f"velocity.{DOF}.damping", "(bool)"]),
    (["velocity", DOF, "damping"], 1.5, None, [f"velocity.{DOF}.damping", "[0, 1]"]),
    (["velocity"], {}, None, ["velocity is empty"]),
    (["velocity", "no.such.Rx"], {"damping": 0.5, "spread": 1e-3}, None, ["velocity.no.such.Rx is not a DoF"]),
    (["velocity", DOF], {"damping": 0.5}, None, [f"velocity.{DOF} has no 'spread'"]),
    (["format_version"], RAW, "9" * 5000, ["format version <an integer of 5000 digits>"]),
    (["format_version"], True, None, ["format version True"]),
    (["frame_time"], 0, None, ["frame_time must be a positive number of seconds"]),
    (["frame_time"], math.inf, None, ["frame_time must be a finite number"]),
    (["frame_time"], "0.03", None, ["frame_time must be a positive number of seconds", "(str)"]),
    (["variances", "random-walk", "dofs", "l_knee.Rx"], 1e300, None,
     ["variances.random-walk.dofs.l_knee.Rx", "(0, 1e+06]"]),
    (["variances", "random-walk", "dofs", "l_knee.Rx"], False, None,
     ["variances.random-walk.dofs.l_knee.Rx", "(bool)"]),
    (["variances", "constant-velocity", "dofs", "l_knee.Rx"], -1, None, ["variances.constant-velocity.dofs"]),
    (["variances", "random-walk", "points", "head"], [1e-4, 1e-4], None,
     ["variances.random-walk.points.head must be a list of 3 numbers, got a list of 2"]),
    (["variances", "random-walk", "points", "head"], [1e-4, True, 1e-4], None,
     ["variances.random-walk.points.head[1]", "(bool)"]),
    (["variances", "random-walk", "points", "head"], list(range(3_000_000)), None,
     ["variances.random-walk.points.head must be a list of 3 numbers, got a list of 3000000"]),
    (["variances", "random-walk"], "x" * 20_000_000, None, ["variances.random-walk must be an object",
                                                             "(20000000 characters)"]),
    (["calibration", "angular", "random-walk", "factor"], "big", None,
     ["calibration.angular.random-walk.factor"]),
    (["calibration", "angular", "random-walk", "points", "pelvis"], math.inf, None,
     ["calibration.angular.random-walk.points.pelvis"]),
    (["trunk", "std"], [1.0] * 6 + ["x"], None, ["trunk.std[6]"]),
    (["trunk", "mean"], [0.0] * 6 + [1e300], None, ["trunk.mean[6]"]),
    (["provenance", "frames"], 1e999, None, ["provenance.frames"]),
    (["provenance", "velocity_scope"], "arms", None, ["provenance.velocity_scope"]),
]


@pytest.mark.parametrize("keys, value, raw, parts", CASES, ids=[".".join(map(str, c[0])) + f"={str(c[1])[:12]}"
                                                               for c in CASES])
def test_a_bad_library_value_is_refused_naming_file_and_key(tmp_path, template, keys, value, raw, parts):
    d = copy.deepcopy(template)
    _set(d, keys, value)
    path = _write(tmp_path, d, raw)
    _refused(path, *parts)
    with pytest.raises(LibraryError):  # the pooled reader too
        load_library(path)


def test_the_bundled_libraries_pass(template):
    for p in (DEFAULT_LIBRARY_PATH, DEFAULT_MIXTURE_PATH, DEFAULT_REGIMES_PATH):
        load_prior_library(p)


def test_a_bad_value_in_a_mixture_or_regime_names_the_component(tmp_path):
    mix = json.loads(DEFAULT_MIXTURE_PATH.read_text())
    mix["components"][2]["velocity"] = {}
    _refused(_write(tmp_path, mix, name="mix.json"), "(component 2)", "velocity is empty")
    reg = json.loads(DEFAULT_REGIMES_PATH.read_text())
    reg["standing"]["trunk"]["frames"] = RAW
    _refused(_write(tmp_path, reg, "1e999", name="reg.json"), "(standing regime)", "trunk.frames")
    reg = json.loads(DEFAULT_REGIMES_PATH.read_text())
    reg["format_version"] = RAW
    _refused(_write(tmp_path, reg, "1" * 5000, name="ver.json"), "regimes format version <an integer of 5000")
    mix = json.loads(DEFAULT_MIXTURE_PATH.read_text())
    mix["switching"] = "x" * 10_000
    _refused(_write(tmp_path, mix, name="sw.json"), "\"switching\" must be a probability", "(10000 characters)")


def test_a_library_nested_5000_deep_is_refused(tmp_path, template):
    d = copy.deepcopy(template)
    d["provenance"]["deep"] = RAW
    _refused(_write(tmp_path, d, "[" * 5000 + "]" * 5000), "nested more than 64 deep")


def test_a_library_that_is_not_a_regular_file_is_refused(tmp_path):
    _refused_path = "/dev/zero"
    with pytest.raises(LibraryError, match=r"^/dev/zero: is a character device, not a regular file"):
        load_prior_library(_refused_path)
    with pytest.raises(LibraryError, match="is a folder"):
        load_prior_library(tmp_path)
    bad = tmp_path / "latin.json"
    bad.write_bytes(b'{"format": "\xff"}')
    with pytest.raises(LibraryError, match=r"latin\.json: not UTF-8 text \(byte 0xff"):
        load_prior_library(bad)


# --------------------------------------------------------------------------- fuzz
def _leaves(d, keys=()):
    """The key paths of every number in ``d`` (the values a hostile file would change)."""
    if isinstance(d, dict):
        for k, v in d.items():
            yield from _leaves(v, keys + (k,))
    elif isinstance(d, list):
        for i, v in enumerate(d[:3]):
            yield from _leaves(v, keys + (i,))
    elif isinstance(d, (int, float)) and not isinstance(d, bool):
        yield keys


_TEMPLATE = json.loads(DEFAULT_LIBRARY_PATH.read_text())
_LEAVES = [k for k in _leaves(_TEMPLATE) if k[0] not in ("provenance",) and "energy_score" not in k
           and "spread_ratio_before" not in k and "spread_ratio_after" not in k]
_HOSTILE = st.one_of(st.none(), st.booleans(), st.text(max_size=20), st.just("x" * 100_000),
                     st.floats(allow_nan=True, allow_infinity=True), st.integers(-10 ** 30, 10 ** 30),
                     st.lists(st.floats(), max_size=5), st.dictionaries(st.text(max_size=5), st.integers(), max_size=3),
                     st.sampled_from([0, -1, 1e300, 1e-300, 2.0, 1e7, 5e5]))


@settings(max_examples=50, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(keys=st.sampled_from(_LEAVES), value=_HOSTILE)
def test_fuzz_library_values(tmp_path, keys, value):
    d = copy.deepcopy(_TEMPLATE)
    _set(d, list(keys), value)
    path = tmp_path / "fuzz.json"
    path.write_text(json.dumps(d))
    try:
        lib = load_prior_library(path)
    except LibraryError as e:
        msg = str(e)
        assert msg.startswith(f"{path}: ") and len(msg) < 300 + len(str(path)), msg
        return
    # accepted: it must then be usable, without a warning turned error or a late failure
    model = default_human()
    for dyn in ("random-walk", "constant-velocity"):
        lib.make_prior("angular", model, dynamics=dyn)
    lib.trunk_prior

"""Scene loading cannot be crashed: random and malformed scenes end in a valid scene or in a
one-line SceneError naming a key, never in a traceback (property-based)."""

import copy
import dataclasses
import tomllib

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from fenics_rockfrac.scene import Scene, SceneError, builtin_names, builtin_text, validate

BASES = [tomllib.loads(builtin_text(n)) for n in builtin_names()]
LEAVES = st.one_of(st.none(), st.booleans(), st.integers(-10**6, 10**6),
                   st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=8),
                   st.lists(st.floats(allow_nan=True, allow_infinity=True), max_size=5),
                   st.lists(st.integers(-5, 5), max_size=5), st.dictionaries(st.text(max_size=4),
                                                                             st.integers(),
                                                                             max_size=2))


def _paths(node, prefix=()):
    if isinstance(node, dict):
        yield prefix
        for k, v in node.items():
            yield from _paths(v, (*prefix, k))
    elif isinstance(node, list):
        yield prefix
        for i, v in enumerate(node):
            yield from _paths(v, (*prefix, i))
    else:
        yield prefix


def _set(tree, path, value):
    node = tree
    for p in path[:-1]:
        node = node[p]
    if path:
        node[path[-1]] = value


SECTIONS = {f.name: f.metadata["cls"] for f in dataclasses.fields(Scene)}
KEYS = st.sampled_from(sorted({f.name for cls in SECTIONS.values()
                               for f in dataclasses.fields(cls)} | set(SECTIONS) | {"bogus"}))


@settings(max_examples=600, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(base=st.sampled_from(range(len(BASES))), data=st.data())
def test_mutated_builtin_scenes_validate_or_fail_cleanly(base, data):
    tree = copy.deepcopy(BASES[base])
    for _ in range(data.draw(st.integers(1, 3))):
        paths = list(_paths(tree))
        path = data.draw(st.sampled_from(paths))
        if data.draw(st.booleans()) and isinstance(tree, dict):
            node = tree
            for p in path:
                node = node[p]
            if isinstance(node, dict):  # add a (possibly unknown) key
                node[data.draw(KEYS)] = data.draw(LEAVES)
                continue
        if path:
            _set(tree, path, data.draw(LEAVES))
    try:
        validate(tree)
    except SceneError as e:
        msg = str(e)
        assert msg and "\n" not in msg
        assert "Traceback" not in msg


@settings(max_examples=200, deadline=None)
@given(st.dictionaries(st.sampled_from(list(SECTIONS) + ["x"]), LEAVES, max_size=6))
def test_random_top_level_tables_fail_cleanly(tree):
    try:
        validate(tree)
    except SceneError as e:
        assert "\n" not in str(e)


# --- --set paths and probe names (issue 15) ----------------------------------------------
from fenics_rockfrac.scene.toml import apply_set, parse_set  # noqa: E402

FIELD_NAMES = sorted({f.name for cls in SECTIONS.values() for f in dataclasses.fields(cls)}
                     | set(SECTIONS) | {"regions", "time", "pressure_time", "bogus"})
KEY_PARTS = st.one_of(st.sampled_from(FIELD_NAMES), st.sampled_from(["0", "1", "2", "7", "99"]),
                      st.text(max_size=4))
RAW_VALUES = st.one_of(
    st.sampled_from(["1", "-1", "0", "2.5", "1e400", "nan", "inf", "true", "[1, 2]", "[]",
                     "[[0.1, 0.2], [0.3, 0.4]]", "{kind = 'ramp', t_ramp = 1e-6}", "{}",
                     "'structured'", "\"dg-slab\"", "'a,b'", "'=x'", "\"a\\nb\"", "[1, 'a']",
                     "{a = {b = 1}}", "", "=", "[", "'", "1 2"]),
    st.text(max_size=10))


def _one_line_scene_error(fn):
    try:
        fn()
    except SceneError as e:
        msg = str(e)
        assert msg and "\n" not in msg and "Traceback" not in msg, msg
        return False
    return True


@settings(max_examples=400, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(base=st.sampled_from(range(len(BASES))), data=st.data())
def test_random_set_paths_validate_or_fail_in_one_line(base, data):
    tree = copy.deepcopy(BASES[base])
    items = []
    for _ in range(data.draw(st.integers(1, 3))):
        key = ".".join(data.draw(st.lists(KEY_PARTS, min_size=1, max_size=5)))
        items.append(f"{key}={data.draw(RAW_VALUES)}")

    def go():
        for path, value in parse_set(items):
            apply_set(tree, path, value)
        validate(tree)

    _one_line_scene_error(go)


@settings(max_examples=200, deadline=None)
@given(names=st.lists(st.text(max_size=6), min_size=1, max_size=4))
def test_probe_names_are_unique_identifiers_or_refused(names):
    tree = copy.deepcopy(BASES[0])
    tree["probes"] = [{"name": n, "x": [0.01 * (i + 1), 0.01]} for i, n in enumerate(names)]
    if _one_line_scene_error(lambda: validate(tree)):
        sc = validate(tree)
        got = [p.name for p in sc.probes]
        assert len(set(got)) == len(got)
        for n in got:  # safe as CSV column names and file names
            assert n[0].isalpha() and n.isprintable() and not set(n) & set(",/\\\n\r=\"' ")

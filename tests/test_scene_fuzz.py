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

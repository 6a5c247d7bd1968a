"""Property-based tests of the input files (issue 12): valid experiment and
sweep files, mutated by hypothesis (types; numbers including NaN, inf, huge
and negative; deleted, duplicated and renamed keys; renamed references;
tags, aliases, bad bytes), must

(a) validate within a time bound and either pass or raise
    :class:`~netsim.experiments.ExperimentError` whose every issue names the
    file and a line;
(b) where they validate, run for 1 s (``--set duration_s=1``, in process)
    to the end or raise a :class:`~netsim.errors.NetsimError` with a
    message: never another exception, never a hang; an error that would end
    the command with exit 1 (invalid input) is located (file and line).

The examples are derandomized (the same ones every run) and bounded so that
the file runs in about a minute.
"""
from __future__ import annotations

import json
import math
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from netsim.errors import EXIT_INVALID, NetsimError
from netsim.experiments import ExperimentError, load_yaml, validate
from netsim.experiments.runner import run_experiment
from netsim.sweeps.loading import load_sweep
from netsim.sweeps.plugins import import_plugin
from time_limit import time_limit

ROOT = Path(__file__).resolve().parents[1]
TOY = Path(__file__).resolve().parent / "sweep_toy.py"

#: Wall-clock bounds: validation, and a 1 s run (a hang is a failure). A
#: mutation that changes a design's cache key makes the run build a fresh tube
#: design first, which took over 30 s on this 2-core machine under load; a
#: hang never ends, so a bound of minutes still catches one.
VALIDATE_S = 10
RUN_S = 150

EXPERIMENTS = ["experiments/thesis/6_1_nominal_dpc.yaml", "experiments/thesis/6_4_tube_dpc.yaml",
               "experiments/thesis/7_1_replica_opposite.yaml"]
#: A netsim-only experiment (experiments/ has none: every file there is the
#: case study's): the toy loop of tests/sweep_toy.py over a lossy Gaussian
#: network and a TDMA bus.
TOY_EXPERIMENT = """\
name: toy
seed: 3
duration_s: 2.0
networks:
  radio: {model: gaussian, mean_s: 0.01, std_s: 0.002, loss: {model: bernoulli, p: 0.1}}
  bus: {model: tdma, rate_bps: 1000000.0, slot_s: 0.01, schedule: [sensor, controller]}
setup:
  kind: toy_loop
  gain: 2.0
  sensor_network: radio
outputs: {figures: false}
"""
SWEEP = "experiments/sweeps/robust_stress.yaml"

#: Values a mutation puts in place of another.
WEIRD = [None, True, False, 0, 1, -1, 3, 0.5, -0.5, 1e-300, 1e300, -1e300, 2 ** 70, math.nan,
         math.inf, -math.inf, "", "x", "1.5", [], {}, [1, 2, 3], [0.1, 0.2], {"model": "x"},
         {"model": "constant", "delay_s": 0.1}]
#: Names a reference may be renamed to: registry names, network names, typos.
NAMES = ["uwb", "uwbx", "radio", "bus", "nets", "gaussian", "constant", "ideal", "empirical",
         "tdma", "can", "bernoulli", "gilbert_elliott", "dpc", "robust_dpc", "tube_dpc",
         "centralized_mpc", "continuous", "discrete", "dpc_carts", "dpc_replica", "toy_loop",
         "sensor", "controller", "nobody", "trapezoid", "euler", "lmi", "lqr"]


class Map(list):
    """A mapping as (key, value) pairs, so that a key can be duplicated."""


@dataclass
class Tagged:
    tag: str
    value: Any


def to_tree(data: Any) -> Any:
    if isinstance(data, dict):
        return Map([k, to_tree(v)] for k, v in data.items())
    if isinstance(data, list):
        return [to_tree(v) for v in data]
    return data


def scalar(v: Any) -> str:
    if isinstance(v, Tagged):
        return f"{v.tag} {flow(v.value)}"
    if isinstance(v, str):
        return json.dumps(v)       # a double-quoted YAML scalar
    return yaml.safe_dump(v).removesuffix("\n").removesuffix("\n...").strip()


def flow(v: Any) -> str:
    if isinstance(v, Map):
        return "{" + ", ".join(f"{scalar(k)}: {flow(x)}" for k, x in v) + "}"
    if isinstance(v, list):
        return "[" + ", ".join(flow(x) for x in v) + "]"
    return scalar(v)


def emit(tree: Any) -> str:
    """YAML text: mappings in block style (a key a line), lists in flow style."""
    lines: list[str] = []

    def block(m: Map, indent: int) -> None:
        for k, v in m:
            if isinstance(v, Map) and v:
                lines.append(" " * indent + scalar(k) + ":")
                block(v, indent + 2)
            else:
                lines.append(" " * indent + scalar(k) + ": " + flow(v))

    if isinstance(tree, Map) and tree:
        block(tree, 0)
    else:
        lines.append(flow(tree))
    return "\n".join(lines) + "\n"


def slots(tree: Any) -> list[tuple[Any, int]]:
    """Every (container, index) of the tree: mapping pairs and list items."""
    out = []
    if isinstance(tree, Map):
        for i, (_, v) in enumerate(tree):
            out.append((tree, i))
            out += slots(v)
    elif isinstance(tree, list):
        for i, v in enumerate(tree):
            out.append((tree, i))
            out += slots(v)
    return out


def get(container: Any, i: int) -> Any:
    return container[i][1] if isinstance(container, Map) else container[i]


def put(container: Any, i: int, value: Any) -> None:
    if isinstance(container, Map):
        container[i][1] = value
    else:
        container[i] = value


VALUE_KINDS = ["weird", "number", "reference", "delete", "duplicate", "rename", "wrap",
               "stringify", "tag"]
TEXT_KINDS = ["alias_bomb", "bad_bytes", "truncate", "recursive_alias"]
NUMBERS = st.one_of(st.floats(allow_nan=True, allow_infinity=True),
                    st.integers(min_value=-2 ** 80, max_value=2 ** 80),
                    st.sampled_from([0.0, -0.0, 1e-9, 0.2, 1.0, 10.0, 240.0, 1e6]))


def leaves(tree: Any) -> list[tuple[Any, int]]:
    """The slots that hold a scalar."""
    return [(c, i) for c, i in slots(tree) if not isinstance(get(c, i), (Map, list))]


def nudge(data: st.DataObject, text: str) -> bytes:
    """One or two mutations that keep a file's shape (so that many still
    validate and run): a scalar scaled, flipped, renamed or set to an edge
    value, or a key deleted (its default used)."""
    tree = to_tree(yaml.safe_load(text))
    for _ in range(data.draw(st.integers(1, 2), label="mutations")):
        where = leaves(tree)
        container, i = data.draw(st.sampled_from(where), label="leaf")
        value = get(container, i)
        if isinstance(container, Map) and data.draw(st.booleans(), label="delete"):
            del container[i]
        elif isinstance(value, bool):
            put(container, i, not value)
        elif isinstance(value, (int, float)):
            put(container, i, data.draw(st.one_of(
                st.sampled_from([0, 1, 2, -1, 1e-3, 1e3, 1e300]),
                st.sampled_from([0.5, 2.0, 10.0, -1.0]).map(lambda f: value * f)), label="number"))
        elif isinstance(value, str):
            put(container, i, data.draw(st.sampled_from(NAMES), label="name"))
    return emit(tree).encode()


def mutate(data: st.DataObject, text: str) -> bytes:
    """One to three mutations of a valid file's text."""
    tree = to_tree(yaml.safe_load(text))
    raw_kinds = []
    for _ in range(data.draw(st.integers(1, 3), label="mutations")):
        kind = data.draw(st.sampled_from(VALUE_KINDS + TEXT_KINDS), label="kind")
        if kind in TEXT_KINDS:
            raw_kinds.append(kind)
            continue
        where = slots(tree)
        if not where:
            continue
        container, i = data.draw(st.sampled_from(where), label="slot")
        value = get(container, i)
        if kind == "weird":
            put(container, i, to_tree(data.draw(st.sampled_from(WEIRD), label="value")))
        elif kind == "number":
            put(container, i, data.draw(NUMBERS, label="number"))
        elif kind == "reference":
            put(container, i, data.draw(st.sampled_from(NAMES), label="name"))
        elif kind == "delete":
            del container[i]
        elif kind == "duplicate" and isinstance(container, Map):
            container.insert(i + 1, [container[i][0], data.draw(st.sampled_from(
                [value, 1, "x"]), label="duplicate")])
        elif kind == "rename" and isinstance(container, Map):
            key = container[i][0]
            container[i][0] = data.draw(st.sampled_from(
                [key + "x", key[:-1], key.upper(), "colour", *NAMES[:3]]), label="key")
        elif kind == "wrap":
            put(container, i, [value])
        elif kind == "stringify":
            put(container, i, str(value))
        elif kind == "tag":
            put(container, i, Tagged(data.draw(st.sampled_from(
                ["!foo", "!!python/name:os.system", "!!binary", "!!set", "!!str"]), label="tag"),
                value))
    out = emit(tree).encode()
    for kind in raw_kinds:
        if kind == "alias_bomb":
            out += b"a0: &a0 [x, x, x, x, x, x, x, x, x, x]\n" + b"".join(
                f"a{n}: &a{n} [{', '.join([f'*a{n - 1}'] * 10)}]\n".encode() for n in range(1, 8))
        elif kind == "recursive_alias":
            out += b"loop: &loop [1, *loop]\n"
        elif kind == "bad_bytes":
            at = data.draw(st.integers(0, len(out)), label="at")
            out = out[:at] + data.draw(st.sampled_from([b"\xff\xfe", b"\x00", b"\t", b"\x1b"]),
                                       label="bytes") + out[at:]
        elif kind == "truncate":
            out = out[:data.draw(st.integers(0, len(out)), label="at")]
    return out


def check_issues(path: Path, exc: ExperimentError) -> None:
    """Every issue names the file and a line (not a traceback's words)."""
    assert exc.issues, "an ExperimentError without issues"
    for issue in exc.issues:
        assert str(issue).startswith(f"{path}:{issue.line}:{issue.column}: "), issue
        assert issue.line >= 1 and issue.message, issue


def validates(path: Path, load: Any) -> bool:
    """(a): True if valid, False with located issues; anything else fails."""
    t0 = time.perf_counter()
    try:
        with time_limit(VALIDATE_S):
            load(path)
    except ExperimentError as exc:
        check_issues(path, exc)
        return False
    finally:
        assert time.perf_counter() - t0 < VALIDATE_S
    return True


COUNTS = {"examples": 0, "valid": 0, "ran": 0, "refused_at_run": 0}


def runs(path: Path, out: Path) -> None:
    """(b): a 1 s run ends, or stops with a NetsimError that says why."""
    try:
        with time_limit(RUN_S):
            run_experiment(path, out, overrides={("duration_s",): 1.0}, progress=False)
    except NetsimError as exc:
        assert str(exc).strip(), f"{type(exc).__name__} without a message"
        # exit 1 says "your input is invalid": then it must say where (file:line)
        assert exc.exit_status != EXIT_INVALID or isinstance(exc, ExperimentError), \
            f"exit 1 without a line: {type(exc).__name__}: {exc}"
        COUNTS["refused_at_run"] += 1
        return
    COUNTS["ran"] += 1


@pytest.fixture(scope="module")
def sources(tmp_path_factory: pytest.TempPathFactory) -> dict[str, str]:
    import_plugin(str(TOY))           # toy_loop, registered once per process as sweeps do
    texts = {name: (ROOT / name).read_text() for name in EXPERIMENTS}
    texts["toy.yaml"] = TOY_EXPERIMENT
    sweep = load_yaml(ROOT / SWEEP)[0]
    sweep["base"] = str((ROOT / SWEEP).parent / sweep["base"])   # the copy lives elsewhere
    texts[SWEEP] = yaml.safe_dump(sweep, sort_keys=False)
    return texts


SETTINGS = dict(derandomize=True, deadline=None, database=None,
                suppress_health_check=list(HealthCheck))


def test_mutated_files_validate_or_name_file_and_line(sources, tmp_path):
    """(a) on many mutants of every source, the sweep file included."""
    names = sorted(sources)

    @settings(max_examples=300, **SETTINGS)
    @given(st.data())
    def check(data: st.DataObject) -> None:
        name = data.draw(st.sampled_from(names), label="source")
        path = tmp_path / ("sweep.yaml" if name == SWEEP else "experiment.yaml")
        path.write_bytes(mutate(data, sources[name]))
        validates(path, load_sweep if name == SWEEP else validate)

    check()


def test_mutated_valid_experiments_run_or_stop_with_a_reason(sources, tmp_path):
    """(b) on the mutants that validate: a 1 s run, in process."""
    names = sorted(n for n in sources if n != SWEEP)
    n_examples = 80

    @settings(max_examples=n_examples, **SETTINGS)
    @given(st.data())
    def check(data: st.DataObject) -> None:
        name = data.draw(st.sampled_from(names), label="source")
        COUNTS["examples"] += 1
        path = tmp_path / "experiment.yaml"
        path.write_bytes(nudge(data, sources[name]))
        if validates(path, validate):
            COUNTS["valid"] += 1
            runs(path, tmp_path / f"run{COUNTS['examples']}")

    check()
    print(f"\nfuzz: {COUNTS['examples']} examples, {COUNTS['valid']} valid, "
          f"{COUNTS['ran']} ran 1 s, {COUNTS['refused_at_run']} stopped with a NetsimError")
    assert COUNTS["ran"] >= 5, COUNTS

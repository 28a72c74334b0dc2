"""Fuzzing: mutated inputs of every kind end in success or one ``RescueDesError`` line, never another
exception, never a hang (each case has a time bound); so does the command line on a disk of a
drawn size and under a signal at a drawn moment. The cases come from ``tests/fuzz_cases.py``;
``bench/fuzz.py --cases 10000`` is the long run."""

from __future__ import annotations

import random

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tests.fuzz_cases import KINDS, PROCESS_TIME_BOUND_S, Bases, outcome

EXAMPLES = 30  # per kind: about 10 s in all; the long run has thousands
PROCESS_EXAMPLES = 3  # per kind that starts the command line: seconds each


@pytest.fixture(scope="module")
def bases(tmp_path_factory) -> Bases:
    return Bases(tmp_path_factory.mktemp("fuzz-bases"))


@pytest.mark.parametrize(
    "name",
    # the cases that start processes (a disk filling, a signal) take minutes: the full suite runs them
    [pytest.param(name, marks=pytest.mark.slow) if kind.process else name for name, kind in KINDS.items()],
)
def test_mutated_input_is_read_or_refused_in_one_line(name, bases, tmp_path_factory):
    kind = KINDS[name]
    folder = tmp_path_factory.mktemp("case")

    examples, bound = (PROCESS_EXAMPLES, PROCESS_TIME_BOUND_S) if kind.process else (EXAMPLES, 20.0)

    @settings(max_examples=examples, deadline=None, suppress_health_check=list(HealthCheck), database=None)
    @given(st.randoms(use_true_random=False))
    def case(rng: random.Random) -> None:
        result, detail = outcome(kind.load, bases.case(kind, rng, folder / "c"), time_bound=bound)
        assert result in ("ok", "error"), detail

    case()


def test_the_oracle_tells_each_outcome_apart(tmp_path):
    """The fuzz oracle itself: a traceback, a two-line error and a hang are caught as such."""
    from rescue_des.errors import ScenarioError

    def boom(path):
        raise KeyError("x")

    def two_lines(path):
        raise ScenarioError("a\nb")

    def forever(path):
        while True:
            pass

    assert outcome(lambda p: None, tmp_path)[0] == "ok"
    assert outcome(lambda p: (_ for _ in ()).throw(ScenarioError("bad", path=p)), tmp_path)[0] == "error"
    assert outcome(boom, tmp_path)[0] == "traceback"
    assert outcome(two_lines, tmp_path)[0] == "traceback"
    assert outcome(forever, tmp_path, time_bound=0.2)[0] == "hang"

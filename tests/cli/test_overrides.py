"""Sweep values through Hydra's own parser and basic sweeper (mpadapt.experiments.overrides), not a comma split."""

import pytest
from hydra.errors import HydraException

from mpadapt.experiments.overrides import expand, values


@pytest.mark.parametrize("text, want", [
    ("0,1e-3,1.0e-04", [0, 0.001, 0.0001]),  # YAML 1.1 would read 1e-3 as a string
    ("adapter,reps", ["adapter", "reps"]),
    ("null,1", [None, 1]),
    ("'a,b',c", ["a,b", "c"]),  # a quoted comma stays inside its value
    ("[1,2],[3,4]", [[1, 2], [3, 4]]),
    ("true,false", [True, False]),
    (0.5, [0.5]),
    ([1, 2], [[1, 2]]),  # a list that YAML read is one value, not a sweep
    (None, [None]),
])
def test_values_are_typed_by_hydras_grammar(text, want):
    got = values("k", text)
    assert got == want and [type(g) for g in got] == [type(w) for w in want]


def test_expand_is_the_basic_sweepers_product_in_its_order():
    assert expand(["+experiment=fig3_3", "gamma=0,1", "seed=0,1", "task.x=[1,2]"]) == [
        ["+experiment=fig3_3", "gamma=0", "seed=0", "task.x=[1,2]"],
        ["+experiment=fig3_3", "gamma=0", "seed=1", "task.x=[1,2]"],
        ["+experiment=fig3_3", "gamma=1", "seed=0", "task.x=[1,2]"],
        ["+experiment=fig3_3", "gamma=1", "seed=1", "task.x=[1,2]"]]
    assert expand([]) == [[]] and expand(["gamma=1"]) == [["gamma=1"]]
    with pytest.raises(HydraException, match="does not support sweep type"):
        expand(["gamma=interval(0,1)"])
    assert expand(["seed=range(0,3)"]) == [["seed=0"], ["seed=1"], ["seed=2"]]  # Hydra's grammar, not commas

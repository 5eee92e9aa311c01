"""The ``>>>`` examples of the docstrings run as tests (docs/contributing-docs.md).

A module with examples is listed here; ``python -m pytest --doctest-modules
iarc_gym/rules.py`` runs one module's on its own.
"""

from __future__ import annotations

import doctest
import importlib

import pytest

MODULES = [
    "iarc_gym.rules",
    "iarc_gym.layout",
    "iarc_gym.envs.mission7a",
    "iarc_gym.envs.intercept",
]


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples(name):
    module = importlib.import_module(name)
    finder = doctest.DocTestFinder(exclude_empty=True)
    tests = [t for t in finder.find(module) if t.examples]
    assert tests, f"{name} has no >>> examples: drop it from MODULES or give it some"
    runner = doctest.DocTestRunner(optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    for t in tests:
        runner.run(t)
    result = runner.summarize(verbose=False)
    assert result.failed == 0, f"{result.failed} of {result.attempted} examples of {name} failed"

"""The docstring examples of the public API run as tests (doctest), so they stay true."""
from __future__ import annotations

import doctest
import importlib

import pytest

#: Modules whose docstrings hold examples.
MODULES = ("depthfill.types", "depthfill.core", "depthfill.solve.api", "depthfill.solve.weights",
           "depthfill.geometry.camera", "depthfill.frame_io")


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples(name):
    module = importlib.import_module(name)
    result = doctest.testmod(module, optionflags=doctest.NORMALIZE_WHITESPACE)
    assert result.attempted > 0, f"{name} has no docstring examples"
    assert result.failed == 0

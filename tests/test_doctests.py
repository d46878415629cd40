"""Run the docstring examples of the installed package (they are part of the documentation)."""

import doctest
import importlib
import pkgutil

import pytest

import rsfix

MODULES = sorted(m.name for m in pkgutil.walk_packages(rsfix.__path__, "rsfix.") if not m.name.endswith("__main__"))


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples(name):
    result = doctest.testmod(importlib.import_module(name), optionflags=doctest.ELLIPSIS)
    assert result.failed == 0

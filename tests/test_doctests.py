"""The examples in the docstrings run, and the public API documents itself.

Every module of the installed package is imported by its ``featuregraph.``
name and its docstring examples run with :mod:`doctest` (one test per
module); every public function and class (the names of a module's
``__all__`` it defines) and the top-level API names of the contract each
carry a numpydoc ``Examples`` section.
"""

import doctest
import importlib
import inspect
import os
import pkgutil

import pytest

import featuregraph

__all__: list = []


def _modules():
    names = ["featuregraph"]
    for info in pkgutil.walk_packages(featuregraph.__path__, "featuregraph."):
        if info.name.split(".")[1] in ("tests", "docs", "benchmarks"):
            continue          # an editable install maps the whole repository
        names.append(info.name)
    return sorted(names)


@pytest.mark.parametrize("name", _modules())
def test_docstring_examples_run(name, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)          # examples that write files write them here
    module = importlib.import_module(name)
    finder = doctest.DocTestFinder(exclude_empty=True)
    runner = doctest.DocTestRunner(optionflags=doctest.ELLIPSIS |
                                   doctest.NORMALIZE_WHITESPACE)
    report = []      # doctest swaps sys.stdout while it runs: collect, then show
    for test in finder.find(module, name, globs=dict(vars(module))):
        runner.run(test, out=report.append)
    result = runner.summarize(verbose=False)
    assert result.failed == 0, "".join(report)


CONTRACT_API = ["load_world", "compute_cspace", "compile_graph", "FeatureGraph", "load_graph",
                "simulate", "Trace", "read_trace", "Observer", "evaluate"]


@pytest.mark.parametrize("name", CONTRACT_API)
def test_top_level_api_has_examples(name):
    obj = getattr(featuregraph, name)
    doc = obj.__doc__ or ""
    if isinstance(obj, type) and "Examples" not in doc:   # a class: its main method
        doc = (getattr(obj, "update", None) or obj.__init__).__doc__ or ""
    assert "Examples\n" in doc and ">>>" in doc, f"fg.{name} has no runnable example"


@pytest.mark.parametrize("name", _modules())
def test_every_public_function_and_class_has_an_example(name):
    module = importlib.import_module(name)
    bare = [n for n in getattr(module, "__all__", [])
            if (inspect.isfunction(getattr(module, n)) or inspect.isclass(getattr(module, n)))
            and getattr(module, n).__module__ == name
            and ">>>" not in (inspect.getdoc(getattr(module, n)) or "")]
    assert not bare, f"{name}: no runnable example in the docstring of {bare}"


def test_every_name_in_all_is_defined():
    for name in _modules():
        module = importlib.import_module(name)
        exported = getattr(module, "__all__", None)
        assert exported is not None, f"{name} has no __all__"
        missing = [n for n in exported if not hasattr(module, n)]
        assert not missing, f"{name}.__all__ names undefined {missing}"


def test_version_is_the_distributions():
    from importlib.metadata import version
    assert featuregraph.__version__ == version("featuregraph")
    assert os.path.isfile(os.path.join(os.path.dirname(featuregraph.__file__), "py.typed"))

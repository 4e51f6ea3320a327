"""No module of kille_voice can deserialise code: no pickle (or kin) imports, no eval/exec."""

from __future__ import annotations

import ast
from pathlib import Path

import kille_voice

FORBIDDEN_MODULES = {"pickle", "cPickle", "_pickle", "dill", "shelve", "marshal",
                     "cloudpickle", "joblib", "jsonpickle"}
FORBIDDEN_CALLS = {"eval", "exec", "__import__"}
PACKAGE = Path(kille_voice.__file__).resolve().parent


def offences(source: str, filename: str) -> list[str]:
    """Every forbidden import or call in ``source``, as "file:line: what"."""
    found = []
    for node in ast.walk(ast.parse(source, filename)):
        names: list[str] = []
        if isinstance(node, ast.Import):
            names = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names = [node.module]
        for name in names:
            if name.split(".")[0] in FORBIDDEN_MODULES:
                found.append(f"{filename}:{node.lineno}: imports {name}")
        if isinstance(node, ast.Call):
            func = node.func
            called = func.id if isinstance(func, ast.Name) else (
                func.attr if isinstance(func, ast.Attribute) and isinstance(func.value, ast.Name)
                and func.value.id == "builtins" else None)
            if called in FORBIDDEN_CALLS:
                found.append(f"{filename}:{node.lineno}: calls {called}()")
            # importlib.import_module("pickle") is an import too.
            if (isinstance(func, ast.Attribute) and func.attr == "import_module" and node.args
                    and isinstance(node.args[0], ast.Constant)
                    and str(node.args[0].value).split(".")[0] in FORBIDDEN_MODULES):
                found.append(f"{filename}:{node.lineno}: imports {node.args[0].value}")
        # numpy's np.load(..., allow_pickle=True) unpickles object arrays.
        if isinstance(node, ast.keyword) and node.arg == "allow_pickle":
            if not (isinstance(node.value, ast.Constant) and node.value.value is False):
                found.append(f"{filename}:{node.value.lineno}: allow_pickle")
    return found


def test_no_module_of_kille_voice_imports_pickle_or_calls_eval():
    modules = sorted(PACKAGE.rglob("*.py"))
    assert len(modules) > 10  # the whole package is scanned, not an empty folder
    problems = []
    for path in modules:
        problems += offences(path.read_text(encoding="utf-8"), str(path.relative_to(PACKAGE)))
    assert problems == []


def test_the_scanner_finds_what_it_must():
    bad = ("import pickle\nfrom dill import loads\nimport shelve as s\nimport marshal\n"
           "x = eval('1')\nexec('y = 1')\nimportlib.import_module('cPickle')\n"
           "np.load('f.npy', allow_pickle=True)\n__import__('os')\n")
    assert len(offences(bad, "bad.py")) == 9
    good = ("import json\nfrom kille_voice.pickled import thing\nmodel.eval_score()\n"
            "np.load('f.npy', allow_pickle=False)\nliteral_eval = 1\n")
    assert offences(good, "good.py") == []

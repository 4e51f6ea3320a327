"""The package's shape (issue 17.2): every module imports on its own, and no module reaches
another project module through an import inside a function.

Imports inside functions are how import cycles hid: ``a`` imported ``b`` at the top and
``b`` imported ``a`` inside a function, so both imported as long as nobody moved the inner
import up. The static check below finds every such import; the fresh-interpreter check
imports each module first thing in a new Python, which is where a cycle that is still
there (or a module that only worked because a sibling was imported before it) breaks.
A function-level import is allowed only when its line says ``# lazy`` (kept for heavy
third-party libraries, written ``# lazy: heavy (why)``).
"""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import kille_voice

PACKAGE_DIR = Path(kille_voice.__file__).resolve().parent
PROJECT = "kille_voice"

def module_names() -> list[str]:
    """Every module of the package, dotted, in alphabetical order."""
    names = []
    for path in sorted(PACKAGE_DIR.rglob("*.py")):
        rel = path.relative_to(PACKAGE_DIR.parent).with_suffix("")
        parts = list(rel.parts)
        if parts[-1] == "__init__":
            parts.pop()
        names.append(".".join(parts))
    return sorted(names)


def _imports_project(node: ast.AST) -> bool:
    if isinstance(node, ast.Import):
        return any(a.name == PROJECT or a.name.startswith(PROJECT + ".") for a in node.names)
    if isinstance(node, ast.ImportFrom):
        if node.level:                      # "from . import x", "from ..errors import y"
            return True
        module = node.module or ""
        return module == PROJECT or module.startswith(PROJECT + ".")
    return False


def function_level_project_imports(source: str) -> list[tuple[int, str]]:
    """(line, text) of each project import inside a function whose lines carry no
    ``# lazy`` mark."""
    lines = source.splitlines()
    found = []

    def visit(node: ast.AST, in_function: bool) -> None:
        for child in ast.iter_child_nodes(node):
            inside = in_function or isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef,
                                                       ast.Lambda))
            if in_function and _imports_project(child):
                text = lines[child.lineno - 1:child.end_lineno]
                if not any("# lazy" in line for line in text):
                    found.append((child.lineno, text[0].strip()))
            visit(child, inside)

    visit(ast.parse(source), False)
    return found


def offenders() -> dict[str, list[tuple[int, str]]]:
    """File (relative to the repository) -> its unmarked function-level project imports."""
    out = {}
    for path in sorted(PACKAGE_DIR.rglob("*.py")):
        hits = function_level_project_imports(path.read_text(encoding="utf-8"))
        if hits:
            out[path.relative_to(PACKAGE_DIR.parent).as_posix()] = hits
    return out


def test_the_static_check_finds_inner_imports_and_honours_the_lazy_mark():
    source = (
        "import kille_voice.errors\n"                 # top level: fine
        "def f():\n"
        "    from kille_voice.events import Event\n"  # found
        "    import numpy\n"                          # third-party: not this check's business
        "    from . import sibling\n"                 # relative: found
        "class C:\n"
        "    def m(self):\n"
        "        import kille_voice.tts  # lazy: heavy (test)\n"   # marked: allowed
        "        if True:\n"
        "            from kille_voice import (\n"
        "                config)\n"                   # nested in a block: found
    )
    assert [line for line, _ in function_level_project_imports(source)] == [3, 5, 10]


def test_no_function_level_imports_of_project_modules():
    # Every module is clean now (the allow-list kept during the issue 17 restructure is
    # gone). Move a new inner import to the top; only a heavy library may stay, marked
    # "# lazy: heavy (why)" as the *commands.py modules do to keep the CLI's start-up light.
    found = offenders()
    assert not found, "function-level project imports (move them to the top):\n" + \
        "\n".join(f"{f}:{line}: {text}" for f, hits in found.items() for line, text in hits)


def test_every_module_imports_first_in_a_fresh_interpreter():
    # One interpreter per module, in alphabetical order: a module that only imports after
    # some other module has been imported, or sits in a cycle, fails here on its own.
    names = module_names()
    assert "kille_voice.tts" in names and "kille_voice.errors" in names
    failed = []
    for name in names:
        # Importing __main__ runs the program, so it is run instead, with --help.
        command = (["-m", "kille_voice", "--help"] if name == "kille_voice.__main__"
                   else ["-c", f"import {name}"])
        done = subprocess.run([sys.executable, *command], capture_output=True, text=True,
                              timeout=120)
        if done.returncode != 0:
            last = (done.stderr.strip().splitlines() or ["(no message)"])[-1]
            failed.append(f"{name}: {last}")
    assert not failed, "modules that do not import in a fresh interpreter:\n" + "\n".join(failed)

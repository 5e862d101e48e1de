"""The arrows of the code run one way: the command line and the editor sit on top.

Nothing under ``src/quadwalk`` imports :mod:`quadwalk.cli` or :mod:`quadwalk.edit`
except the command line itself (which starts the editor) and the editor's own
modules; no module imports another module's private (underscore) names.
"""

from __future__ import annotations

import ast
from pathlib import Path as FilePath

SRC = FilePath(__file__).resolve().parents[1] / "src" / "quadwalk"


def imports(file: FilePath) -> list[tuple[str, list[str]]]:
    """(module, names) of every import in ``file``, function-level ones too."""
    out = []
    for node in ast.walk(ast.parse(file.read_text())):
        if isinstance(node, ast.ImportFrom) and node.module:
            out.append((node.module, [a.name for a in node.names]))
        elif isinstance(node, ast.Import):
            out += [(a.name, []) for a in node.names]
    return out


def test_nothing_imports_the_command_line_or_the_editor() -> None:
    bad = []
    for f in SRC.rglob("*.py"):
        rel = f.relative_to(SRC).as_posix()
        for module, _ in imports(f):
            if module == "quadwalk.cli" or module.startswith("quadwalk.cli."):
                if rel != "__main__.py":
                    bad.append(f"{rel} imports {module}")
            if module == "quadwalk.edit" or module.startswith("quadwalk.edit."):
                if rel not in ("cli.py",) and not rel.startswith("edit/"):
                    bad.append(f"{rel} imports {module}")
    assert bad == [], bad


def test_no_module_imports_another_modules_private_names() -> None:
    bad = []
    for f in SRC.rglob("*.py"):
        rel = f.relative_to(SRC).as_posix()
        here = "quadwalk." + rel.removesuffix(".py").replace("/", ".")
        for module, names in imports(f):
            if not module.startswith("quadwalk") or module == here:
                continue
            # A package's own modules may share its private helpers.
            same_package = module.rsplit(".", 1)[0] == here.rsplit(".", 1)[0]
            private = [n for n in names if n.startswith("_") and not n.startswith("__")]
            if private and not same_package:
                bad.append(f"{rel}: {module} {private}")
    assert bad == [], bad

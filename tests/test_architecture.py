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


#: String methods that take a message apart or rewrite it (``splitlines`` is not
#: among them: keeping a foreign error's first line rewrites nothing).
REWRITES = {
    "replace", "removeprefix", "removesuffix", "split", "rsplit", "partition", "rpartition",
    "startswith", "endswith", "find", "rfind", "index", "rindex", "count", "strip", "lstrip",
    "rstrip", "translate", "format",
}  # fmt: skip


def _message_of(node: ast.AST, name: str) -> bool:
    """Whether ``node`` is the text of the exception bound to ``name``:
    ``str(e)``, ``e.args``, or an f-string with ``{e}`` in it."""
    if isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.func.id == "str":
        return any(isinstance(a, ast.Name) and a.id == name for a in node.args)
    if isinstance(node, ast.Attribute) and node.attr == "args":
        return isinstance(node.value, ast.Name) and node.value.id == name
    if isinstance(node, ast.JoinedStr):
        return any(
            isinstance(v, ast.FormattedValue) and isinstance(v.value, ast.Name)
            and v.value.id == name for v in node.values
        )  # fmt: skip
    return False


def message_parsing(tree: ast.AST) -> list[int]:
    """Lines that run a regular expression on, or rewrite, a caught exception's text."""
    bad = []
    for handler in ast.walk(tree):
        if not isinstance(handler, ast.ExceptHandler) or handler.name is None:
            continue
        for node in (n for stmt in handler.body for n in ast.walk(stmt)):
            if not isinstance(node, ast.Call) or not isinstance(node.func, ast.Attribute):
                continue
            f = node.func
            on_re = isinstance(f.value, ast.Name) and f.value.id == "re"
            if on_re and any(_message_of(n, handler.name) for a in node.args for n in ast.walk(a)):
                bad.append(node.lineno)
            elif f.attr in REWRITES and _message_of(f.value, handler.name):
                bad.append(node.lineno)
    return bad


def test_no_message_is_parsed_or_rewritten() -> None:
    # Errors carry their field and objects as data (quadwalk.errors): the command
    # line and the API word them from that, never from the text.
    bad = [f"{f.relative_to(SRC)}:{line}" for f in SRC.rglob("*.py")
           for line in message_parsing(ast.parse(f.read_text()))]  # fmt: skip
    assert bad == [], bad
    for rel in ("edit/errors.py", "edit/requests.py", "edit/server.py", "errors.py"):
        modules = [m for m, _ in imports(SRC / rel)]
        assert "re" not in modules, f"{rel} imports re"


def test_the_check_finds_message_parsing() -> None:
    code = """
try:
    f()
except ValueError as e:
    a = re.findall(r"C(\\\\d+)", str(e))
    b = str(e).replace("--start", "points[0]")
    c = f"{e}".removeprefix("value ")
    d = f"{type(e).__name__}: {e}".splitlines()[0]
"""
    assert message_parsing(ast.parse(code)) == [5, 6, 7]


def test_python_dash_m_quadwalk_is_the_command_line() -> None:
    import subprocess
    import sys

    out = subprocess.run(
        [sys.executable, "-m", "quadwalk", "--version"], capture_output=True, text=True, timeout=60
    )
    assert out.returncode == 0, out.stderr
    assert out.stdout.startswith("quadwalk ")

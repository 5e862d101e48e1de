"""Every command the README shows runs as written, from the repository root.

The README's ```sh blocks are read line by line (``a && b`` is two commands,
``  # ...`` a comment) and each command is run in a scratch copy of the
repository's root files (``examples/``, ``tools/``, ``benchmarks/``), in the
README's order, so that later commands find what earlier ones wrote
(``quadwalk-demo/fig2.npz``). ``quadwalk`` runs as ``python -m quadwalk.cli``
and ``python`` as this interpreter. The ```python block runs there too.

What is not run as written, and why, is in :data:`SKIPPED` and
:data:`SUBSTITUTED`; a README command that is in neither and not run fails
:func:`test_every_readme_command_is_accounted_for`.
"""

from __future__ import annotations

import re
import select
import shlex
import shutil
import signal
import subprocess
import sys
import time
import urllib.request
from pathlib import Path as FilePath

import pytest

ROOT = FilePath(__file__).resolve().parents[1]

#: Commands not run, with the reason.
SKIPPED = {
    "pip install .": "installs the package into the environment (the test runs this checkout)",
    "pip install -e '.[test]'": "installs the package into the environment",
    "sh tests/system-deps.sh": "installs Debian packages (with sudo)",
    "python -m pytest": "the test suite itself",
    "python benchmarks/bench_walk.py": "a timed run of minutes (speed lives in benchmarks)",
    "python benchmarks/bench_route.py": "a timed run of minutes (speed lives in benchmarks)",
    "python benchmarks/bench_export.py": "a timed run of minutes (speed lives in benchmarks)",
    "python benchmarks/bench_render.py": "a timed run of minutes, the whole demo included",
    "python benchmarks/bench_edit.py": "a timed run of minutes (speed lives in benchmarks)",
    "python benchmarks/bench_edit_load.py": "starts a server and loads it for minutes",
    "python benchmarks/bench_percore.py": "a timed run of minutes (speed lives in benchmarks)",
    "python benchmarks/bench_rig.py": "a timed run (speed lives in benchmarks)",
    "python benchmarks/bench_batch.py": "a timed run of minutes, Ray started (see benchmarks)",
}

#: Slow commands run with a short stand-in: command -> (stand-in argv, why).
#: ``{python}`` is this interpreter. The short demo is the real ``quadwalk demo``
#: (the same command line, steps and files) on 0.1 lap of Fig. 2 and small videos.
SHORT_DEMO = (
    "import quadwalk.animate, quadwalk.demo\n"
    "walk = quadwalk.animate.walk\n"
    "quadwalk.animate.walk = lambda g, **kw: walk(g, **(kw | {'laps': 0.1}))\n"
    "quadwalk.demo.run_demo.__kwdefaults__['mp4_size'] = (320, 180)\n"
    "quadwalk.demo.GIF_SIZE = (160, 90)\n"
    "from quadwalk.cli import main\n"
    "raise SystemExit(main(['demo']))\n"
)
SHORT_GRAPH = "examples/short.json"
SUBSTITUTED = {
    "quadwalk demo": (
        ["{python}", "-c", SHORT_DEMO],
        "a whole lap renders for minutes: 0.1 lap, MP4 320x180, GIF 160x90",
    ),
    "quadwalk crowd examples/crowd-scene.json -o crowd.glb -o crowd.mp4": (
        ["quadwalk", "crowd", "examples/crowd-scene.json", "-o", "crowd.glb", "-o", "crowd.mp4",
         "--size", "320x180", "--fps", "10"],
        "three dogs over 90 s at 1280x720 render for minutes: 320x180 at 10 fps",
    ),
    "quadwalk render examples/fig2.json -o walk.mp4 --size 1280x720 --fps 30": (
        ["quadwalk", "render", SHORT_GRAPH, "-o", "walk.mp4", "--size", "1280x720", "--fps", "30"],
        "a whole lap at 1280x720 renders for minutes: a 3 m path instead",
    ),
}  # fmt: skip
#: The short path of the stand-ins (an open graph, about 3 m).
SHORT_JSON = (
    '{"circles": [{"center": [0, 0], "radius": 1.0}, {"center": [3, 0.5], "radius": 1.0}],'
    ' "tangents": ["external"], "closed": false}'
)


def readme_blocks(lang: str) -> list[str]:
    """The bodies of the README's fenced blocks of language ``lang``, in order."""
    text = (ROOT / "README.md").read_text()
    return re.findall(rf"^```{lang}\n(.*?)^```", text, re.S | re.M)


def readme_commands() -> list[str]:
    """Every command of the README's ``sh`` blocks, comments stripped, in order."""
    out = []
    for block in readme_blocks("sh"):
        for line in block.splitlines():
            line = re.split(r"\s+#\s", line, maxsplit=1)[0].strip()
            out += [c.strip() for c in line.split("&&") if c.strip()]
    return out


def argv_of(cmd: str) -> list[str]:
    """How a README command (or its stand-in) runs here."""
    args = SUBSTITUTED[cmd][0] if cmd in SUBSTITUTED else shlex.split(cmd)
    head = {"quadwalk": [sys.executable, "-m", "quadwalk.cli"], "python": [sys.executable]}
    args = [*head.get(args[0], [args[0]]), *args[1:]]
    return [sys.executable if a == "{python}" else a for a in args]


@pytest.fixture(scope="module")
def scratch(tmp_path_factory: pytest.TempPathFactory) -> FilePath:
    """A repository root to run in: its example, tool and benchmark folders."""
    root = tmp_path_factory.mktemp("readme")
    for name in ("examples", "tools", "benchmarks"):
        shutil.copytree(ROOT / name, root / name)
    (root / "docs" / "img").mkdir(parents=True)
    (root / SHORT_GRAPH).write_text(SHORT_JSON)
    return root


def test_every_readme_command_is_accounted_for() -> None:
    commands = readme_commands()
    assert len(commands) >= 25, commands
    for cmd in commands:
        runs = cmd.startswith(("quadwalk ", "python "))
        assert runs or cmd in SKIPPED, f"README command with no runner: {cmd}"
    assert set(SKIPPED) <= set(commands), set(SKIPPED) - set(commands)
    assert set(SUBSTITUTED) <= set(commands), set(SUBSTITUTED) - set(commands)
    assert not any(c.startswith("quadwalk edit") and c in SKIPPED for c in commands)


def test_the_readme_commands_run_from_the_repository_root(scratch: FilePath) -> None:
    ran = []
    for cmd in readme_commands():
        if cmd in SKIPPED or cmd.startswith("quadwalk edit"):
            continue
        r = subprocess.run(argv_of(cmd), cwd=scratch, capture_output=True, text=True, timeout=600)
        assert r.returncode == 0, (cmd, r.stdout[-800:], r.stderr[-800:])
        assert "Traceback" not in r.stderr, (cmd, r.stderr[-800:])
        ran.append(cmd)
    assert any(c.startswith("quadwalk route") and "--obstacles" in c for c in ran)
    for name in ("quadwalk-demo/fig2.npz", "walk.gif", "frame.png", "gait.svg", "route.json",
                 "fig2.csv", "run.npz", "walk.glb", "walk.bvh", "fig2.png", "cat_walk.glb",
                 "horse_walk.npz", "quadwalk_blender.zip", "dogs/manifest.json", "crowd.glb",
                 "crowd.mp4"):  # fmt: skip
        assert (scratch / name).stat().st_size > 0, name


def test_the_readme_python_runs(scratch: FilePath) -> None:
    (code,) = readme_blocks("python")
    r = subprocess.run([sys.executable, "-c", code], cwd=scratch, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr[-800:]


def _start_and_stop(cmd: str, cwd: FilePath) -> None:
    """Run an editor command on a free port (``--port 0``: 8000 may be taken), fetch
    the page it prints, then stop it with SIGTERM as a user's Ctrl-C would."""
    args = [*argv_of(cmd)]
    if "--port" in args:
        args[args.index("--port") + 1] = "0"
    else:
        args += ["--port", "0"]
    # A test listens on loopback only, never on every interface.
    args = ["127.0.0.1" if a == "0.0.0.0" else a for a in args]
    proc = subprocess.Popen(
        args, cwd=cwd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    try:
        assert proc.stdout is not None
        ready, _, _ = select.select([proc.stdout], [], [], 60.0)
        assert ready, cmd
        line = proc.stdout.readline()
        url = re.search(r"http://\S+", line)
        assert url, (cmd, line)
        with urllib.request.urlopen(url[0], timeout=30) as page:
            assert page.status == 200 and b"<html" in page.read().lower()
    finally:
        proc.send_signal(signal.SIGTERM)
        t0 = time.monotonic()
        proc.wait(timeout=30)
    assert time.monotonic() - t0 < 10
    assert proc.returncode in (0, 143, -signal.SIGTERM), (cmd, proc.returncode)


def test_the_readme_editor_commands_start_and_stop(scratch: FilePath) -> None:
    commands = [c for c in readme_commands() if c.startswith("quadwalk edit")]
    assert len(commands) >= 3
    for cmd in commands:
        _start_and_stop(cmd, scratch)

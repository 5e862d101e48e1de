"""The `quadwalk path` command line and the JSON format: round trips and every error."""

from __future__ import annotations

import csv
import itertools
import json
import math
import os
import re
import subprocess
import sys
from pathlib import Path as FilePath

import numpy as np
import pytest

from conftest import EXAMPLE_NAMES, EXAMPLES
from quadwalk import InputError
from quadwalk.cli import main
from quadwalk.path import build_path, load_path_graph, path_graph_from_dict, save_path_graph

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def run(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def write_doc(tmp_path: FilePath, doc: object, name: str = "graph.json") -> FilePath:
    f = tmp_path / name
    f.write_text(doc if isinstance(doc, str) else json.dumps(doc), encoding="utf-8")
    return f


def two_circles(**extra: object) -> dict:
    return {
        "circles": [{"center": [0.0, 0.0], "radius": 1.0}, {"center": [6.0, 0.0], "radius": 1.5}],
        "tangents": ["internal"],
        **extra,
    }


# --- round trips on the examples ------------------------------------------


@pytest.mark.parametrize("name", EXAMPLE_NAMES)
def test_summary_lists_every_label_and_the_total(
    name: str, capsys: pytest.CaptureFixture[str]
) -> None:
    f = EXAMPLES / f"{name}.json"
    path = build_path(load_path_graph(f))
    code, out, err = run(capsys, "path", f)
    assert code == 0 and err == ""
    lines = out.splitlines()
    for label, length in zip(path.labels, path.length, strict=True):
        row = [ln for ln in lines if ln.split()[:1] == [label]]
        assert len(row) == 1, label
        assert f"{length:.3f}" in row[0]
    assert f"total length {path.total_length:.3f} m" in out


@pytest.mark.parametrize("name", EXAMPLE_NAMES)
def test_json_output(name: str, capsys: pytest.CaptureFixture[str]) -> None:
    f = EXAMPLES / f"{name}.json"
    graph = load_path_graph(f)
    path = build_path(graph)
    code, out, _ = run(capsys, "path", f, "--json")
    assert code == 0
    doc = json.loads(out)
    assert set(doc) == {"length", "closed", "segments", "warnings"}
    assert doc["warnings"] == []  # the examples' senses are right
    assert doc["closed"] is graph.closed
    segs = doc["segments"]
    assert [s["label"] for s in segs] == list(path.labels)
    common = {"label", "kind", "start", "end", "length", "start_heading", "end_heading"}
    for s, j in zip(segs, range(len(path)), strict=True):
        if s["kind"] == "arc":
            assert set(s) == common | {"center", "radius", "sense", "sweep"}
            i = path.circle[j]
            c = graph.circles[i]
            assert s["center"] == list(c.center) and s["radius"] == c.radius
            assert s["sense"] == ("ccw" if c.sense > 0 else "cw")
            assert s["sweep"] == pytest.approx(c.sense * s["length"] / c.radius, rel=1e-12)
            assert s["end_heading"] - s["start_heading"] == pytest.approx(s["sweep"], abs=1e-12)
            for p in (s["start"], s["end"]):
                assert math.dist(p, s["center"]) == pytest.approx(s["radius"], abs=1e-9)
        else:
            assert s["kind"] == "line" and set(s) == common
            assert s["start_heading"] == s["end_heading"]
            d = np.subtract(s["end"], s["start"])
            assert np.linalg.norm(d) == pytest.approx(s["length"], abs=1e-9)
        assert s["length"] >= 0
    assert sum(s["length"] for s in segs) == pytest.approx(doc["length"], rel=1e-12)
    assert doc["length"] == pytest.approx(path.total_length, rel=1e-15)
    for a, b in itertools.pairwise(segs):
        np.testing.assert_allclose(a["end"], b["start"], atol=1e-9)
        assert a["end_heading"] == pytest.approx(b["start_heading"], abs=1e-9)
    if graph.closed:
        np.testing.assert_allclose(segs[-1]["end"], segs[0]["start"], atol=1e-9)


@pytest.mark.parametrize("name", EXAMPLE_NAMES)
def test_plot_writes_a_png(
    name: str, tmp_path: FilePath, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "graph.png"
    code, stdout, _ = run(capsys, "path", EXAMPLES / f"{name}.json", "--plot", out)
    assert code == 0
    data = out.read_bytes()
    assert data[:8] == PNG_MAGIC
    assert len(data) > 20_000  # a drawn figure, not an empty canvas
    # PNG IHDR: width and height of a 9 x 7 in figure at 110 dpi, cropped.
    width, height = int.from_bytes(data[16:20], "big"), int.from_bytes(data[20:24], "big")
    assert 400 < width < 1100 and 300 < height < 900
    assert f"wrote {out}" in stdout
    assert [p.name for p in tmp_path.iterdir()] == ["graph.png"]  # no temporary left


@pytest.mark.parametrize("name", EXAMPLE_NAMES)
def test_samples_csv(name: str, tmp_path: FilePath, capsys: pytest.CaptureFixture[str]) -> None:
    f = EXAMPLES / f"{name}.json"
    path = build_path(load_path_graph(f))
    out = tmp_path / "samples.csv"
    step = 0.05
    code, _, err = run(capsys, "path", f, "--samples", out, "--step", step)
    assert code == 0
    with out.open(newline="") as fh:
        rows = list(csv.reader(fh))
    assert rows[0] == ["s", "x", "y", "heading", "curvature", "label"]
    body = rows[1:]
    assert f"wrote {len(body)} samples" in err
    s = np.array([float(r[0]) for r in body])
    xy = np.array([[float(r[1]), float(r[2])] for r in body])
    heading = np.array([float(r[3]) for r in body])
    kappa = np.array([float(r[4]) for r in body])
    labels = [r[5] for r in body]
    L = path.total_length
    assert s[0] == 0.0
    gaps = np.diff(s)
    if path.closed:
        np.testing.assert_allclose(gaps, step, atol=2e-6)
        assert L - step <= s[-1] < L
    else:
        np.testing.assert_allclose(gaps[:-1], step, atol=2e-6)
        assert 0 < gaps[-1] <= step + 1e-6
        assert s[-1] == pytest.approx(L, abs=1e-6)
    at = path.evaluate(s)
    np.testing.assert_allclose(xy, at.position, atol=1e-6)
    np.testing.assert_allclose(heading, at.heading, atol=1e-8)
    np.testing.assert_allclose(kappa, at.curvature, atol=1e-8)
    assert labels == [path.labels[j] for j in at.segment]
    assert set(labels) == {lab for lab, n in zip(path.labels, path.length, strict=True) if n > step}
    assert np.linalg.norm(np.diff(xy, axis=0), axis=1).max() <= step + 1e-6


def test_plot_samples_and_json_together(tmp_path: FilePath, capsys) -> None:
    png, samples = tmp_path / "a.png", tmp_path / "a.csv"
    code, out, _ = run(
        capsys, "path", EXAMPLES / "open.json", "--json", "--plot", png, "--samples", samples
    )
    assert code == 0
    assert json.loads(out)["closed"] is False  # stdout stays pure JSON
    assert png.read_bytes()[:8] == PNG_MAGIC and samples.stat().st_size > 0


def test_save_and_load_round_trip(tmp_path: FilePath) -> None:
    for name in EXAMPLE_NAMES:
        g = load_path_graph(EXAMPLES / f"{name}.json")
        f = tmp_path / f"{name}.json"
        save_path_graph(g, f)
        again = load_path_graph(f)
        assert again == g


def test_subprocess_success_and_module_entry_point() -> None:
    r = subprocess.run(
        [sys.executable, "-m", "quadwalk.cli", "path", str(EXAMPLES / "figure8.json"), "--json"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert r.returncode == 0 and r.stderr == ""
    assert [s["label"] for s in json.loads(r.stdout)["segments"]] == ["A1", "L2", "A3", "L4"]


# --- every error class ----------------------------------------------------


def test_subprocess_error_is_one_line_exit_2(tmp_path: FilePath) -> None:
    doc = two_circles()
    doc["circles"].append({"center": [10.0, 0.0], "radius": -1})
    doc["tangents"] = ["internal", "external"]
    f = write_doc(tmp_path, doc)
    r = subprocess.run(
        [sys.executable, "-m", "quadwalk.cli", "path", str(f)],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert r.returncode == 2
    assert r.stdout == ""
    assert r.stderr == f"quadwalk: error: {f}: C3: radius must be > 0, got -1\n"
    assert "Traceback" not in r.stderr


def test_subprocess_malformed_json_one_line(tmp_path: FilePath) -> None:
    f = write_doc(tmp_path, '{"circles": [\n  {"center": [0, 0], "radius": 1},\n  oops\n]}')
    r = subprocess.run(
        [sys.executable, "-m", "quadwalk.cli", "path", str(f), "--json"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert r.returncode == 2 and r.stdout == ""
    assert r.stderr.count("\n") == 1 and "Traceback" not in r.stderr
    assert "line 3, column 3" in r.stderr


def overlapping() -> dict:
    circles = [{"center": [6.0 * i, 0.0], "radius": 1.0} for i in range(4)]
    circles[3]["center"] = [13.5, 0.0]  # C3 at 12, C4 at 13.5: overlap
    return {"circles": circles, "tangents": ["external", "external", "internal"]}


def nested() -> dict:
    # Closed square of four unit circles; C5 (r = 3) swallows C1, its neighbour
    # through the closing tangent C5 -> C1.
    centers = [[0.0, 0.0], [8.0, 0.0], [8.0, 8.0], [0.0, 8.0], [0.5, 0.0]]
    circles = [{"center": c, "radius": 1.0} for c in centers]
    circles[4]["radius"] = 3.0
    return {"circles": circles, "tangents": ["external"] * 5, "closed": True}


ERROR_CASES = {
    "malformed": ('{"circles": [1, 2', r"malformed JSON at line 1, column 18"),
    "malformed_multiline": ('{\n  "circles": [],\n  "closed": tru\n}', r"line 3, column 13"),
    "not_object": ("[1, 2]", r"must be a JSON object"),
    "missing_circles": ({"tangents": []}, r"missing field 'circles'"),
    "circles_type": ({"circles": {"a": 1}}, r"'circles' must be a list"),
    "missing_radius": (
        {
            "circles": [{"center": [0, 0]}, {"center": [5, 0], "radius": 1}],
            "tangents": ["external"],
        },
        r"C1: missing field 'radius'",
    ),
    "missing_center": (
        {"circles": [{"radius": 1}, {"center": [5, 0], "radius": 1}], "tangents": ["external"]},
        r"C1: missing field 'center'",
    ),
    "radius_string": (
        {"circles": [{"center": [0, 0], "radius": 1}, {"center": [5, 0], "radius": "2"}]},
        r'C2: radius must be a number, got "2"',
    ),
    "radius_bool": (
        {"circles": [{"center": [0, 0], "radius": True}, {"center": [5, 0], "radius": 1}]},
        r"C1: radius must be a number, got true",
    ),
    "center_shape": (
        {"circles": [{"center": [0, 0, 0], "radius": 1}, {"center": [5, 0], "radius": 1}]},
        r"C1: center must be \[x, y\]",
    ),
    "center_type": (
        {"circles": [{"center": [0, 0], "radius": 1}, {"center": [5, "0"], "radius": 1}]},
        r"C2: center y must be a number",
    ),
    "closed_type": (two_circles(closed="yes"), r"'closed' must be true or false"),
    "tangents_type": (two_circles(tangents="internal"), r"'tangents' must be a list"),
    "tangent_kind": (two_circles(tangents=["inner"]), r"tangents\[0\]: must be 'external' or"),
    "sense_type": (two_circles(first_sense=1), r"first_sense must be 'cw' or 'ccw', got 1"),
    "sense_list": (two_circles(first_sense=["cw"]), r"first_sense must be 'cw' or 'ccw'"),
    "unknown_field": (two_circles(colour="red"), r"unknown field 'colour'"),
    "angle_type": (two_circles(start_angle="north"), r"start_angle must be a number"),
    "radius_negative": (
        {
            "circles": [
                {"center": [6.0 * i, 0.0], "radius": -1 if i == 2 else 1} for i in range(3)
            ],
            "tangents": ["external"] * 2,
        },
        r"C3: radius must be > 0, got -1$",
    ),
    "radius_zero": (
        {"circles": [{"center": [0, 0], "radius": 0}, {"center": [5, 0], "radius": 1}]},
        r"C1: radius must be > 0, got 0$",
    ),
    "radius_nan": (
        '{"circles": [{"center": [0, 0], "radius": 1}, {"center": [5, 0], "radius": NaN}],'
        ' "tangents": ["external"]}',
        r"C2: radius must be a finite number, got nan",
    ),
    "center_infinity": (
        '{"circles": [{"center": [Infinity, 0], "radius": 1}, {"center": [5, 0], "radius": 1}],'
        ' "tangents": ["external"]}',
        r"C1: center x must be a finite number, got inf",
    ),
    "center_minus_infinity": (
        '{"circles": [{"center": [0, 0], "radius": 1}, {"center": [5, -Infinity], "radius": 1}],'
        ' "tangents": ["external"]}',
        r"C2: center y must be a finite number, got -inf",
    ),
    "radius_overflow": (
        '{"circles": [{"center": [0, 0], "radius": 1}, {"center": [5, 0], "radius": 1e999}],'
        ' "tangents": ["external"]}',
        r"C2: radius must be a finite number",
    ),
    "radius_huge_int": (
        '{"circles": [{"center": [0, 0], "radius": 1}, {"center": [5, 0], "radius": 1'
        + "0" * 400
        + "}], "
        '"tangents": ["external"]}',
        r"C2: radius must be a finite number",
    ),
    "angle_nan": (two_circles(start_angle=math.nan), r"start_angle must be a finite number"),
    "deep_nesting": ("[" * 100_000, r"malformed JSON"),
    "one_circle": (
        {"circles": [{"center": [0, 0], "radius": 1}], "tangents": []},
        r"a path graph needs at least two circles, got 1",
    ),
    "no_circles": ({"circles": []}, r"at least two circles, got 0"),
    "tangent_count_open": (
        two_circles(tangents=["internal", "internal"]),
        r"tangents: a.* graph of 2 circles needs 1 entries, got 2",
    ),
    "tangent_count_closed": (
        two_circles(tangents=["internal"], closed=True),
        r"graph of 2 circles needs 2 entries, got 1",
    ),
    "missing_tangents": (
        {"circles": [{"center": [0, 0], "radius": 1}, {"center": [5, 0], "radius": 1}]},
        r"missing field 'tangents'",
    ),
    "overlap_internal": (overlapping(), r"C3 and C4 overlap: no internal tangent between them"),
    "inside_external": (nested(), r"^C1 lies inside C5: no external tangent between them$"),
    "coincide": (
        {"circles": [{"center": [1, 1], "radius": 1}] * 2, "tangents": ["external"]},
        r"C1 and C2 coincide",
    ),
    "odd_internal_closed": (
        {
            "circles": [{"center": [6.0 * i, 3.0 * (i % 2)], "radius": 1} for i in range(3)],
            "tangents": ["internal", "external", "external"],
            "closed": True,
        },
        r"even number of internal tangents, got 1: an odd number",
    ),
    "contradictory_senses": (
        {
            "circles": [
                {"center": [0, 0], "radius": 1, "sense": "cw"},
                {"center": [6, 0], "radius": 1, "sense": "cw"},
            ],
            "tangents": ["internal"],
        },
        r"C2: sense 'cw' contradicts the tangents, which make it 'ccw'",
    ),
    "contradictory_first_sense": (
        {
            "circles": [
                {"center": [0, 0], "radius": 1, "sense": "ccw"},
                {"center": [6, 0], "radius": 1},
            ],
            "tangents": ["external"],
            "first_sense": "cw",
        },
        r"C1: sense 'ccw' contradicts first_sense 'cw'",
    ),
    "contradictory_senses_without_tangents": (
        {
            "circles": [
                {"center": [0, 0], "radius": 1, "sense": "ccw"},
                {"center": [6, 0], "radius": 1, "sense": "cw"},
            ],
            "first_sense": "cw",
        },
        r"C1: sense 'ccw' contradicts first_sense",
    ),
    "angle_on_closed": (
        two_circles(tangents=["internal", "internal"], closed=True, end_angle=10.0),
        r"end_angle applies to open graphs only",
    ),
}


@pytest.mark.parametrize("case", sorted(ERROR_CASES))
def test_every_error_class_through_the_cli(
    case: str, tmp_path: FilePath, capsys: pytest.CaptureFixture[str]
) -> None:
    doc, pattern = ERROR_CASES[case]
    f = write_doc(tmp_path, doc)
    code, out, err = run(capsys, "path", f, "--json")
    assert code == 2
    assert out == ""
    assert err.endswith("\n") and err.count("\n") == 1, err
    assert "Traceback" not in err
    assert err.startswith("quadwalk: error: "), err
    msg = err.removeprefix("quadwalk: error: ").removeprefix(f"{f}: ").rstrip("\n")
    assert re.search(pattern, msg), err


def test_graph_given_by_senses_alone_is_valid(capsys: pytest.CaptureFixture[str], tmp_path) -> None:
    doc = {
        "circles": [
            {"center": [0, 0], "radius": 1, "sense": "ccw"},
            {"center": [6, 0], "radius": 1, "sense": "cw"},
            {"center": [12, 0], "radius": 1, "sense": "cw"},
        ]
    }
    code, out, _ = run(capsys, "path", write_doc(tmp_path, doc), "--json")
    assert code == 0
    segs = json.loads(out)["segments"]
    assert [s["label"] for s in segs] == ["L2", "A3", "L4"]
    assert segs[1]["sense"] == "cw"


def test_missing_file(capsys: pytest.CaptureFixture[str], tmp_path: FilePath) -> None:
    code, out, err = run(capsys, "path", tmp_path / "nope.json")
    assert code == 2 and out == ""
    assert err == f"quadwalk: error: {tmp_path / 'nope.json'}: no such file\n"


def test_non_utf8_file(capsys: pytest.CaptureFixture[str], tmp_path: FilePath) -> None:
    f = tmp_path / "bin.json"
    f.write_bytes(b"\xff\xfe\x00garbage")
    code, _, err = run(capsys, "path", f)
    assert code == 2 and err.count("\n") == 1 and "cannot read" in err


def test_library_raises_input_error() -> None:
    with pytest.raises(InputError, match=r"^C3: radius must be > 0, got -1$"):
        path_graph_from_dict(ERROR_CASES["radius_negative"][0])


# --- outputs that cannot be written ----------------------------------------


@pytest.mark.parametrize("option, name", [("--plot", "out.png"), ("--samples", "out.csv")])
@pytest.mark.parametrize("where", ["missing_dir", "file_as_dir", "read_only"])
def test_unwritable_output_exits_2_and_leaves_nothing(
    option: str, name: str, where: str, tmp_path: FilePath, capsys: pytest.CaptureFixture[str]
) -> None:
    if where == "missing_dir":
        target_dir = tmp_path / "no" / "such" / "dir"
        watch = tmp_path
    elif where == "file_as_dir":
        (tmp_path / "plain").write_text("x")
        target_dir = tmp_path / "plain"
        watch = tmp_path
    else:
        target_dir = tmp_path / "ro"
        target_dir.mkdir()
        os.chmod(target_dir, 0o500)
        watch = target_dir
        if os.access(target_dir, os.W_OK):  # root ignores permissions: use /proc instead
            target_dir = FilePath("/proc/self")
    try:
        before = sorted(watch.rglob("*"))
        out = target_dir / name
        code, _, err = run(capsys, "path", EXAMPLES / "open.json", option, out)
        after = sorted(watch.rglob("*"))
    finally:
        if where == "read_only":
            os.chmod(tmp_path / "ro", 0o700)
    assert code == 2
    assert err.count("\n") == 1 and err.startswith("quadwalk: error: ") and "Traceback" not in err
    assert str(out) in err
    assert not out.exists()
    assert after == before  # no temporary file left either


def test_unknown_plot_format_is_an_input_error(tmp_path, capsys) -> None:
    code, _, err = run(capsys, "path", EXAMPLES / "fig2.json", "--plot", tmp_path / "x.bmp")
    assert code == 2 and "unknown figure format '.bmp'" in err
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("step", ["0", "-0.1", "nan", "inf"])
def test_bad_step(step: str, tmp_path: FilePath, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "s.csv"
    code, _, err = run(capsys, "path", EXAMPLES / "fig2.json", "--samples", out, "--step", step)
    assert code == 2 and "--step must be a positive number" in err
    assert not out.exists()


def test_failed_samples_keep_existing_file(tmp_path: FilePath, capsys) -> None:
    out = tmp_path / "s.csv"
    out.write_text("old\n")
    code, _, _ = run(capsys, "path", EXAMPLES / "fig2.json", "--samples", out, "--step", "-1")
    assert code == 2
    assert out.read_text() == "old\n"


def test_subprocess_geometric_error_writes_no_plot(tmp_path: FilePath) -> None:
    # One more subprocess check on a geometric error, through the console module.
    f = write_doc(tmp_path, overlapping())
    r = subprocess.run(
        [sys.executable, "-m", "quadwalk.cli", "path", str(f), "--plot", str(tmp_path / "p.png")],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert r.returncode == 2 and r.stdout == ""
    assert r.stderr.splitlines() == [
        f"quadwalk: error: {f}: C3 and C4 overlap: no internal tangent between them "
        "(centres 1.5 m apart, radii sum to 2 m)"
    ]
    assert not (tmp_path / "p.png").exists()


def test_samples_step_too_small_is_refused_before_writing(
    tmp_path: FilePath, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "s.csv"
    code, _, err = run(
        capsys, "path", str(EXAMPLES / "fig2.json"), "--samples", str(out), "--step", "1e-9"
    )
    assert code == 2
    assert err.count("\n") == 1 and "would write 6.26e+10 samples" in err
    assert not out.exists()

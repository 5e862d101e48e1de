"""Errors carry what they name as data: the field at fault and the objects named.

The command line prints an error's line in the library's words; the API words
the same error from its own table and returns the field and the objects, read
from the error's data (nothing parses the text: see test_architecture).
"""

from __future__ import annotations

import json
import math
import pickle

import numpy as np
import pytest
from fastapi.testclient import TestClient

from edit_tools import fig2, local_client
from quadwalk.edit.errors import error_body
from quadwalk.edit.limits import ServerLimits
from quadwalk.errors import (
    InputError,
    Name,
    Ref,
    WorkLimitError,
    circle_ref,
    field_name,
    obstacle_ref,
    tangent_ref,
    word,
)
from quadwalk.path import build_path, path_graph_from_dict
from quadwalk.route import obstacles_from_json
from quadwalk.walkspec import ReachError

HUGE = int("1" + "0" * 400)
ROUTE = {"points": [[0, 0], [5, 0.9], [12, 1]], "min_radius": 0.8}


@pytest.fixture(scope="module")
def client() -> TestClient:
    return local_client()


def body_of(r, status: int = 400) -> dict:
    assert r.status_code == status, (r.status_code, r.text[:300])
    return r.json()


# ------------------------------------------------------------------ the error itself


def test_a_name_is_worded_by_each_edge_from_its_table() -> None:
    via = Name(("via", 2), "--via #2")
    assert str(via) == word(via) == word(via, {"start": "points[0]"}) == "--via #2"
    assert word(via, {"via": "points[{}]"}) == "points[2]"
    assert word(via, {"via": lambda i: f"waypoint {i}"}) == "waypoint 2"
    assert Name("speed").key == ("speed",) and Name("speed").text == "speed"
    assert field_name(("circles", 2, "radius")) == "circles[2].radius"
    assert field_name(("obstacles", 0)) == "obstacles[0]"


def test_an_error_is_its_parts_its_field_and_its_objects() -> None:
    via = Name(("via", 2), "--via #2")
    named = (Ref("point", 2), obstacle_ref(0))
    e = InputError(via, " (3.2, 0.1) is inside obstacle 1", objects=named)
    assert str(e) == e.args[0] == "--via #2 (3.2, 0.1) is inside obstacle 1"
    api = {"via": "points[{}]"}
    assert e.text(api) == "points[2] (3.2, 0.1) is inside obstacle 1"
    assert e.field == via  # the first name, unless given
    assert e.field_path() == "via[2]" and e.field_path(api) == "points[2]"
    assert InputError("plain").field is None and InputError("plain").field_path() is None
    assert InputError("x", field=("circles", 1, "center")).field_path() == "circles[1].center"
    with pytest.raises(ValueError, match="Ref kind"):
        Ref("wheel", 0)


def test_prefixed_and_reworded_keep_the_class_and_the_data() -> None:
    e = WorkLimitError(Name("min_radius", "--min-radius"), " is too big", objects=[circle_ref(1)])
    p = e.prefixed("f.json: ")
    assert type(p) is WorkLimitError and str(p) == "f.json: --min-radius is too big"
    assert (p.field, p.objects) == (e.field, e.objects) == (Name("min_radius", "--min-radius"),
                                                            (circle_ref(1),))  # fmt: skip
    r = p.reworded({"min_radius": "min_radius"})
    assert str(r) == r.args[0] == "f.json: min_radius is too big"
    assert str(p) == "f.json: --min-radius is too big"  # the original is unchanged
    assert r.field_path() == "min_radius"


def test_an_error_pickles_with_its_data() -> None:
    # Errors cross process boundaries (worker pools): the data must survive.
    e = ReachError("speed 3 m/s on L2 is too fast", field="speed",
                   objects=(Ref("segment", 1, "L2"), tangent_ref(0)))  # fmt: skip
    for err in (e, e.reworded({"speed": "'speed'"})):
        back = pickle.loads(pickle.dumps(err))
        assert type(back) is ReachError and str(back) == str(err)
        assert (back.field, back.objects, back.words) == (err.field, err.objects, err.words)


def test_the_error_body_lists_what_the_data_names() -> None:
    e = InputError("x", field=("circles", 2, "radius"),
                   objects=(circle_ref(2), tangent_ref(4), Ref("segment", 4, "A5"),
                            obstacle_ref(0), Ref("point", 3), circle_ref(2)))  # fmt: skip
    assert error_body(e) == {"error": "x", "field": "circles[2].radius", "circles": [3],
                             "tangents": [4], "segments": ["A5"], "obstacles": [1]}  # fmt: skip
    # Text alone names nothing, whatever it says.
    plain = error_body("C3: radius must be > 0, got -1 on A5 near obstacle 2")
    assert plain["field"] is None and plain["circles"] == plain["segments"] == []


# ------------------------------------------------------------------ library raise sites


def test_a_negative_radius_names_its_field_and_circle() -> None:
    doc = fig2()
    doc["circles"][2]["radius"] = -1
    with pytest.raises(InputError) as e:
        path_graph_from_dict(doc)
    assert str(e.value) == "C3: radius must be > 0, got -1"
    assert e.value.field.key == ("circles", 2, "radius") and e.value.objects == (circle_ref(2),)


def test_a_file_error_keeps_its_data_and_the_cli_prints_its_line(tmp_path, capsys) -> None:
    from quadwalk.cli import main
    from quadwalk.path import load_path_graph

    doc = fig2()
    doc["circles"][2]["radius"] = -1
    f = tmp_path / "bad.json"
    f.write_text(json.dumps(doc))
    with pytest.raises(InputError) as e:
        load_path_graph(f)
    assert str(e.value) == f"{f}: C3: radius must be > 0, got -1"
    assert e.value.field.key == ("circles", 2, "radius") and e.value.objects == (circle_ref(2),)
    assert main(["path", str(f)]) == 2
    assert capsys.readouterr().err == f"quadwalk: error: {f}: C3: radius must be > 0, got -1\n"


def test_an_impossible_tangent_names_both_circles_and_the_tangent() -> None:
    doc = fig2()
    doc["circles"][1]["center"] = [2.5, 6.0]
    with pytest.raises(InputError) as e:
        build_path(path_graph_from_dict(doc))
    assert str(e.value).startswith("C2 and C3 overlap: no internal tangent between them")
    assert e.value.field is None
    assert set(e.value.objects) == {circle_ref(1), circle_ref(2), tangent_ref(1)}


def test_a_path_segment_is_named_with_its_circle_or_its_tangent() -> None:
    path = build_path(path_graph_from_dict(fig2()))
    assert path.refs(0) == (Ref("segment", 0, "A1"), circle_ref(0))
    j = path.labels.index("L14")
    assert path.refs(j) == (Ref("segment", j, "L14"), tangent_ref(6))


def test_a_waypoint_inside_an_obstacle_is_named_with_the_obstacle() -> None:
    from quadwalk.route.plan import plan_route

    obstacles = obstacles_from_json([{"center": [3, 0], "radius": 1}])
    with pytest.raises(InputError) as e:
        plan_route([0, 0, 0], [8, 0, 0], 0.5, via=[[1.5, 2.0], [3.2, 0.1]], obstacles=obstacles)
    assert str(e.value).startswith("--via #2 (3.2, 0.1) is inside obstacle 1")
    assert e.value.field.key == ("via", 2)
    assert e.value.objects == (Ref("point", 2), obstacle_ref(0))


def test_an_obstacle_number_of_400_digits_is_refused_unconverted() -> None:
    with pytest.raises(InputError) as e:
        obstacles_from_json([{"center": [1, 1], "radius": 1}, {"polygon": [[0, 0], [1, HUGE],
                                                                           [1, 0]]}])  # fmt: skip
    assert str(e.value) == "obstacle 2: vertex 2 must be a number in [-1e+06, 1e+06] m, got 1e+400"
    assert e.value.field.key == ("obstacles", 1) and e.value.objects == (obstacle_ref(1),)


def test_a_walk_over_budget_names_the_argument_to_blame() -> None:
    from quadwalk.budget import Budget, BudgetError
    from quadwalk.walkspec import walk_spec

    path = build_path(path_graph_from_dict(fig2()))
    with pytest.raises(BudgetError) as e:
        walk_spec(path, laps=1e4, budget=Budget(1e5), names={"laps": "--laps"})
    assert str(e.value).startswith("--laps 10000: the walk would be")
    assert e.value.field.key == ("laps",)


# ------------------------------------------------------------------ the API's fields


def test_api_a_negative_radius(client: TestClient) -> None:
    doc = fig2()
    doc["circles"][2]["radius"] = -1
    b = body_of(client.post("/api/path", json=doc))
    assert b["error"] == "C3: radius must be > 0, got -1"
    assert (b["field"], b["circles"], b["tangents"]) == ("circles[2].radius", [3], [])


def test_api_an_impossible_tangent_names_both_circles(client: TestClient) -> None:
    doc = fig2()
    doc["circles"][1]["center"] = [2.5, 6.0]
    b = body_of(client.post("/api/walk", json={"graph": doc}))
    assert "C2 and C3 overlap" in b["error"]
    assert (b["field"], b["circles"], b["tangents"], b["segments"]) == (None, [2, 3], [1], [])


def test_api_a_segment_too_tight_for_the_speed(client: TestClient) -> None:
    tight = fig2()
    tight["circles"][0]["radius"] = 0.2
    b = body_of(client.post("/api/walk", json={"graph": tight}))
    assert "minimum turning radius" in b["error"] and "on A1" in b["error"]
    assert (b["segments"], b["circles"], b["tangents"]) == (["A1"], [1], [])
    # Too fast on a line: the speed is the field, the line and its tangent the objects.
    b = body_of(client.post("/api/check", json={"graph": fig2(), "gait": "walk", "speed": 3}))
    assert b["error"].startswith("speed 3 m/s on L2 is too fast for a walk")
    assert (b["field"], b["segments"], b["tangents"], b["circles"]) == ("speed", ["L2"], [0], [])


def test_api_a_gait_too_slow_suggests_the_apis_field(client: TestClient) -> None:
    b = body_of(client.post("/api/check", json={"graph": fig2(), "gait": "gallop"}))
    assert "too slow for a gallop" in b["error"] and b["error"].endswith('use "gait": "auto"')
    assert "--" not in b["error"] and b["field"] == "speed"


def test_api_an_obstacle_coordinate_of_400_digits_is_a_400(client: TestClient) -> None:
    raw = f'{{"points": [[0, 0], [8, 0]], "obstacles": [{{"center": [4, {HUGE}], "radius": 1}}]}}'
    b = body_of(client.post("/api/route", content=raw,
                            headers={"content-type": "application/json"}))  # fmt: skip
    assert b["error"] == "obstacle 1: center must be a number in [-1e+06, 1e+06] m, got 1e+400"
    assert (b["field"], b["obstacles"]) == ("obstacles[0]", [1])


def test_api_a_waypoint_inside_an_obstacle(client: TestClient) -> None:
    body = ROUTE | {"obstacles": [{"polygon": [[4, 0], [6, 0], [6, 2], [4, 2]]}]}
    b = body_of(client.post("/api/route", json=body))
    assert b["error"].startswith("points[1] (5, 0.9) is inside obstacle 1")
    assert (b["field"], b["obstacles"], b["circles"]) == ("points[1]", [1], [])


def test_api_the_planners_other_names_in_the_apis_words(client: TestClient) -> None:
    # A ring of obstacles round the goal: no way in, from the start or a waypoint.
    ring = [{"center": [4 * math.cos(t), 4 * math.sin(t)], "radius": 1.5}
            for t in np.linspace(0, 2 * math.pi, 12, endpoint=False)]  # fmt: skip
    no_way = "no route: the obstacles leave no collision-free way from {} to {} ({})"
    for points, legs in (([[10, 0], [0, 0]], ("points[0]", "points[1]")),
                         ([[10, 0], [12, 5], [0, 0]], ("points[1]", "points[2]"))):  # fmt: skip
        body = {"points": points, "min_radius": 0.5, "obstacles": ring, "margin": 0.2}
        b = body_of(client.post("/api/route", json=body))
        assert b["error"] == no_way.format(*legs, "lower min_radius, margin, or move the points")
        assert b["field"] == legs[0]
    from quadwalk.route.plan import plan_route

    with pytest.raises(InputError) as e:  # the same error, in the library's (the CLI's) words
        plan_route([10, 0, 0], [0, 0, 0], 0.5, via=[[12, 5]], obstacles=obstacles_from_json(ring),
                   margin=0.2)  # fmt: skip
    why = "lower --min-radius, --clearance or --half-width, or move start or goal"
    assert str(e.value) == no_way.format("--via #1", "--goal", why)
    b = body_of(client.post("/api/route", json=ROUTE | {"corners": True, "obstacles": [
        {"center": [30, 30], "radius": 1}]}))  # fmt: skip
    assert b["error"] == "obstacles cannot be combined with corners (yet)"
    assert b["field"] == "obstacles"


def test_api_a_route_over_its_time_is_a_422_still() -> None:
    # The planner's WorkLimitError keeps its class through the API's wording.
    c = local_client(limits=ServerLimits(route_seconds=0.0))
    body = ROUTE | {"obstacles": [{"center": [3, 3], "radius": 0.5}]}
    b = body_of(c.post("/api/route", json=body), 422)
    assert b["error"].startswith("route planning took longer than")


# ------------------------------------------------------------------ one list of each


def test_the_servers_lists_and_bounds_are_the_librarys() -> None:
    from quadwalk.edit import limits, schemas
    from quadwalk.gait.patterns import AUTO, GAITS
    from quadwalk.render.gl import CAMERAS
    from quadwalk.walkspec import FPS_RANGE, SIZE_RANGE

    assert limits.GAITS == (AUTO, *GAITS) and limits.CAMERAS is CAMERAS
    walk = schemas.WalkRequest.model_json_schema()["properties"]
    render = schemas.RenderRequest.model_json_schema()["properties"]
    assert walk["gait"]["enum"] == list(limits.GAITS)
    assert render["camera"]["enum"] == list(CAMERAS)
    assert (walk["size"]["minimum"], walk["size"]["maximum"]) == limits.DOG_SIZES
    # The editor's narrower bounds lie within the library's.
    assert SIZE_RANGE[0] <= limits.DOG_SIZES[0] < limits.DOG_SIZES[1] <= SIZE_RANGE[1]
    assert FPS_RANGE[0] <= limits.WALK_FPS <= FPS_RANGE[1]

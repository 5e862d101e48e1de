"""`quadwalk batch --engine ray`: the same bytes as the local engine, on a local Ray."""

from __future__ import annotations

import json

import pytest
import ray

from quadwalk.batch.run import ray_runtime_env, run_batch
from quadwalk.batch.spec import parse_spec
from quadwalk.cli import main
from quadwalk.errors import InputError
from test_batch import SMALL, tree


@pytest.fixture(scope="module")
def local_ray():
    """One local Ray of 2 CPUs for the module, shut down at its end."""
    ray.init(
        num_cpus=2,
        include_dashboard=False,
        log_to_driver=False,
        logging_level="WARNING",
        runtime_env=ray_runtime_env(),
    )
    yield
    ray.shutdown()


def test_ray_writes_the_same_bytes_as_one_local_worker(local_ray, tmp_path, capsys) -> None:
    spec = parse_spec(SMALL)
    run_batch(spec, tmp_path / "local", workers=1, progress=False)
    file = tmp_path / "spec.json"
    file.write_text(json.dumps(SMALL))
    code = main(["batch", str(file), "-o", str(tmp_path / "ray"), "--engine", "ray",
                 "--workers", "2"])  # fmt: skip
    out = capsys.readouterr().out
    assert code == 0 and "wrote 6 items in 3 shards" in out
    assert ray.is_initialized()  # the run used the Ray already running and left it so
    assert tree(tmp_path / "ray") == tree(tmp_path / "local")


def test_ray_resumes_a_partial_set_and_reports_item_errors(local_ray, tmp_path) -> None:
    spec = parse_spec(SMALL)
    run_batch(spec, tmp_path / "local", workers=1, progress=False)
    import shutil

    shutil.copytree(tmp_path / "local", tmp_path / "ray")
    shutil.rmtree(tmp_path / "ray" / "shard-00001")
    (tmp_path / "ray" / "manifest.json").unlink()
    r = run_batch(spec, tmp_path / "ray", engine="ray", workers=2, progress=False)
    assert (r.shards_kept, r.shards_made) == (2, 1)
    assert tree(tmp_path / "ray") == tree(tmp_path / "local")
    # An item no draw can make: the worker's one-line error reaches the caller.
    bad = parse_spec(SMALL | {"max_frames": 2, "attempts": 1, "count": 1})
    with pytest.raises(InputError, match=r"item 0: every one of 1 draws was refused"):
        run_batch(bad, tmp_path / "bad", engine="ray", workers=2, progress=False)
    assert [p.name for p in (tmp_path / "bad").iterdir()] == ["spec.json"]

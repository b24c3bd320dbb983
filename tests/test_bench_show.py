"""`mosab bench world` output contract and the world tour (`make run`)."""
from __future__ import annotations

import json

from conftest import run_mosab


def test_bench_world_ends_with_one_json_line(tmp_path):
    res = run_mosab("bench", "world", "bench.steps=50", "bench.repeats=1", "bench.num_envs=[1,16]",
                    f"hydra.run.dir={tmp_path}/run", cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    result = json.loads(res.stdout.strip().splitlines()[-1])
    assert result["what"] == "world" and result["num_envs"] == 16
    assert result["env_steps_per_s"] > 0 and set(result["env_steps_per_s_by_num_envs"]) == {"1", "16"}
    for key in ("apartment_gen_s_median", "geodesic_field_ms_700", "igibson_load_s_median"):
        assert key in result
    assert json.loads((tmp_path / "run" / "bench.json").read_text()) == result


def test_world_tour_writes_pictures_and_a_page(tmp_path):
    out = tmp_path / "world"
    res = run_mosab("show", "world", "show.scenes=1", "show.steps=60", "bench.num_envs=[16]", f"show.out={out}",
                    f"hydra.run.dir={tmp_path}/run", cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    page = (out / "README.md").read_text()
    pngs = sorted(out.glob("*.png"))
    assert len(pngs) >= 3 and all(p.stat().st_size > 1000 for p in pngs)
    for png in pngs:
        assert f"]({png.name})" in page
    assert "env-steps/s" in page and "procedural-test-0000" in page


def test_bench_env_contract_for_presets(tmp_path):
    for preset, sizes in (("cpu", (64, 48)), ("smoke", (32, 24))):
        res = run_mosab("bench", "env", f"preset={preset}", "bench.steps=30", "bench.repeats=1",
                        f"hydra.run.dir={tmp_path}/{preset}", cwd=tmp_path)
        assert res.returncode == 0, res.stderr
        result = json.loads(res.stdout.strip().splitlines()[-1])
        assert result["what"] == "env" and (result["coarse_px"], result["fine_px"]) == sizes
        assert result["env_steps_per_s"] > 0 and result["num_envs"] >= 1 and result["reset_ms_median"] > 0


def test_bench_train_contract(tmp_path):
    res = run_mosab("bench", "train", "preset=smoke", "bench.updates=1", f"hydra.run.dir={tmp_path}/run", cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    result = json.loads(res.stdout.strip().splitlines()[-1])
    assert result["what"] == "train" and result["env_steps_per_s"] > 0
    shares = [result[f"share_{k}"] for k in ("env", "forward", "update")]
    assert all(0 < s < 1 for s in shares) and sum(shares) <= 1.0 + 1e-6

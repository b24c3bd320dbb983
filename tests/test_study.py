"""A study arm's evaluation blocks: a split of the arm's scene source, or another
source of conf/scenes/ named beside its split (the paper's seen iGibson plans)."""
from __future__ import annotations

import json

from hydra import compose, initialize_config_module

from conftest import config_error, needs_igibson, run_mosab
from mosab import guard
from mosab.study import eval_config


def config(*overrides):
    with initialize_config_module("mosab.conf", version_base="1.3"):
        return compose("config", overrides=["command=train", *overrides])


def test_a_block_names_a_split_or_a_source_and_its_split(tmp_path):
    cfg = config("preset=paper_study")
    assert dict(cfg.eval.splits) == {"seen": "igibson:train", "unseen": "procedural:test"}
    seen, unseen = (eval_config(cfg, tmp_path, str(cfg.eval.splits[b])) for b in ("seen", "unseen"))
    assert (seen.scenes.source, seen.scenes.split) == ("igibson", "train")
    assert (unseen.scenes.source, unseen.scenes.split, unseen.scenes.num_scenes) == ("procedural", "test", 100)
    assert (seen.task.k_max, seen.task.max_steps, seen.eval.episodes_per_scene) == (6, 3500, 75)
    assert cfg.task.k_max == 3 and cfg.train.total_steps == 4500000  # training keeps the CPU preset's task; the paper's budget
    plain = eval_config(config(), tmp_path, "test")
    assert (plain.scenes.source, plain.scenes.split) == ("procedural", "test")
    assert "scene source 'nowhere' is not in conf/scenes/" in config_error("eval.splits.seen=nowhere:train")
    assert config_error("eval.splits={seen: null, unseen: null}").startswith("eval.splits must map block names")
    guard.check_types(config("eval.splits={seen: null, unseen: null}", "eval.after_train=false"))  # none evaluated


@needs_igibson
def test_a_baseline_arm_is_evaluated_on_the_igibson_plans_beside_procedural_apartments(tmp_path):
    res = run_mosab("train", "agent=oracle", "preset=smoke", "eval.splits.seen=igibson:train",
                    "eval.num_scenes=1", "eval.episodes_per_scene=1", f"hydra.run.dir={tmp_path}")
    assert res.returncode == 0, res.stderr[-2000:]
    seen, unseen = (json.loads((tmp_path / "eval" / b / "summary.json").read_text()) for b in ("seen", "unseen"))
    assert seen["source"].startswith("igibson") and unseen["source"].startswith("procedural"), (seen["source"],
                                                                                               unseen["source"])
    assert seen["episodes"] == unseen["episodes"] == 1

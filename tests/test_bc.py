"""Behaviour cloning (where +ablation=target_hint_bc_moving starts): the action's inverse, the clone's
fit on data with a known answer, and the warm-up in which PPO leaves the cloned actor alone."""
from __future__ import annotations

import numpy as np
import pytest
import torch
from hydra import compose, initialize_config_module

from mosab.agents.actions import DiffDriveGaussian, DiffDriveTanh, Discrete
from mosab.errors import ConfigError
from mosab.guard import check_types
from mosab.eval import predictor
from mosab.pretrain import data as td
from mosab.task.core import StateInputs
from mosab.task.state import state_dim_of
from mosab.train.ppo import Trainer


def config(*overrides: str):
    with initialize_config_module("mosab.conf", version_base="1.3"):
        return compose("config", overrides=["command=train", "preset=smoke", *overrides])


@pytest.mark.parametrize("reverse", [False, True])
def test_from_env_inverts_to_env_on_every_reachable_command(reverse):
    action = DiffDriveGaussian(reverse=reverse)
    command = torch.rand(200, 2, generator=torch.Generator().manual_seed(0)) * 2 - 1
    if not reverse:
        command[:, 0] = command[:, 0].abs()  # forward only: the linear command is in [0, 1]
    torch.testing.assert_close(action.to_env(action.from_env(command)), command)
    if not reverse:  # a command it cannot give (reversing) is cloned as the nearest it can: a stop
        torch.testing.assert_close(action.to_env(action.from_env(torch.tensor([[-0.5, 0.3]]))),
                                   torch.tensor([[0.0, 0.3]]))


def test_the_tanh_action_centres_on_the_squashed_mean_and_discrete_actions_cannot_be_cloned():
    loc = torch.tensor([[0.0, 3.0], [-3.0, 0.5]])
    torch.testing.assert_close(DiffDriveTanh().mean_action(loc), torch.tanh(loc))
    with pytest.raises(ConfigError, match="continuous action"):
        Discrete().from_env(torch.zeros(1, 2))


def _turn_dataset(cfg, n: int, seed: int) -> td.Dataset:
    """Crops lit on the left or the right half; the behaviour turns towards the lit side at
    0.8 and drives at 0.5. The state is noise: only the map says which way to turn."""
    rng = np.random.default_rng(seed)
    s_c, s_f = int(cfg.obs.coarse_px), int(cfg.obs.fine_px)
    left = rng.random(n) < 0.5
    coarse = np.zeros((n, 3, s_c, s_c), np.uint8)
    coarse[left, :, :, : s_c // 2] = 255
    coarse[~left, :, :, s_c // 2:] = 255
    fine = np.zeros((n, 3, s_f, s_f), np.uint8)
    nb, hist, cats = int(cfg.world.geodesic.num_bins), int(cfg.task.history), int(cfg.task.num_categories)
    dim = state_dim_of(StateInputs.of(cfg.model).slots(nb, hist, cats))
    action = np.stack([np.full(n, 0.5), np.where(left, 0.8, -0.8)], 1).astype(np.float32)
    return td.Dataset(coarse, fine, rng.standard_normal((n, dim)).astype(np.float32) * 0.1,
                             rng.integers(0, nb, n), np.zeros(n, np.int64), np.zeros(n, bool), np.zeros(n, bool),
                             action)


def test_behaviour_cloning_learns_the_turn_the_map_shows():
    cfg = config()
    nb, hist, cats = int(cfg.world.geodesic.num_bins), int(cfg.task.history), int(cfg.task.num_categories)
    train, test = _turn_dataset(cfg, 512, 0), _turn_dataset(cfg, 256, 1)
    torch.manual_seed(0)
    net = td.Net(td.new_model(cfg, train, nb, hist, cats))
    before = predictor.action_scores(predictor._predict_actions(net, test), test, "bc")
    td.train_supervised(net, train, epochs=6, lr=2e-3, seed=0, actor_weight=1.0)
    after = predictor.action_scores(predictor._predict_actions(net, test), test, "bc")
    assert after["bc_turn_agree"] > 0.95 and before["bc_turn_agree"] < 0.9
    assert after["bc_mse"] < 0.1 * after["bc_mse_mean_command"]  # the baseline: SGoLAM's mean command, 0.32
    # without the actor's term the actor is left as it was
    torch.manual_seed(0)
    plain = td.Net(td.new_model(cfg, train, nb, hist, cats))
    start = {k: v.clone() for k, v in plain.actor.state_dict().items()}
    td.train_supervised(plain, train, epochs=1, lr=2e-3, seed=0)
    assert all(torch.equal(v, start[k]) for k, v in plain.actor.state_dict().items())


def test_the_clone_leaves_out_commands_slower_than_actor_min_linear():
    """Half the behaviour's commands turn in place the other way (as a scan would): with
    actor_min_linear the clone drives and turns as the moving half does; without, it averages."""
    cfg = config()
    nb, hist, cats = int(cfg.world.geodesic.num_bins), int(cfg.task.history), int(cfg.task.num_categories)
    train, test = _turn_dataset(cfg, 512, 0), _turn_dataset(cfg, 256, 1)
    in_place = np.arange(len(train)) % 2 == 0
    train.action[in_place] = np.stack([np.zeros(in_place.sum()), -train.action[in_place, 1]], 1)
    clones = {}
    for min_linear in (0.0, 0.1):
        torch.manual_seed(0)
        net = td.Net(td.new_model(cfg, train, nb, hist, cats))
        cloned = td.clone_mask(train, min_linear)
        td.train_supervised(net, train, epochs=6, lr=2e-3, seed=0, actor_weight=1.0, cloned=cloned)
        clones[min_linear] = predictor._predict_actions(net, test)
    filtered = predictor.action_scores(clones[0.1], test, "bc")
    assert filtered["bc_turn_agree"] > 0.95 and abs(clones[0.1][:, 0].mean() - 0.5) < 0.1
    assert clones[0.0][:, 0].mean() < 0.4  # the stops pull the unfiltered clone's speed down


def test_without_actor_min_linear_every_command_is_cloned_with_it_only_the_fast_ones():
    data = _turn_dataset(config(), 4, 0)
    data.action[:] = [[-0.2, 0.5], [0.0, 1.0], [0.05, 0.0], [0.8, -0.3]]
    assert td.clone_mask(data, 0.0).tolist() == [True, True, True, True]  # reversing ones too
    assert td.clone_mask(data, 0.1).tolist() == [False, False, False, True]
    assert td.clone_mask(data, 0.8).tolist() == [False, False, False, True]  # at least as fast


def test_the_warm_up_trains_the_critic_and_leaves_the_actor_as_it_was(tmp_path):
    tr = Trainer(config("train.actor_warmup_updates=1", "train.epochs=1"), tmp_path / "a")
    actor0 = {k: v.clone() for k, v in tr.model.actor.state_dict().items()}
    critic0 = {k: v.clone() for k, v in tr.model.critic.state_dict().items()}
    batch = tr.collect()
    tr.advantages(batch)
    tr.update(batch)
    assert all(torch.equal(v, actor0[k]) for k, v in tr.model.actor.state_dict().items())
    assert not all(torch.equal(v, critic0[k]) for k, v in tr.model.critic.state_dict().items())
    tr.updates += 1  # the warm-up is over: PPO moves the actor
    batch = tr.collect()
    tr.advantages(batch)
    tr.update(batch)
    assert not all(torch.equal(v, actor0[k]) for k, v in tr.model.actor.state_dict().items())
    with pytest.raises(ConfigError, match="actor_warmup_updates must be >= 0"):
        check_types(config("train.actor_warmup_updates=-1"))  # the check when a job starts


@pytest.mark.parametrize("fusion", ["late", "early"])
def test_silenced_state_inputs_do_not_move_the_actor_until_ppo_trains_them(fusion):
    from mosab.agents.policy import FusionBody

    body = FusionBody(map_dim=8, state_dim=6, direction=None, hidden=16, fusion=fusion, map_proj=4)
    body.silence_state(torch.tensor([1, 4]))
    feat, state = torch.randn(3, 8), torch.randn(3, 6)
    moved = state.clone()
    moved[:, [1, 4]] += 5.0
    torch.testing.assert_close(body(feat, moved), body(feat, state))
    other = state.clone()
    other[:, 2] += 5.0
    assert not torch.allclose(body(feat, other), body(feat, state))
    body(feat, moved).sum().backward()  # the silenced weights still learn
    first = body.state_branch[0] if fusion == "late" else body.out[0]
    assert first.weight.grad[:, -6:][:, [1, 4]].abs().sum() > 0

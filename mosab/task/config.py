"""Task settings: episodes, the found rule, rewards and episode ends (paper defaults); their
values are checked when a job starts (mosab/guard.py)."""
from __future__ import annotations

from dataclasses import dataclass, fields

from mosab.errors import ConfigError


@dataclass(frozen=True)
class TaskConfig:
    num_categories: int = 6  # c: target categories
    k_min: int = 1  # targets per episode drawn uniformly in [k_min, k_max] ...
    k_max: int = 6
    fixed_k: int | None = None  # ... or exactly this many (evaluation per k)
    min_start_dist_m: float = 3.0  # geodesic, start -> each target
    min_target_sep_m: float = 1.0  # Euclidean, between targets
    all_categories_present: bool = False  # reference-code habit: unwanted categories placed, drawn as found
    found_dist_m: float = 1.3  # seen and within this distance -> found
    found_metric: str = "euclidean"  # or "geodesic"
    reward_found: float = 10.0
    reward_time: float = -0.0025
    reward_distance_weight: float = 1.0  # times the decrease of geodesic distance to the closest target
    reward_collision: float = -0.1  # per collision step (the paper's code used -0.15)
    max_collisions: int = 600  # more collision steps -> terminated (failure)
    max_steps: int = 3500  # truncated
    history: int = 16  # steps of prediction / pose / collision history in the state vector
    direction_label: str = "waypoint"  # ground truth shown as the direction input (one-hot): waypoint bin, or "goal" bearing bin
    placement_tries: int = 50

    def k_range(self) -> tuple[int, int]:
        return (self.fixed_k, self.fixed_k) if self.fixed_k else (self.k_min, self.k_max)

    @classmethod
    def from_dict(cls, d) -> "TaskConfig":
        d = dict(d)
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(d) - known)
        if unknown:
            raise ConfigError(f"unknown key(s) {', '.join('task.' + k for k in unknown)}; known: {', '.join(sorted(known))}")
        try:
            return cls(**d)
        except TypeError as err:
            raise ConfigError(f"task config: {err}") from None


def training_task(cfg):
    """``cfg`` with ``train.task`` merged over ``task``: the config of the training episodes
    (``cfg`` itself keeps ``task``, the episodes every evaluation uses)."""
    from omegaconf import OmegaConf, open_dict

    over = OmegaConf.to_container(cfg.train.task, resolve=True)  # its keys are checked when the job starts (guard.py)
    if not over:
        return cfg
    out = cfg.copy()
    with open_dict(out):
        out.task = OmegaConf.merge(cfg.task, over)
    return out

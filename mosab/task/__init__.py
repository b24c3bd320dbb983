"""The multi-object search task: episodes, rewards, the robot state, and its
batched torchrl and gymnasium environments."""
from mosab.task.config import TaskConfig
from mosab.task.episodes import Episode, episode_set, sample_episode
from mosab.task.gym_env import ENV_ID  # mosab/MultiObjectSearch-v0 (registered by `import mosab`)

__all__ = ["ENV_ID", "TaskConfig", "Episode", "episode_set", "sample_episode"]

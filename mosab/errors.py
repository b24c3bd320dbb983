"""User-facing errors: the CLI prints their message on one line (``mosab: error:
...``) and exits with their ``exit_code``: 2 for bad input, 3 when training
diverged; a run stopped by SIGTERM exits with 143 after writing a checkpoint."""


class MosabError(Exception):
    """Bad input from the user (config, scene files, names); never a bug."""

    exit_code = 2


class ConfigError(MosabError, ValueError):
    """A config value of the wrong type, out of range, or unknown."""


class SceneError(MosabError, ValueError):
    """A scene that cannot be used; the message names the scene and the problem."""


class TrainingDiverged(MosabError, FloatingPointError):
    """A loss or a parameter went non-finite; the last good checkpoint is kept."""

    exit_code = 3


class Stopped(Exception):
    """Training stopped on a signal (SIGTERM: SLURM preemption) after writing a
    checkpoint; ``mosab resume <run_dir>`` continues it."""

    exit_code = 143

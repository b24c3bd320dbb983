"""User-facing errors: the CLI prints their message on one line and exits with 2."""


class MosabError(Exception):
    """Bad input from the user (config, scene files, names); never a bug."""


class ConfigError(MosabError, ValueError):
    """A config value of the wrong type, out of range, or unknown."""


class SceneError(MosabError, ValueError):
    """A scene that cannot be used; the message names the scene and the problem."""

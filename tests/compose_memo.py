"""A memo of Hydra's compositions for the test-suite: the same command line on the same config folder and
ConfigStore is composed by Hydra once per test process, and every later call gets a deep copy.

About 190 compositions of about 0.1 s ran in the quick loop, most of them of the same few command lines (the
defaults alone 57 times): with this memo about 80 are left.  Everything that Hydra's result depends on is in the
key: the config folder's path and the bytes of every file in it, the plugin nodes in Hydra's ConfigStore
(``task/`` and ``algorithm/``) and the overrides; a config whose ``hydra.searchpath`` names more folders is not
kept.  Interpolations (``${oc.env:...}``) are resolved by the callers after the copy, so they see the
environment of their own call.  The ``mpadapt`` subprocesses of the tests compose without it.
"""

import copy
import hashlib
from pathlib import Path


def _folder_digest(folder):
    """sha256 over the relative path and bytes of every file under ``folder``."""
    h = hashlib.sha256()
    for path in sorted(Path(folder).rglob("*")):
        if path.is_file() and "__pycache__" not in path.parts:
            h.update(str(path.relative_to(folder)).encode() + b"\0" + path.read_bytes() + b"\0")
    return h.hexdigest()


def _plugin_nodes():
    """The task and algorithm nodes of Hydra's ConfigStore, as text (what ``register_plugins`` stored)."""
    from hydra.core.config_store import ConfigStore
    from omegaconf import OmegaConf

    repo = ConfigStore.instance().repo
    return tuple((group, name, OmegaConf.to_yaml(node.node))
                 for group in ("task", "algorithm") for name, node in sorted(repo.get(group, {}).items()))


def memoised(compose_once):
    """``compose_once(overrides)`` (Hydra's composition inside ``initialize_config_dir``), memoised per process."""
    from hydra.core.global_hydra import GlobalHydra

    done = {}

    def compose(overrides):
        sources = GlobalHydra.instance().hydra.config_loader.repository.get_sources()
        (main,) = [s.path for s in sources if s.provider == "main"]
        key = (main, _folder_digest(main), _plugin_nodes(), tuple(overrides))
        if key in done:
            return copy.deepcopy(done[key])
        cfg = compose_once(overrides)  # an error is raised and not kept
        if not cfg.hydra.searchpath:  # the bytes of further folders are not in the key
            done[key] = copy.deepcopy(cfg)
        return cfg

    return compose

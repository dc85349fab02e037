"""Where the Hydra configs (``conf/``) are: the one place that knows it.

``$MPADAPT_CONF`` if it is set (a copy of ``conf/`` with configs of your own), else the ``conf/`` that ships with
the package: the repository's top-level ``conf/`` in a source checkout (an editable install), ``mpadapt/conf``
in an installed wheel.  ``mpadapt run``, the figures' sweeps and the report all read it from here.
"""

from __future__ import annotations

import os
from pathlib import Path

__all__ = ["CONF_ENV", "PACKAGED_CONF", "conf_dir", "file_stamp"]

#: the environment variable that points at another config folder
CONF_ENV = "MPADAPT_CONF"


def _packaged():
    here = Path(__file__).resolve().parent
    for candidate in (here / "conf", here.parent / "conf"):  # a wheel's mpadapt/conf; a checkout's conf/
        if (candidate / "config.yaml").is_file():
            return candidate
    return here.parent / "conf"


#: the conf/ that ships with the package (whatever $MPADAPT_CONF says)
PACKAGED_CONF = _packaged()


def conf_dir() -> Path:
    """Path: the Hydra config folder, ``$MPADAPT_CONF`` if set, else :data:`PACKAGED_CONF`."""
    return Path(os.environ[CONF_ENV]) if os.environ.get(CONF_ENV) else PACKAGED_CONF


def file_stamp(path) -> tuple[int, int] | None:
    """(mtime_ns, size) of a file, or None if it is missing: the key under which a read config is cached."""
    try:
        st = Path(path).stat()
        return st.st_mtime_ns, st.st_size
    except OSError:
        return None

"""The writer processes of the event-log tests: a small module, so a spawned writer imports only the event log
(importing the whole test module, with Hydra and the CLI, cost each writer about a second)."""

from mpadapt.cli.progress import EventLog


def write_many(path, tag, n):
    """Emit ``n`` iteration events of about 380 bytes for run ``tag`` into the event file ``path``."""
    log = EventLog(path)
    for i in range(n):
        log.emit("iter", run_id=tag, it=i, pad="x" * 300)

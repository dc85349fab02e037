"""The mpadapt command line: ``mpadapt run | ls | report``."""

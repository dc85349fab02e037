"""The README's library example runs and does what it says."""

import contextlib
import io
import re
from pathlib import Path

README = Path(__file__).resolve().parents[1] / "README.md"


def test_library_example_runs_and_reaches_the_new_via_point():
    text = README.read_text()
    block = re.search(r"## The library in ten lines\n\n```python\n(.*?)```", text, re.S).group(1)
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        exec(compile(block, "README.md", "exec"), {})
    numbers = [float(x) for x in re.findall(r"[-+]?\d+\.\d+(?:e[-+]?\d+)?", out.getvalue())]
    y_at_via, kl = numbers[0], numbers[-1]
    assert abs(y_at_via - 1.3) < 0.06  # the demonstrations pass y = 1.0 +- 0.1 there
    assert 0 < kl < 20

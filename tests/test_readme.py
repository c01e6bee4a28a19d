"""The README's Python examples run as written (in order, in one namespace, as a reader would paste them)."""

import re
from pathlib import Path

README = Path(__file__).resolve().parents[1] / "README.md"


def _python_blocks() -> list[str]:
    return re.findall(r"^```python\n(.*?)^```", README.read_text(), flags=re.S | re.M)


def test_readme_python_examples_run():
    blocks = _python_blocks()
    assert len(blocks) >= 3
    namespace: dict = {}
    for block in blocks:
        exec(compile(block, str(README), "exec"), namespace)  # noqa: S102
    for obj in namespace.values():
        close = getattr(obj, "close", None)
        if callable(close) and type(obj).__module__.startswith(("delta_gym", "gymnasium")):
            close()

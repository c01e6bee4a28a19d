"""The README's Python examples run as written (in order, in one namespace, as a reader would paste them)."""

import re
from pathlib import Path

README = Path(__file__).resolve().parents[1] / "README.md"


def python_blocks(path: Path) -> list[str]:
    """The ```python blocks of a Markdown file, in order."""
    return re.findall(r"^```python\n(.*?)^```", path.read_text(), flags=re.S | re.M)


def run_python_blocks(path: Path) -> int:
    """Run a Markdown file's ```python blocks in order in one namespace; close what they opened. Returns
    how many ran."""
    blocks = python_blocks(path)
    namespace: dict = {}
    try:
        for block in blocks:
            exec(compile(block, str(path), "exec"), namespace)  # noqa: S102
    finally:
        for obj in namespace.values():
            close = getattr(obj, "close", None)
            if callable(close) and type(obj).__module__.startswith(("delta_gym", "gymnasium")):
                close()
    return len(blocks)


def test_readme_python_examples_run():
    assert run_python_blocks(README) >= 3

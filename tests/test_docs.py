"""The documentation site: every page's Python examples run, and the site builds with warnings as errors."""

import importlib
import os
from pathlib import Path

import pytest

from tests.test_readme import python_blocks, run_python_blocks

DOCS = Path(__file__).resolve().parents[1] / "docs"
PAGES = sorted(p for p in DOCS.rglob("*.md") if "_build" not in p.parts)
PAGES_WITH_CODE = [p for p in PAGES if python_blocks(p)]


def test_docs_pages_are_found():
    names = {p.relative_to(DOCS).as_posix() for p in PAGES}
    assert {"index.md", "getting-started.md", "api.md", "envs/DeltaHapticMix-v0.md"} <= names
    assert len(PAGES_WITH_CODE) >= 7


@pytest.mark.parametrize("page", PAGES_WITH_CODE, ids=lambda p: p.relative_to(DOCS).as_posix())
def test_docs_python_examples_run(page):
    """Each page's blocks run in order, in one namespace of their own, as a reader would paste them."""
    assert run_python_blocks(page) >= 1


@pytest.mark.filterwarnings("ignore::DeprecationWarning", "ignore::PendingDeprecationWarning")
def test_docs_build_without_warnings(tmp_path):
    """``sphinx-build -W --keep-going -b html docs OUT``: offline, generated env tables and API reference."""
    load = importlib.import_module if os.environ.get("DELTA_GYM_REQUIRE_DOCS") == "1" else pytest.importorskip
    build, _, _ = (load(name) for name in ("sphinx.cmd.build", "myst_parser", "furo"))  # CI requires them
    status = build.build_main(
        ["-W", "--keep-going", "-b", "html", "-q", "-d", str(tmp_path / "doctrees"), str(DOCS), str(tmp_path / "html")]
    )
    assert status == 0
    for page in ("index", "envs/DeltaHaptic-v0", "api", "benchmark"):
        assert (tmp_path / "html" / f"{page}.html").is_file()
    assert "hand_force_n" in (tmp_path / "html" / "envs" / "DeltaHaptic-v0.html").read_text()

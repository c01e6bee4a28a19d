"""Every distribution installed in this environment is pinned, at its installed version, in
constraints.txt (the project itself aside). Run by .ci/run after the install; exit 1 names the
packages that are not."""

from __future__ import annotations

import re
import sys
from importlib import metadata
from pathlib import Path


def canonical(name: str) -> str:
    return re.sub(r"[-_.]+", "-", name).lower()


def pins(path: Path) -> dict[str, str]:
    out = {}
    for line in path.read_text().splitlines():
        line = line.split("#", 1)[0].strip()
        if line:
            name, _, version = line.partition("==")
            out[canonical(name)] = version.strip()
    return out


def main() -> int:
    pinned = pins(Path(__file__).resolve().parents[1] / "constraints.txt")
    ignored = {"delta-gym", "pip", "setuptools", "wheel"}
    problems = []
    for dist in metadata.distributions():
        name = canonical(dist.metadata["Name"])
        if name in ignored:
            continue
        version = dist.version.split("+", 1)[0]  # torch's local "+cpu" label
        if name not in pinned:
            problems.append(f"{name}=={version} is installed but not pinned")
        elif pinned[name] != version:
            problems.append(f"{name}=={version} is installed but pinned at {pinned[name]}")
    for p in sorted(problems):
        print(p, file=sys.stderr)
    if problems:
        print("refresh the pins with: bash .ci/refresh-pins", file=sys.stderr)
    return 1 if problems else 0


if __name__ == "__main__":
    raise SystemExit(main())

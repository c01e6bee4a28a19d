"""Configs as a dataclass, a dict or a JSON/YAML file, with errors that name the bad key.

``as_config(value, DeltaParams, "params")`` accepts a ``DeltaParams``, a dict of its fields, or the
path of a JSON or YAML file holding such a dict (optionally under a top-level ``"params"`` key,
as ``delta-gym urdf`` writes it); the same goes for ``DriveParams`` (``"drive"``), ``ArmParams``
(``"arm"``) and the task keyword arguments. An unknown key raises ``DeltaInputError`` naming it,
the valid keys and the closest one.
"""

from __future__ import annotations

import dataclasses
import difflib
import inspect
import json
from collections.abc import Callable, Iterable, Mapping
from pathlib import Path
from typing import Any, TypeVar

from delta_gym.errors import DeltaInputError

T = TypeVar("T")


def load_config_file(path: str | Path, section: str | None = None) -> dict[str, Any]:
    """A dict from a ``.json``, ``.yml`` or ``.yaml`` file; ``section``: take ``data[section]``
    when the file holds that top-level key (a file of several sections)."""
    file = Path(path)
    if not file.is_file():
        raise DeltaInputError(f"config file {file} does not exist")
    text = file.read_text()
    if file.suffix.lower() in (".yml", ".yaml"):
        try:
            import yaml
        except ImportError as exc:  # pyyaml comes with the [train] extra
            raise DeltaInputError(f"reading {file} needs pyyaml (pip install pyyaml), or use JSON") from exc
        try:
            data = yaml.safe_load(text)
        except yaml.YAMLError as exc:
            raise DeltaInputError(f"{file} is not valid YAML: {exc}") from exc
    else:
        try:
            data = json.loads(text)
        except json.JSONDecodeError as exc:
            raise DeltaInputError(f"{file} is not valid JSON: {exc}") from exc
    if not isinstance(data, dict):
        raise DeltaInputError(f"{file} must hold a mapping of keys to values, got {type(data).__name__}")
    if section is not None and isinstance(data.get(section), dict):
        data = data[section]
    return data


def check_keys(given: Iterable[str], valid: Iterable[str], name: str) -> None:
    """Raise ``DeltaInputError`` for the first key of ``given`` not in ``valid``."""
    valid = list(valid)
    for key in given:
        if key not in valid:
            close = difflib.get_close_matches(str(key), valid, n=1)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            raise DeltaInputError(f"{name}: unknown key {key!r}{hint}; valid keys: {', '.join(valid)}")


def as_mapping(value: Mapping[str, Any] | str | Path | None, name: str) -> dict[str, Any]:
    """A dict, or a JSON/YAML file's dict (its ``name`` section if it has one); None -> {}."""
    if value is None:
        return {}
    if isinstance(value, str | Path):
        return load_config_file(value, section=name)
    if isinstance(value, Mapping):
        return dict(value)
    raise DeltaInputError(f"{name} must be a mapping or a JSON/YAML file path, got {type(value).__name__}")


def as_config(value: Any, cls: type[T], name: str) -> T:
    """``value`` as a ``cls`` instance: an instance, a dict of its fields or a JSON/YAML file."""
    if isinstance(value, cls):
        return value
    data = as_mapping(value, name)
    fields = [f.name for f in dataclasses.fields(cls) if f.init]  # type: ignore[arg-type]
    check_keys(data, fields, name)
    try:
        return cls(**data)
    except DeltaInputError:
        raise
    except (TypeError, ValueError) as exc:
        raise DeltaInputError(f"{name}: {exc}") from exc


def as_option(value: Any, cls: type[T], name: str) -> T | None:
    """An optional device feature (a gate, the soft boundary): False or None for none, True for
    ``cls()``'s defaults, else ``as_config`` (an instance, a dict of its fields or a JSON/YAML file)."""
    if value is None or value is False:
        return None
    if value is True:
        return cls()
    return as_config(value, cls, name)


def as_kwargs(value: Any, target: Callable[..., Any], name: str, skip: Iterable[str] = ("self",)) -> dict[str, Any]:
    """Keyword arguments of ``target`` (a dict or a JSON/YAML file), checked against its signature."""
    data = as_mapping(value, name)
    params = inspect.signature(target).parameters
    if not any(p.kind is inspect.Parameter.VAR_KEYWORD for p in params.values()):
        check_keys(data, [k for k in params if k not in set(skip)], name)
    return data


def config_dict(value: Any) -> dict[str, Any]:
    """A dataclass config as a JSON-ready dict of its init fields (the inverse of ``as_config``)."""
    return {f.name: getattr(value, f.name) for f in dataclasses.fields(value) if f.init}

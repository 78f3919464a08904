"""YAML read from users (scenario files, ``--set`` values) with limits: a size cap on the
text, no aliases (a few bytes of aliases expand to gigabytes when the value is copied or
printed: the 'billion laughs'), a cap on every string, and errors that quote at most the
start of a value. Scenario files never need aliases: ``extends`` is the way to share."""

from __future__ import annotations

import re
from pathlib import Path

import yaml

from .errors import ScenarioError

__all__ = ["load_yaml_file", "load_yaml_value", "short", "MAX_FILE_BYTES", "MAX_STRING_CHARS",
           "builtin_or_path"]

#: a scenario file is a few kB; 1 MiB leaves room for long sensor lists
MAX_FILE_BYTES = 1 << 20
#: descriptions and names are one line; 10,000 characters is far beyond any
MAX_STRING_CHARS = 10_000


def short(value, n: int = 60) -> str:
    """repr of ``value`` cut to about n characters (errors never echo a huge value)."""
    r = repr(value)
    return r if len(r) <= n else f"{r[:n]}... ({len(r)} characters)"


class _NoAliasLoader(yaml.SafeLoader):
    def compose_node(self, parent, index):
        if self.check_event(yaml.AliasEvent):
            mark = self.peek_event().start_mark
            raise ScenarioError(f"YAML alias at line {mark.line + 1}: aliases are not accepted "
                                f"in rail_dyn input (use 'extends' to share a scenario)")
        return super().compose_node(parent, index)


# YAML 1.1 (PyYAML) reads 1e6 and 1.22e6 as strings (its floats need a dot and a signed
# exponent); YAML 1.2 and every user read them as numbers, so they resolve to floats here.
_NoAliasLoader.yaml_implicit_resolvers = {
    k: list(v) for k, v in yaml.SafeLoader.yaml_implicit_resolvers.items()}
_NoAliasLoader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?(?:[0-9][0-9_]*(?:\.[0-9_]*)?|\.[0-9_]+)[eE][-+]?[0-9]+$"),
    list("-+0123456789."))


def _check_strings(value, where: str) -> None:
    if isinstance(value, str) and len(value) > MAX_STRING_CHARS:
        raise ScenarioError(f"{where}: got a string of {len(value)} characters "
                            f"({short(value)}); allowed: at most {MAX_STRING_CHARS}")
    if isinstance(value, dict):
        for k, v in value.items():
            _check_strings(v, f"{where}.{k}" if where else str(k))
    elif isinstance(value, list):
        for i, v in enumerate(value):
            _check_strings(v, f"{where}.{i}")


def _load(text: str, where: str):
    try:
        data = yaml.load(text, Loader=_NoAliasLoader)  # noqa: S506 - a SafeLoader subclass
    except yaml.YAMLError as exc:
        raise ScenarioError(f"{where}: not valid YAML: {short(str(exc), 300)}") from exc
    _check_strings(data, "")
    return data


def load_yaml_file(path: Path):
    """The YAML document of a scenario file, within the limits above."""
    where = f"scenario {str(path)!r}"
    if path.is_dir():
        raise ScenarioError(f"{where}: is a directory; allowed: a YAML file")
    size = path.stat().st_size
    if size > MAX_FILE_BYTES:
        raise ScenarioError(f"{where}: {size} bytes; allowed: at most {MAX_FILE_BYTES}")
    try:
        text = path.read_text(encoding="utf-8")
    except (UnicodeDecodeError, OSError) as exc:
        raise ScenarioError(f"{where}: not a readable UTF-8 text file ({exc})") from exc
    return _load(text, where)


def load_yaml_value(text: str, where: str):
    """One YAML value given on a command line (``--set key=value``)."""
    if len(text) > MAX_STRING_CHARS:
        raise ScenarioError(f"{where}: {len(text)} characters; allowed: at most "
                            f"{MAX_STRING_CHARS}")
    return _load(text, where)


def builtin_or_path(source, directory: Path) -> Path:
    """``directory/<source>.yaml`` where ``source`` is a bare name of a file there (a
    built-in), else ``source`` as a path."""
    p = Path(source)
    if not p.suffix and (Path(directory) / f"{source}.yaml").is_file():
        return Path(directory) / f"{source}.yaml"
    return p

"""Design files: TOML in and out, refusing unknown keys."""

from __future__ import annotations

import dataclasses
import tomllib
import types
import typing
from pathlib import Path

from warpcat.design import toml_table as tt
from warpcat.design.pantographs import expand
from warpcat.design.presets import PRESETS, preset
from warpcat.design.spec import Design
from warpcat.errors import DesignError


def _hints(cls) -> dict:
    return typing.get_type_hints(cls)


def _strip_optional(tp):
    if typing.get_origin(tp) in (typing.Union, types.UnionType):
        args = [a for a in typing.get_args(tp) if a is not type(None)]
        if len(args) == 1:
            return args[0]
    return tp


RETIRED = {
    "run.tolerance": "renamed run.displacement_tolerance [m]; rename the key",
    "run.rotation_tolerance": (
        "removed: the Newmark local solve has no rotation unknowns (docs/model.md §5.4); delete the key"
    ),
}
"""Keys that design files once had: refused with the key's new name, or told it is gone."""


def _build(cls, data: dict, path: str):
    if not isinstance(data, dict):
        raise DesignError(path, data, f"must be a table of {cls.__name__} fields")
    hints = _hints(cls)
    tt.refuse_unknown(data, [f.name for f in dataclasses.fields(cls)], path, RETIRED)
    kwargs = {}
    for f in dataclasses.fields(cls):
        if f.name not in data:
            continue
        sub = f"{path}.{f.name}" if path else f.name
        tp = _strip_optional(hints[f.name])
        kwargs[f.name] = _convert(tp, data[f.name], sub)
    try:
        return cls(**kwargs)
    except TypeError as e:
        missing = [
            f.name
            for f in dataclasses.fields(cls)
            if f.name not in data and f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING
        ]
        raise DesignError(f"{path}.{missing[0]}" if missing else path, None, "is required") from e


def _convert(tp, value, path: str):
    if dataclasses.is_dataclass(tp):
        return _build(tp, value, path)
    if typing.get_origin(tp) is list:
        (item,) = typing.get_args(tp)
        if not isinstance(value, list):
            raise tt.type_error(path, value, "a list")
        return [_convert(item, v, f"{path}[{i}]") for i, v in enumerate(value)]
    if tp is float:  # its range is the design's own check (Design.validate)
        return tt.number(path, value, finite=False)
    if tp is int:
        return tt.integer(path, value)
    if tp is str:
        return tt.string(path, value)
    return value


def design_from_dict(data: dict) -> Design:
    """Build and validate a design from nested dicts (as read from TOML); a pantograph may name
    a model of the library (warpcat.design.pantographs)."""
    if isinstance(data, dict) and "pantograph" in data:
        data = dict(data, pantograph=expand(data["pantograph"]))
    if isinstance(data, dict) and isinstance(data.get("pantographs"), list):
        data = dict(data, pantographs=[expand(t, f"pantographs[{q}]") for q, t in enumerate(data["pantographs"])])
    return _build(Design, data, "").validate()


def read_toml(path: str | Path, field: str, what: str = "file") -> dict:
    """The tables of a TOML file, or a DesignError under `field` when it is missing or not TOML."""
    p = Path(path)
    try:
        return tomllib.loads(p.read_text())
    except FileNotFoundError:
        raise DesignError(field, str(p), f"{what} not found") from None
    except tomllib.TOMLDecodeError as e:
        raise DesignError(field, str(p), f"is not valid TOML ({e})") from None


def load_design(path: str | Path) -> Design:
    """Read and validate a design TOML file."""
    return design_from_dict(read_toml(path, "--design"))


def base_design(spec, field: str, folder: Path | str = ".") -> tuple[Design, str]:
    """The design an input file names under `field`: a preset name, or a design file (relative to
    `folder`, the naming file's folder), read and validated now; with its source (the preset's
    name or the file's path)."""
    if not isinstance(spec, str) or not spec:
        raise DesignError(field, spec, f"must be a preset name {sorted(PRESETS)} or a design file")
    if spec in PRESETS:
        return preset(spec), spec
    path = (Path(folder) / spec) if not Path(spec).is_absolute() else Path(spec)
    if not path.exists():
        raise DesignError(field, spec, f"is neither a preset {sorted(PRESETS)} nor a design file ({path} not found)")
    return design_from_dict(read_toml(path, field, "design file")), str(path)


def _fmt(value) -> str:
    """A value as TOML writes it (toml_table.spelled): only TOML's scalars and lists."""
    if not isinstance(value, (bool, int, float, str, list)):
        raise TypeError(f"cannot write {value!r} to TOML")
    return tt.spelled(value)


def design_to_toml(design: Design, comments: dict[str, str] | None = None) -> str:
    """The design as TOML text; `comments` maps dotted field paths to end-of-line notes.

    Fields that are None (meaning "use the default") are left out, so the file reads
    back to the same design.
    """
    comments = comments or {}
    out: list[str] = []

    def table(obj, path: str, header: str | None, name: str, item: bool = False):
        """`path`: the dotted path of obj, list items indexed (for comments); `name`: its TOML
        table name (list items not indexed); `item`: obj is an item of an array of tables, whose
        header starts it even when it holds sub-tables only."""
        scalars, subs = [], []
        for f in dataclasses.fields(obj):
            v = getattr(obj, f.name)
            sub = f"{path}.{f.name}" if path else f.name
            sub_name = f"{name}.{f.name}" if name else f.name
            if v is None:
                continue
            if dataclasses.is_dataclass(v):
                subs.append((v, sub, sub_name, "table"))
            elif isinstance(v, list) and v and dataclasses.is_dataclass(v[0]):
                subs.append((v, sub, sub_name, "array"))
            else:
                note = f"  # {comments[sub]}" if sub in comments else ""
                scalars.append(f"{f.name} = {_fmt(v)}{note}")
        if header is not None and (scalars or not subs or item):
            out.append(header)
        out.extend(scalars)
        if scalars:
            out.append("")
        for v, sub, sub_name, kind in subs:
            if kind == "table":
                table(v, sub, f"[{sub_name}]", sub_name)
            else:
                for i, entry in enumerate(v):
                    table(entry, f"{sub}[{i}]", f"[[{sub_name}]]", sub_name, item=True)

    table(design, "", None, "")
    return "\n".join(out).rstrip() + "\n"

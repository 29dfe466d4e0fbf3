"""The configuration reference, generated from the configuration models themselves: every key
of every section, with its type, default, allowed values and meaning (the comment beside or
above the field in the model's source), so the reference cannot disagree with the code.
``docs/reference/configuration.md`` holds its output in a Cog block (``cog -r`` writes it,
``cog --check`` and the tests check it).

Written here rather than taken from a schema tool: pydantic's JSON schema has the types and
defaults but not the meaning, which lives in the models' comments (where a reader of the code
finds it), and no tool reads those.
"""

from __future__ import annotations

import inspect
import re
import types
import typing
from typing import Any

from pydantic import BaseModel
from pydantic.fields import FieldInfo
from pydantic_core import PydanticUndefined

_FIELD = re.compile(r"^    (\w+): [^#]*?(?:#\s*(?P<comment>.*))?$")


def field_comments(model: type[BaseModel]) -> dict[str, str]:
    """Each field's meaning: the comment lines right above it and the comment beside it."""
    comments: dict[str, str] = {}
    above: list[str] = []
    for line in inspect.getsource(model).splitlines()[1:]:
        stripped = line.strip()
        if stripped.startswith("#"):
            above.append(stripped.lstrip("#").strip())
            continue
        match = _FIELD.match(line)
        if match and match.group(1) in model.model_fields:
            parts = [*above, match["comment"] or ""]
            comments[match.group(1)] = " ".join(p for p in parts if p).strip()
        if stripped:
            above = []
    return comments


def _type(annotation: Any) -> str:
    """A short reader's name of a field's type (``int``, ``list of int``, ``one of a, b``)."""
    origin = typing.get_origin(annotation)
    args = typing.get_args(annotation)
    if origin is typing.Annotated:
        return _type(args[0])
    if origin is typing.Literal:
        return "one of " + ", ".join(f"`{a}`" for a in args)
    if origin in (typing.Union, types.UnionType):
        return " or ".join(_type(a) for a in args)
    if origin in (list, tuple):
        inner = ", ".join(_type(a) for a in args if a is not Ellipsis)
        return f"{origin.__name__} of {inner}"
    if origin is dict:
        return f"mapping of {_type(args[0])} to {_type(args[1])}"
    if annotation is type(None):
        return "null"
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return annotation.__name__
    return getattr(annotation, "__name__", str(annotation))


def _bounds(info: FieldInfo) -> str:
    """The allowed range pydantic checks (``> 0``, ``<= 65535``), if any."""
    words = {"gt": ">", "ge": ">=", "lt": "<", "le": "<=", "min_length": "at least"}
    found = []
    for meta in info.metadata:
        for name, word in words.items():
            value = getattr(meta, name, None)
            if value is not None:
                found.append(f"{word} {value}" + (" items" if name == "min_length" else ""))
    for arg in typing.get_args(info.annotation):  # an Annotated inside a union
        for meta in getattr(arg, "__metadata__", ()):
            for name, word in words.items():
                value = getattr(meta, name, None)
                if value is not None:
                    found.append(f"{word} {value}")
    return ", ".join(found)


def _default(model: type[BaseModel], name: str, info: FieldInfo) -> str:
    if info.default is PydanticUndefined and info.default_factory is None:
        return "(required)"
    value = getattr(model(), name)
    if isinstance(value, BaseModel):
        return "(its section)"
    dumped = value.model_dump() if isinstance(value, BaseModel) else value
    if dumped is None:
        return "`null`"
    if isinstance(dumped, bool):
        return f"`{str(dumped).lower()}`"
    return f"`{dumped}`"


def _cell(text: str) -> str:
    return text.replace("|", "\\|")


def section_table(model: type[BaseModel], prefix: str) -> list[str]:
    """The rows of one section: key, type, default, allowed values, meaning."""
    comments = field_comments(model)
    rows = ["| key | type | default | allowed | meaning |", "|---|---|---|---|---|"]
    nested: list[tuple[str, type[BaseModel]]] = []
    for name, info in model.model_fields.items():
        annotation = info.annotation
        if isinstance(annotation, type) and issubclass(annotation, BaseModel):
            nested.append((f"{prefix}.{name}", annotation))
            continue
        cells = [f"`{prefix}.{name}`", _type(annotation), _default(model, name, info),
                 _bounds(info), comments.get(name, "")]  # fmt: skip
        rows.append("| " + " | ".join(_cell(c) for c in cells) + " |")
    out = rows
    for path, sub in nested:
        doc = inspect.getdoc(sub) or ""
        out += ["", f"### `{path}`", "", doc.split("\n\n")[0].replace("\n", " "), "",
                *section_table(sub, path)]  # fmt: skip
    return out


def markdown() -> str:
    """The whole reference: one table per section, in the configuration's order."""
    from reacher_agent.config import Config

    lines: list[str] = []
    for name, info in Config.model_fields.items():
        model = info.annotation
        doc = inspect.getdoc(model) or ""
        lines += [f"## `{name}`", "", doc.split("\n\n")[0].replace("\n", " "), ""]
        lines += section_table(model, name)
        lines.append("")
    return "\n".join(lines)

"""JSON Schema (draft 2020-12) of the result records, derived from their type hints.

``python -m activeslam.results.schema`` rewrites the committed files in
``schema/``; a test checks they match the records.
"""

from __future__ import annotations

import dataclasses
import json
import types
import typing
from pathlib import Path
from typing import Any

from activeslam.results.records import SCHEMA_VERSION, EvaluationResult, ExplorationResult
from activeslam.results.serialize import json_name

__all__ = ["SCHEMAS", "json_schema", "write_schemas"]

SCHEMAS = {"evaluation": EvaluationResult, "exploration": ExplorationResult}
SCHEMA_DIR = Path(__file__).resolve().parent / "schema"
_SCALARS = {float: ["number", "null"], int: "integer", bool: "boolean", str: "string"}


def json_schema(cls: type) -> dict[str, Any]:
    """The JSON Schema of record ``cls`` (its nested records under ``$defs``)."""
    defs: dict[str, Any] = {}
    root = _object(cls, defs)
    root["properties"]["kind"] = {"const": cls.KIND}
    root["properties"]["schema_version"] = {"const": SCHEMA_VERSION}
    return {
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "title": f"activeslam {cls.__name__} (metrics.json)",
        **root,
        "$defs": dict(sorted(defs.items())),
    }


def _object(cls: type, defs: dict[str, Any]) -> dict[str, Any]:
    hints = typing.get_type_hints(cls)
    props, required = {}, []
    for f in dataclasses.fields(cls):
        props[json_name(f)] = _type(hints[f.name], defs)
        if not f.metadata.get("omit_none"):  # left out of JSON while None
            required.append(json_name(f))
    return {"type": "object", "properties": props, "required": required,
            "additionalProperties": False}  # fmt: skip


def _type(tp: Any, defs: dict[str, Any]) -> dict[str, Any]:
    origin, args = typing.get_origin(tp), typing.get_args(tp)
    if tp is Any:
        return {}
    if origin in (typing.Union, types.UnionType):
        return {"anyOf": [_type(a, defs) for a in args]}
    if tp is type(None):
        return {"type": "null"}
    if dataclasses.is_dataclass(tp):
        if tp.__name__ not in defs:
            defs[tp.__name__] = {}
            defs[tp.__name__] = _object(tp, defs)
        return {"$ref": f"#/$defs/{tp.__name__}"}
    if origin is tuple and args and args[-1] is not Ellipsis:
        items = [_type(a, defs) for a in args]
        return {"type": "array", "prefixItems": items, "minItems": len(items),
                "maxItems": len(items)}  # fmt: skip
    if origin in (list, tuple):
        return {"type": "array", "items": _type(args[0], defs) if args else {}}
    if origin is dict:
        return {"type": "object", "additionalProperties": _type(args[1], defs)}
    return {"type": _SCALARS[tp]}


def write_schemas(directory: Path = SCHEMA_DIR) -> list[Path]:
    """Write ``<name>.schema.json`` for every record in :data:`SCHEMAS`."""
    directory.mkdir(parents=True, exist_ok=True)
    paths = []
    for name, cls in SCHEMAS.items():
        path = directory / f"{name}.schema.json"
        path.write_text(json.dumps(json_schema(cls), indent=2) + "\n")
        paths.append(path)
    return paths


if __name__ == "__main__":  # pragma: no cover
    for p in write_schemas():
        print(f"wrote {p}")

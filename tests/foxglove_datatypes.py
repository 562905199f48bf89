"""How Foxglove Studio and Lichtblick read a channel's JSON schema, for the tests.

Their MCAP support (mcap-support's parseJsonSchema) turns a "jsonschema" channel's schema into
message datatypes, the field lists that message paths, plots and the panels' pickers use, and gives
up on the whole channel when it meets something it does not support. Its rules, as read from that
code and restated here:

- a schema is an object: "type": "object", and it must have "properties" (each property is a field);
- a property with a "oneOf" must be all numeric "const" alternatives (an enum: each becomes a
  named constant, the field an integer);
- otherwise its "type" must be one of boolean, string (no contentEncoding, or base64: bytes),
  number, integer (a float64 in Lichtblick, uint32 in older Foxglove), object (its own datatype,
  by the same rules) or array, whose "items" has one of those types (strings without a
  contentEncoding); a type list (["integer", "null"]), "null", a missing type or an array of
  arrays is refused. Everything else in the schema (required, patternProperties, additional
  properties, enum, pattern, minimum...) is not looked at.

`datatypes(schema, name)` returns {datatype name: {field: (type, is_array)}} or raises ValueError
with the reason Foxglove would give; `resolve(datatypes, name, path)` follows a message path's
field names (the part after the topic, e.g. "scores.0") to its field's (type, is_array).
"""

from __future__ import annotations

PRIMITIVES = {"boolean": "bool", "string": "string", "number": "float64", "integer": "integer"}


def datatypes(schema: dict, name: str) -> dict[str, dict[str, tuple[str, bool]]]:
    out: dict[str, dict[str, tuple[str, bool]]] = {}

    def visit(node: dict, type_name: str, where: str) -> None:
        if node.get("type") != "object":
            raise ValueError(f'{where or type_name}: expected "type": "object", got {node.get("type")!r}')
        if not isinstance(node.get("properties"), dict):
            raise ValueError(f"{where or type_name}: an object without properties")
        fields: dict[str, tuple[str, bool]] = {}
        for field, prop in node["properties"].items():
            at = f"{where}.{field}" if where else field
            if isinstance(prop.get("oneOf"), list):
                if not all(isinstance(alt.get("const"), (int, float)) for alt in prop["oneOf"]):
                    raise ValueError(f"{at}: oneOf alternatives must have number values")
                fields[field] = ("integer", False)
                continue
            kind = prop.get("type")
            if not isinstance(kind, str):
                raise ValueError(f"{at}: unsupported type {kind!r}")
            if kind == "string" and prop.get("contentEncoding") not in (None, "base64"):
                raise ValueError(f"{at}: unsupported contentEncoding {prop['contentEncoding']!r}")
            if kind == "string" and prop.get("contentEncoding") == "base64":
                fields[field] = ("uint8", True)
            elif kind in PRIMITIVES:
                fields[field] = (PRIMITIVES[kind], False)
            elif kind == "object":
                visit(prop, f"{type_name}.{field}", at)
                fields[field] = (f"{type_name}.{field}", False)
            elif kind == "array":
                items = prop.get("items")
                if not isinstance(items, dict):
                    raise ValueError(f"{at}: an array without items")
                item = items.get("type")
                if not isinstance(item, str):
                    raise ValueError(f"{at}: unsupported type {item!r} for array items")
                if item == "string" and items.get("contentEncoding") is not None:
                    raise ValueError(f"{at}: unsupported contentEncoding for array items")
                if item in PRIMITIVES:
                    fields[field] = (PRIMITIVES[item], True)
                elif item == "object":
                    visit(items, f"{type_name}.{field}", at)
                    fields[field] = (f"{type_name}.{field}", True)
                else:
                    raise ValueError(f"{at}: unsupported type {item!r} for array items")
            else:
                raise ValueError(f"{at}: unsupported type {kind!r}")
        out[type_name] = fields

    visit(schema, name, "")
    return out


def resolve(types: dict, name: str, path: str) -> tuple[str, bool]:
    """(type, is_array) of the field that `path` ("a.b.c") names in datatype `name`."""
    kind, is_array = name, False
    for field in path.split("."):
        if is_array or kind not in types:
            raise ValueError(f"{path}: {field!r} is inside a {'list' if is_array else kind}, not a message")
        if field not in types[kind]:
            raise ValueError(f"{path}: no field {field!r} in {kind} (fields: {sorted(types[kind])})")
        kind, is_array = types[kind][field]
    return kind, is_array

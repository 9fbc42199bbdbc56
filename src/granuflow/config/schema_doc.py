"""Markdown table of every config key (unit, default, allowed range) from the schema, for README."""

from __future__ import annotations

from granuflow.config import _resolve, load_schema


def _range(node: dict) -> str:
    if "allowed" in node:
        return node["allowed"]
    if "enum" in node:
        return " \\| ".join(map(str, node["enum"]))
    parts = []
    for kw, sym in (("minimum", ">="), ("exclusiveMinimum", ">"), ("maximum", "<="), ("exclusiveMaximum", "<")):
        if kw in node:
            parts.append(f"{sym} {node[kw]:g}" if isinstance(node[kw], float) else f"{sym} {node[kw]}")
    return ", ".join(parts) or node.get("type", "")


def rows(schema: dict, node: dict, prefix: str = ""):
    for key, sub in node.get("properties", {}).items():
        sub = _resolve(schema, sub)
        path = f"{prefix}{key}"
        if sub.get("type") == "object":
            yield from rows(schema, sub, path + ".")
            continue
        target = sub.get("items", sub) if sub.get("type") == "array" else sub
        default = sub.get("default", "required" if key in node.get("required", ()) else "unset")
        if isinstance(default, list):
            default = "[" + ", ".join(f"{v:g}" if isinstance(v, float) else str(v) for v in default) + "]"
        elif isinstance(default, float):
            default = f"{default:g}"
        desc = " ".join(str(sub.get("description", "")).split()).replace("|", "\\|")
        yield path, sub.get("unit", "-"), default, _range(target), desc


def markdown() -> str:
    schema = load_schema()
    out = ["| key | unit | default | allowed | meaning |", "|---|---|---|---|---|"]
    out += [f"| `{p}` | {u} | {d} | {r} | {m} |" for p, u, d, r, m in rows(schema, schema)]
    return "\n".join(out) + "\n"


if __name__ == "__main__":
    print(markdown(), end="")

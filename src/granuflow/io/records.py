"""JSON records (manifests, completion markers, the records beside tables), read with one error shape."""

from __future__ import annotations

import json
from pathlib import Path

from granuflow.errors import GranuflowError


def read_json_record(path: str | Path, missing: str, redo: str, error: type[GranuflowError] = GranuflowError) -> dict:
    """The JSON object in ``path``.

    ``missing`` is the whole message when the file does not exist; ``redo`` (what to run again) ends the
    message when it is unreadable, not JSON or not an object. Every message names the file."""
    path = Path(path)
    try:
        data = json.loads(path.read_text())
    except FileNotFoundError:
        raise error(missing) from None
    except json.JSONDecodeError as exc:
        raise error(f"{path}: not valid JSON ({exc.msg}, line {exc.lineno}); {redo}") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise error(f"{path}: cannot read ({getattr(exc, 'strerror', None) or exc}); {redo}") from None
    if not isinstance(data, dict):
        raise error(f"{path}: not a record (a JSON object); {redo}")
    return data

"""What the Rust extension asks of Python."""

import json
from typing import Any, Mapping


def _plain(value: Any) -> Any:
    """numpy arrays and scalars as lists and numbers, for JSON."""
    tolist = getattr(value, "tolist", None)
    if callable(tolist):
        return tolist()
    raise TypeError(f"{value!r} is not a number, a text, a list or a mapping")


def config_json(config: Mapping[str, Any]) -> str:
    """The configuration keywords as JSON (numpy values as plain ones; NaN refused)."""
    try:
        return json.dumps(dict(config), default=_plain, allow_nan=False)
    except (TypeError, ValueError) as e:
        from ._errors import ConfigError

        raise ConfigError(f"configuration keywords: {e}") from None

"""Typed access to parsed YAML mappings that fails with one-line errors naming the field.

Every accessor raises :class:`armtable.planners.fileio.InputError` ``"<file>: <field path>: <reason>"``,
the field path written like ``methods[2].max_orders``.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from armtable.planners.fileio import InputError, json_number
from armtable.planners.fileio import short_repr as _short

__all__ = ["MAX_INTEGER", "MAX_NUMBER", "Fields"]

#: Largest number a suite field may hold (s, rad, m: beyond it a value is damage, not a setting).
MAX_NUMBER = 1e9
#: Largest integer a suite field may hold (counts such as max_orders; seeds have their own bound).
MAX_INTEGER = 10**9


class Fields:
    """A mapping read from ``source`` at field path ``path``; unknown keys are an error."""

    def __init__(self, data: Any, source: str, path: str, allowed: Sequence[str]) -> None:
        if not isinstance(data, dict):
            raise InputError(source, path or "(top level)", f"expected a mapping, got {_kind(data)}")
        self.data, self.source, self.path = data, source, path
        unknown = [str(k) for k in data if k not in allowed]
        if unknown:
            raise self.error(unknown[0], f"unknown field; known: {', '.join(allowed)}")

    def name(self, key: str) -> str:
        """The field path of ``key``."""
        return f"{self.path}.{key}" if self.path else key

    def error(self, key: str, reason: str) -> InputError:
        return InputError(self.source, self.name(key), reason)

    def get(self, key: str, default: Any = None) -> Any:
        return self.data.get(key, default)

    def string(self, key: str, default: str | None = None) -> str:
        value = self.data.get(key, default)
        if value is None:
            raise self.error(key, "missing")
        if not isinstance(value, str) or not value.strip():
            raise self.error(key, f"expected a non-empty string, got {_short(value)}")
        return value

    def boolean(self, key: str, default: bool) -> bool:
        value = self.data.get(key, default)
        if not isinstance(value, bool):
            raise self.error(key, f"expected true or false, got {_short(value)}")
        return value

    def number(self, key: str, default: float | None, *, maximum: float = MAX_NUMBER) -> float | None:
        """A finite number in ``(0, maximum]``, or ``default`` when absent."""
        value = self.data.get(key, default)
        if value is None:
            return None
        value = self._finite(key, value)
        if value <= 0:
            raise self.error(key, f"must be > 0, got {value:g}")
        if value > maximum:
            raise self.error(key, f"must be <= {maximum:g}, got {value:g}")
        return value

    def real(self, key: str, *, bound: float = MAX_NUMBER) -> float:
        """A finite number with ``|x| <= bound`` (its finer range is the caller's to check)."""
        value = self._finite(key, self.data.get(key))
        if abs(value) > bound:
            raise self.error(key, f"{value:g} is beyond the sane magnitude {bound:g}")
        return value

    def _finite(self, key: str, value: Any) -> float:
        try:
            return json_number(value)
        except ValueError as e:
            raise self.error(key, str(e)) from None

    def integer(self, key: str, default: int | None, *, minimum: int = 0, maximum: int = MAX_INTEGER) -> int | None:
        value = self.data.get(key, default)
        if value is None:
            return None
        if isinstance(value, bool) or not isinstance(value, int):
            raise self.error(key, f"expected an integer, got {_short(value)}")
        if not minimum <= value <= maximum:
            raise self.error(key, f"must be in [{minimum}, {maximum}], got {_short(value)}")
        return value

    def integers(self, key: str, default: Sequence[int] | None = None, *, minimum: int = 0,
                 maximum: int = MAX_INTEGER) -> tuple[int, ...]:  # fmt: skip
        """An integer or a non-empty list of distinct integers, as a tuple."""
        value = self.data.get(key, default)
        if value is None:
            raise self.error(key, "missing")
        values = value if isinstance(value, list | tuple) else [value]
        if not values:
            raise self.error(key, "empty list")
        for v in values:
            if isinstance(v, bool) or not isinstance(v, int):
                raise self.error(key, f"expected integers, got {_short(v)}")
            if not minimum <= v <= maximum:
                raise self.error(key, f"must be in [{minimum}, {maximum}], got {_short(v)}")
        if len(set(values)) != len(values):
            raise self.error(key, f"repeated values in {list(values)}")
        return tuple(values)

    def items(self, key: str) -> list[tuple[str, Any]]:
        """A non-empty list: ``(field path of the item, item)`` pairs."""
        value = self.data.get(key)
        if value is None:
            raise self.error(key, "missing")
        if not isinstance(value, list) or not value:
            raise self.error(key, f"expected a non-empty list, got {_kind(value)}")
        return [(f"{self.name(key)}[{i}]", v) for i, v in enumerate(value)]


def _kind(value: Any) -> str:
    if isinstance(value, list):
        return "an empty list" if not value else "a list"
    return repr(value) if isinstance(value, str | int | float | bool) or value is None else type(value).__name__

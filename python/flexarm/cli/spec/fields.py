"""The schema language of run specifications: reading the TOML file, `SpecError`, field
types (`Field` and its constructors), tables and kind-selected tables."""

from __future__ import annotations

import dataclasses
import difflib
import json
import math
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10: the same parser as the `tomli` package
    import tomli as tomllib  # type: ignore[no-redef]

from flexarm.errors import SpecError


# -------------------------------------------------------------------------------------------
# Reading
# -------------------------------------------------------------------------------------------
def read_spec(path: str | Path) -> dict[str, Any]:
    """The parsed TOML document; `SpecError('')` if the file cannot be read or parsed."""
    try:
        data = Path(path).read_bytes()
    except OSError as exc:
        raise SpecError("", f"cannot read the spec: {exc.strerror or exc}") from exc
    try:
        return tomllib.loads(data.decode("utf-8"))
    except UnicodeDecodeError as exc:
        raise SpecError("", f"not a UTF-8 text file ({exc.reason} at byte {exc.start})") from exc
    except tomllib.TOMLDecodeError as exc:
        raise SpecError("", f"invalid TOML: {exc}") from exc
    except RecursionError as exc:
        # tomllib parses nested arrays and tables recursively.
        raise SpecError("", "invalid TOML: arrays or tables nested too deeply") from exc


# -------------------------------------------------------------------------------------------
# Field types
# -------------------------------------------------------------------------------------------
def show(value: Any) -> str:
    """A value as it is written in TOML, for error messages."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, dict):
        inner = ", ".join(f"{k} = {show(v)}" for k, v in value.items())
        return "{" + inner + "}"
    if isinstance(value, list):
        text = "[" + ", ".join(show(v) for v in value) + "]"
        return text if len(text) <= 60 else text[:57] + "...]"
    return repr(value)


def _kind_name(value: Any) -> str:
    if isinstance(value, bool):
        return "a boolean"
    if isinstance(value, int):
        return "an integer"
    if isinstance(value, float):
        return "a number"
    if isinstance(value, str):
        return "a string"
    if isinstance(value, list):
        return "a list"
    if isinstance(value, dict):
        return "a table"
    return type(value).__name__


def _got(value: Any) -> str:
    kind = _kind_name(value)
    if isinstance(value, dict | list) or kind in ("a string", "a boolean"):
        return f"{show(value)} ({kind})"
    return show(value)


def is_number(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


@dataclasses.dataclass(frozen=True)
class Field:
    """One accepted key: its `check(value, key) -> value`, default and documentation.

    `required=True` fields have no default. `expected` describes the accepted values in
    error messages ("a number > 0"). `model_default` is the default the model itself applies
    when the key is absent (from the Rust schema; validation leaves such keys `None`, so that a
    preset keeps its own values).
    """

    check: Callable[[Any, str], Any]
    expected: str
    required: bool = False
    default: Any = None
    doc: str = ""
    model_default: Any = None


def _fail(key: str, expected: str, value: Any) -> SpecError:
    return SpecError(key, f"expected {expected}, got {_got(value)}")


def number(
    gt: float | None = None, ge: float | None = None, le: float | None = None, **kw: Any
) -> Field:
    """A finite real number (TOML integer or float) with optional bounds."""
    parts = []
    if gt is not None:
        parts.append(f"> {show(gt)}")
    if ge is not None:
        parts.append(f">= {show(ge)}")
    if le is not None:
        parts.append(f"<= {show(le)}")
    expected = "a number" + (" " + " and ".join(parts) if parts else "")

    def check(value: Any, key: str) -> float:
        ok = is_number(value) and math.isfinite(value)
        ok = ok and (gt is None or value > gt) and (ge is None or value >= ge)
        ok = ok and (le is None or value <= le)
        if not ok:
            raise _fail(key, expected, value)
        return float(value)

    return Field(check, expected, **kw)


def integer(ge: int | None = None, **kw: Any) -> Field:
    expected = "an integer" + (f" >= {ge}" if ge is not None else "")

    def check(value: Any, key: str) -> int:
        if not (isinstance(value, int) and not isinstance(value, bool)) or (
            ge is not None and value < ge
        ):
            raise _fail(key, expected, value)
        return int(value)

    return Field(check, expected, **kw)


def boolean(**kw: Any) -> Field:
    def check(value: Any, key: str) -> bool:
        if not isinstance(value, bool):
            raise _fail(key, "true or false", value)
        return value

    return Field(check, "true or false", **kw)


def choice(options: tuple[str, ...], **kw: Any) -> Field:
    expected = "one of " + ", ".join(json.dumps(o) for o in options)

    def check(value: Any, key: str) -> str:
        if not isinstance(value, str) or value not in options:
            raise _fail(key, expected, value)
        return value

    return Field(check, expected, **kw)


def string(**kw: Any) -> Field:
    def check(value: Any, key: str) -> str:
        if not isinstance(value, str):
            raise _fail(key, "a string", value)
        return value

    return Field(check, "a string", **kw)


def number_list(
    length: int | None = None, ge: float | None = None, nonempty: bool = True, **kw: Any
) -> Field:
    """A list of finite numbers (`length` fixed if given; entries >= `ge`)."""
    expected = "a list of " + (f"{length} " if length else "") + "numbers"
    if ge is not None:
        expected += f" >= {show(ge)}"

    def check(value: Any, key: str) -> list[float]:
        ok = isinstance(value, list) and (len(value) > 0 or not nonempty)
        ok = ok and all(is_number(v) and math.isfinite(v) for v in value)
        ok = ok and (length is None or len(value) == length)
        ok = ok and (ge is None or all(v >= ge for v in value))
        if not ok:
            raise _fail(key, expected, value)
        return [float(v) for v in value]

    return Field(check, expected, **kw)


def number_or_list(ge: float | None = None, **kw: Any) -> Field:
    expected = "a number or a list of numbers" + (f" >= {show(ge)}" if ge is not None else "")
    inner = number_list(ge=ge)

    def check(value: Any, key: str) -> float | list[float]:
        if is_number(value) and math.isfinite(value) and (ge is None or value >= ge):
            return float(value)
        if isinstance(value, list):
            try:
                return inner.check(value, key)
            except SpecError:
                pass
        raise _fail(key, expected, value)

    return Field(check, expected, **kw)


def kept_rollouts(**kw: Any) -> Field:
    """A count `k >= 0` or a list of distinct rollout indices `>= 0` (checked against the
    batch size when the batch is known)."""
    expected = "an integer >= 0 or a list of distinct integers >= 0"

    def check(value: Any, key: str) -> int | list[int]:
        def whole(v: Any) -> bool:
            return isinstance(v, int) and not isinstance(v, bool) and v >= 0

        if whole(value):
            return int(value)
        if isinstance(value, list) and all(whole(v) for v in value):
            if len(set(value)) == len(value):
                return [int(v) for v in value]
        raise _fail(key, expected, value)

    return Field(check, expected, **kw)


def matrix(**kw: Any) -> Field:
    """A matrix as a list of equal-length rows, or a list of numbers (a diagonal)."""
    expected = "a list of numbers (a diagonal) or a list of equal-length rows of numbers"

    def check(value: Any, key: str) -> list[float] | list[list[float]]:
        if isinstance(value, list) and value:
            if all(is_number(v) and math.isfinite(v) for v in value):
                return [float(v) for v in value]
            if all(isinstance(r, list) and r for r in value):
                rows = value
                if len({len(r) for r in rows}) == 1 and all(
                    is_number(v) and math.isfinite(v) for r in rows for v in r
                ):
                    return [[float(v) for v in r] for r in rows]
        raise _fail(key, expected, value)

    return Field(check, expected, **kw)


NAMED_STATES = ("upright", "hanging")


def state(**kw: Any) -> Field:
    """A named equilibrium (`upright`, `hanging`) or an explicit state (list of numbers);
    the length is checked against the model in `resolve`."""
    expected = 'a state: "upright", "hanging" or a list of numbers'

    def check(value: Any, key: str) -> str | list[float]:
        if isinstance(value, str) and value in NAMED_STATES:
            return value
        if (
            isinstance(value, list)
            and value
            and all(is_number(v) and math.isfinite(v) for v in value)
        ):
            return [float(v) for v in value]
        raise _fail(key, expected, value)

    return Field(check, expected, **kw)


def string_list(**kw: Any) -> Field:
    def check(value: Any, key: str) -> list[str]:
        if not (isinstance(value, list) and value and all(isinstance(v, str) for v in value)):
            raise _fail(key, "a non-empty list of strings", value)
        return list(value)

    return Field(check, "a non-empty list of strings", **kw)


def table(fields: Mapping[str, Field], **kw: Any) -> Field:
    """A nested (inline) table with its own fields."""

    def check(value: Any, key: str) -> dict[str, Any]:
        if not isinstance(value, dict):
            raise _fail(key, "a table", value)
        return check_table(value, fields, key)

    return Field(check, "a table", **kw)


def check_table(raw: Mapping[str, Any], fields: Mapping[str, Field], prefix: str) -> dict:
    """Checks `raw` against `fields`: unknown keys, missing required keys, each value."""
    for key in raw:
        if key not in fields:
            raise unknown_key(join(prefix, key), key, fields)
    out: dict[str, Any] = {}
    for name, field in fields.items():
        full = join(prefix, name)
        if name in raw:
            out[name] = field.check(raw[name], full)
        elif field.required:
            raise SpecError(full, f"missing required key (expected {field.expected})")
        else:
            out[name] = field.default
    return out


def join(prefix: str, key: str) -> str:
    return f"{prefix}.{key}" if prefix else key


def unknown_key(full: str, key: str, accepted: Mapping[str, Any] | list[str]) -> SpecError:
    names = list(accepted)
    close = difflib.get_close_matches(key, names, n=1)
    hint = f" (did you mean '{close[0]}'?)" if close else ""
    listed = ", ".join(names) if names else "none"
    return SpecError(full, f"unknown key{hint}; accepted keys: {listed}")


def _kinded(
    raw: Mapping[str, Any],
    prefix: str,
    kinds: Mapping[str, Mapping[str, Field]],
    common: Mapping[str, Field] | None = None,
    default: str | None = None,
) -> dict[str, Any]:
    """A section with a `kind` key that selects its other fields."""
    kind_field = choice(tuple(kinds), required=default is None, default=default)
    kind = kind_field.check(raw["kind"], join(prefix, "kind")) if "kind" in raw else default
    if kind is None:
        raise SpecError(
            join(prefix, "kind"), f"missing required key (expected {kind_field.expected})"
        )
    fields = {"kind": kind_field, **(common or {}), **kinds[kind]}
    for key in raw:
        if key not in fields:
            other = [k for k, f in kinds.items() if key in f]
            if other:
                raise SpecError(
                    join(prefix, key),
                    f"not accepted with kind = {json.dumps(kind)} (it belongs to kind = "
                    f"{json.dumps(other[0])}); accepted keys: {', '.join(fields)}",
                )
            raise unknown_key(join(prefix, key), key, fields)
    return check_table(raw, fields, prefix)

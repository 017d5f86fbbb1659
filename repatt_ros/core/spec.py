"""One parameter's schema entry (:class:`Spec`) and the error of bad input (:class:`ParamError`).

Apart from :mod:`repatt_ros.core.params` so that the plugins' loader
(:mod:`repatt_ros.core.plugins`), which the parameter loading calls, can declare a plugin's
keys without importing the loading itself.
"""
from __future__ import annotations

from dataclasses import dataclass
import math
import re
from typing import Any, Callable


class ParamError(ValueError):
    """A parameter file or override is invalid; the message names the key."""


class _Unset:
    """The value of a :class:`Spec` field that is not given (``neutral``, ``default``)."""

    def __repr__(self) -> str:
        return "UNSET"


#: a :class:`Spec`'s ``neutral`` or ``default`` that is not given
UNSET = _Unset()


@dataclass(frozen=True)
class Spec:
    """Schema entry of one parameter.

    ``kind`` is ``float``, ``int``, ``bool``, ``str`` or ``list``; numbers must lie in
    ``[lo, hi]`` (``lo_open`` / ``hi_open`` make an end exclusive); strings must be
    one of ``choices``, or, where ``pattern`` (a regular expression) is given, match it
    whole (``pattern_text`` says in words what it allows).  A ``list`` is an increasing
    list of numbers > ``lo``, or, where ``item`` is given, a list of items each checked by
    ``item(value)`` (it returns the item's canonical form or raises ValueError saying what
    is wrong; ``item_text`` says in words what an item may be): a list with bad items is
    refused with one line per bad item, naming the key, its index and ``item_text``;
    ``None`` (a YAML key with no value) is the empty list.  Its value is a list of the
    canonical items (as :meth:`repatt_ros.core.params.Params.as_dict` and YAML hold it).

    ``neutral``: for a key added after experiment results were committed, the value that is
    the behaviour from before the key existed; at that value the key stays out of an
    experiment's config hash (``repatt_ros.tools.experiments.definitions.config_hash``), so
    the committed rows keep their hashes and a resumed sweep does not redo them.  Every key
    that changes a run and is added later must declare it (``test/tools/test_config_hash.py``
    fails otherwise, naming this file).  ``default``: the value when ``config/params.yaml``
    has no line for the key (a key without one must have its line there).
    """

    kind: type
    unit: str = ""
    lo: float = -math.inf
    hi: float = math.inf
    lo_open: bool = False
    hi_open: bool = False
    choices: tuple[str, ...] = ()
    pattern: str = ""
    pattern_text: str = ""
    neutral: Any = UNSET
    default: Any = UNSET
    item: Callable[[Any], Any] | None = None
    item_text: str = ""

    def describe(self) -> str:
        if self.kind is str and self.pattern:
            return self.pattern_text or f"a string matching {self.pattern}"
        if self.kind is str:
            return "one of " + ", ".join(self.choices)
        if self.kind is bool:
            return "true or false"
        if self.kind is list and self.item is not None:
            return f"a list of items, each {self.item_text}"
        if self.kind is list:
            return f"an increasing list of numbers > {self.lo:g}{' ' + self.unit if self.unit else ''}"
        lo = "(" if self.lo_open else "["
        hi = ")" if self.hi_open else "]"
        unit = f" {self.unit}" if self.unit else ""
        return f"{self.kind.__name__} in {lo}{self.lo:g}, {self.hi:g}{hi}{unit}"

    def check(self, key: str, value: Any) -> Any:
        """Return ``value`` converted to the schema type or raise ParamError naming ``key``."""
        allowed = self.describe()
        if self.kind is bool:
            if not isinstance(value, bool):
                raise ParamError(f"{key}: {value!r} is not allowed; expected {allowed}")
            return value
        if self.kind is str and self.pattern:
            if not isinstance(value, str) or re.fullmatch(self.pattern, value) is None:
                raise ParamError(f"{key}: {value!r} is not allowed; expected {allowed}")
            return value
        if self.kind is str:
            if not isinstance(value, str) or value not in self.choices:
                raise ParamError(f"{key}: {value!r} is not allowed; expected {allowed}")
            return value
        if self.kind is list and self.item is not None:
            return self._check_items(key, value)
        if self.kind is list:
            if isinstance(value, (int, float)) and not isinstance(value, bool):
                value = [value]
            ok = isinstance(value, (list, tuple)) and all(
                isinstance(v, (int, float)) and not isinstance(v, bool) and v > self.lo for v in value)
            if not ok or any(b <= a for a, b in zip(value, value[1:])):
                raise ParamError(f"{key}: {value!r} is not allowed; expected {allowed}")
            return tuple(float(v) for v in value)
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ParamError(f"{key}: {value!r} is not a number; expected {allowed}")
        if self.kind is int:
            if isinstance(value, float):
                if not value.is_integer():
                    raise ParamError(f"{key}: {value!r} is not an integer; expected {allowed}")
                value = int(value)
        else:
            value = float(value)
        if math.isnan(value):
            raise ParamError(f"{key}: NaN is not allowed; expected {allowed}")
        too_low = value <= self.lo if self.lo_open else value < self.lo
        too_high = value >= self.hi if self.hi_open else value > self.hi
        if too_low or too_high:
            raise ParamError(f"{key}: {value!r} is out of range; expected {allowed}")
        return value

    def _check_items(self, key: str, value: Any) -> list:
        """Return a list of ``item`` values checked (canonical); ParamError with one line per bad item."""
        if value is None:
            return []
        if not isinstance(value, (list, tuple)):
            raise ParamError(f"{key}: {value!r} is not a list; expected {self.describe()}")
        out, bad = [], []
        for i, entry in enumerate(value):
            try:
                out.append(self.item(entry))
            except ValueError as exc:
                bad.append(f"{key}[{i}] {exc}; {self.item_text}")
        if bad:
            raise ParamError("\n".join(bad))
        return out

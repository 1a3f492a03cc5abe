"""The search space of a tuning study: ``--space`` items parsed and checked.

Two forms, as on the command line:

* ``name=lo..hi`` a range of a numeric parameter, with ``:log`` (sampled on a
  log scale) or ``:int`` (whole numbers only; an integer parameter is always
  tuned over whole numbers);
* ``name=a,b,c`` a choice among the values of a parameter that is not a
  number (``layout``, ``reset_wait``, ``rvb_on_equal``).

A numeric parameter is always tuned over a range, never a list: a list of
numbers would hide from the sampler that 1.5 lies between 1 and 2.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from typing import Any, Mapping, Sequence

from ..errors import ParameterError
from ..params import Params, defaults, names, parse_value

#: Parameters with an option of their own (``--rule``, ``--robots``), or a list
#: (``state_units``), which a search space cannot hold.
NOT_TUNABLE = ("rule", "robots", "state_units")

_RANGE = re.compile(r"^\s*([^.\s][^\s]*?)\s*\.\.\s*([^\s:]+)\s*(?::\s*(\w+)\s*)?$")
_ALLOWED = "allowed: name=lo..hi, name=lo..hi:log, name=lo..hi:int, or name=a,b,c for a parameter that is not a number"


@dataclass(frozen=True)
class Dimension:
    """One tuned parameter.

    Attributes
    ----------
    name : str
        The parameter's MODEL.md name.
    kind : str
        ``float``, ``int`` or ``categorical``.
    low, high : float or int or None
        The range's ends, both included (numeric kinds).
    log : bool
        Sample the range on a log scale.
    choices : tuple
        The values of a categorical dimension.
    """

    name: str
    kind: str
    low: Any = None
    high: Any = None
    log: bool = False
    choices: tuple = ()

    def distribution(self):
        """The matching :mod:`optuna.distributions` object."""
        from optuna.distributions import CategoricalDistribution, FloatDistribution, IntDistribution

        if self.kind == "categorical":
            return CategoricalDistribution(list(self.choices))
        if self.kind == "int":
            return IntDistribution(int(self.low), int(self.high), log=self.log)
        return FloatDistribution(float(self.low), float(self.high), log=self.log)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready, for the study's record."""
        if self.kind == "categorical":
            return {"name": self.name, "kind": self.kind, "choices": list(self.choices)}
        return {"name": self.name, "kind": self.kind, "low": self.low, "high": self.high, "log": self.log}

    def describe(self) -> str:
        """As written on the command line."""
        if self.kind == "categorical":
            return f"{self.name}=" + ",".join(str(c).lower() if isinstance(c, bool) else str(c)
                                              for c in self.choices)
        mod = ":log" if self.log else (":int" if self.kind == "int" else "")
        return f"{self.name}={self.low:g}..{self.high:g}{mod}"


def _numeric(name: str) -> str | None:
    """``int`` or ``float`` for a numeric parameter, else None (from its default's type)."""
    default = defaults().get(name)
    if isinstance(default, bool) or default is None:
        return None
    if isinstance(default, int):
        return "int"
    if isinstance(default, float):
        return "float"
    return None


def parse_dimension(text: str) -> Dimension:
    """One ``--space`` item as a :class:`Dimension` (not yet checked against a scenario).

    Raises
    ------
    ParameterError
        For an unknown parameter, a malformed item, an empty or backward
        range, a bad modifier, or a list given for a numeric parameter.
    """
    if "=" not in text:
        raise ParameterError("--space", text, _ALLOWED)
    name, spec = (s.strip() for s in text.split("=", 1))
    if name not in names():
        raise ParameterError(name, spec, f"unknown parameter; known: {', '.join(n for n in names() if n not in NOT_TUNABLE)}")
    if name in NOT_TUNABLE:
        how = {"rule": "--rule", "robots": "--robots", "state_units": "a scenario"}[name]
        raise ParameterError(name, spec, f"not tunable; set it with {how}")
    if not spec:
        raise ParameterError(name, spec, "an empty space; " + _ALLOWED)
    numeric = _numeric(name)
    if ".." in spec:
        if numeric is None:
            raise ParameterError(name, spec, f"{name} is not a number, so it has no range; allowed: a list of values, e.g. {name}=a,b")
        m = _RANGE.match(spec)
        if not m:
            raise ParameterError(name, spec, _ALLOWED)
        lo, hi = (_number(name, m.group(i), spec) for i in (1, 2))
        mod = (m.group(3) or "").lower()
        if mod not in ("", "log", "int"):
            raise ParameterError(name, spec, f"unknown modifier :{mod}; allowed: :log or :int")
        if not lo < hi:
            raise ParameterError(name, spec, "an empty range; allowed: lo..hi with lo < hi")
        kind = "int" if numeric == "int" or mod == "int" else "float"
        if kind == "int":
            if not (float(lo).is_integer() and float(hi).is_integer()):
                raise ParameterError(name, spec, "the ends of an integer range must be whole numbers")
            lo, hi = int(lo), int(hi)
        else:
            lo, hi = float(lo), float(hi)
        if mod == "log" and lo <= 0:
            raise ParameterError(name, spec, "a :log range must lie above 0")
        return Dimension(name, kind, lo, hi, log=mod == "log")
    if numeric is not None:
        raise ParameterError(name, spec, f"{name} is a number: tune it over a range, "
                             f"e.g. {name}=lo..hi (with :log or :int), not a list of values")
    parts = [s.strip() for s in spec.split(",")]
    if any(not p for p in parts):
        raise ParameterError(name, spec, "an empty value in the list; allowed: name=a,b,c")
    values = tuple(parse_value(name, p) for p in parts)
    if len(set(values)) != len(values):
        raise ParameterError(name, spec, "a value listed twice; allowed: distinct values")
    if len(values) < 2:
        raise ParameterError(name, spec, "one value is no choice; allowed: two or more, or --set for one")
    return Dimension(name, "categorical", choices=values)


def _number(name: str, text: str, spec: str) -> float:
    if not text.strip().isascii():  # float() takes other scripts' digits, which nobody types on purpose
        raise ParameterError(name, spec, f"{text!r} is not a number in ASCII digits; " + _ALLOWED)
    try:
        v = float(text)
    except ValueError:
        raise ParameterError(name, spec, f"{text!r} is not a number; " + _ALLOWED) from None
    if not math.isfinite(v):
        raise ParameterError(name, spec, "the ends of a range must be finite numbers")
    return v


def parse_space(items: Sequence[str] | Sequence[Dimension]) -> tuple[Dimension, ...]:
    """Every ``--space`` item; a parameter named twice is an error.

    Parameters
    ----------
    items : sequence of str or Dimension
        ``name=lo..hi[:log|:int]`` or ``name=a,b`` items (or dimensions already parsed).
    """
    dims = tuple(d if isinstance(d, Dimension) else parse_dimension(d) for d in items)
    if not dims:
        raise ParameterError("space", [], "nothing to tune; allowed: one or more --space name=lo..hi")
    seen: set[str] = set()
    for d in dims:
        if d.name in seen:
            raise ParameterError(d.name, d.describe(), "named twice in --space; allowed: each parameter once")
        seen.add(d.name)
    return dims


def check_space(dims: Sequence[Dimension], base: Params, fixed: Mapping[str, Any]) -> None:
    """Check that every corner of the space is a valid point of ``base``.

    Each end of each range (and each choice) is tried on ``base`` with the
    other dimensions at their own first value, so a range that leaves a
    parameter's allowed values (``ke_base=10..200``) is refused before anything
    runs, naming the parameter and the value.

    Raises
    ------
    ParameterError
        For a parameter both fixed (``--set``) and tuned, or a value the
        model does not allow.
    """
    for d in dims:
        if d.name in fixed:
            raise ParameterError(d.name, d.describe(), "both fixed with --set and tuned with --space; allowed: one of them")
    first = {d.name: (d.choices[0] if d.kind == "categorical" else d.low) for d in dims}
    for d in dims:
        for value in (d.choices if d.kind == "categorical" else (d.low, d.high)):
            try:
                base.replace(**{**first, d.name: value})
            except ParameterError as exc:
                raise ParameterError(d.name, d.describe(), f"{value!r} is not allowed: {exc.allowed}") from None

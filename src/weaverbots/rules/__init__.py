"""Decision rules: what a robot chooses at the end of its scan (MODEL.md section 5).

A rule is a function ``choose(values, rng, params) -> int``:

* ``values``: the snapshot ``V_i = U_i * N_i`` the robot scanned, a read-only
  ``float64`` array indexed by object (object ``i`` sits at ``360 * i / N``
  degrees);
* ``rng``: the trial's :class:`~weaverbots.rng.TrialRandom`, the only source
  of randomness a rule may use (``rng.random()``, ``rng.below(k)``,
  ``rng.choice(seq)``);
* ``params``: the trial's :class:`~weaverbots.params.Params` (for ``alpha``,
  ``ke_base`` and the variants);

and returns the index of the object to move to. Add your own with
:func:`register_rule` and use it by name everywhere a rule is named::

    import weaverbots

    @weaverbots.register_rule("nearest-lifted")
    def nearest_lifted(values, rng, params):
        ...
        return index
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable

from ..errors import RuleError

ChooseFn = Callable[..., int]


@dataclass(frozen=True)
class Rule:
    """A registered decision rule.

    Attributes
    ----------
    name : str
        The name users give (``--rule NAME``, ``Params(rule=NAME)``).
    choose : callable
        ``choose(values, rng, params) -> int``, run by the reference engine.
    kernel : object or None
        The compiled kernel the fast engine runs (see
        :mod:`weaverbots.rules.compiled`), or None when the rule is plain Python
        (the fast engine then falls back to the reference engine).
    builtin : bool
        True for the paper's four rules.
    description : str
        One line for listings.
    """

    name: str
    choose: ChooseFn
    kernel: Any = None
    builtin: bool = False
    description: str = ""


class RuleRegistry:
    """Name -> :class:`Rule`. One registry per process, :data:`registry`."""

    def __init__(self) -> None:
        self._rules: dict[str, Rule] = {}

    def register(
        self,
        name: str,
        choose: ChooseFn,
        *,
        kernel: Any = None,
        description: str = "",
        builtin: bool = False,
        replace: bool = False,
    ) -> Rule:
        """Register ``choose`` (and its compiled ``kernel``) under ``name``.

        :func:`register_rule`, :func:`weaverbots.rules.compiled.kernel_rule`
        and :func:`weaverbots.rules.memory.memory_rule` are the ways a user
        registers a rule; they call this.

        Parameters
        ----------
        name : str
            A word without spaces, commas, ``=`` or brackets.
        choose : callable
            ``choose(values, rng, params) -> int``, run by the reference engine.
        kernel : optional
            The compiled kernel the fast engine runs; given as its own
            ``choose``, the reference engine runs it through its Python twin.
        description : str
            One line for listings (default: the first line of ``choose``'s docstring).
        builtin : bool
            One of the package's own rules, which a user cannot replace.
        replace : bool
            Replace a user's rule already registered under ``name`` (else an error).

        Returns
        -------
        Rule
            The registered rule.
        """
        if not isinstance(name, str) or not name or any(c.isspace() or c in ",=[]" for c in name):
            raise RuleError(f"rule name {name!r} is not allowed; use a word without spaces, commas, '=' or brackets")
        if name in self._rules and not replace:
            if self._rules[name].builtin:
                raise RuleError(f"rule name {name!r} is one of the paper's rules and cannot be replaced")
            raise RuleError(f"rule {name!r} is already registered; pass replace=True to replace it")
        if not callable(choose):
            raise RuleError(f"rule {name!r}: choose must be callable")
        if kernel is not None and choose is kernel:
            # a kernel given as its own choose: the reference engine runs its Python
            # twin, the same kernel on the same stream (weaverbots.rules.compiled)
            from .compiled import kernel_choose

            choose = kernel_choose(kernel)
        rule = Rule(name, choose, kernel, builtin, description or (choose.__doc__ or "").strip().split("\n")[0])
        self._rules[name] = rule
        return rule

    def get(self, name: str) -> Rule:
        """The rule registered under ``name``; an unknown name is a :class:`~weaverbots.errors.RuleError`.

        Parameters
        ----------
        name : str
            The rule's name.
        """
        try:
            return self._rules[name]
        except KeyError:
            raise RuleError(f"rule: {name!r} is not a known rule; known: {', '.join(self.names())}") from None

    def unregister(self, name: str) -> None:
        """Remove a user's rule (the paper's rules stay); an unknown name is no error.

        Parameters
        ----------
        name : str
            The rule's name.
        """
        if name in self._rules and self._rules[name].builtin:
            raise RuleError(f"rule {name!r} is one of the paper's rules and cannot be removed")
        self._rules.pop(name, None)

    def names(self) -> list[str]:
        """Every registered rule's name, in the order they were registered."""
        return list(self._rules)

    def __contains__(self, name: object) -> bool:
        return name in self._rules

    def __iter__(self):
        return iter(self._rules.values())


registry = RuleRegistry()


def register_rule(name: str, choose: ChooseFn | None = None, *, kernel: Any = None,
                  description: str = "", replace: bool = False):
    """Register a decision rule under ``name``; usable as a decorator.

    Parameters
    ----------
    name : str
        The rule's name.
    choose : callable, optional
        ``choose(values, rng, params) -> int``. Omit to use as a decorator.
    kernel : optional
        A compiled kernel for the fast engine, with ``choose`` its Python twin
        (it is then up to you that the two draw alike). To register a compiled
        rule, use :func:`weaverbots.rules.compiled.kernel_rule`: it builds the
        twin from the kernel.
    description : str
        One line shown by listings (default: the first line of the docstring).
    replace : bool
        Allow replacing a user rule of the same name.
    """
    if choose is None:
        def deco(fn: ChooseFn) -> ChooseFn:
            registry.register(name, fn, kernel=kernel, description=description, replace=replace)
            return fn

        return deco
    registry.register(name, choose, kernel=kernel, description=description, replace=replace)
    return choose


from . import builtin as _builtin  # noqa: E402,F401  (registers the paper's rules)
from . import adaptive as _adaptive  # noqa: E402,F401  (registers the rules beyond the paper)

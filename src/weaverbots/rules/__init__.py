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

import json
from dataclasses import dataclass
from pathlib import Path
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
        ``choose(values, rng, params) -> int``, run by the reference engine
        (for a user's rule, wrapped by :mod:`weaverbots.rules.usercode`).
    kernel : object or None
        The compiled kernel the fast engine runs (see
        :mod:`weaverbots.rules.compiled`), or None when the rule is plain Python
        (the fast engine then falls back to the reference engine).
    builtin : bool
        True for the paper's four rules.
    description : str
        One line for listings.
    shipped : bool
        True for weaverbots' own rules: the paper's four and the adaptive
        ones. They are never replaced or removed, and their code is not wrapped.
    identity : str
        What the results store keys the rule's points by besides their
        parameters: empty for weaverbots' own rules, else the user's code
        (a plugin's file name and a digest of its source, or the file a rule
        was defined in and its digest), so that a stored point is never taken
        for another code's under the same name.
    """

    name: str
    choose: ChooseFn
    kernel: Any = None
    builtin: bool = False
    description: str = ""
    shipped: bool = False
    identity: str = ""


def _own(name: str) -> RuleError:
    return RuleError(f"rule name {name!r} is one of weaverbots' own rules (the paper's four and the adaptive "
                     "ones), which are never replaced: results stored under it must stay its own; allowed: "
                     "a rule under a new name")


class RuleRegistry:
    """Name -> :class:`Rule`. One registry per process, :data:`registry`.

    Every rule registered after weaverbots' own (:meth:`seal`) is the user's:
    its ``choose`` is wrapped (:func:`weaverbots.rules.usercode.guard`) so that
    whatever fails in it says the rule, the event, the file and the line.
    """

    def __init__(self) -> None:
        self._rules: dict[str, Rule] = {}
        self._sealed = False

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
        registers a rule; they call this. Once the registry is sealed (at
        import), a rule is a user's: its ``choose`` is wrapped so that its
        failures name it, and it gets the identity of its code.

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
            One of the paper's four rules (registered before the seal).
        replace : bool
            Replace a user's rule already registered under ``name`` (else an
            error; weaverbots' own rules are never replaced).

        Returns
        -------
        Rule
            The registered rule.
        """
        if not isinstance(name, str) or not name or any(c.isspace() or c in ",=[]" for c in name):
            raise RuleError(f"rule name {name!r} is not allowed; use a word without spaces, commas, '=' or brackets")
        if name in self._rules and self._rules[name].shipped:
            raise _own(name)
        if name in self._rules and not replace:
            raise RuleError(f"rule {name!r} is already registered; pass replace=True to replace it")
        if not callable(choose):
            raise RuleError(f"rule {name!r}: choose must be callable")
        if kernel is not None and choose is kernel:
            # a kernel given as its own choose: the reference engine runs its Python
            # twin, the same kernel on the same stream (weaverbots.rules.compiled)
            from .compiled import kernel_choose

            choose = kernel_choose(kernel)
        description = description or (choose.__doc__ or "").strip().split("\n")[0]
        if not self._sealed:  # weaverbots' own, registered at import
            rule = Rule(name, choose, kernel, builtin, description, shipped=True)
        else:
            from .usercode import code_digest, guard

            wrapped = guard(name, choose)
            path = wrapped.code.path
            identity = f"{Path(path).name if path else name}:{code_digest(path, choose)}"
            rule = Rule(name, wrapped, kernel, False, description, identity=identity)
        self._rules[name] = rule
        return rule

    def seal(self) -> None:
        """Mark the rules registered so far as weaverbots' own (done once, at import)."""
        self._sealed = True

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
        """Remove a user's rule (weaverbots' own stay).

        Parameters
        ----------
        name : str
            The rule's name (an unknown one is no error).
        """
        if name in self._rules and self._rules[name].shipped:
            raise RuleError(f"rule {name!r} is one of weaverbots' own rules and cannot be removed")
        self._rules.pop(name, None)

    def snapshot(self) -> dict[str, Rule]:
        """The rules as they are now, for :meth:`restore`."""
        return dict(self._rules)

    def restore(self, rules: dict[str, Rule]) -> None:
        """Put back the rules of a :meth:`snapshot` exactly (a plugin that failed half-way).

        Parameters
        ----------
        rules : dict of str to Rule
            What :meth:`snapshot` returned.
        """
        self._rules = dict(rules)

    def set_identity(self, name: str, identity: str) -> Rule:
        """Give a user's rule the identity its code has (a plugin file's name and source digest).

        Parameters
        ----------
        name : str
            The user's rule.
        identity : str
            ``FILE:DIGEST``: its file's name (the rule's, without a file) and a digest of its code.
        """
        import dataclasses

        rule = self._rules[name]
        if rule.shipped:
            raise _own(name)
        rule = self._rules[name] = dataclasses.replace(rule, identity=identity)
        return rule

    def names(self) -> list[str]:
        """Every registered rule's name, in the order they were registered."""
        return list(self._rules)

    def __contains__(self, name: object) -> bool:
        return name in self._rules

    def __iter__(self):
        return iter(self._rules.values())


registry = RuleRegistry()

#: The member a results store's key adds to a point's canonical JSON for a user's rule: its code's identity.
CODE_MEMBER = "~code"


def store_key(identity: str, rule_name: str) -> str:
    """The key a results store keeps a point under: its canonical JSON ``identity``, and for a
    user's rule the identity of its code (:attr:`Rule.identity`) as the member :data:`CODE_MEMBER`.

    A point of weaverbots' own rules is keyed by its parameters alone, as ever;
    a point of a plugin's rule is reused only by the same code, never by a
    rule of the same name from another file or another version of it. The
    point's seed is made from ``identity`` alone, so outcomes do not change.

    Parameters
    ----------
    identity : str
        The point's canonical parameter JSON.
    rule_name : str
        The point's rule.
    """
    code = code_identity(rule_name)
    if not code:
        return identity
    # "~" sorts after every parameter's name: the key is still canonical (sorted) JSON
    return f'{identity[:-1]},"{CODE_MEMBER}":{json.dumps(code)}}}'


def code_identity(rule_name: str) -> str:
    """The identity of a user's rule's code (:attr:`Rule.identity`); ``""`` for weaverbots' own rules.

    What a stored result of the rule is keyed by beside its parameters
    (:func:`store_key`, a tuning study's record), so that an edited plugin's
    rule is never answered with its older version's results.

    Parameters
    ----------
    rule_name : str
        A registered rule's name.
    """
    rule = registry._rules.get(rule_name)
    if rule is None or rule.shipped:
        return ""
    return rule.identity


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
        Allow replacing a user rule of the same name (weaverbots' own rules,
        the paper's four and the adaptive ones, are never replaced).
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

registry.seal()  # every rule registered from now on is a user's

"""Propositional formulas of KB_O files: parsing, evaluation, DNF and printing.

Grammar (infix, precedence ``not`` > ``and`` > ``or``)::

    formula := term ('or' term)*
    term    := factor ('and' factor)*
    factor  := 'not' factor | 'true' | 'false' | NAME | '(' formula ')'
    NAME    := [a-z][a-z0-9_]*   (but not a keyword)

``And`` and ``Or`` are n-ary and keep the grouping the text wrote, so
``parse(to_text(f)) == f`` for every formula built from these classes.
"""

from __future__ import annotations

import itertools
import re
from dataclasses import dataclass
from typing import Iterable, Mapping, Union

from cpmp_cli.errors import InputError

KEYWORDS = frozenset({"true", "false", "not", "and", "or"})
NAME_RE = re.compile(r"[a-z][a-z0-9_]*\Z")
_WORD_RE = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")


@dataclass(frozen=True)
class Const:
    value: bool


@dataclass(frozen=True)
class Var:
    name: str


@dataclass(frozen=True)
class Not:
    arg: "Formula"


@dataclass(frozen=True)
class And:
    args: tuple["Formula", ...]

    def __post_init__(self) -> None:
        # A one-argument And has no text of its own, which would break round-trips.
        if len(self.args) < 2:
            raise ValueError("And needs at least two arguments; use conj() to build any number")


@dataclass(frozen=True)
class Or:
    args: tuple["Formula", ...]

    def __post_init__(self) -> None:
        if len(self.args) < 2:
            raise ValueError("Or needs at least two arguments; use disj() to build any number")


Formula = Union[Const, Var, Not, And, Or]
TRUE = Const(True)
FALSE = Const(False)
Term = dict[str, bool]  # a conjunction of literals: proposition -> required value


def is_name(text: str) -> bool:
    """True if ``text`` can name a proposition (lower-case identifier, not a keyword)."""
    return bool(NAME_RE.match(text)) and text not in KEYWORDS


# --------------------------------------------------------------------------- parsing


@dataclass(frozen=True)
class _Token:
    text: str  # "(", ")", a keyword or a name; "" marks the end of input
    column: int  # 1-based


def _tokenize(text: str, where: str) -> list[_Token]:
    tokens: list[_Token] = []
    i = 0
    while i < len(text):
        char = text[i]
        if char.isspace():
            i += 1
        elif char in "()":
            tokens.append(_Token(char, i + 1))
            i += 1
        elif match := _WORD_RE.match(text, i):
            word = match.group()
            if word not in KEYWORDS and not NAME_RE.match(word):
                raise InputError(
                    where,
                    f"bad proposition name {word!r} at column {i + 1} in {text!r}: "
                    "expected [a-z][a-z0-9_]*",
                )
            tokens.append(_Token(word, i + 1))
            i = match.end()
        else:
            raise InputError(
                where,
                f"unexpected character {char!r} at column {i + 1} in {text!r}: "
                "expected a proposition, not, and, or, true, false or parentheses",
            )
    tokens.append(_Token("", len(text) + 1))
    return tokens


class _Parser:
    def __init__(self, text: str, where: str):
        self.text = text
        self.where = where
        self.tokens = _tokenize(text, where)
        self.pos = 0

    def peek(self) -> _Token:
        return self.tokens[self.pos]

    def take(self) -> _Token:
        token = self.tokens[self.pos]
        self.pos += 1
        return token

    def fail(self, expected: str) -> InputError:
        token = self.peek()
        found = f"{token.text!r}" if token.text else "the end"
        return InputError(
            self.where, f"expected {expected} at column {token.column} in {self.text!r} (found {found})"
        )

    def formula(self) -> Formula:
        args = [self.term()]
        while self.peek().text == "or":
            self.take()
            args.append(self.term())
        return args[0] if len(args) == 1 else Or(tuple(args))

    def term(self) -> Formula:
        args = [self.factor()]
        while self.peek().text == "and":
            self.take()
            args.append(self.factor())
        return args[0] if len(args) == 1 else And(tuple(args))

    def factor(self) -> Formula:
        token = self.peek()
        if token.text == "not":
            self.take()
            return Not(self.factor())
        if token.text == "(":
            self.take()
            inner = self.formula()
            if self.peek().text != ")":
                raise self.fail("')'")
            self.take()
            return inner
        if token.text in ("true", "false"):
            self.take()
            return Const(token.text == "true")
        if token.text and token.text not in KEYWORDS and token.text != ")":
            self.take()
            return Var(token.text)
        raise self.fail("a proposition")

    def parse(self) -> Formula:
        result = self.formula()
        if self.peek().text:
            raise self.fail("'and', 'or' or the end of the formula")
        return result


def parse(text: str, where: str) -> Formula:
    """Parse ``text``; errors raise InputError(where, ...) with the column."""
    if not isinstance(text, str):
        raise InputError(where, f"expected a formula (a string), found {type(text).__name__}")
    try:
        return _Parser(text, where).parse()
    except RecursionError:
        raise InputError(where, f"formula nested too deeply ({len(text)} characters)") from None


# --------------------------------------------------------------------------- queries


def props(f: Formula) -> frozenset[str]:
    """The proposition names ``f`` mentions."""
    if isinstance(f, Var):
        return frozenset({f.name})
    if isinstance(f, Not):
        return props(f.arg)
    if isinstance(f, (And, Or)):
        return frozenset().union(*(props(a) for a in f.args))
    return frozenset()


def evaluate(f: Formula, state: Mapping[str, bool]) -> bool:
    """Truth value of ``f``; a proposition missing from ``state`` raises KeyError."""
    if isinstance(f, Const):
        return f.value
    if isinstance(f, Var):
        return bool(state[f.name])
    if isinstance(f, Not):
        return not evaluate(f.arg, state)
    if isinstance(f, And):
        return all(evaluate(a, state) for a in f.args)
    return any(evaluate(a, state) for a in f.args)


# --------------------------------------------------------------------------- building


def conj(args: Iterable[Formula]) -> Formula:
    """The conjunction of ``args``, folding constants (``true`` for none)."""
    kept: list[Formula] = []
    for arg in args:
        if arg == FALSE:
            return FALSE
        if arg != TRUE:
            kept.append(arg)
    if not kept:
        return TRUE
    return kept[0] if len(kept) == 1 else And(tuple(kept))


def disj(args: Iterable[Formula]) -> Formula:
    """The disjunction of ``args``, folding constants (``false`` for none)."""
    kept: list[Formula] = []
    for arg in args:
        if arg == TRUE:
            return TRUE
        if arg != FALSE:
            kept.append(arg)
    if not kept:
        return FALSE
    return kept[0] if len(kept) == 1 else Or(tuple(kept))


def negate(f: Formula) -> Formula:
    """``not f``, folding constants and double negation."""
    if isinstance(f, Const):
        return Const(not f.value)
    if isinstance(f, Not):
        return f.arg
    return Not(f)


def literal(name: str, value: bool) -> Formula:
    return Var(name) if value else Not(Var(name))


def from_term(term: Mapping[str, bool]) -> Formula:
    """The conjunction of a literal map, in sorted order."""
    return conj(literal(name, term[name]) for name in sorted(term))


# --------------------------------------------------------------------------- rewriting


def replace(f: Formula, definitions: Mapping[str, Formula]) -> Formula:
    """Replace each proposition named in ``definitions`` by its formula (once, not recursively)."""
    if isinstance(f, Var):
        return definitions.get(f.name, f)
    if isinstance(f, Not):
        return Not(replace(f.arg, definitions))
    if isinstance(f, And):
        return And(tuple(replace(a, definitions) for a in f.args))
    if isinstance(f, Or):
        return Or(tuple(replace(a, definitions) for a in f.args))
    return f


def substitute(f: Formula, values: Mapping[str, bool]) -> Formula:
    """Partial evaluation: fix the propositions in ``values`` and fold constants.

    Regressing a condition through an action whose effects set ``values`` is
    ``substitute(condition, values)``: the result holds before the action
    exactly when the condition holds after it.
    """
    if isinstance(f, Var):
        return Const(bool(values[f.name])) if f.name in values else f
    if isinstance(f, Not):
        return negate(substitute(f.arg, values))
    if isinstance(f, And):
        return conj(substitute(a, values) for a in f.args)
    if isinstance(f, Or):
        return disj(substitute(a, values) for a in f.args)
    return f


def satisfiable(f: Formula) -> bool:
    """True if some assignment makes ``f`` true (case split with constant folding)."""
    f = substitute(f, {})
    if isinstance(f, Const):
        return f.value
    name = min(props(f))
    return satisfiable(substitute(f, {name: True})) or satisfiable(substitute(f, {name: False}))


# --------------------------------------------------------------------------- DNF

_FrozenTerm = frozenset[tuple[str, bool]]


def _nnf_dnf(f: Formula, positive: bool) -> set[_FrozenTerm]:
    """DNF of ``f`` (or of ``not f``) as a set of consistent literal sets."""
    if isinstance(f, Const):
        return {frozenset()} if f.value == positive else set()
    if isinstance(f, Var):
        return {frozenset({(f.name, positive)})}
    if isinstance(f, Not):
        return _nnf_dnf(f.arg, not positive)
    # De Morgan: a negated And is an Or of negations and vice versa.
    is_conjunction = isinstance(f, And) == positive
    parts = [_nnf_dnf(a, positive) for a in f.args]
    if not is_conjunction:
        return _absorb(set().union(*parts))
    result: set[_FrozenTerm] = {frozenset()}
    for part in parts:
        # Absorbing after every product keeps the intermediate sets small.
        result = _absorb({a | b for a, b in itertools.product(result, part) if _consistent(a | b)})
        if not result:
            break
    return result


def _consistent(term: _FrozenTerm) -> bool:
    names = [name for name, _ in term]
    return len(names) == len(set(names))


def _absorb(terms: set[_FrozenTerm]) -> set[_FrozenTerm]:
    """Drop every term that is a strict superset of another (it adds no models)."""
    ordered = sorted(terms, key=len)
    kept: list[_FrozenTerm] = []
    for term in ordered:
        if not any(other <= term for other in kept):
            kept.append(term)
    return set(kept)


def _term_key(term: _FrozenTerm) -> tuple:
    # Positive literals sort before negative ones of the same name.
    return (len(term), sorted((name, not value) for name, value in term))


def to_dnf(f: Formula) -> list[Term]:
    """Equivalent DNF: consistent, distinct, non-subsumed terms in a fixed order.

    ``[]`` is ``false``; ``[{}]`` is ``true``. Terms are ordered by size, then
    by their sorted literals, and each term's keys are sorted.
    """
    terms = sorted(_nnf_dnf(f, True), key=_term_key)
    return [dict(sorted(term)) for term in terms]


def conjunction_of_literals(f: Formula, where: str) -> Term:
    """The literal map of ``f`` if it is ``true`` or a conjunction of literals."""
    items: list[Formula] = list(f.args) if isinstance(f, And) else [f]
    result: Term = {}
    for item in items:
        if item == TRUE:
            continue
        if isinstance(item, Var):
            name, value = item.name, True
        elif isinstance(item, Not) and isinstance(item.arg, Var):
            name, value = item.arg.name, False
        else:
            raise InputError(
                where,
                f"expected a conjunction of literals like 'p and not q', found {to_text(f)!r}",
            )
        if result.get(name, value) != value:
            raise InputError(where, f"sets {name!r} both true and false in {to_text(f)!r}")
        result[name] = value
    return dict(sorted(result.items()))


# --------------------------------------------------------------------------- printing

_PRECEDENCE = {Or: 1, And: 2, Not: 3, Var: 4, Const: 4}


def to_text(f: Formula) -> str:
    """Infix text that :func:`parse` reads back to ``f``, with the fewest parentheses."""
    if isinstance(f, Const):
        return "true" if f.value else "false"
    if isinstance(f, Var):
        return f.name
    if isinstance(f, Not):
        return "not " + _child(f.arg, _PRECEDENCE[Not], strict=False)
    joiner = " and " if isinstance(f, And) else " or "
    # A nested And inside an And was grouped by the author; keep its parentheses.
    return joiner.join(_child(a, _PRECEDENCE[type(f)], strict=True) for a in f.args)


def _child(f: Formula, parent: int, strict: bool) -> str:
    mine = _PRECEDENCE[type(f)]
    needs = mine < parent or (strict and mine == parent)
    text = to_text(f)
    return f"({text})" if needs else text

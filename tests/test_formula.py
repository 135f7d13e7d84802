"""Properties of the KB formula language: parsing, printing, DNF, substitution."""

from __future__ import annotations

import itertools
import re

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cpmp_cli.pddl import formula as fm
from cpmp_cli.errors import InputError
from cpmp_cli.pddl.formula import And, Const, Not, Or, Var

NAMES = ("a", "b", "c", "d")


def _formulas() -> st.SearchStrategy:
    leaves = st.one_of(st.sampled_from(NAMES).map(Var), st.booleans().map(Const))

    def extend(children: st.SearchStrategy) -> st.SearchStrategy:
        groups = st.lists(children, min_size=2, max_size=3).map(tuple)
        return st.one_of(children.map(Not), groups.map(And), groups.map(Or))

    return st.recursive(leaves, extend, max_leaves=10)


FORMULAS = _formulas()


def _states(names=NAMES):
    for values in itertools.product([False, True], repeat=len(names)):
        yield dict(zip(names, values))


def _term_holds(term: dict[str, bool], state: dict[str, bool]) -> bool:
    return all(state[name] == value for name, value in term.items())


@pytest.mark.parametrize(
    "text, expected",
    [
        ("(not light_on)", Not(Var("light_on"))),
        ("not locked and selected_a", And((Not(Var("locked")), Var("selected_a")))),
        ("a or (b and not c)", Or((Var("a"), And((Var("b"), Not(Var("c"))))))),
        ("a or b and c", Or((Var("a"), And((Var("b"), Var("c")))))),
        ("not a and b", And((Not(Var("a")), Var("b")))),
        ("not (a or b)", Not(Or((Var("a"), Var("b"))))),
        ("a and b and c", And((Var("a"), Var("b"), Var("c")))),
        ("true or false", Or((Const(True), Const(False)))),
        ("  key1_pushed  ", Var("key1_pushed")),
    ],
)
def test_parse_respects_precedence(text, expected):
    assert fm.parse(text, "t") == expected


@pytest.mark.parametrize(
    "text, column",
    [
        ("locked and", 11),
        ("a b", 3),
        ("(a and b", 9),
        ("a & b", 3),
        ("Locked", 1),
        ("not", 4),
        ("", 1),
        ("a and or b", 7),
        ("a )", 3),
        ("and", 1),
    ],
)
def test_parse_errors_name_the_item_and_column(text, column):
    where = "kb/phone.yaml: rules[3].pre"
    with pytest.raises(InputError) as info:
        fm.parse(text, where)
    message = str(info.value)
    assert message.startswith(f"{where}: ")
    assert f"at column {column} " in message
    assert repr(text) in message


def test_parse_refuses_non_strings():
    with pytest.raises(InputError, match="expected a formula"):
        fm.parse(3, "x")  # type: ignore[arg-type]


@given(FORMULAS)
def test_to_text_round_trips(f):
    assert fm.parse(fm.to_text(f), "t") == f


@given(FORMULAS)
@settings(max_examples=300)
def test_dnf_is_equivalent_and_canonical(f):
    terms = fm.to_dnf(f)
    for state in _states():
        assert fm.evaluate(f, state) == any(_term_holds(t, state) for t in terms)
    as_sets = [frozenset(t.items()) for t in terms]
    assert len(set(as_sets)) == len(as_sets), "duplicate terms"
    for i, j in itertools.permutations(range(len(as_sets)), 2):
        assert not as_sets[i] <= as_sets[j], f"{terms[j]} is subsumed by {terms[i]}"
    for t in terms:
        assert list(t) == sorted(t)
    assert fm.to_dnf(f) == terms
    assert fm.to_dnf(fm.parse(fm.to_text(f), "t")) == terms


def test_dnf_of_constants_and_contradictions():
    assert fm.to_dnf(Const(True)) == [{}]
    assert fm.to_dnf(Const(False)) == []
    assert fm.to_dnf(fm.parse("a and not a", "t")) == []
    assert fm.to_dnf(fm.parse("a or a and b", "t")) == [{"a": True}]
    assert fm.to_dnf(fm.parse("b and a or c", "t")) == [{"c": True}, {"a": True, "b": True}]


@given(FORMULAS, st.dictionaries(st.sampled_from(NAMES), st.booleans()))
def test_substitute_is_partial_evaluation(f, fixed):
    g = fm.substitute(f, fixed)
    assert not fm.props(g) & fixed.keys()
    for state in _states():
        if all(state[k] == v for k, v in fixed.items()):
            assert fm.evaluate(g, state) == fm.evaluate(f, state)


@given(FORMULAS)
def test_satisfiable_matches_truth_table(f):
    assert fm.satisfiable(f) == any(fm.evaluate(f, s) for s in _states())


@given(FORMULAS)
def test_props_lists_exactly_the_names_in_the_text(f):
    words = set(fm.to_text(f).replace("(", " ").replace(")", " ").split())
    assert fm.props(f) == words - fm.KEYWORDS


def test_evaluate_needs_every_proposition():
    with pytest.raises(KeyError):
        fm.evaluate(Var("a"), {})


def test_conjunction_of_literals():
    parse = lambda text: fm.parse(text, "t")  # noqa: E731
    assert fm.conjunction_of_literals(parse("b and not a"), "w") == {"a": False, "b": True}
    assert fm.conjunction_of_literals(parse("true"), "w") == {}
    assert fm.conjunction_of_literals(parse("a and a"), "w") == {"a": True}
    for bad in ("a or b", "not (a and b)", "a and (b and c)", "not not a", "false"):
        with pytest.raises(InputError, match="^w: expected a conjunction of literals"):
            fm.conjunction_of_literals(parse(bad), "w")
    with pytest.raises(InputError, match="both true and false"):
        fm.conjunction_of_literals(parse("a and not a"), "w")


def test_replace_expands_definitions():
    f = fm.parse("not d or a", "t")
    g = fm.replace(f, {"d": fm.parse("b and c", "t")})
    assert fm.to_text(g) == "not (b and c) or a"


def test_builders_fold_constants():
    a, b = Var("a"), Var("b")
    assert fm.conj([]) == Const(True)
    assert fm.conj([a]) == a
    assert fm.conj([a, Const(False)]) == Const(False)
    assert fm.disj([Const(False), b]) == b
    assert fm.negate(Not(a)) == a
    assert fm.from_term({"b": False, "a": True}) == And((a, Not(b)))
    with pytest.raises(ValueError):
        And((a,))


# --------------------------------------------------------------------------- found by mutation testing (docs/mutation.md)


@pytest.mark.parametrize("text, found", [("a and or b", "(found 'or')"), ("locked and", "(found the end)"),
                                         ("a )", "(found ')')")])
def test_parse_errors_say_what_was_found(text, found):
    with pytest.raises(InputError) as info:
        fm.parse(text, "w")
    assert str(info.value).endswith(found)


def test_a_true_among_the_literals_is_skipped_not_the_end():
    """'true and p' (an effect or a task's goal may be written so) sets p."""
    assert fm.conjunction_of_literals(fm.parse("true and p and not q", "w"), "w") == {"p": True, "q": False}
    assert fm.conjunction_of_literals(fm.TRUE, "w") == {}


def test_a_contradictory_conjunction_names_its_item():
    with pytest.raises(InputError) as info:
        fm.conjunction_of_literals(fm.parse("p and not p", "w"), "kb.yaml: rules[0].eff")
    assert info.value.where == "kb.yaml: rules[0].eff" and "sets 'p' both true and false" in str(info.value)


def test_keywords_and_capitals_are_not_names():
    assert fm.is_name("light_on") and fm.is_name("door1_open")
    for text in ("and", "or", "not", "true", "false", "Locked", "1st", ""):
        assert not fm.is_name(text), text


def test_dnf_terms_come_by_size_then_literals_positive_first():
    """to_dnf's documented order: by size, then by sorted literals, a positive literal before its negation."""
    assert fm.to_dnf(fm.parse("(a and b) or c", "w")) == [{"c": True}, {"a": True, "b": True}]
    assert fm.to_dnf(fm.parse("(d and e) or (not b and c) or a", "w")) == [
        {"a": True}, {"b": False, "c": True}, {"d": True, "e": True}]
    assert fm.to_dnf(fm.parse("(not p and r) or (p and q)", "w")) == [{"p": True, "q": True}, {"p": False, "r": True}]


def test_dnf_keeps_no_term_that_another_term_absorbs():
    """A term that is a superset of another adds no models: to_dnf drops it, whatever the order terms come in."""
    import random

    rng = random.Random(3)
    names = ["a", "b", "c", "d"]
    for _ in range(300):
        terms = [" and ".join(rng.sample(names, rng.randint(1, 3))) for _ in range(rng.randint(2, 5))]
        dnf = fm.to_dnf(fm.parse(" or ".join(f"({t})" for t in terms), "w"))
        keys = [set(t.items()) for t in dnf]
        assert not any(i != j and a <= b for i, a in enumerate(keys) for j, b in enumerate(keys)), dnf


def test_parse_errors_say_what_was_expected():
    for text, expected in (("(a and b", "expected ')' at column 9"), ("a b", "expected 'and', 'or' or the end"),
                           ("not", "expected a proposition at column 4")):
        with pytest.raises(InputError, match=re.escape(expected)):
            fm.parse(text, "w")


def test_and_and_or_need_two_arguments():
    """The constructors refuse a one-argument And/Or (conj and disj build those); the message says so."""
    for kind, builder in ((fm.And, "conj"), (fm.Or, "disj")):
        with pytest.raises(ValueError) as info:
            kind((fm.Var("p"),))
        assert str(info.value) == f"{kind.__name__} needs at least two arguments; use {builder}() to build any number"

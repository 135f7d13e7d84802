"""Read grounded propositional PDDL (as ``cpmp merge`` writes it) into a :class:`StripsTask`.

What is read: a domain with 0-ary predicates and unary predicates over the
domain's ``:constants`` (``(at free)``), actions without parameters whose
preconditions and effects are conjunctions of literals, and ``:derived``
predicates with and/or/not bodies; a problem with an ``:init`` list of atoms
and a conjunction of literals as ``:goal``. That is what cpmp_cli/pddl/task.py
writes, and what hand-written test fixtures of the same shape contain
(hyphenated names, a single literal without ``and``).

The propositions of the task are the declared 0-ary predicates (derived ones
excepted) and every unary predicate applied to every constant (domain
constants and problem objects). Every error is an :class:`InputError` naming
the file, the line and what was expected.

unified-planning's reader covers full PDDL but takes seconds on the domains of
the scaling benchmark (thousands of grounded actions); this one takes
milliseconds and is what the factored planner and ``partition`` use.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path
from typing import Union

from cpmp_cli import collector
from cpmp_cli.pddl import formula as fm
from cpmp_cli.errors import InputError
from cpmp_cli.pddl.task import StripsAction, StripsTask, UniqueNames

_REQUIREMENTS = frozenset(
    {":strips", ":negative-preconditions", ":derived-predicates", ":disjunctive-preconditions"}
)


_TOKEN = re.compile(r"[()]|[^\s()]+")


@dataclass(frozen=True)
class _Word:
    text: str
    line: int


@dataclass(frozen=True)
class _List:
    items: tuple["_Expr", ...]
    line: int


_Expr = Union[_Word, _List]


class _File:
    """One PDDL file: its s-expression tree and error helpers naming the file and line."""

    def __init__(self, path: Path):
        self.path = Path(path)
        if not self.path.is_file():
            raise InputError(self.path, "no such file (expected a PDDL file)")
        try:
            text = self.path.read_text(encoding="utf-8")
        except UnicodeDecodeError:
            raise InputError(self.path, "not UTF-8 text (expected a PDDL file)") from None
        self.root = self._parse(text)

    def error(self, expr: _Expr | int, message: str) -> InputError:
        line = expr if isinstance(expr, int) else expr.line
        return InputError(f"{self.path}, line {line}", message)

    def _parse(self, text: str) -> _List:
        stack: list[tuple[list[_Expr], int]] = []
        top: list[_Expr] = []
        for number, raw in enumerate(text.lower().splitlines(), start=1):
            for token in _TOKEN.findall(raw.split(";", 1)[0]):
                if token == "(":
                    stack.append(([], number))
                elif token == ")":
                    if not stack:
                        raise self.error(number, "unbalanced ')'")
                    items, start = stack.pop()
                    (stack[-1][0] if stack else top).append(_List(tuple(items), start))
                else:
                    (stack[-1][0] if stack else top).append(_Word(token, number))
        if stack:
            raise self.error(stack[-1][1], "unbalanced '(': the file may be truncated")
        lists = [e for e in top if isinstance(e, _List)]
        if len(top) != 1 or len(lists) != 1:
            raise self.error(top[0].line if top else 1, "expected exactly one (define ...) form")
        return lists[0]

    def words(self, expr: _Expr, what: str) -> list[str]:
        if not isinstance(expr, _List) or not all(isinstance(i, _Word) for i in expr.items):
            raise self.error(expr, f"expected {what}")
        return [i.text for i in expr.items]  # type: ignore[union-attr]

    def define(self, kind: str) -> tuple[str, list[_List]]:
        """The name and the sections of ``(define (<kind> <name>) section...)``."""
        items = self.root.items
        head = items[0] if items else None
        if not isinstance(head, _Word) or head.text != "define" or len(items) < 2:
            raise self.error(self.root, f"expected (define ({kind} <name>) ...)")
        header = self.words(items[1], f"({kind} <name>)")
        if len(header) != 2 or header[0] != kind:
            raise self.error(items[1], f"expected ({kind} <name>), found ({' '.join(header)})")
        sections = []
        for item in items[2:]:
            if not isinstance(item, _List) or not item.items or not isinstance(item.items[0], _Word):
                raise self.error(item, "expected a section such as (:action ...)")
            sections.append(item)
        return header[1], sections


def _head(section: _List) -> str:
    return section.items[0].text  # type: ignore[union-attr]


class _Atoms:
    """Turns ``(p)`` and ``(p c)`` into proposition names, checking declarations."""

    def __init__(self, file: _File, arity: dict[str, int], constants: set[str]):
        self.file, self.arity, self.constants = file, arity, constants

    def atom(self, expr: _Expr) -> str:
        words = self.file.words(expr, "an atom (predicate) or (predicate constant)")
        if not words:
            raise self.file.error(expr, "empty atom ()")
        name, args = words[0], words[1:]
        if name not in self.arity:
            raise self.file.error(expr, f"undeclared predicate {name!r}")
        if len(args) != self.arity[name]:
            raise self.file.error(expr, f"predicate {name!r} takes {self.arity[name]} arguments, found {len(args)}")
        for arg in args:
            if arg.startswith("?"):
                raise self.file.error(expr, f"variable {arg} in a grounded task (expected a constant)")
            if arg not in self.constants:
                raise self.file.error(expr, f"unknown constant {arg!r}")
        return " ".join(words)

    def literals(self, expr: _Expr, what: str) -> tuple[list[str], list[str]]:
        """(positive, negative) atoms of ``(and lit...)``, a single literal or ``(and)``."""
        if isinstance(expr, _List) and expr.items and isinstance(expr.items[0], _Word) and expr.items[0].text == "and":
            parts = list(expr.items[1:])
        else:
            parts = [expr]
        pos: list[str] = []
        neg: list[str] = []
        for part in parts:
            if isinstance(part, _List) and part.items and isinstance(part.items[0], _Word):
                if part.items[0].text == "not":
                    if len(part.items) != 2:
                        raise self.file.error(part, "expected (not (atom))")
                    neg.append(self.atom(part.items[1]))
                    continue
                if part.items[0].text in ("or", "imply", "forall", "exists", "when"):
                    raise self.file.error(part, f"{what}: '{part.items[0].text}' is not supported (expected a conjunction of literals)")
            pos.append(self.atom(part))
        return pos, neg

    def formula(self, expr: _Expr) -> fm.Formula:
        """A derived predicate's body: and/or/not over atoms."""
        if isinstance(expr, _List) and expr.items and isinstance(expr.items[0], _Word):
            op = expr.items[0].text
            args = list(expr.items[1:])
            if op == "and":
                return fm.conj(self.formula(a) for a in args)
            if op == "or":
                return fm.disj(self.formula(a) for a in args)
            if op == "not":
                if len(args) != 1:
                    raise self.file.error(expr, "expected (not <formula>)")
                return fm.negate(self.formula(args[0]))
        return fm.Var(self.atom(expr))


def _sorted_unique(items: list[str]) -> tuple[str, ...]:
    return tuple(sorted(set(items)))


def _read_domain(file: _File) -> tuple[str, dict[str, int], set[str], list, list]:
    name, sections = file.define("domain")
    arity: dict[str, int] = {}
    constants: set[str] = set()
    derived_raw: list[tuple[str, _Expr, _List]] = []
    actions_raw: list[_List] = []
    for section in sections:
        head = _head(section)
        if head == ":requirements":
            for req in file.words(section, "(:requirements :strips ...)")[1:]:
                if req not in _REQUIREMENTS:
                    raise file.error(section, f"requirement {req} is not supported; expected some of {sorted(_REQUIREMENTS)}")
        elif head == ":constants":
            words = file.words(section, "(:constants name ...)")[1:]
            if "-" in words:
                raise file.error(section, "typed constants are not supported (expected an untyped list)")
            constants.update(words)
        elif head == ":predicates":
            for decl in section.items[1:]:
                words = file.words(decl, "a predicate declaration (p) or (p ?x)")
                if not words or any(not w.startswith("?") for w in words[1:]) or len(words) > 2:
                    raise file.error(decl, "expected (p) or (p ?x): at most one untyped parameter")
                arity[words[0]] = len(words) - 1
        elif head == ":derived":
            if len(section.items) != 3:
                raise file.error(section, "expected (:derived (name) <formula>)")
            dname = file.words(section.items[1], "(name) of a 0-ary derived predicate")
            if len(dname) != 1:
                raise file.error(section, "derived predicates must be 0-ary")
            derived_raw.append((dname[0], section.items[2], section))
        elif head == ":action":
            actions_raw.append(section)
        elif head == ":types":
            raise file.error(section, "typing is not supported (expected an untyped grounded domain)")
        else:
            raise file.error(section, f"unknown section {head}; expected :requirements, :constants, :predicates, :derived or :action")
    return name, arity, constants, derived_raw, actions_raw


def _action(file: _File, atoms: _Atoms, section: _List) -> StripsAction:
    items = section.items
    if len(items) < 2 or not isinstance(items[1], _Word):
        raise file.error(section, "expected (:action <name> :parameters () :precondition ... :effect ...)")
    name = items[1].text
    fields: dict[str, _Expr] = {}
    rest = list(items[2:])
    if len(rest) % 2:
        raise file.error(section, f"action {name}: expected :keyword value pairs")
    for key, value in zip(rest[::2], rest[1::2]):
        if not isinstance(key, _Word) or key.text not in (":parameters", ":precondition", ":effect"):
            raise file.error(key, f"action {name}: expected :parameters, :precondition or :effect")
        fields[key.text] = value
    params = fields.get(":parameters")
    if params is not None and (not isinstance(params, _List) or params.items):
        raise file.error(params, f"action {name} has parameters; expected a grounded action with :parameters ()")
    pre, pre_neg = atoms.literals(fields[":precondition"], f"action {name}") if ":precondition" in fields else ([], [])
    if ":effect" not in fields:
        raise file.error(section, f"action {name} has no :effect")
    add, delete = atoms.literals(fields[":effect"], f"action {name}")
    # PDDL applies deletes before adds: an atom both added and deleted ends up true.
    delete = [d for d in delete if d not in add]
    try:
        return StripsAction(name, _sorted_unique(pre), _sorted_unique(add), _sorted_unique(delete), _sorted_unique(pre_neg))
    except ValueError as exc:
        raise file.error(section, f"action {name}: {exc}") from None


@collector.paused()
def read_domain(domain: Path) -> StripsTask:
    """The domain alone, as a task with an empty initial state and goal (for ``partition``)."""
    dfile = _File(domain)
    dname, arity, constants, derived_raw, actions_raw = _read_domain(dfile)
    return _task(domain, dfile, dname, arity, constants, derived_raw, actions_raw, "domain-only", [], [], [])


@collector.paused()
def read_task(domain: Path, problem: Path) -> StripsTask:
    """Parse ``domain`` and ``problem`` into a checked StripsTask; InputError on anything else."""
    dfile = _File(domain)
    dname, arity, constants, derived_raw, actions_raw = _read_domain(dfile)
    pfile = _File(problem)
    pname, sections = pfile.define("problem")
    init_raw: _List | None = None
    goal_raw: _Expr | None = None
    for section in sections:
        head = _head(section)
        if head == ":domain":
            named = pfile.words(section, "(:domain <name>)")
            if len(named) != 2 or named[1] != dname:
                raise pfile.error(section, f"the problem is for domain {named[1:]}, but {domain} defines {dname!r}")
        elif head == ":objects":
            words = pfile.words(section, "(:objects name ...)")[1:]
            if "-" in words:
                raise pfile.error(section, "typed objects are not supported")
            constants.update(words)
        elif head == ":init":
            init_raw = section
        elif head == ":goal":
            if len(section.items) != 2:
                raise pfile.error(section, "expected (:goal <conjunction>)")
            goal_raw = section.items[1]
        else:
            raise pfile.error(section, f"unknown section {head}; expected :domain, :objects, :init or :goal")
    if init_raw is None or goal_raw is None:
        raise pfile.error(pfile.root, "expected both (:init ...) and (:goal ...)")
    patoms = _Atoms(pfile, arity, constants)
    init = []
    for item in init_raw.items[1:]:
        atom = patoms.atom(item)
        if atom in {d for d, _, _ in derived_raw}:
            raise pfile.error(item, f"derived predicate {atom!r} cannot be set in :init")
        init.append(atom)
    goal, goal_neg = patoms.literals(goal_raw, "goal")
    where = f"{domain} + {problem}"
    return _task(where, dfile, dname, arity, constants, derived_raw, actions_raw, pname, init, goal, goal_neg)


def _task(
    where, dfile: _File, dname: str, arity: dict[str, int], constants: set[str], derived_raw: list,
    actions_raw: list, pname: str, init: list[str], goal: list[str], goal_neg: list[str],
) -> StripsTask:
    derived_names = [d for d, _, _ in derived_raw]
    for dn, _, section in derived_raw:
        if arity.get(dn) != 0:
            raise dfile.error(section, f"derived predicate {dn!r} is not declared as a 0-ary predicate")
    datoms = _Atoms(dfile, arity, constants)
    derived = tuple((dn, datoms.formula(body)) for dn, body, _ in derived_raw)
    actions = [_action(dfile, datoms, s) for s in actions_raw]
    names = [a.name for a in actions]
    if len(set(names)) != len(names):
        dup = sorted({n for n in names if names.count(n) > 1})[0]
        raise dfile.error(next(s for s in actions_raw if s.items[1].text == dup), f"action {dup!r} is defined twice")
    propositions = [p for p, k in arity.items() if k == 0 and p not in derived_names]
    propositions += [f"{p} {c}" for p, k in arity.items() if k == 1 for c in constants]
    try:
        return StripsTask(
            name=dname, problem=pname, propositions=_sorted_unique(propositions),
            actions=tuple(sorted(actions, key=lambda a: a.name)), init=_sorted_unique(init),
            goal=_sorted_unique(goal), goal_neg=_sorted_unique(goal_neg), derived=derived,
        )
    except ValueError as exc:
        raise InputError(str(where), str(exc)) from None


# --------------------------------------------------------------------------- any STRIPS PDDL, grounded

# cpmp's own reader says these when a file uses more PDDL than cpmp writes (types,
# parameters, n-ary predicates...): the file is then grounded by Fast Downward's translator.
_BEYOND_CPMP = (
    "not supported", "has parameters", "at most one untyped parameter", "variable ?", "unknown section",
    "takes", "unknown constant", "typed",
)
# Invariant synthesis (the candidate mutex groups) may take long on big lifted tasks: bounded.
INVARIANT_SECONDS = 10


@dataclass(frozen=True)
class Grounded:
    """A task as the factored planner and ``partition`` use it, however it was read.

    ``plan_names`` maps each action's name to the step a plan file must show
    (``move a b``); it is None for cpmp's own files, where they are the same.
    ``groups`` are candidate "at most one" groups found by the grounder
    (the planner verifies them before use).
    """

    task: StripsTask
    plan_names: dict[str, str] | None = None
    groups: tuple[tuple[str, ...], ...] = ()
    grounder: str = "cpmp"  # "cpmp" (cpmp's dialect, read as is) or "fast-downward"

    def plan_step(self, name: str) -> str:
        return self.plan_names[name] if self.plan_names is not None else name


def read_any_task(domain: Path, problem: Path) -> Grounded:
    """cpmp's own files as they are; any other STRIPS PDDL grounded by Fast Downward's translator.

    A file cpmp's reader rejects for a reason other than a PDDL feature it
    does not read (a syntax error, an undeclared predicate) keeps that error:
    it names the line. Otherwise Fast Downward's verdict is the one reported.
    """
    try:
        return Grounded(read_task(domain, problem))
    except InputError as own:
        if not beyond_cpmp(own):
            raise
    return ground_with_fast_downward(Path(domain), Path(problem))


def beyond_cpmp(error: InputError) -> bool:
    """Whether cpmp's reader refused a file for using PDDL it does not read (not for being broken)."""
    return any(words in error.detail for words in _BEYOND_CPMP)


def _fd_translator():
    """Fast Downward's translator modules (the ``fast-downward.translate`` package, up-fast-downward's)."""
    try:
        from fast_downward.translate import fact_groups, instantiate, normalize, options, pddl, pddl_parser
    except ImportError as exc:  # pragma: no cover - it is a dependency
        raise InputError("fast-downward.translate", f"not installed ({exc}); it grounds non-cpmp PDDL") from None
    return fact_groups, instantiate, normalize, options, pddl, pddl_parser


def ground_with_fast_downward(domain: Path, problem: Path) -> Grounded:
    """Parse, normalise and ground with FD's translator (relaxed-reachable actions only), as a StripsTask."""
    import contextlib
    import io

    fact_groups, instantiate, normalize, options, fdpddl, pddl_parser = _fd_translator()
    where = f"{domain} + {problem}"
    for path in (domain, problem):
        if not path.is_file():
            raise InputError(path, "no such file (expected a PDDL file)")
    options.set_options([str(domain), str(problem), "--invariant-generation-max-time", str(INVARIANT_SECONDS)])
    chatter = io.StringIO()  # the translator reports its phases on stdout
    try:
        with contextlib.redirect_stdout(chatter):
            fd_task = pddl_parser.open(str(domain), str(problem))
            normalize.normalize(fd_task)
            _, atoms, actions, goal, axioms, params = instantiate.explore(fd_task)
            groups = fact_groups.compute_groups(fd_task, atoms, params, set())[1] if actions else []
    except (pddl_parser.ParseError, SystemExit, AssertionError, KeyError, ValueError, TypeError, AttributeError) as exc:
        text = str(exc).replace("\n", " ").strip() or type(exc).__name__
        raise InputError(where, f"Fast Downward's translator cannot read it: {text[:300]}") from None
    if axioms:
        raise InputError(
            where, "needs axioms (derived predicates, or conditions Fast Downward compiles into axioms such as"
            " negated quantifiers); the factored planner takes STRIPS"
        )
    return _as_strips(fd_task, fdpddl, atoms, actions, goal, groups, where)


def _pddl_name(text: str) -> str:
    name = re.sub(r"[^a-z0-9_-]+", "_", text.lower()).strip("_-")
    return name if re.match(r"[a-z]", name) else f"x-{name}"


def _as_strips(fd_task, fdpddl, atoms, actions, goal, groups, where: str) -> Grounded:
    def text(atom) -> str:
        return " ".join((atom.predicate, *atom.args))

    namer = UniqueNames()  # cpmp names for grounded atoms and actions (on_a_b; _2... on a clash)
    atom_name = {a: namer.take(_pddl_name(text(a))) for a in sorted(atoms, key=text)}
    plan_names: dict[str, str] = {}
    converted = []
    for action in sorted(actions, key=lambda a: (a.name, str(a.precondition))):
        converted.append(_fd_action(action, atom_name, namer, plan_names, where))
    if goal is None:  # a static goal fact is false: FD's instantiate_goal says so
        goal_pos, goal_neg = ["unreachable-goal"], []
        atom_name[None] = "unreachable-goal"
    else:
        goal_pos = [atom_name[g] for g in goal if not g.negated and g in atom_name]
        goal_neg = [atom_name[g.negate()] for g in goal if g.negated and g.negate() in atom_name]
    init = [atom_name[a] for a in fd_task.init if isinstance(a, fdpddl.Atom) and a in atom_name]
    candidate = tuple(
        tuple(sorted(atom_name[a] for a in group if a in atom_name)) for group in groups if len(group) > 1
    )
    try:
        task = StripsTask(
            name=_pddl_name(fd_task.domain_name), problem=_pddl_name(fd_task.problem_name),
            propositions=_sorted_unique(list(atom_name.values())), actions=tuple(sorted(converted, key=lambda a: a.name)),
            init=_sorted_unique(init), goal=_sorted_unique(goal_pos), goal_neg=_sorted_unique(goal_neg),
        )
    except ValueError as exc:
        raise InputError(where, str(exc)) from None
    return Grounded(task, plan_names, tuple(sorted(set(g for g in candidate if len(g) > 1))), "fast-downward")


def _fd_action(action, atom_name: dict, namer: UniqueNames, plan_names: dict[str, str], where: str) -> StripsAction:
    step = action.name.strip("()").strip()
    if any(cond for cond, _ in action.add_effects + action.del_effects):
        raise InputError(where, f"action ({step}) has conditional effects; expected STRIPS")
    name = namer.take(_pddl_name(step))
    plan_names[name] = step
    pre = [atom_name[p] for p in action.precondition if not p.negated and p in atom_name]
    pre_neg = [atom_name[p.negate()] for p in action.precondition if p.negated and p.negate() in atom_name]
    add = [atom_name[a] for _, a in action.add_effects]
    delete = [atom_name[a] for _, a in action.del_effects if atom_name[a] not in add]  # add wins, as in PDDL
    return StripsAction(name, _sorted_unique(pre), _sorted_unique(add), _sorted_unique(delete), _sorted_unique(pre_neg))

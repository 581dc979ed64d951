"""Exercises that teach without telling: a student sets named answers, a check says "correct" or
gives a hint that points to the idea, never the expected value.

An exercise is two code cells after the question (a Markdown cell of the notebook's
``## Exercises`` section):

* a **solution cell** (tag ``solution``) that only sets the answers, e.g. ``chance_estimate = ...``;
  the student copy (:mod:`sfaloc.artefact.student`) replaces its code by a prompt;
* a **check cell** that states the exercise and checks it::

      ex = Exercise(1, {"chance_estimate": chance}, rel=0.05,
                    hints=("What is the distance to the centre of a point of a side, at offset u "
                           "from the side's middle?", "Average sqrt(a^2 + u^2) over u in [-a, a]."),
                    reveal=lambda: f"the chance level is {chance:.2f} m")
      ### BEGIN HIDDEN TESTS
      ex.rejects(chance_estimate=6.5, why="the half-size a: the distance of a side's middle only")
      ### END HIDDEN TESTS
      ex.check(globals())

The expected value is computed by the notebook (often by a run the student's prediction is about:
"predict, then run"), so a check holds on every profile. ``rejects`` states a plausible wrong
answer the tolerance must refuse; between the nbgrader-style markers it is a *hidden test*: it is
in the teacher's and the grader's copy, not in the student's. Every run of a check cell tests the
exercise itself (:class:`ExerciseDefect` if it fails): each stated wrong answer is refused, and no
hint, nor the message for a wrong answer, contains the expected value. So `make test`, which runs
the teacher's copies, tests every exercise both ways.

A wrong answer raises ``AssertionError("Exercise k: not yet - <hint>")`` (a teacher's copy with a
wrong solution fails its run); :func:`hint` gives the next, more specific hint on request. The
grader (:mod:`sfaloc.artefact.grade`) reads these verdicts from the check cells' outputs.
"""
from __future__ import annotations

import math
import re
from typing import Any, Callable

import numpy as np

HIDDEN_BEGIN = "### BEGIN HIDDEN TESTS"
HIDDEN_END = "### END HIDDEN TESTS"

_REGISTRY: dict[int, "Exercise"] = {}
# a number a text states; not an exponent or subscript (x^2, u_1) nor part of a name (t1, fig-06)
_NUMBER = re.compile(r"(?<![\w^_.])[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?")


class ExerciseDefect(Exception):
    """The exercise itself is wrong (a teacher's error): it accepts a stated wrong answer, or a
    hint gives the expected value away."""


def _is_number(v) -> bool:
    return isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(v, (bool, np.bool_))


def _numeric(v) -> bool:
    """A number or a non-empty sequence/array of numbers."""
    if _is_number(v):
        return True
    if isinstance(v, (list, tuple, np.ndarray)) and len(v):
        return all(_is_number(x) for x in np.asarray(v, dtype=object).ravel())
    return False


class Exercise:
    """Exercise ``k`` of a notebook: the answers' names and expected values, how close counts.

    ``expected``: ``{answer name: right answer}``. A bool, str or set answer must be equal; an int
    answer equal unless a tolerance is given; a float, or a list/array of numbers, must agree within
    ``rel`` (relative) or ``abs_`` (absolute), one of which is required for floats.
    ``accept``: optional predicate over the answers (keyword arguments) that replaces the equality,
    for questions with more than one right answer (e.g. a shift of 300 or -300 columns); the
    expected values are then one right answer, used for the self-tests.
    ``hints``: at least one hint, the first shown with a wrong answer, the others on request by
    :func:`hint`; none may contain an expected value. ``reveal``: a callable returning the text
    shown after a right answer (the measurement the exercise was about). ``choices``: for a str answer, the options a hint may name (a hint that names all
    of them gives nothing away).
    """

    def __init__(self, k: int, expected: dict[str, Any], *, hints: tuple[str, ...] | list[str],
                 rel: float | None = None, abs_: float | None = None,
                 accept: Callable[..., bool] | None = None, reveal: Callable[[], str] | None = None,
                 choices: tuple[str, ...] = ()):
        if not isinstance(k, int) or k < 1:
            raise ExerciseDefect(f"the exercise number must be an int >= 1, got {k!r}")
        if not expected:
            raise ExerciseDefect(f"Exercise {k}: no answer to check")
        if isinstance(hints, str) or not hints:
            raise ExerciseDefect(f"Exercise {k}: give hints as a tuple of at least one sentence")
        for name, value in expected.items():
            if _numeric(value) and not isinstance(value, (int, np.integer)) and rel is None and abs_ is None \
                    and accept is None:
                raise ExerciseDefect(f"Exercise {k}: {name} is a float; give rel= or abs_= (how close counts)")
        self.k, self.expected, self.hints = k, dict(expected), tuple(hints)
        self.rel, self.abs, self.accept, self.reveal = rel, abs_, accept, reveal
        self.choices = tuple(choices)
        self.wrong: list[tuple[dict, str]] = []
        self.hints_given = 1
        _REGISTRY[k] = self

    # -- the verdict ----------------------------------------------------------------------------
    def _close(self, value, expected) -> bool:
        if isinstance(expected, (bool, np.bool_)):
            return isinstance(value, (bool, np.bool_)) and bool(value) == bool(expected)
        if isinstance(expected, str):
            return isinstance(value, str) and value.strip() == expected
        if isinstance(expected, (set, frozenset)):
            try:
                return set(value) == set(expected)
            except TypeError:
                return False
        if _numeric(expected):
            if not _numeric(value) or np.shape(value) != np.shape(expected):
                return False
            v, e = np.asarray(value, dtype=float), np.asarray(expected, dtype=float)
            if self.rel is None and self.abs is None:  # ints without a tolerance: exact
                return bool(np.array_equal(v, e))
            return bool(np.allclose(v, e, rtol=self.rel or 0.0, atol=self.abs or 0.0))
        return value == expected

    def accepts(self, answers: dict) -> bool:
        """Whether ``answers`` (``{name: value}``, every name of ``expected``) is right."""
        if self.accept is not None:
            try:
                return bool(self.accept(**answers))
            except Exception:  # an answer of the wrong kind is a wrong answer, not a crash
                return False
        return all(self._close(answers[n], e) for n, e in self.expected.items())

    def _kind_hint(self, answers: dict) -> str | None:
        """A hint about the answer's kind (a number where a name is wanted, ...), or None."""
        for name, e in self.expected.items():
            v = answers[name]
            if isinstance(e, (bool, np.bool_)) and not isinstance(v, (bool, np.bool_)):
                return f"{name} is True or False"
            if isinstance(e, str) and not isinstance(v, str):
                return f"{name} is a name (a str)" + (f": one of {', '.join(self.choices)}" if self.choices else "")
            if _numeric(e) and not _numeric(v):
                return f"{name} is a number" if _is_number(e) else f"{name} is a list of {len(e)} numbers"
            if _numeric(e) and np.shape(v) != np.shape(e):
                return f"{name} should have {len(e)} entries" if np.ndim(e) == 1 else f"{name} is one number"
        return None

    # -- what a wrong answer may say -------------------------------------------------------------
    def leaks(self, text: str) -> str | None:
        """The expected value that ``text`` gives away, or None."""
        for name, e in self.expected.items():
            if isinstance(e, (bool, np.bool_)):
                if re.search(r"\b(True|False)\b", text):
                    return f"{name} (it says True/False)"
            elif isinstance(e, str):
                if e and e in text and not (self.choices and all(c in text for c in self.choices)):
                    return f"{name} = {e!r}"
            elif isinstance(e, (set, frozenset)):
                named = [str(x) for x in e if str(x) and str(x) in text]
                if named and not (self.choices and all(c in text for c in self.choices)):
                    return f"{name} (it names {named[0]!r})"
            elif _numeric(e):
                values = np.asarray(e, dtype=float).ravel()
                said = [float(m) for m in _NUMBER.findall(text)]
                hits = [v for v in values if v != 0 and math.isfinite(v)  # 0: said by every "at least 0"
                        and any(abs(s - v) <= max(self.rel or 0.0, 1e-9) * abs(v) + (self.abs or 0.0) for s in said)]
                # one number gives a scalar away; a list is given away by half of its entries (one
                # entry, e.g. a ratio's leading 1, may be named)
                if hits and len(hits) >= (1 if values.size == 1 else max(2, (values.size + 1) // 2)):
                    return f"{name} = {hits[0]:g}" if values.size == 1 else f"{name} (it says {len(hits)} of its entries)"
        return None

    def rejects(self, why: str = "", **answers) -> "Exercise":
        """State a plausible wrong answer (``why``: the mistake it makes) that the check must refuse.

        Tested on every :meth:`check`: :class:`ExerciseDefect` if the check accepts it."""
        missing = set(self.expected) - set(answers)
        if missing:
            raise ExerciseDefect(f"Exercise {self.k}: rejects() needs every answer, missing {', '.join(sorted(missing))}")
        self.wrong.append((answers, why))
        return self

    def self_test(self) -> None:
        """ExerciseDefect if the exercise accepts a stated wrong answer, refuses its own expected
        answer, or a hint, or what a stated wrong answer is told, gives the expected value away."""
        if self.accept is not None and not self.accepts(self.expected):
            raise ExerciseDefect(f"Exercise {self.k}: its own expected answers are refused by accept=")
        for i, h in enumerate(self.hints, 1):
            leak = self.leaks(h)
            if leak:
                raise ExerciseDefect(f"Exercise {self.k}: hint {i} gives away {leak}")
        for answers, why in self.wrong:
            said = ", ".join(f"{n} = {v!r}" for n, v in answers.items())
            if self.accepts(answers):
                raise ExerciseDefect(f"Exercise {self.k} accepts the wrong answer {said}" + (f" ({why})" if why else ""))
            leak = self.leaks(self.told(answers))
            if leak:
                raise ExerciseDefect(f"Exercise {self.k}: what the wrong answer {said} is told gives away {leak}")

    def told(self, answers: dict) -> str:
        """The hint a wrong answer is told: one about its kind, or the first hint."""
        return self._kind_hint(answers) or self.hints[0]

    def message(self, answers: dict) -> str:
        """What a wrong answer is told: :meth:`told`, and how to get the next hint."""
        return self.told(answers) + (f" (another hint: run hint({self.k}))" if len(self.hints) > 1 else "")

    def check(self, namespace: dict) -> None:
        """Check the answers in ``namespace`` (the notebook's ``globals()``) and print the verdict:
        "Exercise k: not yet - set ..." while an answer is missing, "Exercise k: correct" (then the
        ``reveal`` text) for a right one; a wrong one raises ``AssertionError("Exercise k: not yet -
        <hint>")``."""
        self.self_test()
        missing = [n for n in self.expected if n not in namespace]
        if missing:
            print(f"Exercise {self.k}: not yet - set {', '.join(missing)} in the cell above, then run this cell again")
            return
        answers = {n: namespace[n] for n in self.expected}
        if self.accepts(answers):
            print(f"Exercise {self.k}: correct" + (f" - {self.reveal()}" if self.reveal else ""))
            return
        text = self.message(answers)
        leak = self.leaks(self.told(answers))  # the hint, not the "run hint(k)" after it
        if leak:  # a kind hint built from the choices may not name the answer alone either
            raise ExerciseDefect(f"Exercise {self.k}: the message for a wrong answer gives away {leak}")
        raise AssertionError(f"Exercise {self.k}: not yet - {text}")


def hint(k: int) -> str:
    """Print (and return) the next hint of exercise ``k`` of this notebook (after its check cell ran)."""
    ex = _REGISTRY.get(k)
    if ex is None:
        text = f"Exercise {k}: run its check cell first"
    else:
        level = min(ex.hints_given, len(ex.hints) - 1)
        ex.hints_given = level + 1
        more = "" if level + 1 < len(ex.hints) else " (that is the last hint)"
        text = f"Exercise {k}, hint {level + 1}: {ex.hints[level]}{more}"
    print(text)
    return text


def strip_hidden(source: str) -> str:
    """``source`` without its hidden tests: the lines from :data:`HIDDEN_BEGIN` to
    :data:`HIDDEN_END`, both included (ValueError for an unclosed block)."""
    out, hidden = [], False
    for line in source.splitlines(keepends=True):
        mark = line.strip()
        if mark == HIDDEN_BEGIN:
            if hidden:
                raise ValueError(f"{HIDDEN_BEGIN} inside a hidden block")
            hidden = True
        elif mark == HIDDEN_END:
            if not hidden:
                raise ValueError(f"{HIDDEN_END} without {HIDDEN_BEGIN}")
            hidden = False
        elif not hidden:
            out.append(line)
    if hidden:
        raise ValueError(f"{HIDDEN_BEGIN} is not closed by {HIDDEN_END}")
    return "".join(out)

"""The exercises' checks: a right answer passes, a wrong one fails with a hint that does not say
the expected value, a missing one says which names to set; an exercise that would accept a stated
wrong answer, or whose hint gives the answer away, is refused as a teacher's error."""
import numpy as np
import pytest

from sfaloc.artefact.exercise import Exercise, ExerciseDefect, hint, strip_hidden


def _ex(**kw):
    base = dict(hints=("What does a step of the route cover?", "Divide the loop by the poses."), rel=0.02)
    base.update(kw)
    return Exercise(1, {"spacing": 0.2137}, **base)


def test_right_answer_is_correct_and_reveals_only_then(capsys):
    ex = _ex(reveal=lambda: "the poses are 0.214 m apart")
    ex.check({"spacing": 0.214})
    assert capsys.readouterr().out == "Exercise 1: correct - the poses are 0.214 m apart\n"


def test_missing_answer_says_what_to_set(capsys):
    _ex(reveal=lambda: "0.214").check({})
    out = capsys.readouterr().out
    assert out.startswith("Exercise 1: not yet - set spacing in the cell above") and "0.214" not in out


def test_wrong_answer_fails_with_the_first_hint_and_not_the_value():
    with pytest.raises(AssertionError) as err:
        _ex().check({"spacing": 0.3})
    text = str(err.value)
    assert text.startswith("Exercise 1: not yet - What does a step of the route cover?")
    assert "hint(1)" in text and "0.21" not in text


def test_hint_gives_the_next_level_then_stays_on_the_last(capsys):
    _ex()
    assert hint(1).endswith("Divide the loop by the poses. (that is the last hint)")
    assert hint(1).endswith("(that is the last hint)")
    assert "run its check cell first" in hint(99)


@pytest.mark.parametrize("answer, kind", [("0.2", "is a number"), (True, "is a number"), ([0.2, 0.2], "is one number")])
def test_an_answer_of_the_wrong_kind_is_told_its_kind(answer, kind):
    with pytest.raises(AssertionError, match=kind):
        _ex().check({"spacing": answer})


def test_stated_wrong_answer_that_is_accepted_is_a_defect():
    ex = _ex(rel=0.5).rejects(spacing=0.3, why="forgets to close the loop")
    with pytest.raises(ExerciseDefect, match=r"accepts the wrong answer spacing = 0.3 \(forgets to close the loop\)"):
        ex.check({"spacing": 0.2137})
    _ex().rejects(spacing=0.3).check({"spacing": 0.2137})  # 2 %: refuses it


@pytest.mark.parametrize("hints, kind", [
    (("It is about 0.21 m.",), "0.2137"),
    (("Think of 2.137e-1 m.",), "0.2137"),
])
def test_a_hint_that_says_the_value_is_a_defect(hints, kind):
    with pytest.raises(ExerciseDefect, match="hint 1 gives away spacing"):
        _ex(hints=hints).check({})


def test_leaks_of_bools_strings_sets_and_lists():
    b = Exercise(1, {"exact": True}, hints=("Shift theorem.",))
    assert b.leaks("It is True.") and not b.leaks("Use the shift theorem.")
    s = Exercise(2, {"name": "light_energy"}, hints=("h",), choices=("light_energy", "red"))
    assert s.leaks("Think of light_energy.") and not s.leaks("One of light_energy or red.")
    st = Exercise(3, {"which": {"knn"}}, hints=("h",))
    assert st.leaks("knn stores them")
    lst = Exercise(4, {"ratios": [1.0, 4.0, 9.0]}, rel=0.01, hints=("h",))
    assert not lst.leaks("the first is 1") and lst.leaks("1, 4 and 9")
    assert not Exercise(5, {"d": 2.0}, abs_=0.1, hints=("h",)).leaks("expand (a - b)^2 and u_1")


def test_exact_kinds_and_accept():
    assert Exercise(1, {"n": 230}, hints=("h",)).accepts({"n": 230.0})
    assert not Exercise(1, {"n": 230}, hints=("h",)).accepts({"n": 231})
    assert Exercise(1, {"s": {"a", "b"}}, hints=("h",)).accepts({"s": ["b", "a"]})
    assert not Exercise(1, {"b": True}, hints=("h",)).accepts({"b": 1})
    turn = Exercise(1, {"shift": 300}, hints=("h",), accept=lambda shift: shift % 600 == 300)
    assert turn.accepts({"shift": -300}) and not turn.accepts({"shift": "x"})
    assert Exercise(1, {"v": np.array([1.0, 2.0])}, rel=0.01, hints=("h",)).accepts({"v": [1.001, 2.0]})


def test_a_float_needs_a_tolerance_and_hints_a_tuple():
    with pytest.raises(ExerciseDefect, match="give rel= or abs_="):
        Exercise(1, {"x": 0.5}, hints=("h",))
    with pytest.raises(ExerciseDefect, match="tuple"):
        Exercise(1, {"x": 1}, hints="one string")


def test_strip_hidden():
    src = "a = 1\n### BEGIN HIDDEN TESTS\nex.rejects(a=2)\n### END HIDDEN TESTS\nex.check(globals())\n"
    assert strip_hidden(src) == "a = 1\nex.check(globals())\n"
    for bad in ("### BEGIN HIDDEN TESTS\nx\n", "### END HIDDEN TESTS\n"):
        with pytest.raises(ValueError):
            strip_hidden(bad)


def test_the_pointer_to_the_next_hint_is_no_leak():
    # exercise 1 whose answer is 1.0: "run hint(1)" names the exercise, not the answer
    ex = Exercise(1, {"floor": 1.0}, rel=0.01, hints=("Which stored pose is nearest?", "Measure the offset."))
    ex.rejects(floor=0.0).check({"floor": 1.0})
    with pytest.raises(AssertionError, match=r"run hint\(1\)"):
        ex.check({"floor": 0.5})

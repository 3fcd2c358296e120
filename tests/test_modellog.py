"""What an FMU logs, as the master keeps it (cosim.master.modellog): each distinct message once
with its count, a bounded memory however often a model logs, the order messages first came
across instances, every message to a stream as it comes, and the FMU's own explanation of a failure."""
from cosim.master.modellog import ModelLog, merged, one_line


def test_a_repeated_message_is_kept_once_with_its_count():
    log = ModelLog("motor")
    for _ in range(300):
        log.add(1, "current above the rating")
    log.add(3, "sensor out of range")
    assert [(m.instance, m.level, m.text, m.count) for m in log.messages()] == [
        ("motor", "warning", "current above the rating", 300), ("motor", "error", "sensor out of range", 1)]
    assert log.errors == 1


def test_ok_messages_are_kept_but_not_among_the_warnings():
    log = ModelLog("m")
    log.add(0, "started")
    log.add(1, "careful")
    assert [m.text for m in log.messages()] == ["careful"]
    assert [m.text for m in log.messages(least=0)] == ["started", "careful"]
    assert [m.text for m in log.messages(least=3)] == []


def test_a_text_that_changes_at_every_step_is_held_to_the_distinct_limit_and_the_rest_counted():
    log = ModelLog("m")
    for k in range(ModelLog.DISTINCT + 50):
        log.add(1, f"at step {k}: slow")
    log.add(3, "a new error, beyond the limit")
    messages = log.messages()
    assert len(messages) == ModelLog.DISTINCT + 2 and [m.text for m in messages[:2]] == ["at step 0: slow", "at step 1: slow"]
    assert [(m.status, m.text, m.count) for m in messages[-2:]] == [(1, ModelLog.OVERFLOW, 50), (3, ModelLog.OVERFLOW, 1)]
    assert log.errors == 1 and log.last_problem() == "a new error, beyond the limit"  # counted and explained all the same
    log.add(1, "at step 0: slow")  # one already kept is still counted with it
    assert log.messages()[0].count == 2 and log.messages()[-2].count == 50


def test_the_explanation_is_the_last_error_else_the_last_warning_or_worse():
    log = ModelLog("m")
    assert log.last_problem() == ""
    log.add(0, "fine")
    assert log.last_problem() == ""
    log.add(1, "only a\n  warning\n")
    assert log.last_problem() == "only a\n  warning"
    log.add(3, "the reason")
    log.add(4, "a Python call failed")  # pythonfmu's fatal line says less than the error before it
    log.add(1, "a later warning")
    assert log.last_problem() == "the reason"
    alone = ModelLog("f")
    alone.add(4, "fatal alone")
    assert alone.last_problem() == "fatal alone"


def test_several_instances_merge_in_the_order_their_messages_first_came():
    a, b = ModelLog("a"), ModelLog("b")
    b.add(1, "b first")
    a.add(1, "a second")
    b.add(3, "b third")
    a.add(1, "a second")
    assert [(m.instance, m.text, m.count) for m in merged([a, b])] == [("b", "b first", 1), ("a", "a second", 2), ("b", "b third", 1)]


def test_a_stream_gets_every_message_as_it_comes():
    seen = []
    log = ModelLog("m", stream=lambda *message: seen.append(message))
    for status, text in ((0, "x"), (1, "y"), (1, "y")):
        log.add(status, text)
    assert seen == [("m", 0, "x"), ("m", 1, "y"), ("m", 1, "y")]


def test_on_one_line_a_python_traceback_gives_way_to_the_exception_named_before_it():
    raised = ("fmi2DoStep: the slave raised ValueError: u = -1.0 is negative\nTraceback (most recent call last):\n"
              '  File "Talker.py", line 31, in do_step\n    check(self.u)\nValueError: u = -1.0 is negative')
    assert one_line(raised) == "fmi2DoStep: the slave raised ValueError: u = -1.0 is negative"
    assert one_line("The following error was detected at time 0.5:\n  division by zero") == \
        "The following error was detected at time 0.5: division by zero"  # another tool's two lines: both kept
    bare = "Traceback (most recent call last):\n  File x\nKeyError: 1"
    assert one_line(bare) == "Traceback (most recent call last): File x KeyError: 1"  # nothing before it: all of it

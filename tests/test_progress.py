"""cosim/master/progress.py in process, with its clock set by the test: what the terminal's bar
writes and when (half a second in, at most ten redraws a second, the last row always, a check of
the clock only every thousandth of the run), the notebook's bar (a display updated in place, left
saying how far the run got), and which of them a process gets.  The notebook's bar in a real
kernel is tests/test_notebook.py."""
import sys
import types

import pytest

import cosim.master.progress as progress
from cosim.master.progress import NotebookBar, Progress, TerminalBar, in_notebook


class Clock:
    def __init__(self, now: float = 100.0):
        self.now = now
        self.reads = 0

    def __call__(self):
        self.reads += 1
        return self.now


class Terminal:
    def __init__(self, tty: bool = True):
        self.parts, self.tty, self.flushes = [], tty, 0

    def isatty(self):
        return self.tty

    def write(self, text):
        self.parts.append(text)

    def flush(self):
        self.flushes += 1


@pytest.fixture
def clock(monkeypatch):
    now = Clock()
    monkeypatch.setattr(progress.time, "perf_counter", now)
    return now


def test_the_terminals_bar_says_the_fraction_the_count_and_the_times(clock):
    term = Terminal()
    bar = TerminalBar(term)
    bar.draw(250, 1000, 2.0, None)
    assert term.parts == ["\r[#######                       ]  25.0%    2.0 s elapsed,   6.0 s left"] and term.flushes == 1
    bar.draw(3, 4, 1.5, "points")
    assert term.parts[-1] == "\r[######################        ]  75.0%  3/4 points    1.5 s elapsed,   0.5 s left"
    bar.draw(0, 0, 0.2, None)  # nothing to do: done
    assert term.parts[-1] == "\r[##############################] 100.0%    0.2 s elapsed,   0.0 s left"
    bar.draw(0, 10, 0.2, None)  # nothing done yet: no estimate
    assert term.parts[-1] == "\r[                              ]   0.0%    0.2 s elapsed,   0.0 s left"
    bar.close(10, 10, 1.0, None)
    assert term.parts[-1] == "\r" + " " * 79 + "\r" and term.flushes == 5
    assert TerminalBar.on(Terminal(tty=False)) is None and TerminalBar.on(term).stream is term
    assert TerminalBar.interval == 0.1 and NotebookBar.interval == 0.2


def test_the_bar_waits_half_a_second_redraws_at_most_ten_times_a_second_and_always_shows_the_end(clock):
    term = Terminal()
    bar = Progress(stream=term)
    assert bar.enabled and bar.delay == 0.5
    bar.started(["time"], 10_000, 0.0, 0.001)
    bar.update(1000, 10_000)
    assert term.parts == []  # at once: not yet
    clock.now += 0.6
    bar.update(2000, 10_000)
    assert len(term.parts) == 1 and " 20.0%" in term.parts[0] and "0.6 s elapsed" in term.parts[0]
    clock.now += 0.05
    bar.update(3000, 10_000)
    assert len(term.parts) == 1  # within a tenth of a second of the last
    clock.now += 0.06
    bar.update(4000, 10_000)
    assert len(term.parts) == 2 and " 40.0%" in term.parts[1]
    bar.update(10_000, 10_000)  # the end, however soon
    assert len(term.parts) == 3 and "100.0%" in term.parts[2]
    bar.__exit__()
    bar.__exit__()  # once only
    assert term.parts[3:] == ["\r" + " " * 79 + "\r"]


def test_between_two_checks_of_the_clock_a_thousandth_of_the_run_passes(clock):
    bar = Progress(stream=Terminal(), delay=0.0)
    bar.started(["time"], 100_000, 0.0, 0.001)
    before = clock.reads
    for k in range(1, 101):  # 100 rows: up to a thousandth of 100 000 after the first look
        bar.update(k, 100_000)
    assert clock.reads - before == 1
    bar.update(101, 100_000)
    assert clock.reads - before == 2
    small = Progress(stream=Terminal(), delay=0.0)
    small.started(["time"], 10, 0.0, 1.0)
    before = clock.reads
    for k in range(1, 6):
        small.update(k, 10)
    assert clock.reads - before == 5  # a run of ten rows is looked at every row


def test_as_an_observer_the_bar_counts_the_rows_beyond_the_first(clock):
    term = Terminal()
    bar = Progress(stream=term, delay=0.0, label=None)
    bar.started(["time", "a.y"], 4, 0.0, 0.5)
    bar.rows([(0.0, 1.0), (0.5, 1.0)])
    assert "25.0%" in term.parts[-1]
    clock.now += 1.0
    bar.rows([(1.0, 1.0), (1.5, 1.0), (2.0, 1.0)])
    assert "100.0%" in term.parts[-1] and "1.0 s elapsed" in term.parts[-1]
    bar.finished(None)
    assert term.parts[-1] == "\r" + " " * 79 + "\r"


def test_without_a_bar_the_command_line_notes_a_long_run_and_the_api_stays_silent(clock):
    for note, said in ((True, True), (False, False)):
        stream = Terminal(tty=False)
        bar = Progress(stream=stream, note=note)
        assert not bar.enabled
        bar.started(["time"], 1_000_000, 0.0, 0.001)
        clock.now += 2.0
        bar.rows([(0.0,)] * 1001)
        assert bool(stream.parts) is said
    disabled = Progress(enabled=False, stream=Terminal())
    assert disabled.bar is None and not disabled.enabled


class FakeHandle:
    def __init__(self, shown):
        self.shown = [shown]

    def update(self, shown, raw=False):
        assert raw
        self.shown.append(shown)


def test_the_notebooks_bar_is_one_display_updated_in_place_and_left_saying_how_it_ended(monkeypatch):
    displays = []

    def display(shown, raw=False, display_id=False):
        assert raw and display_id is True
        displays.append(FakeHandle(shown))
        return displays[-1]

    import IPython.display

    monkeypatch.setattr(IPython.display, "display", display)
    bar = NotebookBar()
    bar.draw(1, 4, 2.0, "points")
    bar.draw(2, 4, 3.0, None)
    bar.close(4, 4, 5.25, "points")
    assert len(displays) == 1
    first, second, last = displays[0].shown
    assert first == {"text/plain": "[#######                       ] 25.0%  1/4 points  2.0 s elapsed, 6.0 s left",
                     "text/html": '<progress value="1" max="4" style="width: 30em"></progress> 25.0%  1/4 points  2.0 s elapsed, 6.0 s left'}
    assert second["text/plain"] == "[###############               ] 50.0%  2/4 steps  3.0 s elapsed, 3.0 s left"
    assert last == {"text/plain": "[##############################] done: 4/4 points in 5.2 s",
                    "text/html": '<progress value="4" max="4" style="width: 30em"></progress> done: 4/4 points in 5.2 s'}
    stopped = NotebookBar()
    stopped.close(3, 10, 1.0, None)
    assert displays[1].shown == [{"text/plain": "[#########                     ] stopped: 3/10 steps in 1.0 s",
                                  "text/html": '<progress value="3" max="10" style="width: 30em"></progress> stopped: 3/10 steps in 1.0 s'}]
    NotebookBar().draw(0, 0, 0.0, "<b>")  # nothing to do, and a label that is not HTML
    assert displays[2].shown[0] == {
        "text/plain": "[##############################] 100.0%  0/0 <b>  0.0 s elapsed, 0.0 s left",
        "text/html": '<progress value="0" max="1" style="width: 30em"></progress> 100.0%  0/0 &lt;b&gt;  0.0 s elapsed, 0.0 s left'}
    NotebookBar().draw(0, 10, 4.0, None)  # nothing done yet: no time left can be told
    assert displays[3].shown[0]["text/plain"] == "[                              ] 0.0%  0/10 steps  4.0 s elapsed, 0.0 s left"


def test_a_jupyter_kernel_gets_the_notebooks_bar_and_a_terminal_ipython_does_not(monkeypatch):
    monkeypatch.delitem(sys.modules, "IPython", raising=False)
    assert not in_notebook()  # no IPython loaded
    shell = types.SimpleNamespace()
    monkeypatch.setitem(sys.modules, "IPython", types.SimpleNamespace(get_ipython=lambda: shell))
    assert not in_notebook()  # IPython in a terminal: a shell without a kernel
    shell.kernel = None
    assert not in_notebook()
    shell.kernel = object()
    assert in_notebook()
    assert isinstance(Progress().bar, NotebookBar) and Progress(stream=Terminal(tty=False)).bar is None
    assert isinstance(Progress(stream=Terminal()).bar, TerminalBar)  # a stream given: that stream
    assert Progress(enabled=False).bar is None
    monkeypatch.setitem(sys.modules, "IPython", types.SimpleNamespace(get_ipython=lambda: None))
    assert not in_notebook()
    monkeypatch.setitem(sys.modules, "IPython", types.SimpleNamespace())  # half imported
    assert not in_notebook()


def test_through_progress_the_notebooks_bar_counts_what_it_is_told_and_ends_with_the_count(clock, monkeypatch):
    displays = []

    def display(shown, raw=False, display_id=False):
        displays.append(FakeHandle(shown))
        return displays[-1]

    import IPython.display

    monkeypatch.setattr(IPython.display, "display", display)
    monkeypatch.setattr(progress, "in_notebook", lambda: True)
    with Progress(label="points") as bar:
        assert isinstance(bar.bar, NotebookBar)
        clock.now += 1.0
        bar.update(1, 4)
        clock.now += 1.0
        bar.update(4, 4)
        clock.now += 0.5
    shown = [s["text/plain"].split("] ", 1)[1] for s in displays[0].shown]
    assert shown == ["25.0%  1/4 points  1.0 s elapsed, 3.0 s left", "100.0%  4/4 points  2.0 s elapsed, 0.0 s left",
                     "done: 4/4 points in 2.5 s"]
    terminal = Terminal()
    steps = Progress(stream=terminal, delay=0.0, label="points")
    steps.update(2, 8)
    assert "  2/8 points  " in terminal.parts[-1]


def test_the_note_of_a_long_run_says_its_steps_and_the_time_it_needs_as_soon_as_it_can_tell(clock):
    """A second in and a step done, the pace is known: a run that needs more than a minute more
    is said once, with its steps, its end and the time left at that pace; one that needs a
    minute or less is not."""
    stream = Terminal(tty=False)
    bar = Progress(stream=stream)
    bar.started(["time"], 1000, 0.0, 0.001)
    bar.rows([(0.0,)])  # the first row: no step done yet
    clock.now += 2.0
    bar.rows([(0.0,)])
    assert "".join(stream.parts) == ("note: this run has 1,000 steps to t = 1 s; at the pace of its first 2 s it needs about "
                                     "33 minutes more (no progress bar: --quiet or no terminal; Ctrl-C stops it and keeps what it "
                                     "recorded)\n")
    bar.rows([(0.0,)] * 10)
    assert len(stream.parts) == 1  # once
    for steps, said in ((31, False), (32, True)):  # 60 s left is not more than a minute; 62 s is
        stream = Terminal(tty=False)
        bar = Progress(stream=stream)
        bar.started(["time"], steps, 0.0, 1.0)
        bar.rows([(0.0,)])
        clock.now += 2.0
        bar.rows([(1.0,)])
        assert bool(stream.parts) is said, steps

"""The CSV writer as the master's observer, in-process: every interval-th row from the first and
the last one always, grid times as the step's decimals, values as Python writes them back
exactly, the file invisible until it is whole, nothing left when no row came."""
import csv
import os
import stat
from decimal import Decimal

import pytest

from cosim.master.formats import grid_time
from cosim.master.formats.csvfile import Csv
from cosim.master.recording import CsvWriter, ResultFile


@pytest.mark.parametrize("start, step, k, text", [
    ("0", "0.001", 0, "0"), ("0", "0.001", 9, "0.009"), ("0", "0.001", 1000, "1"), ("0", "0.1", 3, "0.3"),
    ("1.5", "0.25", 2, "2"), ("-1", "0.5", 1, "-0.5"), ("0", "1e-05", 3, "0.00003"), ("100", "10", 1000, "10100"),
])
def test_grid_time_is_the_exact_decimal_of_t0_plus_k_h(start, step, k, text):
    assert grid_time(Decimal(start), Decimal(step), k) == text


def rows(n, step=0.001):
    return [(k * step, k * 1.5, k % 2 == 0, k) for k in range(n)]


def read(path):
    with open(path, newline="") as f:
        return list(csv.reader(f))


@pytest.mark.parametrize("interval, expected", [(1, list(range(7))), (2, [0, 2, 4, 6]), (4, [0, 4, 6]), (10, [0, 6])])
def test_every_interval_th_row_and_the_last(tmp_path, interval, expected):
    writer = CsvWriter(tmp_path / "out.csv", interval)
    writer.started(["time", "a", "b", "c"], 6, 0.0, 0.001)
    writer.rows(rows(3))
    writer.rows(rows(7)[3:])  # blocks of any size
    writer.close()
    table = read(tmp_path / "out.csv")
    assert table[0] == ["time", "a", "b", "c"]
    assert [row[0] for row in table[1:]] == [grid_time(Decimal("0"), Decimal("0.001"), k) for k in expected]
    assert [row[1:] for row in table[1:]] == [[repr(k * 1.5), "1" if k % 2 == 0 else "0", str(k)] for k in expected]
    assert writer.written == len(expected) and writer.last_time == table[-1][0]


def test_values_are_written_as_python_reads_them_back_exactly(tmp_path):
    values = [0.1 + 0.2, 1e-300, -2.5e17, 123456789.12345679, 5e-324]
    writer = CsvWriter(tmp_path / "v.csv")
    writer.started(["time", "x"], len(values) - 1, 0.0, 1.0)
    writer.rows([(float(k), v) for k, v in enumerate(values)])
    writer.close()
    assert [float(row[1]) for row in read(tmp_path / "v.csv")[1:]] == values


def test_the_file_appears_whole_or_not_at_all_with_the_umask_permissions(tmp_path):
    target = tmp_path / "out.csv"
    target.write_text("old\n")
    old = os.umask(0o027)
    try:
        writer = CsvWriter(target)
        writer.started(["time", "a"], 3, 0.0, 0.5)
    finally:
        os.umask(old)
    writer.rows([(0.0, 1.0), (0.5, 2.0)])
    assert target.read_text() == "old\n"  # while the run goes, the old file stays as it was
    (hidden,) = [p for p in tmp_path.iterdir() if p != target]
    assert hidden.name.startswith(".out.csv.") and hidden.name.endswith(".partial")
    writer.close()
    assert read(target) == [["time", "a"], ["0", "1.0"], ["0.5", "2.0"]]
    assert sorted(tmp_path.iterdir()) == [target] and stat.S_IMODE(target.stat().st_mode) == 0o640
    writer.close()  # a second close changes nothing
    assert read(target)[-1] == ["0.5", "2.0"]


def test_a_run_without_rows_leaves_no_file(tmp_path):
    writer = CsvWriter(tmp_path / "none.csv")
    writer.started(["time"], 10, 0.0, 1.0)
    writer.close()
    assert list(tmp_path.iterdir()) == [] and writer.written == 0


def test_finished_closes(tmp_path):
    writer = CsvWriter(tmp_path / "f.csv", 5)
    writer.started(["time", "a"], 2, 0.0, 1.0)
    writer.rows([(0.0, 1.0), (1.0, 2.0), (2.0, 3.0)])
    writer.finished(None)
    assert read(tmp_path / "f.csv") == [["time", "a"], ["0", "1.0"], ["2", "3.0"]]


def test_before_it_starts_the_writer_has_written_nothing_and_closing_it_is_harmless(tmp_path):
    writer = CsvWriter(tmp_path / "x.csv")
    assert writer.written == 0 and writer.last_time is None
    writer.close()
    assert list(tmp_path.iterdir()) == []


def test_lines_end_in_a_bare_newline(tmp_path):
    writer = CsvWriter(tmp_path / "n.csv")
    writer.started(["time", "a"], 1, 0.0, 1.0)
    writer.rows([(0.0, 1.0), (1.0, 2.0)])
    writer.close()
    assert (tmp_path / "n.csv").read_bytes() == b"time,a\n0,1.0\n1,2.0\n"


SPECIAL = [0.0, -0.0, 1.0, -150.0, 0.1, 1e16, 1e-5, 1e-4, 2.5e-7, 5e-324, 1.7976931348623157e308, 123456789012345678.0,
           3.599999999999999, 0.30000000000000004]


@pytest.mark.parametrize("start, step, n", [(0.0, 1e-3, 3000), (0.5, 0.002, 999), (-1.0, 0.1, 30), (1e-7, 1e-7, 300), (1e6, 1e-3, 1500)])
def test_the_c_row_formatter_writes_the_python_lines_byte_for_byte(tmp_path, monkeypatch, start, step, n):
    """loop.c's cosim_csv_rows (every column a float, every row written) against the writer's
    Python lines, on random floats of every magnitude and the cases float.__repr__ is particular
    about; and a row off the grid (an FMU's last successful time) falls back to the Python lines."""
    import random

    from cosim.master import native

    assert native.csv_rows() is not None, native.library()[1]
    rnd = random.Random(n)
    rows = [(start + k * step, *[rnd.choice(SPECIAL) if rnd.random() < 0.3 else rnd.uniform(-1e3, 1e3) * 10 ** rnd.randint(-15, 15)
                                for _ in range(6)]) for k in range(n + 1)]
    rows[-1] = (rows[-1][0] + 0.3 * step, *rows[-1][1:])  # off the grid
    texts = {}
    for kind in ("c", "python"):
        if kind == "python":
            monkeypatch.setattr(native, "csv_rows", lambda: None)
        writer = CsvWriter(tmp_path / f"{kind}.csv")
        writer.started(["time", *"abcdef"], n, start, step)
        for i in range(0, len(rows), 1024):
            writer.rows(rows[i:i + 1024])
        assert (writer._out._fast is not None) == (kind == "c")  # the CSV format chose its writer of lines
        writer.close()
        texts[kind] = (tmp_path / f"{kind}.csv").read_bytes()
    assert texts["c"] == texts["python"]
    assert texts["c"].count(b"\n") == n + 2


def test_the_c_row_formatter_gives_back_every_number_text_it_has_python_make(tmp_path):
    """cosim_csv_rows has CPython format each number (PyOS_double_to_string, PyMem_Malloc'd) and
    frees each text: a thousand blocks of rows leave Python's traced memory where it was."""
    import tracemalloc

    from cosim.master import native

    assert native.csv_rows() is not None, native.library()[1]
    def block(b):  # 1024 rows on the writer's time grid, so that the C formatter writes them all
        return [((1024 * b + k) * 1e-3, 1.0 / (k + 1), -123.456 * k, 1e-9 * k) for k in range(1024)]

    writer = CsvWriter(tmp_path / "c.csv")
    writer.started(["time", "a", "b", "c"], 51 * 1024, 0.0, 1e-3)
    writer.rows(block(0))  # the first block chooses the formatter and warms what stays (the file's buffer, caches)
    csv, written = writer._out, []  # the CSV format writing the file
    fast = csv._fast
    csv._fast = lambda *args: written.append(fast(*args)) or written[-1]
    tracemalloc.start()
    try:
        base = tracemalloc.get_traced_memory()[0]
        for b in range(1, 51):
            writer.rows(block(b))
        grown = tracemalloc.get_traced_memory()[0] - base
    finally:
        tracemalloc.stop()
    writer.close()
    assert len(written) == 50 and min(written) > 0 and grown < 100_000, f"{grown} bytes more after 50 blocks of 1024 rows"


def test_the_writer_says_what_its_file_holds(tmp_path):
    import io

    writer = CsvWriter(tmp_path / "s.csv")
    assert writer.summary() == f"wrote nothing to {tmp_path / 's.csv'}: no row was recorded"
    writer.started(["time", "a.y"], 2, 0.0, 0.5)
    writer.rows([(0.0, 1.0), (0.5, 2.0)])
    writer.rows([(1.0, 3.0)])
    writer.close()
    assert writer.summary() == f"wrote 3 rows up to t = 1 s to {tmp_path / 's.csv'}"
    one = CsvWriter(io.StringIO())
    one.started(["time"], 0, 0.0, 1.0)
    one.rows([(0.0,)])
    one.close()
    assert one.summary() == "wrote 1 row up to t = 0 s to standard output"
    one.failed = True
    assert one.summary() is None


@pytest.mark.parametrize("number, decimal", [
    (0.009, (9, 3)), (0.5, (5, 1)), (2.0, (2, 0)), (0.0, (0, 0)), (12.25, (1225, 2)), (1e-05, (1, 5)), (2.5e-05, (25, 6)),
    (1e-300, (1, 300)), (1.5e20, (150000000000000000000, 0)), (1e16, (10000000000000000, 0)), (-0.25, (-25, 2)), (123456.0, (123456, 0)),
])
def test_a_number_is_the_shortest_decimal_that_reads_back_as_it(number, decimal):
    from cosim.master.formats import _decimal

    assert _decimal(number) == decimal
    digits, places = decimal
    assert float(f"{digits}e-{places}") == number


@pytest.mark.parametrize("start, step, k, text", [
    (0.0, 0.001, 9, "0.009"), (0.0, 0.1, 3, "0.3"), (0.5, 0.25, 2, "1"), (0.0, 1.0, 7, "7"), (-0.5, 0.25, 1, "-0.25"),
    (-1.0, 0.5, 1, "-0.5"), (1e-05, 1e-05, 2, "0.00003"), (2.0, 1e-05, 100000, "3"), (0.0, 2.5e-05, 3, "0.000075"),
    (10.0, 0.1, 5, "10.5"), (0.0, 1e20, 2, "200000000000000000000"), (0.25, 0.5, 3, "1.75"), (0.125, 0.5, 1, "0.625"),
])
def test_grid_times_are_exact_decimals(start, step, k, text):
    from cosim.master.formats import grid_time

    assert grid_time(start, step, k) == text


def _formatted(rows, *, k0=0, t0=0.0, h=0.5, start=0, step=5, places=1, capacity=None, nrows=None):
    """cosim_csv_rows called directly: (its result, the bytes it wrote)."""
    import ctypes
    from array import array

    from cosim.master import native

    function = native.csv_rows()
    assert function is not None, native.library()[1]
    values = array("d", [v for row in rows for v in row])
    capacity = 4096 if capacity is None else capacity
    out = ctypes.create_string_buffer(capacity + 16)
    n = function(values.buffer_info()[0], len(rows) if nrows is None else nrows, len(rows[0]), k0, t0, h, start, step, places,
                 out, capacity)
    return n, out.raw[:max(n, 0)]


def test_the_c_formatter_writes_exactly_the_rows_it_is_given_and_fills_its_capacity_to_the_byte():
    """The formatter's contract, read from outside: n rows of the buffer and no more, the bytes it
    wrote returned; a block that needs exactly `capacity` bytes fits, one more byte does not (-1:
    the Python lines write it), whether the time or a value is what overflows."""
    rows = [(0.0, 1.0), (0.5, -2.5), (1.0, 3.0)]
    n, text = _formatted(rows, nrows=2)
    assert (n, text) == (len(b"0,1.0\n0.5,-2.5\n"), b"0,1.0\n0.5,-2.5\n")
    whole = b"0,1.0\n0.5,-2.5\n1,3.0\n"
    assert _formatted(rows, capacity=len(whole)) == (len(whole), whole)
    for capacity in range(len(whole)):
        assert _formatted(rows, capacity=capacity)[0] == -1, capacity
    assert _formatted([(0.0,)], capacity=2) == (2, b"0\n")  # a time-only row: the time and its newline
    assert _formatted([(0.0,)], capacity=1)[0] == -1


def test_the_c_formatter_refuses_a_row_off_the_grid_and_grid_integers_that_could_overflow():
    """-2 (the Python lines write the block) for a time that is not t0 + k*h, for |start| or
    |k * step| past half of the long long range; both signs of start refused alike."""
    assert _formatted([(0.0, 1.0), (0.6, 2.0)])[0] == -2
    half = (2**63 - 1) // 2
    assert _formatted([(0.0, 1.0)], start=half, step=0, places=0)[0] > 0
    for start in (half + 1, -half - 1, 2**62 + 2**61):
        assert _formatted([(0.0, 1.0)], start=start, step=0, places=0)[0] == -2, start
    assert _formatted([(0.5, 1.0)], k0=1, start=0, step=half, places=0)[0] > 0
    assert _formatted([(0.5, 1.0)], k0=1, start=0, step=half + 1, places=0)[0] == -2


def test_the_c_formatter_writes_negative_grid_times_as_python_does():
    """Times before zero: the grid's integers negative, their magnitude and sign written as the
    Python lines write them (-1, -0.5, 0, 0.5), also where a block starts past its first row."""
    rows = [(-1.0, 1.0), (-0.5, 2.0), (0.0, 3.0), (0.5, 4.0)]
    assert _formatted(rows, t0=-1.0, start=-10, step=5) == (len(b"-1,1.0\n-0.5,2.0\n0,3.0\n0.5,4.0\n"),
                                                             b"-1,1.0\n-0.5,2.0\n0,3.0\n0.5,4.0\n")
    assert _formatted([(-0.25, 1.0)], k0=3, t0=-1.0, h=0.25, start=-100, step=25, places=2) == (len(b"-0.25,1.0\n"), b"-0.25,1.0\n")
    assert _formatted([(-7.0, 1.0)], t0=-7.0, h=1.0, start=-7, step=1, places=0) == (len(b"-7,1.0\n"), b"-7,1.0\n")


def test_a_string_column_is_quoted_so_that_a_text_like_a_number_stays_text(tmp_path):
    """docs/cli.md's rule: a String always in double quotes ("3" is text, 3 a number), a quote in
    it doubled; Booleans as 1 and 0, integers as they are, Binaries in hexadecimal."""
    writer = CsvWriter(tmp_path / "s.csv")
    writer.started(["time", "m.text", "m.flag", "m.count", "m.data"], 1, 0.0, 1.0)
    writer.rows([(0.0, "3", True, 7, b"\x01\xff"), (1.0, 'say "hi", then', False, -2, b"")])
    writer.close()
    assert (tmp_path / "s.csv").read_text() == 'time,m.text,m.flag,m.count,m.data\n0,"3",1,7,01ff\n1,"say ""hi"", then",0,-2,\n'


def test_a_row_off_the_grid_is_written_at_its_own_time():
    """The last successful time of an FMU that asked to end the run (0.25 on a grid of 0.1) is
    written as it is, the grid's times as their decimals."""
    import io

    out = io.StringIO()
    writer = CsvWriter(out)
    writer.started(["time", "a"], 3, 0.0, 0.1)
    writer.rows([(0.0, 1.0), (0.1, 2.0), (0.2, 3.0), (0.25, 4.0)])
    writer.close()
    assert [line.split(",")[0] for line in out.getvalue().splitlines()[1:]] == ["0", "0.1", "0.2", "0.25"]
    assert writer.summary() == "wrote 4 rows up to t = 0.25 s to standard output"


def test_the_c_formatter_takes_every_block_of_the_longest_numbers(tmp_path):
    """Its buffer holds the longest text a number can have (-1.7976931348623157e+308, 24
    characters) in every column of every row: the fast path writes each block, not the Python lines."""
    widest = -1.7976931348623157e308
    for width in (1, 2, 3, 8):
        writer = CsvWriter(tmp_path / f"w{width}.csv")
        writer.started(["time", *(f"v{i}" for i in range(width))], 2047, 123456.789, 1e-9)
        results = []
        writer.rows([(123456.789 + k * 1e-9, *[widest] * width) for k in range(1)])
        csv = writer._out  # the CSV format writing the file
        fast = csv._fast
        assert fast is not None
        csv._fast = lambda *args: results.append(fast(*args)) or results[-1]
        for b in range(2):
            writer.rows([(123456.789 + k * 1e-9, *[widest] * width) for k in range(1 + 1024 * b, 1 + 1024 * (b + 1))])
        writer.close()
        assert len(results) == 2 and min(results) > 0, (width, results)


def test_a_file_that_cannot_be_made_is_an_output_error_that_names_it_and_nothing_more_is_said(tmp_path):
    from cosim.master.recording import OutputError

    target = tmp_path / "missing" / "x.csv"
    writer = CsvWriter(target)
    with pytest.raises(OutputError) as info:
        writer.started(["time"], 1, 0.0, 1.0)
    assert str(info.value) == f"cannot write {str(target)!r}: No such file or directory"
    assert writer.failed is True and writer.summary() is None


def test_a_stream_that_cannot_be_flushed_is_an_output_error_saying_how_far_it_got():
    import io

    from cosim.master.recording import OutputError

    class Full(io.StringIO):
        def flush(self):
            raise OSError(28, "No space left on device")

    writer = CsvWriter(Full())
    writer.started(["time", "a"], 1, 0.0, 1.0)
    writer.rows([(0.0, 1.0), (1.0, 2.0)])
    with pytest.raises(OutputError) as info:
        writer.close()
    assert str(info.value) == "cannot write standard output: No space left on device (after 2 rows)"
    assert writer.summary() is None


def test_a_file_that_cannot_be_put_in_place_is_an_output_error_and_what_was_there_stays(tmp_path):
    """The target turned into a folder while the run wrote: the file cannot replace it; the error
    says so and the folder is as it was."""
    from cosim.master.recording import OutputError

    target = tmp_path / "out.csv"
    writer = CsvWriter(target)
    writer.started(["time", "a"], 1, 0.0, 1.0)
    writer.rows([(0.0, 1.0)])
    target.mkdir()
    (target / "kept").write_text("mine")
    with pytest.raises(OutputError) as info:
        writer.close()
    assert str(info.value).startswith(f"cannot write {str(target)!r}: ") and str(info.value).endswith(
        f"(after 1 rows); nothing was kept: {str(target)!r} was not created")
    assert [p.name for p in tmp_path.iterdir()] == ["out.csv"] and (target / "kept").read_text() == "mine"


def test_a_format_given_writes_whatever_the_files_name(tmp_path):
    for writer in (CsvWriter(tmp_path / "a.log"), ResultFile(tmp_path / "b.log", format=Csv), ResultFile(tmp_path / "c.csv")):
        writer.started(["time", "a", "b", "c"], 6, 0.0, 0.001)
        writer.rows(rows(7))
        writer.close()
    assert (tmp_path / "a.log").read_bytes() == (tmp_path / "b.log").read_bytes() == (tmp_path / "c.csv").read_bytes()
    assert read(tmp_path / "c.csv")[1] == ["0", "0.0", "1", "0"]

"""docs/testing.md's module-to-tests table is the one tests/module_map.py makes from today's
tests, and every module and C source has a test file of its own, one that imports it or one that
names it."""
import module_map


def test_the_pages_module_map_is_todays():
    assert module_map.page_section() == module_map.markdown(), "python tests/module_map.py --write"


def test_every_module_and_c_source_has_tests_that_name_it():
    table = module_map.module_map()
    assert [m for m, tests in table.items() if not tests] == []
    sources = {p.relative_to(module_map.ROOT).as_posix() for p in module_map.c_sources()}
    assert len(sources) >= 10 and sources <= set(table) and "cosim.master.algorithms" in table
